"""MVNX: the package's header, frames, per-frame REBA, summary and optimal frame equal an
independent XML parse and the `mvnx` CLI on the real fixtures."""

import gzip
import json
import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

import ergo_teleop as et
from conftest import FIXTURES


def ids(p):
    return p.name


@pytest.fixture(scope="module", params=FIXTURES, ids=ids)
def scored_by_cli(request, cli, tmp_path_factory):
    """(fixture, CLI frames DataFrame, CLI summary.json, CLI optimal JSON)."""
    path = request.param
    out = tmp_path_factory.mktemp(path.stem)
    cli("mvnx", "score", path, "--output-dir", out)
    frames = pd.read_csv(out / f"{path.stem}.frames.csv")
    report = json.loads((out / f"{path.stem}.summary.json").read_text())
    optimal = json.loads(cli("mvnx", "optimal", path).stdout)
    return path, frames, report, optimal


def test_reba_frames_equal_cli_csv(scored_by_cli):
    path, want, _, _ = scored_by_cli
    got = et.score_frames(path)
    assert list(got.columns) == list(want.columns) == et.CSV_COLUMNS
    assert len(got) == len(want) > 0
    pd.testing.assert_frame_equal(got, want, check_dtype=False)


def test_summary_and_optimal_equal_cli(scored_by_cli):
    path, frames, report, optimal = scored_by_cli
    table, got = et.score_recording(path)
    assert got["summary"] == report["summary"]
    assert got["optimal"] == report["optimal"] == optimal
    for key in ("frames_read", "special_frames", "frames_scored", "frames_with_errors"):
        assert got[key] == report[key], key
    assert et.summary(path) == report["summary"]
    assert et.optimal_frame(path) == optimal
    assert len(table) == len(frames)


def test_imu_thesis_profile_and_task_equal_cli(cli, tmp_path):
    path = FIXTURES[0]
    cli("mvnx", "score", path, "--output-dir", tmp_path, "--profile", "imu-thesis",
        "--load-kg", "7", "--coupling", "poor", "--repeated")
    want = pd.read_csv(tmp_path / f"{path.stem}.frames.csv")
    task = {"load": {"load_kg": 7.0}, "coupling": "poor", "activity": {"repeated_small_range": True}}
    got = et.score_frames(path, profile="imu_thesis", task=task)
    pd.testing.assert_frame_equal(got, want, check_dtype=False)
    assert not got["reba"].equals(et.score_frames(path)["reba"])


