#!/usr/bin/env bash
# ROS 2 integration tests of crates/drivers-ros2 against Eclipse Cyclone DDS (a real DDS peer,
# from PyPI's `cyclonedds`, which carries its own C library), on the loopback interface only.
#
# Called by .ci/run after `cargo xtask ci`:
#     bash crates/drivers-ros2/ci/ros2-integration.sh
# It makes a virtual environment with cyclonedds, finds the node binaries of the test build
# (and the `mvnx` and `handover` CLIs the handover test runs),
# runs tests/ros2/integration.py (each test in its own DDS domain) and exits non-zero on failure.
#
# Environment:
#   DRIVERS_ROS2_PROFILE  cargo profile of the nodes (default test: the binaries that
#                         `cargo xtask ci`'s test step built, found by running its exact
#                         command with --no-run, which builds nothing after that step;
#                         another profile, e.g. release, builds the nodes alone)
#   DRIVERS_ROS2_BIN_DIR  take the node binaries from this folder and build nothing
#   DRIVERS_ROS2_VENV     the virtual environment (default target/ros2-venv; reused when it
#                         already has cyclonedds)
#   DRIVERS_ROS2_DOMAIN   the first DDS domain id (default: from the process id, 100 to 199)
#   DRIVERS_ROS2_ONLY     run only the tests whose name contains this
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
cd "$ROOT"
START_S=$(date +%s)

PROFILE="${DRIVERS_ROS2_PROFILE:-test}"
if [[ -n "${DRIVERS_ROS2_BIN_DIR:-}" ]]; then
  echo "ros2-integration: the nodes in $DRIVERS_ROS2_BIN_DIR"
elif [[ "$PROFILE" == test ]]; then
  # The very command of `cargo xtask ci`'s test step (xtask/src/main.rs, TEST_ARGS).
  echo "ros2-integration: the nodes of the test build (cargo test --workspace --all-features)"
  cargo test --workspace --all-features --locked --no-run
else
  echo "ros2-integration: building the nodes (profile $PROFILE)"
  cargo build -p drivers-ros2 --features ros2 --bins -p mvnx-cli -p handover-cli --locked \
    --profile "$PROFILE"
fi
TARGET_DIR="$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')"
case "$PROFILE" in dev | test) BIN_DIR="$TARGET_DIR/debug" ;; bench) BIN_DIR="$TARGET_DIR/release" ;; *) BIN_DIR="$TARGET_DIR/$PROFILE" ;; esac
BIN_DIR="${DRIVERS_ROS2_BIN_DIR:-$BIN_DIR}"

VENV="${DRIVERS_ROS2_VENV:-$TARGET_DIR/ros2-venv}"
if ! "$VENV/bin/python" -c 'import cyclonedds' 2>/dev/null; then
  echo "ros2-integration: installing cyclonedds into $VENV"
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check cyclonedds
fi

WORK="$(mktemp -d /tmp/drivers-ros2-itest.XXXXXX)"
DOMAIN_ARGS=()
if [[ -n "${DRIVERS_ROS2_DOMAIN:-}" ]]; then DOMAIN_ARGS=(--domain-base "$DRIVERS_ROS2_DOMAIN"); fi

set +e
"$VENV/bin/python" crates/drivers-ros2/tests/ros2/integration.py \
  --bin-dir "$BIN_DIR" --work "$WORK" \
  --ew crates/drivers-ros/tests/fixtures/ew_box.json --config crates/drivers-ros2/config \
  --mocap crates/mvnx/tests/data/test_mocap.mvnx \
  --only "${DRIVERS_ROS2_ONLY:-}" "${DOMAIN_ARGS[@]}"
STATUS=$?
set -e

if [[ $STATUS -ne 0 ]]; then
  echo "ros2-integration: FAILED; node logs in $WORK"
  for f in "$WORK"/*.log; do
    echo "----- $f (last 30 lines)"
    tail -n 30 "$f"
  done
  exit "$STATUS"
fi
rm -rf "$WORK"
echo "ros2-integration: done in $(( $(date +%s) - START_S )) s"
