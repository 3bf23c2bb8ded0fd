"""Shared fixtures: the reference CLIs (`rula`, `mvnx`, `ew-builder`) and the fixtures' paths.

The CLIs are the workspace's own binaries (ERGO_TELEOP_BIN, default target/debug): every
reference value of this suite comes from them or from an independent computation here,
never from the package under test.
"""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
DATA = ROOT / "crates" / "mvnx" / "tests" / "data"
FIXTURES = [DATA / "test_mocap.mvnx", DATA / "Meri-020.mvnx"]


def _bin_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("ERGO_TELEOP_BIN", ROOT / "target" / "debug"))


@pytest.fixture(scope="session")
def cli():
    """Runs a workspace CLI: cli("rula", *args, input=...) -> CompletedProcess (text)."""

    def run(name, *args, input=None, check=True):
        exe = _bin_dir() / name
        if not exe.exists():
            pytest.fail(f"{exe} is missing: build the workspace first (cargo test --no-run)")
        return subprocess.run(
            [str(exe), *map(str, args)], input=input, capture_output=True, text=True, check=check
        )

    return run