def test_gzip_equals_plain(tmp_path):
    path = FIXTURES[0]
    gz = tmp_path / "rec.mvnx.gz"
    with open(path, "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    pd.testing.assert_frame_equal(et.score_frames(gz), et.score_frames(path))
    assert et.Recording(gz).header == et.Recording(path).header


def xml_frames(path):
    """An independent parse: the <frame> elements' attributes and arrays (ElementTree)."""
    root = ET.parse(path).getroot()
    frames = []
    for f in root.findall(".//{*}frame"):
        values = {c.tag.split("}")[1]: np.array(c.text.split(), dtype=float) if c.text else np.empty(0) for c in f}
        frames.append((f.attrib, values))
    segments = [s.attrib["label"] for s in root.findall(".//{*}segments/{*}segment")]
    return root, frames, segments


@pytest.mark.parametrize("path", FIXTURES, ids=ids)
def test_header_and_channels_equal_xml(path):
    root, frames, segments = xml_frames(path)
    rec = et.Recording(path, channels=["position", "jointAngleErgo", "orientation"])
    subject = root.find("{*}subject").attrib
    assert rec.header["subject"]["frame_rate_hz"] == float(subject["frameRate"])
    if "configuration" in subject:
        assert rec.header["subject"]["configuration"] == subject["configuration"]
    assert len(segments) == int(subject["segmentCount"]) > 0
    assert [s["label"] for s in rec.header["segments"]] == segments
    # Chunked iteration (7 frames a chunk) gives every frame, in order, with its arrays.
    chunks = list(rec.iter_chunks(frames=7))
    assert len(chunks) == -(-len(frames) // 7)
    got_time = np.concatenate([c["time_s"] for c in chunks])
    assert np.array_equal(got_time, [float(a["time"]) / 1000 for a, _ in frames])
    got_normal = np.concatenate([c["normal"] for c in chunks])
    assert np.array_equal(got_normal, [a.get("type") == "normal" for a, _ in frames])
    for channel in ("position", "jointAngleErgo", "orientation"):
        got = np.concatenate([c[channel] for c in chunks])
        for row, (_, values) in zip(got, frames):
            if channel in values:
                assert np.array_equal(row, values[channel]), channel
            else:
                assert np.all(np.isnan(row)) or row.size == 0
    # Channels not asked for are not read.
    assert "velocity" not in chunks[0]


def test_read_all_equals_chunks():
    rec = et.Recording(FIXTURES[0], channels=["position"])
    a = rec.read_all()
    b = et.Recording(FIXTURES[0], channels=["position"]).iter_chunks(frames=1 << 20)
    b = next(b)
    assert np.array_equal(a["position"], b["position"], equal_nan=True)


def test_errors_name_file_and_field(tmp_path):
    with pytest.raises(et.ErgoError, match="nope.mvnx"):
        et.score_frames(tmp_path / "nope.mvnx")
    with pytest.raises(et.ErgoError, match="channel"):
        et.Recording(FIXTURES[0], channels=["positions"])
    with pytest.raises(et.ErgoError, match="load_kg"):
        et.score_frames(FIXTURES[0], task={"load": {"load_kg": -3.0}})
    with pytest.raises(et.ErgoError, match="profile"):
        et.score_frames(FIXTURES[0], profile="owas")
    truncated = tmp_path / "cut.mvnx"
    data = FIXTURES[0].read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(et.ErgoError, match="cut.mvnx"):
        et.score_frames(truncated)


# About 50 MB (7.75 kB a full-body frame); ERGO_TELEOP_LARGE_FRAMES=32000 gives the 250 MB.
LARGE_FRAMES = int(os.environ.get("ERGO_TELEOP_LARGE_FRAMES", "6500"))

MEASURE = textwrap.dedent(
    """
    import resource, sys, json
    import ergo_teleop as et
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rows, total = 0, 0
    for chunk in et.iter_score_frames(sys.argv[1], chunk_frames=4096):
        rows += len(chunk)
        total += int(chunk["reba"].sum())
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"rows": rows, "reba_sum": total, "base_kib": base, "peak_kib": peak}))
    """
)


def test_large_recording_bounded_memory(cli, tmp_path):
    path = tmp_path / "large.mvnx"
    cli("mvnx", "generate", path, "--frames", LARGE_FRAMES)
    size_mib = path.stat().st_size / 2**20
    assert size_mib > LARGE_FRAMES * 7e-3, size_mib
    out = subprocess.run([sys.executable, "-c", MEASURE, str(path)], capture_output=True, text=True, check=True)
    m = json.loads(out.stdout)
    cli("mvnx", "score", path, "--output-dir", tmp_path, "--no-frames")
    report = json.loads((tmp_path / "large.summary.json").read_text())
    assert m["rows"] == report["frames_scored"] == LARGE_FRAMES
    assert m["reba_sum"] == pytest.approx(report["summary"]["reba"]["mean"] * LARGE_FRAMES, abs=1e-6)
    grown_mib = (m["peak_kib"] - m["base_kib"]) / 1024
    print(f"large recording: {size_mib:.0f} MiB, peak RSS {m['peak_kib'] / 1024:.0f} MiB "
          f"(+{grown_mib:.0f} MiB over the imports)")
    # Bounded by a chunk, not the file: far below the file's size.
    assert grown_mib < 40, grown_mib


def count_during(call):
    """Iterations of a Python loop in this thread while another thread runs `call`, from 0.1 s
    after it starts to its end, as a share of the loop's rate alone: about 0 while `call`
    holds the GIL, far above while it has released it."""
    import threading
    import time

    t0, alone = time.perf_counter(), 0
    while time.perf_counter() - t0 < 0.2:
        alone += 1
    rate_alone = alone / (time.perf_counter() - t0)
    done, span = threading.Event(), {}

    def work():
        span["start"] = time.perf_counter()
        span["result"] = call()
        span["end"] = time.perf_counter()
        done.set()

    thread = threading.Thread(target=work)
    thread.start()
    while "start" not in span:
        pass
    counted = 0
    while not done.is_set():
        if time.perf_counter() - span["start"] > 0.1:
            counted += 1
    thread.join()
    window = span["end"] - span["start"] - 0.1
    assert window > 0.1, f"the call took only {window + 0.1:.3f} s: too short to tell"
    return counted / (rate_alone * window), span["result"]


def test_scoring_releases_the_gil(cli, tmp_path):
    """Another Python thread runs while native calls score a recording."""
    import time

    from ergo_teleop import _native

    path = tmp_path / "gil.mvnx"
    cli("mvnx", "generate", path, "--frames", 10000)
    # Enough whole-file passes for about a second of scoring on any machine (one pass took 0.15 s
    # on CI's, 0.5 s here: a single pass was too short to tell on a fast one). Between two passes
    # Python runs for microseconds only, so a call that held the GIL would still give about 0.
    t0 = time.perf_counter()
    _native.ScorePass(str(path)).next_chunk(10**9, False)
    passes = max(2, min(100, round(1.0 / (time.perf_counter() - t0))))

    def score_passes():
        return sum(_native.ScorePass(str(path)).next_chunk(10**9, False)[0] for _ in range(passes))

    share, frames = count_during(score_passes)
    assert frames == 10000 * passes
    # A call that holds the GIL (sorting a long list of floats) gave 0.016 here, this one 0.77.
    assert share > 0.1, share
