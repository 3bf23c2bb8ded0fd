#!/usr/bin/env bash
# Builds the ergo_teleop wheel with maturin (from PyPI), installs it into a fresh virtual
# environment and runs the pytest suite against it and the workspace's CLIs (no test skipped:
# ERGO_TELEOP_REQUIRE_DASK=1 makes the Dask test fail rather than skip without dask).
#
# Called by .ci/run after `cargo xtask ci`. The wheel is built with the release profile in the
# workspace's target/ (a cold build is about 2 minutes on 2 cores, a warm one seconds); the
# suite runs the `rula`, `mvnx` and `ew-builder` binaries it builds the same way. A run that
# collects no test fails (pytest's exit status 5 is not success).
set -euo pipefail
cd "$(dirname "$0")/../../.."
root=$(pwd)

venv=$(mktemp -d "${TMPDIR:-/tmp}/ergo-teleop-venv.XXXXXX")
wheels=$(mktemp -d "${TMPDIR:-/tmp}/ergo-teleop-wheels.XXXXXX")
trap 'rm -rf "$venv" "$wheels"' EXIT

python3 -m venv "$venv"
# dask[distributed]: the scaling example's test runs a local cluster of two workers.
"$venv/bin/pip" install --quiet --disable-pip-version-check maturin numpy pandas pytest "dask[distributed]"

start=$(date +%s)
"$venv/bin/maturin" build --release --locked --manifest-path crates/python/Cargo.toml --out "$wheels"
echo "python-tests: wheel built in $(( $(date +%s) - start )) s"

# The reference CLIs, exactly as the test step builds them (after `cargo xtask ci` this
# builds nothing; alone, it builds the workspace's tests).
start=$(date +%s)
cargo test --workspace --all-features --locked --no-run
echo "python-tests: CLIs ready in $(( $(date +%s) - start )) s"

"$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps "$wheels"/ergo_teleop-*.whl

start=$(date +%s)
status=0
# ERGO_TELEOP_LARGE_FRAMES=32000: the bounded-memory test scores the issue's 250 MB recording.
(cd "$root/crates/python" && ERGO_TELEOP_BIN="$root/target/debug" ERGO_TELEOP_REQUIRE_DASK=1 \
  ERGO_TELEOP_LARGE_FRAMES="${ERGO_TELEOP_LARGE_FRAMES:-32000}" \
  "$venv/bin/python" -m pytest -q -s -rs tests) || status=$?
echo "python-tests: pytest ran in $(( $(date +%s) - start )) s (exit status $status)"
if [ "$status" -eq 5 ]; then
  echo "python-tests: pytest collected no test" >&2
  exit 1
fi
exit "$status"
