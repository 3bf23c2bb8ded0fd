"""Ergonomic Workspace: a build from a small coarse profile equals `ew-builder build`'s file,
and the queries agree with an independent ray-casting inside test and with each other."""

import json

import numpy as np
import pytest

import ergo_teleop as et

COARSE = {
    "resolution_m": 0.02,
    "sweep": {
        "elbow_points": 300,
        "elbow_bend_deg": {"min_deg": 0.0, "max_deg": 150.0, "step_deg": 10.0},
        "upper_arm_rotation_deg": {"min_deg": -180.0, "max_deg": 180.0, "step_deg": 20.0},
    },
}

COARSE_TOML = """resolution_m = 0.02
[sweep]
elbow_points = 300
[sweep.elbow_bend_deg]
min_deg = 0.0
max_deg = 150.0
step_deg = 10.0
[sweep.upper_arm_rotation_deg]
min_deg = -180.0
max_deg = 180.0
step_deg = 20.0
"""


@pytest.fixture(scope="module")
def built():
    stages = []
    ew = et.build_ew(COARSE, progress=stages.append, fidelity_targets=False)
    return ew, stages


@pytest.fixture(scope="module")
def cli_ew(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("ew")
    (out / "p.toml").write_text(COARSE_TOML)
    cli("ew-builder", "build", "--profile", out / "p.toml", "--out", out / "o", "--no-preview", "--allow-low-fidelity")
    return out / "o" / "ew.json", out / "p.toml"


def test_build_equals_cli_file(built, cli_ew):
    ew, stages = built
    path, toml_path = cli_ew
    ref = et.read_ew(path)
    assert np.array_equal(ew.vertices, ref.vertices)
    assert np.array_equal(ew.triangles, ref.triangles)
    assert len(ew.triangles) > 100
    # The same from the TOML path.
    from_toml = et.build_ew(toml_path, fidelity_targets=False)
    assert np.array_equal(from_toml.vertices, ref.vertices)
    assert stages[0] == "sweep" and "fidelity" in stages and stages[-1] == "assemble"
    assert ew.build_summary["resolution_m"] == 0.02
    assert et.read_ew(path).build_summary is None


def test_write_read_round_trip(built, tmp_path):
    ew, _ = built
    ew.write(tmp_path / "ew.json")
    back = et.read_ew(tmp_path / "ew.json")
    assert np.array_equal(back.vertices, ew.vertices)
    assert np.array_equal(back.triangles, ew.triangles)
    assert back.metadata == ew.metadata
    assert back.volume_m3 == ew.volume_m3 > 0


def ray_parity_inside(vertices, triangles, points, direction):
    """Independent inside test: an odd number of crossings of a ray with the triangles
    (Moller-Trumbore, numpy)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    e1, e2 = b - a, c - a
    inside = []
    for p in points:
        h = np.cross(direction, e2)
        det = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(det) > 1e-15
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = p - a
        u = inv * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        v = inv * (q @ direction)
        t = inv * np.einsum("ij,ij->i", e2, q)
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        inside.append(hit.sum() % 2 == 1)
    return np.array(inside)


def test_queries_along_a_ray(built):
    ew, _ = built
    v, t = ew.vertices, ew.triangles
    lo, hi = v.min(axis=0), v.max(axis=0)
    # Points along a line through the EW's box, from outside to outside.
    s = np.linspace(-0.2, 1.2, 141)[:, None]
    points = lo + s * (hi - lo)
    q = ew.query(points)
    want = ray_parity_inside(v, t, points, np.array([0.5773, 0.5774, 0.5775]))
    assert np.array_equal(q["inside"], want)
    assert q["inside"].any() and not q["inside"].all()
    # Closest points: at the reported distance, on the surface, signed by inside.
    assert np.allclose(np.linalg.norm(q["closest_point"] - points, axis=1), q["distance_m"], atol=1e-12)
    assert np.allclose(np.where(q["inside"], -q["distance_m"], q["distance_m"]), q["signed_distance_m"])
    assert np.all(ew.query(q["closest_point"])["distance_m"] < 1e-9)
    assert np.allclose(np.linalg.norm(q["outward_normal"], axis=1), 1.0)
    # Outside points: the normal points from the surface towards them.
    out = ~q["inside"] & (q["distance_m"] > 1e-6)
    d = points[out] - q["closest_point"][out]
    assert np.all(np.einsum("ij,ij->i", d, q["outward_normal"][out]) > 0)
    # Shapes are kept; the one-point helpers agree.
    grid = points[:12].reshape(3, 4, 3)
    assert ew.inside(grid).shape == (3, 4)
    assert np.array_equal(ew.signed_distance(grid).ravel(), q["signed_distance_m"][:12])
    assert np.array_equal(ew.closest_point(points[5]), q["closest_point"][5])
    assert np.array_equal(ew.normal(points), q["outward_normal"])


def test_bad_profile_and_points_raise(tmp_path):
    with pytest.raises(et.ErgoError, match="resolution_m"):
        et.build_ew({"resolution_m": -1.0})
    with pytest.raises(et.ErgoError, match="resolutio_m"):
        et.build_ew({"resolutio_m": 0.02})
    with pytest.raises(et.ErgoError, match="missing.toml"):
        et.build_ew(tmp_path / "missing.toml")
    with pytest.raises(et.ErgoError, match="missing.json"):
        et.read_ew(tmp_path / "missing.json")


def test_bad_points_raise(built):
    ew, _ = built
    with pytest.raises(et.ErgoError, match="points"):
        ew.query(np.zeros((4, 2)))
    with pytest.raises(et.ErgoError, match=r"points\[1\]"):
        ew.query([[0, 0, 0], [np.nan, 0, 0]])


def test_default_ew_equals_cli(cli, tmp_path):
    """The thesis's operator (no profile), as `ew-builder build` writes it."""
    cli("ew-builder", "build", "--out", tmp_path, "--no-preview")
    ref = et.read_ew(tmp_path / "ew.json")
    ew = et.build_ew()
    assert np.array_equal(ew.vertices, ref.vertices)
    assert np.array_equal(ew.triangles, ref.triangles)
    assert ew.metadata["fidelity"] == ref.metadata["fidelity"]
    points = ref.vertices.mean(axis=0) + np.linspace(-0.5, 0.5, 101)[:, None] * np.array([0.0, 1.0, 0.2])
    q = ew.query(points)
    assert np.array_equal(q["inside"], ray_parity_inside(ref.vertices, ref.triangles, points, np.array([0.5773, 0.5774, 0.5775])))
    assert q["inside"].any() and not q["inside"].all()
