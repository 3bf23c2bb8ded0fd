"""Scoring: the package's results equal the `rula` CLI's on the same postures."""

import json
import random

import pandas as pd
import pytest

import ergo_teleop as et
from conftest import ROOT

EXAMPLES = ROOT / "examples" / "postures.jsonl"


def cli_results(cli, lines):
    """The CLI's results for JSON Lines `lines`, as {method, score, level, breakdown}."""
    out = cli("rula", input="\n".join(json.dumps(l) for l in lines) + "\n").stdout
    results = []
    for line in out.splitlines():
        record = json.loads(line)
        results.append({**record["result"], "score": record["score"], "level": record["level"]})
    return results


def example_lines():
    return [json.loads(l) for l in EXAMPLES.read_text().splitlines() if l.strip() and not l.startswith("//")]


def test_examples_equal_cli(cli):
    lines = example_lines()
    assert {l["method"] for l in lines} >= {"rula", "arm", "reba", "reba_measured"}
    expected = cli_results(cli, lines)
    assert [et.score_request(l) for l in lines] == expected
    assert et.score_requests(lines) == expected


def test_method_functions_equal_cli(cli):
    lines = example_lines()
    expected = cli_results(cli, lines)
    functions = {"rula": et.score_rula, "reba": et.score_reba, "arm": et.score_arm}
    checked = 0
    for line, want in zip(lines, expected):
        if line["method"] in functions:
            got = functions[line["method"]](line["posture"], line.get("settings"))
            checked += 1
        else:
            got = et.score_reba_measured(line["measured"], line.get("task"), line.get("profile"))
        assert got == want, line.get("id")
    assert checked >= 3


def random_reba(rng):
    arm = lambda: {
        "upper_arm_flexion_deg": rng.uniform(-40, 170),
        "abducted_or_rotated": rng.random() < 0.3,
        "elbow_flexion_deg": rng.uniform(0, 150),
        "wrist_flexion_deg": rng.uniform(-60, 60),
        "wrist_deviated_or_twisted": rng.random() < 0.3,
    }
    return {
        "neck": {"flexion_deg": rng.uniform(-30, 60), "twisted_or_side_bent": rng.random() < 0.3},
        "trunk": {"flexion_deg": rng.uniform(-20, 90), "twisted_or_side_bent": rng.random() < 0.3},
        "legs": {"support": rng.choice(["bilateral", "unilateral"]), "knee_flexion_deg": rng.uniform(0, 90)},
        "left": arm(),
        "right": arm(),
        "load": {"load_kg": rng.uniform(0, 15), "shock": rng.random() < 0.2},
        "coupling": rng.choice(["good", "fair", "poor", "unacceptable"]),
    }


def test_postures_dataframe_equals_cli(cli):
    rng = random.Random(28)
    postures = [random_reba(rng) for _ in range(500)]
    expected = cli_results(cli, [{"method": "reba", "posture": p} for p in postures])
    # The DataFrame form: one row per posture, the fields as dotted columns.
    table = pd.json_normalize(postures, sep=".")
    table.index = [f"p{i}" for i in range(len(table))]
    scored = et.score_postures(table, "reba")
    assert list(scored.index) == list(table.index)
    want = pd.json_normalize(
        [{"score": r["score"], "level": r["level"], **r["breakdown"]} for r in expected], sep="."
    )
    want.index = scored.index
    pd.testing.assert_frame_equal(scored[want.columns], want)
    # Every sub-score is a column, and the scores spread over the range (the test can fail).
    assert {"neck.total", "trunk.total", "legs.total", "table_a", "table_c", "left.score_b"} <= set(scored.columns)
    assert scored["score"].nunique() > 5
    # A list of dicts gives the same.
    pd.testing.assert_frame_equal(et.score_postures(postures, "reba"), scored.reset_index(drop=True))


def test_out_of_range_names_the_field_as_the_cli(cli):
    posture = example_lines()[2]["posture"]  # rula-desk
    posture = json.loads(json.dumps(posture))
    posture["upper_arm"]["flexion_deg"] = 500.0
    with pytest.raises(et.ErgoError) as raised:
        et.score_rula(posture)
    message = str(raised.value)
    assert "upper_arm.flexion_deg" in message and "500" in message
    stderr = cli("rula", input=json.dumps({"method": "rula", "posture": posture}) + "\n", check=False).stderr
    assert f"<stdin>:1: {message}" in stderr
    assert isinstance(raised.value, ValueError)


def test_missing_and_unknown_fields_raise():
    with pytest.raises(et.ErgoError, match="missing field `trunk`"):
        et.score_reba({"neck": {"flexion_deg": 10.0}})
    with pytest.raises(et.ErgoError, match="flexion_dg"):
        et.score_reba({"neck": {"flexion_dg": 10.0}})
    with pytest.raises(et.ErgoError, match="unknown variant `owas`"):
        et.score_request({"method": "owas", "posture": {}})


def test_batch_error_names_the_posture():
    rng = random.Random(1)
    postures = [random_reba(rng) for _ in range(5)]
    postures[3]["trunk"]["flexion_deg"] = float("nan")
    with pytest.raises(et.ErgoError, match=r"^posture 3: "):
        et.score_postures(postures, "reba")


@pytest.mark.parametrize("method", ["rula", "arm", "reba_measured"])
def test_postures_dataframe_of_each_method_equals_cli(cli, method):
    lines = [l for l in example_lines() if l["method"] == method]
    assert lines
    expected = cli_results(cli, lines)
    key = "measured" if method == "reba_measured" else "posture"
    rows = []
    for l in lines:
        row = dict(l[key])
        if method == "reba_measured":
            row.update({k: l[k] for k in ("task", "profile") if k in l})
        rows.append(row)
    # Nested fields as dotted columns; vectors (arm positions) stay list cells.
    table = pd.json_normalize(rows, sep=".")
    scored = et.score_postures(table, method)
    want = pd.json_normalize(
        [{"score": r["score"], "level": r["level"], **r["breakdown"]} for r in expected], sep="."
    )
    pd.testing.assert_frame_equal(scored[want.columns], want)
