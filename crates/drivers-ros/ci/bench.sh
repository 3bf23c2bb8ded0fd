#!/usr/bin/env bash
# Loop rate, period jitter and leader-message-to-reference latency of the commander on
# loopback, and of a rospy relay in its place as the peer (docs/BENCHMARKS.md, "drivers-ros"). Called by ros-integration.sh with the node
# directory and a work directory; it starts its own rosmaster and stops everything it started.
#
#     bash crates/drivers-ros/ci/bench.sh target/release /tmp/somewhere [duration_s]
set -euo pipefail

BIN_DIR="$1"
WORK="$2"
DURATION="${3:-10}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
EW="$ROOT/crates/drivers-ros/tests/fixtures/ew_box.json"
PORT="${ROS_BENCH_PORT:-11412}"
export PATH="/usr/bin:$PATH"
export ROS_MASTER_URI="http://127.0.0.1:$PORT" ROS_IP=127.0.0.1 ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$WORK/bench_home" ROS_LOG_DIR="$WORK/bench_log"
mkdir -p "$ROS_HOME" "$ROS_LOG_DIR"

PIDS=()
cleanup() {
  for pid in "${PIDS[@]}"; do
    kill -INT "$pid" 2>/dev/null || true
  done
  sleep 1
  for pid in "${PIDS[@]}"; do
    kill -KILL "$pid" 2>/dev/null || true
  done
}
trap cleanup EXIT

/usr/bin/python3 /usr/bin/rosmaster --core -p "$PORT" >"$WORK/bench_master.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do
  /usr/bin/python3 /usr/bin/rosparam list >/dev/null 2>&1 && break
  sleep 0.1
done

# The commander's reference starts at the follower's measured flange pose: a fake follower
# publishes one (inside the default safety box, tool down) for the whole bench.
/usr/bin/python3 /usr/bin/rostopic pub -s -r 20 /follower/flange_pose geometry_msgs/PoseStamped \
  "{header: {stamp: now, frame_id: iiwa_link_0}, pose: {position: {x: 0.6, y: 0.0, z: 0.5}, orientation: {x: 1.0, y: 0.0, z: 0.0, w: 0.0}}}" \
  >"$WORK/bench_flange.log" 2>&1 &
PIDS+=($!)

# Each configuration twice: as an ordinary process, and under SCHED_FIFO priority 40 (how a
# lab runs a control node; MoveIt Servo's default thread priority), where chrt is allowed.
SCHEDULERS=(plain)
if chrt -f 40 true 2>/dev/null; then SCHEDULERS+=(fifo40); fi
echo "drivers-ros bench: $(nproc) cores, $(uname -r), load $(cut -d' ' -f1-3 /proc/loadavg), ${DURATION} s per run"
for sched in "${SCHEDULERS[@]}"; do
  RUN=()
  [[ "$sched" == fifo40 ]] && RUN=(chrt -f 40)
  for sync in timer leader; do
    tag="${sched}_$sync"
    "${RUN[@]}" "$BIN_DIR/commander_node" "__name:=commander_$tag" "_ew_file:=$EW" "_sync:=$sync" \
      >"$WORK/bench_commander_$tag.log" 2>&1 &
    CMD=$!
    PIDS+=($CMD)
    sleep 1
    "${RUN[@]}" "$BIN_DIR/latency_probe" "__name:=latency_probe_$tag" "_duration_s:=$DURATION" \
      >"$WORK/bench_probe_$tag.log" 2>&1 || true
    kill -INT "$CMD"
    wait "$CMD" || true
    echo "$sched sync=$sync commander: $(grep -o 'loop ran.*' "$WORK/bench_commander_$tag.log" | tail -n 1)"
    echo "$sched sync=$sync commander: $(grep -o 'leader stamp to arrival.*' "$WORK/bench_commander_$tag.log" | tail -n 1)"
    echo "$sched sync=$sync probe:     $(grep -o 'latency_probe: .*' "$WORK/bench_probe_$tag.log" | tail -n 1)"
  done
  # The peer: a rospy node relaying leader/pose to follower/reference from its callback, in the
  # commander's place, measured by the same probe (rospy's transport and dispatch, nothing else).
  tag="${sched}_rospy_relay"
  "${RUN[@]}" /usr/bin/python3 "$ROOT/crates/drivers-ros/ci/rospy_relay.py" "__name:=relay_$tag" \
    >"$WORK/bench_relay_$tag.log" 2>&1 &
  RELAY=$!
  PIDS+=($RELAY)
  sleep 2
  "${RUN[@]}" "$BIN_DIR/latency_probe" "__name:=latency_probe_$tag" "_duration_s:=$DURATION" \
    >"$WORK/bench_probe_$tag.log" 2>&1 || true
  kill -INT "$RELAY"
  wait "$RELAY" || true
  echo "$sched rospy relay probe: $(grep -o 'latency_probe: .*' "$WORK/bench_probe_$tag.log" | tail -n 1)"
done
