"""Scores every recording of a folder on all cores and writes one summary row per file.

    python score_folder.py RECORDINGS_DIR summaries.csv [--dask N_WORKERS]

Without --dask, a thread pool of one thread per core: ergo_teleop releases the GIL while it
reads and scores, so threads run in parallel in one process. With --dask N, a local Dask
cluster of N worker processes (or, with DASK_SCHEDULER=host:port, an existing cluster whose
workers can read the same paths) runs the same function per file.
"""

import os
import pathlib
import sys
from concurrent.futures import ThreadPoolExecutor

import pandas as pd

import ergo_teleop as et


def summarise(path: str) -> dict:
    """One recording's summary row; a file that cannot be scored gives its error instead."""
    try:
        _, report = et.score_recording(path, frames=False)
    except et.ErgoError as e:
        return {"file": path, "error": str(e)}
    s = report["summary"] or {}
    optimal = report["optimal"] or {}
    return {
        "file": path,
        "frames_scored": report["frames_scored"],
        "reba_mean": s.get("reba", {}).get("mean"),
        "reba_max": s.get("reba", {}).get("max"),
        "optimal_frame": optimal.get("frame_index"),
        "h_m": optimal.get("h_m"),
        "d_m": optimal.get("d_m"),
        "error": None,
    }


def recordings(folder) -> list:
    folder = pathlib.Path(folder)
    return sorted(str(p) for p in folder.rglob("*") if p.name.endswith((".mvnx", ".mvnx.gz")))


def score_with_threads(paths, workers=None) -> pd.DataFrame:
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        return pd.DataFrame(list(pool.map(summarise, paths)))


def score_with_dask(paths, n_workers=2) -> pd.DataFrame:
    from dask.distributed import Client, LocalCluster

    address = os.environ.get("DASK_SCHEDULER")
    if address:
        client, cluster = Client(address), None
    else:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        return pd.DataFrame(client.gather(client.map(summarise, paths)))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def main(argv) -> int:
    if len(argv) not in (3, 5) or (len(argv) == 5 and argv[3] != "--dask"):
        print(__doc__, file=sys.stderr)
        return 2
    paths = recordings(argv[1])
    table = score_with_dask(paths, int(argv[4])) if len(argv) == 5 else score_with_threads(paths)
    table.to_csv(argv[2], index=False)
    failed = table["error"].notna().sum()
    print(f"{len(table)} recordings, {failed} failed -> {argv[2]}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
