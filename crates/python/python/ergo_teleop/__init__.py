"""ergo_teleop: RULA/REBA scoring, Xsens MVNX recordings and Ergonomic Workspaces.

A thin layer over the ergo-teleop Rust crates (rula-core, mvnx, ew-builder, ew-query): the
Rust extension ``ergo_teleop._native`` does the work with the GIL released; this module only
converts between it and dicts, numpy arrays and pandas DataFrames. Every error is an
:class:`ErgoError` (a ``ValueError``) carrying the library's message.

Postures use the ``rula`` CLI's JSON Lines schema (crates/rula-cli/README.md): the dict you
pass is the line's ``posture`` (or ``measured``) object.
"""

from __future__ import annotations

import io
import json
import os
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from ergo_teleop import _native
from ergo_teleop._native import ErgoError

__all__ = [
    "ErgoError",
    "score_rula",
    "score_reba",
    "score_arm",
    "score_reba_measured",
    "score_request",
    "score_requests",
    "score_postures",
    "CSV_COLUMNS",
    "Recording",
    "score_frames",
    "iter_score_frames",
    "score_recording",
    "summary",
    "optimal_frame",
    "ErgonomicWorkspace",
    "build_ew",
    "read_ew",
]

PathLike = Union[str, "os.PathLike[str]"]

#: The columns of ``mvnx score``'s per-frame CSV (one definition, mvnx::frames_csv).
CSV_COLUMNS: List[str] = _native.ScorePass.csv_header().split(",")


# --- scoring ----------------------------------------------------------------------------


def score_request(request: Mapping[str, Any]) -> Dict[str, Any]:
    """Scores one request of the ``rula`` CLI's schema (with its ``method`` tag).

    Returns ``{"method", "score", "level", "breakdown"}``: the final score, the action or
    risk level, and every sub-score as the CLI's ``result`` holds them.
    """
    return json.loads(_native.score_request(json.dumps(request)))


def score_requests(requests: Iterable[Mapping[str, Any]]) -> List[Dict[str, Any]]:
    """Scores many requests on all cores (GIL released). The first bad one raises
    :class:`ErgoError` naming its index (``posture 3: ...``)."""
    out = _native.score_requests([json.dumps(r) for r in requests])
    return [json.loads(s) for s in out]


def _request(method: str, key: str, posture: Mapping[str, Any], **extra: Any) -> Dict[str, Any]:
    request: Dict[str, Any] = {"method": method, key: posture}
    request.update({k: v for k, v in extra.items() if v is not None})
    return request


