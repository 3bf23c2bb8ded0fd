#!/usr/bin/env bash
# ROS1 integration tests of crates/drivers-ros against a real rosmaster on loopback.
#
# Called by .ci/run after the plain tests, as root on Debian bookworm:
#     bash crates/drivers-ros/ci/ros-integration.sh
# It installs Debian's ROS1 packages, builds the nodes with the `ros` feature, starts
# rosmaster on 127.0.0.1, runs tests/ros/integration.py (rostopic, rospy, rosbag), measures
# the loop and the latency (bench), stops everything it started and exits non-zero on failure.
#
# Environment:
#   ROS_TEST_PORT       master port (default 11411, away from a developer's 11311)
#   DRIVERS_ROS_PROFILE cargo profile of the nodes (default test: the binaries that
#                       `cargo xtask ci`'s test step built, found by running its exact command
#                       with --no-run, which builds nothing after that step; another profile,
#                       e.g. release, builds the nodes alone)
#   DRIVERS_ROS_SKIP_APT=1  skip apt-get (packages already installed)
#   DRIVERS_ROS_ONLY    run only the tests whose name contains this
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
cd "$ROOT"
START_S=$(date +%s)

PACKAGES=(ros-core ros-geometry-msgs ros-std-msgs ros-sensor-msgs ros-diagnostic-msgs
  python3-geometry-msgs python3-std-msgs python3-sensor-msgs python3-diagnostic-msgs
  python3-rospy python3-rosbag)

if [[ "${DRIVERS_ROS_SKIP_APT:-0}" != 1 ]]; then
  echo "ros-integration: installing ${PACKAGES[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
fi

# The nodes are built from the message definitions vendored in crates/drivers-ros/msg
# (.cargo/config.toml); the integration tests check that they match Debian's, which rospy
# uses: a differing MD5 sum would refuse every connection.
PROFILE="${DRIVERS_ROS_PROFILE:-test}"
if [[ "$PROFILE" == test ]]; then
  # The very command of `cargo xtask ci`'s test step (xtask/src/main.rs, TEST_ARGS): other
  # flags would resolve other features and rebuild most of the workspace.
  echo "ros-integration: the nodes of the test build (cargo test --workspace --all-features)"
  cargo test --workspace --all-features --locked --no-run
else
  echo "ros-integration: building the nodes (profile $PROFILE)"
  cargo build -p drivers-ros --features ros --bins --locked --profile "$PROFILE"
fi
# Debian's python3 must come first: rostopic and rospy live in its dist-packages.
export PATH="/usr/bin:$PATH"
TARGET_DIR="$(cargo metadata --format-version 1 --no-deps | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')"
case "$PROFILE" in dev | test) BIN_DIR="$TARGET_DIR/debug" ;; bench) BIN_DIR="$TARGET_DIR/release" ;; *) BIN_DIR="$TARGET_DIR/$PROFILE" ;; esac

WORK="$(mktemp -d /tmp/drivers-ros-itest.XXXXXX)"
PORT="${ROS_TEST_PORT:-11411}"
export ROS_MASTER_URI="http://127.0.0.1:$PORT" ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$WORK/ros_home" ROS_LOG_DIR="$WORK/log"
mkdir -p "$ROS_HOME" "$ROS_LOG_DIR"

DRIVER_PID=""
cleanup() {
  # The driver stops what it started; this only covers a driver killed midway.
  if [[ -n "$DRIVER_PID" ]] && kill -0 "$DRIVER_PID" 2>/dev/null; then
    kill -INT "$DRIVER_PID" 2>/dev/null || true
    sleep 3
    kill -KILL "$DRIVER_PID" 2>/dev/null || true
  fi
}
trap cleanup EXIT

set +e
/usr/bin/python3 crates/drivers-ros/tests/ros/integration.py \
  --bin-dir "$BIN_DIR" --fixtures crates/drivers-ros/tests/fixtures --work "$WORK" --port "$PORT" \
  --only "${DRIVERS_ROS_ONLY:-}" &
DRIVER_PID=$!
wait "$DRIVER_PID"
STATUS=$?
DRIVER_PID=""
set -e

if [[ $STATUS -ne 0 ]]; then
  echo "ros-integration: FAILED; node logs in $WORK"
  for f in "$WORK"/*.log; do
    echo "----- $f (last 40 lines)"
    tail -n 40 "$f"
  done
  exit "$STATUS"
fi

if [[ -z "${DRIVERS_ROS_ONLY:-}" ]]; then
  bash crates/drivers-ros/ci/bench.sh "$BIN_DIR" "$WORK"
fi
rm -rf "$WORK"
echo "ros-integration: done in $(( $(date +%s) - START_S )) s"
