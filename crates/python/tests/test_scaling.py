"""Scaling: the folder example scores recordings on all cores (threads) and on a local Dask
cluster of two worker processes, with the `mvnx` CLI's summaries."""

import gzip
import importlib.util
import json
import os
import shutil

import pytest

from conftest import FIXTURES, ROOT


def load_example():
    spec = importlib.util.spec_from_file_location("score_folder", ROOT / "crates/python/examples/score_folder.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def folder(tmp_path_factory, cli):
    """Six recordings (the fixtures, plain and gzip, in a subfolder), a broken file, and the
    CLI's mean REBA per recording."""
    d = tmp_path_factory.mktemp("recordings")
    (d / "sub").mkdir()
    paths = []
    for i in range(2):
        for f in FIXTURES:
            p = d / ("sub" if i else ".") / f"{f.stem}-{i}.mvnx"
            shutil.copy(f, p)
            paths.append(p)
    gz = d / "sub" / "packed.mvnx.gz"
    with open(FIXTURES[0], "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    paths.append(gz)
    (d / "broken.mvnx").write_text("<mvnx>")
    out = tmp_path_factory.mktemp("cli")
    means = {}
    for p in paths:
        cli("mvnx", "score", p, "--output-dir", out, "--no-frames")
        stem = p.name.removesuffix(".gz").removesuffix(".mvnx")
        means[str(p)] = json.loads((out / f"{stem}.summary.json").read_text())["summary"]["reba"]["mean"]
    return d, means


def check(table, means, folder_path):
    assert len(table) == len(means) + 1
    ok = table[table["error"].isna()]
    assert dict(zip(ok["file"], ok["reba_mean"])) == means
    broken = table[table["error"].notna()]
    assert list(broken["file"]) == [str(folder_path / "broken.mvnx")]
    assert "broken.mvnx" in broken["error"].iloc[0]


def test_threads(folder):
    d, means = folder
    example = load_example()
    check(example.score_with_threads(example.recordings(d)), means, d)


def test_dask_local_cluster_of_two_workers(folder):
    if os.environ.get("ERGO_TELEOP_REQUIRE_DASK") != "1":
        pytest.importorskip("dask.distributed")
    d, means = folder
    example = load_example()
    check(example.score_with_dask(example.recordings(d), n_workers=2), means, d)