def score_rula(posture: Mapping[str, Any], settings: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """Full RULA (grand score 1..7) of a ``rula`` posture dict."""
    return score_request(_request("rula", "posture", posture, settings=settings))


def score_reba(posture: Mapping[str, Any], settings: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """Full REBA (1..15) of a ``reba`` posture dict."""
    return score_request(_request("reba", "posture", posture, settings=settings))


def score_arm(posture: Mapping[str, Any], settings: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """The teleoperation thesis's arm-only RULA (1..9) of an ``arm`` posture dict."""
    return score_request(_request("arm", "posture", posture, settings=settings))


def score_reba_measured(
    measured: Mapping[str, Any],
    task: Optional[Mapping[str, Any]] = None,
    profile: Optional[str] = None,
) -> Dict[str, Any]:
    """REBA from measured joint angles through a profile (``standard`` or ``imu_thesis``)."""
    return score_request(_request("reba_measured", "measured", measured, task=task, profile=profile))


def _unflatten(row: Mapping[str, Any]) -> Dict[str, Any]:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}``; NaN cells (absent values) are left out."""
    out: Dict[str, Any] = {}
    for key, value in row.items():
        if isinstance(value, float) and value != value:
            continue
        if isinstance(value, np.generic):
            value = value.item()
        node = out
        parts = str(key).split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def score_postures(postures: Any, method: str, settings: Optional[Mapping[str, Any]] = None):
    """Scores a table of postures of one ``method`` (``rula``, ``reba``, ``arm``,
    ``reba_measured``) on all cores; returns a pandas DataFrame, one row per posture, with
    ``score``, ``level`` and every sub-score as a column (dotted names, ``neck.total``).

    ``postures`` is a pandas DataFrame whose columns are the posture's dotted field names
    (``upper_arm.flexion_deg``, ``wrist.twist``; ``reba_measured`` rows may also carry
    ``task.*`` and ``profile``), or a list of posture dicts. Its index is kept.
    """
    import pandas as pd

    key = "measured" if method == "reba_measured" else "posture"
    if isinstance(postures, pd.DataFrame):
        rows = [_unflatten(r) for r in postures.to_dict(orient="records")]
        index = postures.index
    else:
        rows = [dict(p) for p in postures]
        index = None
    requests = []
    for row in rows:
        if method == "reba_measured" and key not in row:
            extra = {k: row.pop(k) for k in ("task", "profile") if k in row}
            row = {key: row, **extra}
        elif key not in row:
            row = {key: row}
        request = {"method": method, **row}
        if settings is not None:
            request["settings"] = settings
        requests.append(request)
    results = score_requests(requests)
    flat = pd.json_normalize(
        [{"score": r["score"], "level": r["level"], **r["breakdown"]} for r in results], sep="."
    )
    if index is not None:
        flat.index = index
    return flat


# --- MVNX -------------------------------------------------------------------------------


class Recording:
    """An Xsens MVNX recording (``.mvnx`` or ``.mvnx.gz``), read frame by frame.

    ``channels`` limits the parsed arrays (``["position", "jointAngleErgo"]``); the others
    are only counted. Memory stays bounded by one chunk whatever the file size.
    """

    def __init__(self, path: PathLike, channels: Optional[Sequence[str]] = None):
        self.path = os.fspath(path)
        self._native = _native.Recording(self.path, list(channels) if channels is not None else None)
        self.header: Dict[str, Any] = json.loads(self._native.header_json())

    def iter_chunks(self, frames: int = 4096) -> Iterator[Dict[str, Any]]:
        """Yields chunks of up to ``frames`` frames (all kinds, in file order) as dicts of numpy
        arrays: ``time_s``, ``index`` (-1: none), ``normal`` (bool), and one 2-D array per
        channel (frames x values; a channel a frame lacks is a row of NaN, or when the rows
        differ in length, an object array of 1-D arrays)."""
        while True:
            n, times, index, normal, channels = self._native.read_chunk(frames)
            if n == 0:
                return
            chunk: Dict[str, Any] = {
                "time_s": np.frombuffer(times, dtype="<f8") / 1000.0,
                "index": np.frombuffer(index, dtype="<i8"),
                "normal": np.frombuffer(normal, dtype=np.uint8).astype(bool),
            }
            for name, values, lengths in channels:
                v = np.frombuffer(values, dtype="<f8")
                lens = np.frombuffer(lengths, dtype="<u8").astype(np.int64)
                width = int(lens.max()) if n else 0
                if np.all(lens == width):
                    chunk[name] = v.reshape(n, width) if width else np.empty((n, 0))
                elif np.all((lens == width) | (lens == 0)):
                    full = np.full((n, width), np.nan)
                    full[lens == width] = v.reshape(-1, width)
                    chunk[name] = full
                else:
                    chunk[name] = np.array(np.split(v, np.cumsum(lens)[:-1]), dtype=object)
            yield chunk

    def read_all(self) -> Dict[str, Any]:
        """Every frame at once (only for recordings that fit in memory)."""
        chunks = list(self.iter_chunks())
        if not chunks:
            return {}
        return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def _pass(path: PathLike, profile: str, task: Optional[Mapping[str, Any]], handedness: str, rule: str, median_window: int):
    return _native.ScorePass(os.fspath(path), profile, json.dumps(dict(task or {})), handedness, rule, median_window)


def _rows_frame(rows: bytes):
    import pandas as pd

    return pd.read_csv(
        io.BytesIO(CSV_HEADER_BYTES + rows),
        dtype={"risk": str, "worse_side": str, "legs_source": str},
        # Only Rust's "NaN" is missing; no text cell is ever taken for one.
        keep_default_na=False,
        na_values=["NaN"],
    )


CSV_HEADER_BYTES = (",".join(CSV_COLUMNS) + "\n").encode()


def iter_score_frames(
    path: PathLike,
    profile: str = "standard",
    task: Optional[Mapping[str, Any]] = None,
    chunk_frames: int = 65536,
) -> Iterator[Any]:
    """Yields the REBA of every normal frame as pandas DataFrames of up to ``chunk_frames``
    rows, with ``mvnx score``'s CSV columns (:data:`CSV_COLUMNS`): bounded memory."""
    p = _pass(path, profile, task, "right", "longest_run", 5)
    while True:
        n, rows = p.next_chunk(chunk_frames)
        if n == 0:
            return
        yield _rows_frame(rows)


def score_frames(path: PathLike, profile: str = "standard", task: Optional[Mapping[str, Any]] = None):
    """The REBA of every normal frame of a recording as one pandas DataFrame with the columns
    of ``mvnx score``'s CSV (``profile``: ``standard`` or ``imu_thesis``; ``task``: rula-core's
    ``TaskInputs`` fields, as ``reba_measured``'s ``task``)."""
    import pandas as pd

    chunks = list(iter_score_frames(path, profile, task))
    if not chunks:
        return pd.DataFrame(columns=CSV_COLUMNS)
    return pd.concat(chunks, ignore_index=True)


def score_recording(
    path: PathLike,
    profile: str = "standard",
    task: Optional[Mapping[str, Any]] = None,
    handedness: str = "right",
    rule: str = "longest_run",
    median_window: int = 5,
    frames: bool = True,
):
    """One pass over a recording: ``(frames DataFrame or None, report dict)``; the report has
    the counts, ``summary`` (as ``mvnx score``'s summary JSON) and ``optimal`` (the optimal
    frame, as ``mvnx optimal``)."""
    import pandas as pd

    p = _pass(path, profile, task, handedness, rule, median_window)
    chunks = []
    while True:
        n, rows = p.next_chunk(65536, frames)
        if n == 0:
            break
        if frames:
            chunks.append(_rows_frame(rows))
    report = json.loads(p.finish())
    table = None
    if frames:
        table = pd.concat(chunks, ignore_index=True) if chunks else pd.DataFrame(columns=CSV_COLUMNS)
    return table, report


def summary(path: PathLike, profile: str = "standard", task: Optional[Mapping[str, Any]] = None) -> Optional[Dict[str, Any]]:
    """The REBA summary (mean, histogram, risk bands, worse side) of a recording; ``None`` when
    no frame could be scored."""
    return score_recording(path, profile, task, frames=False)[1]["summary"]


def optimal_frame(
    path: PathLike,
    profile: str = "standard",
    task: Optional[Mapping[str, Any]] = None,
    handedness: str = "right",
    rule: str = "longest_run",
    median_window: int = 5,
) -> Optional[Dict[str, Any]]:
    """The ergonomically optimal frame (its index, time, REBA, hand position, ``h_m``, ``d_m``)."""
    return score_recording(path, profile, task, handedness, rule, median_window, frames=False)[1]["optimal"]


# --- Ergonomic Workspace ------------------------------------------------------------------


def _points(points: Any) -> "tuple[np.ndarray, tuple]":
    a = np.ascontiguousarray(np.asarray(points, dtype="<f8"))
    if a.shape == (3,):
        return a.reshape(1, 3), ()
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ErgoError(f"points: shape {a.shape} is not (..., 3)")
    return a.reshape(-1, 3), a.shape[:-1]


class ErgonomicWorkspace:
    """An Ergonomic Workspace: the mesh (shoulder frame, metres) and exact queries on it."""

    def __init__(self, native: Any):
        self._native = native

    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64 vertices."""
        return np.frombuffer(self._native.vertices(), dtype="<f8").reshape(-1, 3)

    @property
    def triangles(self) -> np.ndarray:
        """(m, 3) uint32 vertex indices, outward (counter-clockwise seen from outside)."""
        return np.frombuffer(self._native.triangles(), dtype="<u4").reshape(-1, 3)

    @property
    def metadata(self) -> Dict[str, Any]:
        """The EW file's metadata (builder, profile, fidelity, ...)."""
        return json.loads(self._native.metadata_json())

    @property
    def build_summary(self) -> Optional[Dict[str, Any]]:
        """The build's counts, mesh check, fidelity and timings (``None`` for a read file)."""
        s = self._native.build_summary_json()
        return None if s is None else json.loads(s)

    @property
    def volume_m3(self) -> float:
        return self._native.volume_m3()

    def write(self, path: PathLike) -> None:
        """Writes the EW file (atomically)."""
        self._native.write(os.fspath(path))

    def query(self, points: Any) -> Dict[str, np.ndarray]:
        """Queries points of shape (..., 3) on all cores: ``inside`` (bool), ``closest_point``
        (..., 3), ``distance_m``, ``signed_distance_m`` (negative inside) and
        ``outward_normal`` (..., 3)."""
        pts, shape = _points(points)
        inside, closest, dist, signed, normal = self._native.query(pts.tobytes())
        return {
            "inside": np.frombuffer(inside, dtype=np.uint8).astype(bool).reshape(shape),
            "closest_point": np.frombuffer(closest, dtype="<f8").reshape(shape + (3,)),
            "distance_m": np.frombuffer(dist, dtype="<f8").reshape(shape),
            "signed_distance_m": np.frombuffer(signed, dtype="<f8").reshape(shape),
            "outward_normal": np.frombuffer(normal, dtype="<f8").reshape(shape + (3,)),
        }

    def inside(self, points: Any) -> np.ndarray:
        return self.query(points)["inside"]

    def closest_point(self, points: Any) -> np.ndarray:
        return self.query(points)["closest_point"]

    def signed_distance(self, points: Any) -> np.ndarray:
        return self.query(points)["signed_distance_m"]

    def normal(self, points: Any) -> np.ndarray:
        return self.query(points)["outward_normal"]

    def to_trimesh(self):
        """The mesh as a ``trimesh.Trimesh`` (needs trimesh installed)."""
        import trimesh

        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.triangles.astype(np.int64), process=False)


def build_ew(profile: Union[Mapping[str, Any], PathLike, None] = None, progress=None, fidelity_targets: bool = True) -> ErgonomicWorkspace:
    """Builds the EW of an operator profile: a dict (ew-builder's fields, as in its TOML), a
    path to a ``.toml`` or ``.json`` profile, or ``None`` for the thesis's operator.
    ``progress(stage)`` is called as each stage starts (``sweep``, ``reconstruct``, ...);
    ``fidelity_targets=False`` keeps a build that misses the fidelity targets."""
    if profile is None:
        text, fmt = "", "toml"
    elif isinstance(profile, Mapping):
        text, fmt = json.dumps(dict(profile)), "json"
    else:
        path = os.fspath(profile)
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise ErgoError(f"{path}: cannot read the operator profile: {e}") from e
        fmt = "json" if path.endswith(".json") else "toml"
    return ErgonomicWorkspace(_native.Ew.build(text, fmt, progress, fidelity_targets))


def read_ew(path: PathLike) -> ErgonomicWorkspace:
    """Reads and validates an EW file."""
    return ErgonomicWorkspace(_native.Ew.read(os.fspath(path)))
