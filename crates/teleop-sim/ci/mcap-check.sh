#!/usr/bin/env bash
# Reads a teleop-sim MCAP back with an independent reader (the Python `mcap` package, JSON
# decoding) and checks its Foxglove channels against the CSV: a short scenario on the coarse EW,
# the conventional controller, a fresh virtual environment. About a minute on 2 cores after the
# test build of `cargo xtask ci` (the CLI runs from the test profile, whose artifacts that step
# leaves).
set -euo pipefail
cd "$(dirname "$0")/../../.."
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet 'mcap>=1.1,<2'
cargo run --quiet --profile test -p teleop-sim-cli --bin teleop-sim -- run crates/teleop-sim/ci/short_task.toml \
  --coarse --controllers conventional --out "$work/out" > /dev/null
"$work/venv/bin/python" crates/teleop-sim/ci/mcap_check.py \
  "$work/out/mcap_check_conventional.mcap" "$work/out/mcap_check_conventional.csv" \
  crates/teleop-sim/ci/short_task.toml
