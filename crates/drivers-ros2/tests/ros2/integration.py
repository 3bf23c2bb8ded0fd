#!/usr/bin/env python3
"""Integration tests of the ROS 2 nodes against a real DDS peer: Eclipse Cyclone DDS's Python
binding, with the ROS 2 message types declared under their ROS 2 DDS names (ros2_types.py) on
the ROS 2 topics (`rt/...`), as a ROS 2 node on rmw_cyclonedds sees them.

Each test starts the nodes it needs in its own DDS domain (ROS_DOMAIN_ID), on the loopback
interface only (ROS_LOCALHOST_ONLY for RustDDS, CYCLONEDDS_URI for Cyclone), and stops them.
Run by crates/drivers-ros2/ci/ros2-integration.sh; exit status 0 when every test passed.
Latencies are reported (stdout and WORK/ros2-latency.json), never asserted on.
"""

import argparse
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

import ros2_types as T  # noqa: E402

# Loopback only; lo has no multicast, so discovery is unicast to the well-known ports of
# participant indices on 127.0.0.1 (RustDDS announces to them too).
CYCLONE_LO = (
    '<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo"/></Interfaces>'
    "</General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)
os.environ["CYCLONEDDS_URI"] = CYCLONE_LO

JOINTS = ["A1", "A2", "A3", "A4", "A5", "A6", "A7"]
Q0 = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
RATE_HZ = 1000.0

STREAM = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100000))
RELIABLE = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(100000)
)
LATCHED = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(100),
)


def fk_position(q):
    """iiwa 14 flange position by the Denavit-Hartenberg parameters (KUKA's: d1 0.36, d3 0.42,
    d5 0.4, d7 0.126 m to the media flange): a formulation independent of the kinematics
    crate's URDF chain."""
    d = [0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126]
    al = [-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0]
    t = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    for i in range(7):
        ca, sa, ct, st = math.cos(al[i]), math.sin(al[i]), math.cos(q[i]), math.sin(q[i])
        a = [[ct, -st * ca, st * sa, 0.0], [st, ct * ca, -ct * sa, 0.0], [0.0, sa, ca, d[i]],
             [0.0, 0.0, 0.0, 1.0]]
        t = [[sum(t[r][k] * a[k][c] for k in range(4)) for c in range(4)] for r in range(4)]
    return [t[0][3], t[1][3], t[2][3]]


def quantile(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1) + 0.5))]


class Ctx:
    def __init__(self, a):
        self.bin_dir = a.bin_dir
        self.work = a.work
        self.ew = a.ew
        self.config = a.config
        self.mocap = a.mocap
        self.domain = a.domain_base
        self.report = {}

    def next_domain(self):
        self.domain += 1
        return self.domain


class Node:
    """A node process in a domain; its log in WORK/<label>.log."""

    def __init__(self, ctx, binary, label, args, domain):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOCALHOST_ONLY="1")
        self.log_path = os.path.join(ctx.work, f"{label}.log")
        self.log = open(self.log_path, "ab")
        self.p = subprocess.Popen(
            [os.path.join(ctx.bin_dir, binary), "--ros-args", *args],
            stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.log.close()
        return self.p.returncode


def commander_args(ctx, *extra):
    return ["--params-file", os.path.join(ctx.config, "commander.yaml"),
            "-p", f"ew_file:={ctx.ew}", *extra]


class Peer:
    """The Cyclone DDS side of a test: writers and readers on the ROS 2 topics."""

    def __init__(self, domain):
        self.dp = DomainParticipant(domain)
        self.topics = {}

    def topic(self, name, ty):
        if name not in self.topics:
            self.topics[name] = Topic(self.dp, name, ty)
        return self.topics[name]

    def writer(self, name, ty, qos=STREAM):
        return DataWriter(self.dp, self.topic(name, ty), qos=qos)

    def reader(self, name, ty, qos=RELIABLE):
        return DataReader(self.dp, self.topic(name, ty), qos=qos)


def joint_state():
    return T.JointState(name=list(JOINTS), position=list(Q0))


def pose_msg(stamp_ns, xyz, yaw=0.0, frame="leader_base"):
    m = T.PoseStamped()
    m.header.stamp = T.Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    m.header.frame_id = frame
    m.pose.position = T.Point(x=xyz[0], y=xyz[1], z=xyz[2])
    m.pose.orientation = T.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return m


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def wait_for(reader, predicate, timeout_s, what):
    """Takes samples until one satisfies predicate; returns it (fails after timeout_s)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        for s in reader.take(N=1000):
            if predicate(s):
                return s
        time.sleep(0.005)
    raise AssertionError(f"no {what} within {timeout_s} s")


def diag_values(d):
    return {kv.key: kv.value for st in d.status for kv in st.values}


def wait_until_running(peer, js, timeout_s=20.0):
    """Publishes /joint_states until the commander's diagnostics say it left
    waiting_for_follower; returns the diagnostics reader."""
    diags = peer.reader("rt/diagnostics", T.DiagnosticArray)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        js.write(joint_state())
        for d in diags.take(N=100):
            if diag_values(d).get("phase") not in (None, "waiting_for_follower"):
                return diags
        time.sleep(0.02)
    raise AssertionError("the commander never took the measured /joint_states")


def stream(writer, n, make, extra=None, readers=()):
    """Writes make(k, stamp_ns) at 1 kHz on an absolute schedule; returns [(stamp, msg)].
    Between writes, `extra(k)` runs (e.g. /joint_states) and readers are drained into their
    lists every 10 samples."""
    sent = []
    t0 = time.perf_counter()
    for k in range(n):
        target = t0 + k / RATE_HZ
        while True:
            left = target - time.perf_counter()
            if left <= 0:
                break
            if left > 3e-4:
                time.sleep(left - 2.5e-4)
        st = time.time_ns()
        m = make(k, st)
        if m is not None:
            writer.write(m)
            sent.append((st, m))
        if extra is not None:
            extra(k)
        if k % 10 == 0:
            for reader, out in readers:
                out.extend(reader.take(N=100000))
    return sent


# One step per leader message and no step without one during the stream (a 1 s timeout),
# every message kept (deep histories on the leader and reference topics): the node's steps
# are then exactly the library's over the same messages.
VALUES_ARGS = ["-p", "sync:=leader", "-p", "leader_timeout_periods:=1000.0",
               "-p", "qos.reference.depth:=10000", "-p", "qos.leader.depth:=10000"]


def test_values_rate_latency_match_the_library(ctx):
    """The commander (sync leader) on a 4 s 1 kHz stream: every reference equals what the
    library computes from the same messages (commander_replay), the reference rate is 1 kHz
    within 2 %, the leader-to-reference latency is reported; /tf and /diagnostics are there."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "values", commander_args(
        ctx, *VALUES_ARGS), domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        refs = peer.reader("rt/follower/reference", T.PoseStamped)
        tf = peer.reader("rt/tf", T.TFMessage)
        diags = wait_until_running(peer, js)
        time.sleep(0.5)
        refs.take(N=100000)
        got = []

        def make(k, st):
            t = k / RATE_HZ
            # Out of the 10 cm EW and back along x (pose and velocity modes), a little yaw.
            return pose_msg(st, [0.07 * math.sin(math.pi * t / 2), 0.01 * math.sin(math.pi * t),
                                 0.0], yaw=0.1 * math.sin(math.pi * t))

        sent = stream(leader, 4000, make, extra=lambda k: k % 20 == 0 and js.write(joint_state()),
                      readers=[(refs, got)])
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            got.extend(refs.take(N=100000))
            time.sleep(0.01)
        first = {}
        for s in got:
            first.setdefault(stamp_ns(s.header), s)
        sent_stamps = [st for st, _ in sent]
        used = [st for st in sent_stamps if st in first]
        last_diag = {}
        for d in diags.take(N=1000):
            last_diag = diag_values(d)
        assert last_diag.get("publish_failures") == "0", last_diag
        assert len(used) >= 0.98 * len(sent), f"{last_diag}: only {len(used)} of {len(sent)} leader poses made a reference"
        # The library on the same messages.
        lines = ["J," + ",".join(repr(q) for q in Q0)]
        by_stamp = dict(sent)
        for st in used:
            p = by_stamp[st].pose
            lines.append(f"L,{st},leader_base,{p.position.x!r},{p.position.y!r},{p.position.z!r},"
                         f"{p.orientation.x!r},{p.orientation.y!r},{p.orientation.z!r},{p.orientation.w!r}")
        out = subprocess.run(
            [os.path.join(ctx.bin_dir, "commander_replay"), "--ros-args", *commander_args(
                ctx, *VALUES_ARGS)],
            input="\n".join(lines) + "\n", capture_output=True, text=True, check=True).stdout
        expected = {}
        for line in out.splitlines():
            f = line.split(",")
            expected[int(f[0])] = [float(x) for x in f[1:]]
        worst_m, worst_q = 0.0, 0.0
        moved = 0.0
        first_bad = None
        for i, st in enumerate(used):
            r = first[st].pose
            if first_bad is None and math.dist([r.position.x, r.position.y, r.position.z], expected[st][:3]) > 1e-9:
                first_bad = i
        if first_bad is not None:
            print(f"    first difference at leader message {first_bad} of {len(used)} "
                  f"(stamp gap before it {(used[first_bad] - used[first_bad - 1]) * 1e-6 if first_bad else 0:.3f} ms)")
            with open(os.path.join(ctx.work, "values-replay-input.csv"), "w") as f:
                f.write("\n".join(lines) + "\n")
        for st in used:
            r = first[st].pose
            e = expected[st]
            worst_m = max(worst_m, math.dist([r.position.x, r.position.y, r.position.z], e[:3]))
            dot = abs(r.orientation.x * e[3] + r.orientation.y * e[4] + r.orientation.z * e[5]
                      + r.orientation.w * e[6])
            worst_q = max(worst_q, 1.0 - min(1.0, dot))
            moved = max(moved, math.dist(e[:3], expected[used[0]][:3]))
        assert moved > 0.01, f"the reference moved only {moved} m: the test would prove nothing"
        assert worst_m < 1e-9 and worst_q < 1e-12, f"node differs from the library by {worst_m} m, 1-|dot| {worst_q}"
        # Rate and latency from the references' source timestamps (the node's write time).
        src = sorted(first[st].sample_info.source_timestamp for st in used)
        rate = (len(src) - 1) / ((src[-1] - src[0]) * 1e-9)
        sent_rate = (len(sent) - 1) / ((sent[-1][0] - sent[0][0]) * 1e-9)
        lat_us = [(first[st].sample_info.source_timestamp - st) * 1e-3 for st in used]
        ctx.report.update({
            "reference_rate_hz": rate, "leader_rate_hz": sent_rate, "references": len(used),
            "latency_p50_us": quantile(lat_us, 0.5), "latency_p99_us": quantile(lat_us, 0.99),
            "latency_max_us": max(lat_us)})
        print(f"    {len(used)} references equal to the library's (worst {worst_m:.2e} m); "
              f"rate {rate:.1f} Hz (leader {sent_rate:.1f} Hz); leader-to-reference latency "
              f"p50 {quantile(lat_us, 0.5):.0f} us, p99 {quantile(lat_us, 0.99):.0f} us")
        assert abs(rate - RATE_HZ) <= 0.02 * RATE_HZ, f"reference rate {rate:.1f} Hz"
        t = wait_for(tf, lambda m: len(m.transforms) == 2, 2.0, "/tf")
        frames = [(x.header.frame_id, x.child_frame_id) for x in t.transforms]
        assert frames == [("iiwa_link_0", "leader_base"), ("leader_base", "shoulder")], frames
        d = wait_for(diags, lambda m: True, 2.0, "/diagnostics")
        v = diag_values(d)
        for key in ("rate_hz", "latency_p99_us", "rejected_non_finite", "rejected_wrong_frame",
                    "stale_after_ms", "phase", "fault"):
            assert key in v, f"diagnostics lack {key}: {sorted(v)}"
    finally:
        assert node.stop() == 0, "the commander did not exit cleanly"


def test_stalled_publisher_holds_within_one_stale_period(ctx):
    """The leader stops: the commander says fault=stale on ~/modes within its stale limit
    (plus 10 ms for scheduling), and the reference stays where it was."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "stall", commander_args(ctx), domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        modes = peer.reader("rt/commander/modes", T.String, qos=LATCHED)
        refs = peer.reader("rt/follower/reference", T.PoseStamped)
        diags = wait_until_running(peer, js)
        got = []
        sent = stream(leader, 1500, lambda k, st: pose_msg(st, [0.01 * math.sin(k / 300), 0, 0]),
                      extra=lambda k: k % 20 == 0 and js.write(joint_state()), readers=[(refs, got)])
        last_write_ns = sent[-1][0]
        end = time.monotonic() + 1.0
        held_at_ns = None
        while time.monotonic() < end and held_at_ns is None:
            for m in modes.take(N=100):
                if "fault=stale" in m.data or "fault=leader_too_slow" in m.data:
                    # When the node wrote the line: its reaction, not this process's polling.
                    held_at_ns = m.sample_info.source_timestamp
            time.sleep(0.002)
        assert held_at_ns is not None, "no hold after the leader stopped"
        stale_ms = float(diag_values(wait_for(diags, lambda m: True, 2.0, "/diagnostics"))["stale_after_ms"])
        got.extend(refs.take(N=100000))
        # The loop's steps between the last leader pose's reference and the hold: the stale
        # limit is in the controller's time (one period a step), so count steps, which a
        # loaded machine does not change; the wall time is reported.
        # The step that took the last pose: the first reference carrying its stamp.
        last = min(r.sample_info.source_timestamp for r in got if stamp_ns(r.header) == last_write_ns)
        steps = sum(1 for r in got if last < r.sample_info.source_timestamp <= held_at_ns)
        after_ms = (held_at_ns - last_write_ns) * 1e-6
        ctx.report["stall_hold_after_ms"] = after_ms
        ctx.report["stall_hold_after_steps"] = steps
        ctx.report["stale_after_ms"] = stale_ms
        print(f"    hold {steps} steps, {after_ms:.1f} ms after the last leader pose (stale limit "
              f"{stale_ms:.1f} ms, {stale_ms * RATE_HZ / 1000:.0f} steps)")
        assert 1 <= steps <= stale_ms * RATE_HZ / 1000 + 2, f"hold after {steps} steps, stale limit {stale_ms} ms"
        time.sleep(0.2)
        refs.take(N=100000)
        time.sleep(0.2)
        held = refs.take(N=100000)
        assert held, "no references while holding"
        xs = {(r.pose.position.x, r.pose.position.y, r.pose.position.z) for r in held}
        assert len(xs) == 1, f"the reference moved while holding: {len(xs)} distinct positions"
        assert sent
    finally:
        assert node.stop() == 0


def test_nan_and_wrong_frame_are_rejected_and_counted(ctx):
    """NaN positions and a foreign frame_id are refused, never reach the reference, and are
    counted apart on /diagnostics (reliable QoS set by parameter, so every message arrives)."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "reject", commander_args(
        ctx, "-p", "qos.leader.reliability:=reliable", "-p", "qos.leader.depth:=1000"), domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped, qos=RELIABLE)
        refs = peer.reader("rt/follower/reference", T.PoseStamped)
        diags = wait_until_running(peer, js)
        n_nan, n_frame = 0, 0

        def make(k, st):
            nonlocal n_nan, n_frame
            if k % 150 == 75:
                n_nan += 1
                return pose_msg(st, [float("nan"), 0.0, 0.0])
            if k % 200 == 110:
                n_frame += 1
                return pose_msg(st, [0.0, 0.0, 0.0], frame="world")
            return pose_msg(st, [0.005 * math.sin(k / 100), 0.0, 0.0])

        got = []
        sent = stream(leader, 2000, make, extra=lambda k: k % 20 == 0 and js.write(joint_state()),
                      readers=[(refs, got)])
        time.sleep(0.5)
        got.extend(refs.take(N=100000))
        bad = {st for st, m in sent if m.header.frame_id != "leader_base" or math.isnan(m.pose.position.x)}
        assert not any(stamp_ns(r.header) in bad for r in got), "a rejected pose reached the reference"
        assert all(math.isfinite(r.pose.position.x) for r in got)
        time.sleep(0.3)
        v = {}
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            for d in diags.take(N=100):
                v = diag_values(d)
            if v.get("rejected_non_finite") == str(n_nan) and v.get("rejected_wrong_frame") == str(n_frame):
                break
            time.sleep(0.05)
        print(f"    sent {n_nan} NaN and {n_frame} wrong-frame poses; diagnostics count "
              f"{v.get('rejected_non_finite')} and {v.get('rejected_wrong_frame')}")
        assert v.get("rejected_non_finite") == str(n_nan), v
        assert v.get("rejected_wrong_frame") == str(n_frame), v
        assert n_nan > 5 and n_frame > 5
    finally:
        assert node.stop() == 0


# One step per leader message (steps are not lost to a loaded machine's scheduling).
RESTART_ARGS = ["-p", "sync:=leader", "-p", "qos.leader.depth:=1000"]


def test_restarted_commander_reconnects(ctx):
    """The commander is stopped and started again while the leader streams: the new process
    discovers the peer and makes a reference of every leader pose again."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "restart-1", commander_args(ctx, *RESTART_ARGS), domain)
    second = None
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        refs = peer.reader("rt/follower/reference", T.PoseStamped)
        wait_until_running(peer, js)
        got = []
        restarted = {}

        def extra(k):
            nonlocal second
            if k % 20 == 0:
                js.write(joint_state())
            if k == 1000:
                assert node.stop() == 0
                restarted["at"] = time.time_ns()
                second = Node(ctx, "ros2_commander", "restart-2", commander_args(ctx, *RESTART_ARGS),
                              domain)

        sent = stream(leader, 7000, lambda k, st: pose_msg(st, [0.0, 0.0, 0.0]), extra=extra,
                      readers=[(refs, got)])
        time.sleep(0.3)
        got.extend(refs.take(N=100000))
        last_second = {st for st, _ in sent if st > sent[-1][0] - 1_000_000_000}
        answered = last_second & {stamp_ns(r.header) for r in got}
        after = sorted(r.sample_info.source_timestamp for r in got
                       if r.sample_info.source_timestamp > restarted["at"])
        assert after, "no reference after the restart"
        last_s = [t for t in after if t > after[-1] - 1_000_000_000]
        gap_ms = (after[0] - restarted["at"]) * 1e-6
        ctx.report["restart_first_reference_after_ms"] = gap_ms
        print(f"    first reference {gap_ms:.0f} ms after the restart; {len(last_s)} in the last second")
        ctx.report["restart_rate_last_second_hz"] = len(last_s)
        assert len(answered) >= 0.98 * len(last_second), \
            f"{len(answered)} of the last second's {len(last_second)} leader poses got a reference"
    finally:
        if second is not None:
            assert second.stop() == 0


def start_reference(ctx):
    """The commander's start reference for Q0 (the flange pose of the kinematics crate), from
    commander_replay."""
    out = subprocess.run(
        [os.path.join(ctx.bin_dir, "commander_replay"), "--ros-args", *commander_args(ctx)],
        input="J," + ",".join(repr(q) for q in Q0) + "\nL,1000000000,leader_base,0,0,0,0,0,0,1\n",
        capture_output=True, text=True, check=True).stdout
    return [float(x) for x in out.split(",")[1:]]


def test_follower_tracks_on_a_forward_command_controller(ctx):
    """The follower node with `output: forward_command`: Float64MultiArray joint positions on
    /lbr/forward_position_controller/commands (rate reported), whose forward kinematics
    (Denavit-Hartenberg, independent of the node) reaches a reference 1 cm from the start."""
    start = start_reference(ctx)
    assert math.dist(start[:3], fk_position(Q0)) < 1e-4, (start, fk_position(Q0))
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_follower", "follower", [
        "--params-file", os.path.join(ctx.config, "follower.yaml"),
        "-p", "output:=forward_command", "-p", "controller:=lbr/forward_position_controller"],
        domain)
    try:
        peer = Peer(domain)
        ref = peer.writer("rt/follower/reference", T.PoseStamped, qos=RELIABLE)
        cmds = peer.reader("rt/lbr/forward_position_controller/commands", T.Float64MultiArray)
        wait_for(cmds, lambda m: len(m.data) == 7, 20.0, "joint command")
        target = [start[0] + 0.01, start[1], start[2]]
        got = []
        end = time.monotonic() + 2.0
        k = 0
        while time.monotonic() < end:
            m = T.PoseStamped()
            st = time.time_ns()
            m.header.stamp = T.Time(sec=st // 1_000_000_000, nanosec=st % 1_000_000_000)
            m.header.frame_id = "iiwa_link_0"
            m.pose.position = T.Point(x=target[0], y=target[1], z=target[2])
            m.pose.orientation = T.Quaternion(x=start[3], y=start[4], z=start[5], w=start[6])
            ref.write(m)
            k += 1
            got.extend(cmds.take(N=100000))
            time.sleep(0.005)
        got.extend(cmds.take(N=100000))
        src = sorted(c.sample_info.source_timestamp for c in got)
        last_s = [t for t in src if t > src[-1] - 1_000_000_000]
        reached = fk_position(list(got[-1].data))
        err_mm = math.dist(reached, target) * 1e3
        print(f"    {len(last_s)} commands in the last second; flange {err_mm:.3f} mm from the reference")
        # The follower is timer-paced and skips missed deadlines: its rate depends on the
        # machine's load, so it is reported, not asserted on.
        ctx.report["follower_rate_hz"] = len(last_s)
        assert len(last_s) > 50, f"{len(last_s)} commands in the last second"
        assert all(len(c.data) == 7 for c in got)
        assert err_mm < 1.0, f"flange {err_mm} mm from the reference"
    finally:
        assert node.stop() == 0


def test_point_leader_and_empty_frames_by_configuration(ctx):
    """ros_force_dimension's position-only Point on leader/position (remapped from
    /robot/feedback/position), and a PoseStamped driver with an empty frame_id, both taken
    by parameters alone."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "point", commander_args(
        ctx, "-p", "leader_input:=point", "-r", "leader/position:=/robot/feedback/position"),
        domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        pos = peer.writer("rt/robot/feedback/position", T.Point)
        diags = wait_until_running(peer, js)
        stream(pos, 1000, lambda k, st: T.Point(x=0.0, y=0.0, z=0.0),
               extra=lambda k: k % 20 == 0 and js.write(joint_state()))
        v = diag_values(wait_for(diags, lambda m: True, 2.0, "/diagnostics"))
        assert v["phase"] == "running", v
        assert v["fault"] == "none", v
    finally:
        assert node.stop() == 0
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "empty-frame", commander_args(
        ctx, "-p", "accept_empty_frame:=true"), domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        diags = wait_until_running(peer, js)
        stream(leader, 1000, lambda k, st: pose_msg(st, [0.0, 0.0, 0.0], frame=""),
               extra=lambda k: k % 20 == 0 and js.write(joint_state()))
        v = diag_values(wait_for(diags, lambda m: True, 2.0, "/diagnostics"))
        assert v["phase"] == "running" and v["rejected_wrong_frame"] == "0", v
    finally:
        assert node.stop() == 0


def test_twist_for_moveit_servo_matches_the_library(ctx):
    """`reference_type: twist_stamped` (MoveIt Servo's twist input): each TwistStamped's linear
    velocity is the library's reference displacement over the stamps' interval."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_commander", "twist", commander_args(
        ctx, *VALUES_ARGS, "-p", "reference_type:=twist_stamped"), domain)
    try:
        peer = Peer(domain)
        js = peer.writer("rt/joint_states", T.JointState)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        twists = peer.reader("rt/follower/reference", T.TwistStamped)
        wait_until_running(peer, js)
        time.sleep(0.5)
        twists.take(N=100000)
        got = []
        sent = stream(leader, 2000, lambda k, st: pose_msg(st, [0.03 * math.sin(math.pi * k / 1000), 0.0, 0.0]),
                      extra=lambda k: k % 20 == 0 and js.write(joint_state()), readers=[(twists, got)])
        time.sleep(0.5)
        got.extend(twists.take(N=100000))
        first = {}
        for m in got:
            first.setdefault(stamp_ns(m.header), m)
        used = [st for st, _ in sent if st in first]
        assert len(used) >= 0.98 * len(sent), f"only {len(used)} of {len(sent)} leader poses made a twist"
        by_stamp = dict(sent)
        lines = ["J," + ",".join(repr(q) for q in Q0)]
        for st in used:
            p = by_stamp[st].pose
            lines.append(f"L,{st},leader_base,{p.position.x!r},{p.position.y!r},{p.position.z!r},"
                         f"{p.orientation.x!r},{p.orientation.y!r},{p.orientation.z!r},{p.orientation.w!r}")
        out = subprocess.run(
            [os.path.join(ctx.bin_dir, "commander_replay"), "--ros-args", *commander_args(ctx, *VALUES_ARGS)],
            input="\n".join(lines) + "\n", capture_output=True, text=True, check=True).stdout
        poses = {int(f[0]): [float(x) for x in f[1:4]] for f in (l.split(",") for l in out.splitlines())}
        worst, fastest = 0.0, 0.0
        worst_gap_ms = 0.0
        for a, b in zip(used, used[1:]):
            # The interval the loop integrated: the stamps' (at most its 20 ms stale limit).
            dt = min((b - a) * 1e-9, 0.02)
            v = [(poses[b][i] - poses[a][i]) / dt for i in range(3)]
            t = first[b].twist.linear
            d = math.dist(v, [t.x, t.y, t.z])
            if d > worst:
                worst, worst_gap_ms = d, (b - a) * 1e-6
            fastest = max(fastest, abs(v[0]))
        print(f"    {len(used)} twists; worst difference {worst:.2e} m/s (at a {worst_gap_ms:.2f} ms "
              f"interval; fastest {fastest:.3f} m/s)")
        assert fastest > 0.01, f"the reference hardly moved ({fastest} m/s): the test would prove nothing"
        assert worst < 1e-6, f"twist differs from the library's displacement by {worst} m/s"
    finally:
        assert node.stop() == 0


# The RULA worksheet (McAtamney & Corlett 1993), Table A: rows upper arm 1..6 × lower arm 1..3,
# columns wrist 1..4 × twist 1, 2 (transcribed from the published table), for an arm-only score
# independent of rula-core.
RULA_TABLE_A = [
    [1, 2, 2, 2, 2, 3, 3, 3], [2, 2, 2, 2, 3, 3, 3, 3], [2, 3, 3, 3, 3, 3, 4, 4],
    [2, 3, 3, 3, 3, 4, 4, 4], [3, 3, 3, 3, 3, 4, 4, 4], [3, 4, 4, 4, 4, 4, 5, 5],
    [3, 3, 4, 4, 4, 4, 5, 5], [3, 4, 4, 4, 4, 4, 5, 5], [4, 4, 4, 4, 4, 5, 5, 5],
    [4, 4, 4, 4, 4, 5, 5, 5], [4, 4, 4, 4, 4, 5, 5, 5], [4, 4, 4, 5, 5, 5, 6, 6],
    [5, 5, 5, 5, 5, 6, 6, 7], [5, 6, 6, 6, 6, 7, 7, 7], [6, 6, 6, 7, 7, 7, 7, 8],
    [7, 7, 7, 7, 7, 8, 8, 9], [8, 8, 8, 8, 8, 9, 9, 9], [9, 9, 9, 9, 9, 9, 9, 9],
]


def arm_rula(elbow, wrist, yaw_deg, roll_deg):
    """The thesis's arm-only RULA (its Appendix A, the spec's thresholds) of an elbow and a
    wrist position in the shoulder frame (x lateral, y forward, z up) and the handle's yaw and
    roll: (components, margin), margin being the smallest distance of an angle (deg) or of the
    wrist's x (mm) to a band edge, so postures on an edge can be left out."""
    pitch = math.degrees(math.atan2(elbow[1], -elbow[2]))
    abduction = math.degrees(math.atan2(elbow[0], -elbow[2]))
    fore = [wrist[i] - elbow[i] for i in range(3)]
    dot = sum(a * b for a, b in zip(elbow, fore))
    bend = math.degrees(math.acos(max(-1.0, min(1.0, dot / (math.hypot(*elbow) * math.hypot(*fore))))))
    if pitch < -20:
        p = 2
    else:
        p = 1 + sum(pitch > t for t in (20, 45, 90))
    a = 0 if abduction < 20 else 1
    b = 1 if 60 <= bend <= 100 else 2
    m = 0 if -0.15 <= wrist[0] <= 0.10 else 1
    w = 1 + sum(abs(yaw_deg) > t for t in (5, 15))
    t = 1 if abs(roll_deg) <= 15 else 2
    score = RULA_TABLE_A[(p + a - 1) * 3 + (b + m - 1)][(w - 1) * 2 + (t - 1)]
    margin = min([abs(pitch - e) for e in (-20, 20, 45, 90)] + [abs(abduction - 20)]
                 + [abs(bend - e) for e in (60, 100)]
                 + [1e3 * abs(wrist[0] - e) for e in (-0.15, 0.10)]
                 + [abs(abs(yaw_deg) - e) for e in (5, 15)] + [abs(abs(roll_deg) - 15)])
    comps = {"score": score, "upper_arm": p + a, "upper_arm_pitch": p, "upper_arm_abduction": a,
             "lower_arm": b + m, "lower_arm_bend": b, "lower_arm_midline": m, "wrist": w,
             "wrist_twist": t, "shoulder_pitch_deg": pitch, "shoulder_abduction_deg": abduction,
             "elbow_bend_deg": bend}
    return comps, margin


def handle_pose(stamp, yaw_deg, roll_deg):
    """A leader pose rotated by yaw about z after roll about y (R = Rz(yaw) Ry(roll)): the
    handle's yaw and roll as the controller reads them."""
    m = T.PoseStamped()
    m.header.stamp = T.Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    m.header.frame_id = "leader_base"
    cz, sz = math.cos(math.radians(yaw_deg) / 2), math.sin(math.radians(yaw_deg) / 2)
    cy, sy = math.cos(math.radians(roll_deg) / 2), math.sin(math.radians(roll_deg) / 2)
    m.pose.orientation = T.Quaternion(x=-sz * sy, y=cz * sy, z=sz * cy, w=cz * cy)
    return m


SHOULDER = [0.2, 0.1, 1.4]


def keypoints_msg(stamp, elbow, wrist, frame="operator_body", mirror=1.0):
    """Shoulder, elbow, wrist in the body frame; `mirror` -1 gives the left arm (x negated)."""
    m = T.PoseArray()
    m.header.stamp = T.Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    m.header.frame_id = frame
    for p in ([0.0, 0.0, 0.0], elbow, wrist):
        m.poses.append(T.Pose(position=T.Point(x=mirror * (SHOULDER[0] + p[0]),
                                               y=SHOULDER[1] + p[1], z=SHOULDER[2] + p[2])))
    return m


def rula_postures():
    """Upper arm 0.30 m at five pitches and two abductions, five forearms (level forward, in
    line, hanging, across the midline, out to the side): elbow and wrist in the shoulder frame,
    those at least 1° (1 mm) away from every band edge."""
    out = []
    for pitch in (0.0, 30.0, 60.0, 110.0, -35.0):
        for abd in (0.0, 35.0):
            if pitch > 90:
                d = [math.sin(math.radians(abd)) * 0.3, math.sin(math.radians(pitch)),
                     -math.cos(math.radians(pitch))]
            else:
                d = [math.tan(math.radians(abd)), math.tan(math.radians(pitch)), -1.0]
            n = math.hypot(*d)
            elbow = [0.3 * c / n for c in d]
            for fore in ([0.0, 0.28, 0.0], [0.28 * c / n for c in d], [0.05, 0.05, -0.27],
                         [-0.3, 0.15, 0.02], [0.25, 0.12, 0.05]):
                wrist = [elbow[i] + fore[i] for i in range(3)]
                out.append((elbow, wrist))
    return out


def rula_args(ctx, *extra):
    return ["--params-file", os.path.join(ctx.config, "rula.yaml"),
            "-p", "qos.keypoints.reliability:=reliable", "-p", "qos.keypoints.depth:=1000",
            "-p", "handle_timeout_s:=5.0", *extra]


def rula_warm_up(peer, kp, leader, rula, mirror=1.0):
    """Sends a handle pose and keypoints until the node answers; then drains its outputs."""
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        leader.write(handle_pose(time.time_ns(), 0.0, 0.0))
        kp.write(keypoints_msg(time.time_ns(), [0.0, 0.0, -0.3], [0.0, 0.28, -0.3],
                               mirror=mirror))
        time.sleep(0.05)
        if rula.take(N=1000):
            time.sleep(0.3)
            rula.take(N=100000)
            return
    raise AssertionError("the RULA node never answered on operator/rula")


RULA_ROTATIONS = ((0.0, 0.0), (10.0, 0.0), (25.0, 0.0), (0.0, 25.0), (-10.0, 25.0),
                  (-25.0, -25.0))


def test_rula_node_scores_as_the_worksheet(ctx):
    """Keypoints of postures across every band, each under six handle rotations: the node's
    score on operator/rula_score and every component on operator/rula equal the arm-only RULA
    computed here from the worksheet's bands and Table A."""
    check_rula_scores(ctx, "rula", rula_args(ctx), "", "rt/operator/arm_keypoints", 1.0,
                      RULA_ROTATIONS, min_scores=5)


def test_rula_node_left_arm_in_a_namespace_with_a_remap(ctx):
    """`arm: left` mirrors x (the same postures, mirrored, score the same), under `__ns:=/lab`
    with the keypoints remapped to another topic: configuration only."""
    args = rula_args(ctx, "-p", "arm:=left", "-r", "__ns:=/lab",
                     "-r", "operator/arm_keypoints:=/tracker/left_arm")
    check_rula_scores(ctx, "rula-left", args, "/lab", "rt/tracker/left_arm", -1.0,
                      RULA_ROTATIONS[2:4], min_scores=4)


def check_rula_scores(ctx, label, args, ns, keypoints_topic, mirror, rotations, min_scores):
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_rula", label, args, domain)
    try:
        peer = Peer(domain)
        kp = peer.writer(keypoints_topic, T.PoseArray, qos=RELIABLE)
        leader = peer.writer(f"rt{ns}/leader/pose", T.PoseStamped)
        rula = peer.reader(f"rt{ns}/operator/rula", T.DiagnosticArray)
        scores = peer.reader(f"rt{ns}/operator/rula_score", T.UInt8)
        rula_warm_up(peer, kp, leader, rula, mirror)
        scores.take(N=100000)
        expected, skipped = {}, 0
        order = []
        for yaw, roll in rotations:
            for _ in range(5):
                leader.write(handle_pose(time.time_ns(), yaw, roll))
                time.sleep(0.02)
            time.sleep(0.3)
            for elbow, wrist in rula_postures():
                comps, margin = arm_rula(elbow, wrist, yaw, roll)
                if margin < 1.0:
                    skipped += 1
                    continue
                st = time.time_ns()
                kp.write(keypoints_msg(st, elbow, wrist, mirror=mirror))
                expected[st] = comps
                order.append(comps["score"])
                time.sleep(0.002)
            time.sleep(0.2)
        got, got_scores = {}, []
        end = time.monotonic() + 5.0
        while time.monotonic() < end and (len(got) < len(expected) or len(got_scores) < len(order)):
            for d in rula.take(N=1000):
                got[stamp_ns(d.header)] = d
            got_scores.extend(s.data for s in scores.take(N=1000))
            time.sleep(0.02)
        seen = sorted({c["score"] for c in expected.values()})
        print(f"    {len(expected)} postures ({skipped} on a band edge left out), scores {seen}; "
              f"{len(got)} operator/rula and {len(got_scores)} operator/rula_score received")
        assert len(seen) >= min_scores, f"the postures span too few scores ({seen})"
        assert set(got) == set(expected), "not one operator/rula per keypoints message"
        assert got_scores == order, "operator/rula_score differs from the worksheet's scores"
        for st, comps in expected.items():
            d = got[st]
            assert d.status[0].name == "rula_arm" and d.header.frame_id == "operator_body"
            v = diag_values(d)
            for k, want in comps.items():
                if isinstance(want, int):
                    assert v[k] == str(want), (k, v, comps)
                else:
                    assert abs(float(v[k]) - want) < 1e-3, (k, v, comps)
    finally:
        assert node.stop() == 0


def test_rula_node_rejects_and_counts_nan_keypoints(ctx):
    """NaN keypoints and keypoints in a foreign frame get no output and are counted apart on
    /diagnostics; the good ones between them are still scored."""
    domain = ctx.next_domain()
    node = Node(ctx, "ros2_rula", "rula-reject", rula_args(ctx), domain)
    try:
        peer = Peer(domain)
        kp = peer.writer("rt/operator/arm_keypoints", T.PoseArray, qos=RELIABLE)
        leader = peer.writer("rt/leader/pose", T.PoseStamped)
        rula = peer.reader("rt/operator/rula", T.DiagnosticArray)
        diags = peer.reader("rt/diagnostics", T.DiagnosticArray)
        rula_warm_up(peer, kp, leader, rula)
        n_nan, n_frame, good, bad = 0, 0, set(), set()
        for k in range(200):
            st = time.time_ns()
            elbow, wrist = [0.0, 0.0, -0.3], [0.0, 0.28, -0.3]
            if k % 10 == 3:
                n_nan += 1
                elbow = [0.0, float("nan"), -0.3]
                bad.add(st)
                kp.write(keypoints_msg(st, elbow, wrist))
            elif k % 25 == 7:
                n_frame += 1
                bad.add(st)
                kp.write(keypoints_msg(st, elbow, wrist, frame="camera"))
            else:
                good.add(st)
                kp.write(keypoints_msg(st, elbow, wrist))
            if k % 20 == 0:
                leader.write(handle_pose(time.time_ns(), 0.0, 0.0))
            time.sleep(0.002)
        got = set()
        v = {}
        end = time.monotonic() + 5.0
        while time.monotonic() < end:
            got.update(stamp_ns(d.header) for d in rula.take(N=1000))
            for d in diags.take(N=100):
                v = diag_values(d)
            if (good <= got and v.get("rejected_non_finite") == str(n_nan)
                    and v.get("rejected_wrong_frame") == str(n_frame)):
                break
            time.sleep(0.05)
        print(f"    sent {n_nan} NaN and {n_frame} wrong-frame keypoints; diagnostics count "
              f"{v.get('rejected_non_finite')} and {v.get('rejected_wrong_frame')}")
        assert not got & bad, "a rejected keypoints message was scored"
        assert good <= got, f"{len(good - got)} good keypoints were not scored"
        assert v.get("rejected_non_finite") == str(n_nan), v
        assert v.get("rejected_wrong_frame") == str(n_frame), v
        assert n_nan > 5 and n_frame > 5
    finally:
        assert node.stop() == 0


FULL_RULA_PARTS = ["upper_arm", "lower_arm", "wrist", "wrist_twist", "table_a", "neck", "trunk", "legs", "table_b"]


def depth_sequence(ctx, frames=40):
    """`depth-pose synth`'s ray-cast seated operator (1.6 m, 20 deg to the side, raw Z16) with
    keypoints spoiled as a detector spoils them (a right wrist of low score, a right elbow
    whose score is null, one `NaN` as MMPose's Python writer spells it), and `timestamps.csv` giving frame i
    the time 100 + i/32 s (dyadic: a stamp in seconds and nanoseconds is the same number)."""
    import shutil
    seq = os.path.join(ctx.work, "depth-seq")
    shutil.rmtree(seq, ignore_errors=True)
    subprocess.run([os.path.join(ctx.bin_dir, "depth-pose"), "synth", "--out", seq, "--frames", str(frames),
                    "--distance-m", "1.6", "--azimuth-deg", "20", "--z16", "--seed", "11"],
                   check=True, capture_output=True, timeout=600)
    for i, (how, joint) in {18: ("score", 10), 19: ("score", 10), 26: ("null", 8), 33: ("nan", 8)}.items():
        path = os.path.join(seq, "keypoints", f"frame_{i:06d}.json")
        with open(path) as f:
            inst = json.load(f)
        if how == "score":
            inst[0]["keypoint_scores"][joint] = 0.1
        else:
            if how == "null":
                inst[0]["keypoint_scores"][joint] = None
            else:
                inst[0]["keypoints"][joint] = [float("nan"), float("nan")]
        with open(path, "w") as f:
            json.dump(inst, f)
    with open(os.path.join(seq, "timestamps.csv"), "w") as f:
        f.write("frame,time_s\n")
        for i in range(frames):
            f.write(f"frame_{i:06d},{100 + i / 32!r}\n")
    return seq


def test_rula_node_depth_pipeline_scores_as_depth_pose_score(ctx):
    """`pipeline: depth_pose`: CameraInfo, a 16UC1 Image, MMPose JSON (std_msgs/String) and the
    handle's PoseStamped from a sequence's files; every frame's full RULA, its parts or its
    unknown reason, the occluded keypoints and operator/shoulder_pose equal what
    `depth-pose score` writes for the same files (the CLI reading them: an independent path)."""
    import csv
    seq = depth_sequence(ctx)
    out_csv = os.path.join(ctx.work, "depth-seq-rula.csv")
    subprocess.run([os.path.join(ctx.bin_dir, "depth-pose"), "score", "--keypoints", os.path.join(seq, "keypoints"),
                    "--depth", os.path.join(seq, "depth"), "--intrinsics", os.path.join(seq, "intrinsics.json"),
                    "--settings", os.path.join(seq, "settings.json"), "--handle", os.path.join(seq, "handle.csv"),
                    "--timestamps", os.path.join(seq, "timestamps.csv"), "-o", out_csv],
                   check=True, capture_output=True, timeout=600)
    with open(out_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(seq, "handle.csv"), newline="") as f:
        handles = {r["frame"]: (float(r["yaw_deg"]), float(r["roll_deg"])) for r in csv.DictReader(f)}
    with open(os.path.join(seq, "intrinsics.json")) as f:
        k = json.load(f)
    domain = ctx.next_domain()
    args = ["-p", "pipeline:=depth_pose", "-p", f"settings_file:={os.path.join(seq, 'settings.json')}",
            "-p", "plumb_bob_as:=inverse_brown_conrady", "-p", "depth_max_skew_s:=0.001"]
    for topic in ("camera_info", "depth", "keypoints", "leader"):
        args += ["-p", f"qos.{topic}.reliability:=reliable"]
    node = Node(ctx, "ros2_rula", "rula-depth", args, domain)
    try:
        peer = Peer(domain)
        info_w = peer.writer("rt/camera/color/camera_info", T.CameraInfo, qos=RELIABLE)
        depth_w = peer.writer("rt/camera/aligned_depth_to_color/image_raw", T.Image, qos=RELIABLE)
        kp_w = peer.writer("rt/operator/keypoints", T.String, qos=RELIABLE)
        leader_w = peer.writer("rt/leader/pose", T.PoseStamped, qos=RELIABLE)
        rula = peer.reader("rt/operator/rula", T.DiagnosticArray)
        shoulder = peer.reader("rt/operator/shoulder_pose", T.PoseStamped)
        scores = peer.reader("rt/operator/rula_score", T.UInt8)
        frame_id = "camera_color_optical_frame"
        info = T.CameraInfo(width=k["width"], height=k["height"], distortion_model="plumb_bob",
                            d=list(k["coeffs"]), k=[k["fx"], 0.0, k["ppx"], 0.0, k["fy"], k["ppy"], 0.0, 0.0, 1.0])
        info.header.frame_id = frame_id
        # Discovery: every writer matched by the node's reader before the first frame (a
        # sample written before that is lost, and a keypoints message scored without its
        # depth image would leave the filters of the two paths apart).
        end = time.monotonic() + 20
        writers = (info_w, depth_w, kp_w, leader_w)
        while time.monotonic() < end and not all(w.get_matched_subscriptions() for w in writers):
            time.sleep(0.05)
        assert all(w.get_matched_subscriptions() for w in writers), "the node's readers never matched"
        time.sleep(0.5)
        got, poses, got_scores = {}, {}, []
        for i, row in enumerate(rows):
            stamp = T.Time(sec=100 + i // 32, nanosec=(i % 32) * 31_250_000)
            info.header.stamp = stamp
            info_w.write(info)
            with open(os.path.join(seq, "depth", f"{row['frame']}.raw"), "rb") as f:
                data = f.read()
            img = T.Image(height=k["height"], width=k["width"], encoding="16UC1", is_bigendian=0,
                          step=2 * k["width"], data=data)
            img.header = T.Header(stamp=stamp, frame_id=frame_id)
            depth_w.write(img)
            leader_w.write(handle_pose(time.time_ns(), *handles[row["frame"]]))
            time.sleep(0.15)  # the depth image and the handle before the keypoints
            with open(os.path.join(seq, "keypoints", f"{row['frame']}.json")) as f:
                instances = f.read()
            kp_w.write(T.String(data=f'{{"stamp": {100 + i / 32!r}, "instances": {instances}}}'))
            want = 3200 + i
            end = time.monotonic() + 10
            while want not in got and time.monotonic() < end:
                for d in rula.take(N=100):
                    got[round(stamp_ns(d.header) * 32 / 1e9)] = d
                time.sleep(0.01)
            assert want in got, f"no operator/rula for frame {i}"
        time.sleep(0.3)
        for p in shoulder.take(N=10000):
            poses[round(stamp_ns(p.header) * 32 / 1e9)] = p
        got_scores = [s.data for s in scores.take(N=10000)]
        known, reasons, distinct = 0, [], set()
        for i, row in enumerate(rows):
            d = got[3200 + i]
            assert d.status[0].name == "rula_full" and d.header.frame_id == frame_id, d
            v = diag_values(d)
            if row["right_full_rula"]:
                known += 1
                # the score with its parts: a node that published one constant would differ
                distinct.add(tuple(row[f"right_full_{k}"] for k in ["rula"] + FULL_RULA_PARTS))
                assert v.get("score") == row["right_full_rula"], (row["frame"], v, row["right_full_rula"])
                for part in FULL_RULA_PARTS:
                    assert v.get(part) == row[f"right_full_{part}"], (row["frame"], part, v)
            else:
                assert "score" not in v, (row["frame"], v)
                assert v.get("unknown") == row["right_full_rula_reason"], (row["frame"], v, row["right_full_rula_reason"])
                reasons.append(row["right_full_rula_reason"])
            assert v.get("occluded", "") == row["occluded_keypoints"], (row["frame"], v)
            p = poses.get(3200 + i)
            if row["right_shoulder_x_m"]:
                assert p is not None and p.header.frame_id == frame_id, row["frame"]
                for got_v, col, tol in [(p.pose.position.x, "x_m", 6e-5), (p.pose.position.y, "y_m", 6e-5),
                                        (p.pose.position.z, "z_m", 6e-5), (p.pose.orientation.w, "qw", 6e-7),
                                        (p.pose.orientation.x, "qx", 6e-7), (p.pose.orientation.y, "qy", 6e-7),
                                        (p.pose.orientation.z, "qz", 6e-7)]:
                    assert abs(got_v - float(row[f"right_shoulder_{col}"])) <= tol, (row["frame"], col, got_v)
            else:
                assert p is None, row["frame"]
        expected_scores = [int(r["right_full_rula"]) for r in rows if r["right_full_rula"]]
        print(f"    {len(rows)} frames: {known} scored alike (scores {sorted({d[0] for d in distinct})}, "
              f"{len(distinct)} score-and-parts combinations), {len(reasons)} unknown alike: {sorted(set(reasons))}")
        assert got_scores == expected_scores, (got_scores, expected_scores)
        # Not vacuous: scores with parts that differ (this sequence's scores are all 3 at present;
        # its parts differ), the spoiled keypoints' reasons. At least 9 frames scored: 11 of the
        # 40 have every keypoint the right arm and the neck need clear (the renderer's truth) and
        # unspoiled, all scored but the two whose clear right wrist the forearm check flags
        # (depth-pose's tests/occlusion.rs asserts this, with the torso occlusion check on and off).
        assert known >= 9 and len(distinct) >= 2, (known, distinct)
        assert any("right_wrist" in r and "confidence" in r for r in reasons), reasons
        # The spoiled elbows (frame 26: a null score; 33: a `NaN` token) are missing keypoints,
        # not broken frames: both unknown, the reason the elbow unless the torso check reports
        # the right shoulder hidden there as well (the reason names the first joint missing).
        for i in (26, 33):
            r = rows[i]
            assert not r["right_full_rula"] and ("right_elbow" in r["right_full_rula_reason"]
                                                 or "right_shoulder" in r["occluded_keypoints"].split(";")), (i, r)
        assert any(r == "right_elbow not detected" for r in reasons), reasons
    finally:
        assert node.stop() == 0


# The example task's workspace box (metres, base frame) and the follower's rate limit given to
# the node (below the 0.05 m/s default, so that the recording's hand outruns it).
HANDOVER_BOX = [(0.0, 0.85), (-0.8, 0.8), (-0.6, 1.0)]
HANDOVER_MAX_SPEED_M_PER_S = 0.02


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_handover_node_follows_a_real_recording(ctx):
    """The real MVN recording crates/mvnx/tests/data/test_mocap.mvnx (an upper-body suit),
    streamed by `mvnx replay` over UDP: the node publishes handover/targets with the example
    task's 4 targets in frame `base`, every one inside the task's workspace box, none moving
    faster than max_speed_m_per_s between messages (by their stamps), though the hand moves
    faster; handover/status counts the datagrams."""
    domain = ctx.next_domain()
    task = subprocess.run([os.path.join(ctx.bin_dir, "handover"), "example-task"],
                          check=True, capture_output=True, text=True).stdout
    # The recording's toes are not tracked: h is the task's measured hand height. Its worker
    # keeps the hand 0.13 to 0.15 m in front of the pelvis: with the thesis's d range
    # [0.5, 0.8] m d is clamped, and with the pelvis 1.2 m from the base x is clamped to
    # x_max_m, so no target would ever move. A wider d range and a nearer worker (the same
    # workspace box) let the targets follow the hand.
    for old, new in [("# hand_height_m = 1.05", "hand_height_m = 1.05"),
                     ("d_range_m = [0.5, 0.8]", "d_range_m = [0.05, 0.8]"),
                     ("pelvis_distance_from_base_m = 1.2", "pelvis_distance_from_base_m = 0.95")]:
        assert old in task, old
        task = task.replace(old, new)
    task_path = os.path.join(ctx.work, "handover-task.toml")
    with open(task_path, "w") as f:
        f.write(task)
    port = free_udp_port()
    node = Node(ctx, "ros2_handover", "handover",
                ["--params-file", os.path.join(ctx.config, "handover.yaml"),
                 "-p", f"task:={task_path}", "-p", "bind:=127.0.0.1", "-p", f"port:={port}",
                 "-p", "configuration:=upper_body",
                 # The optimal frame of the last 0.2 s and no deadband: the targets follow the
                 # hand as it moves, so the rate limit is what bounds them.
                 "-p", "optimal_window_s:=0.2", "-p", "hysteresis_m:=0.0",
                 "-p", f"max_speed_m_per_s:={HANDOVER_MAX_SPEED_M_PER_S}"], domain)
    try:
        peer = Peer(domain)
        targets = peer.reader("rt/handover/targets", T.PoseArray)
        status = peer.reader("rt/handover/status", T.DiagnosticArray)
        # The socket is bound before the topics exist: a status means the node listens.
        wait_for(status, lambda d: True, 20.0, "handover/status")
        replay = subprocess.run(
            [os.path.join(ctx.bin_dir, "mvnx"), "replay", ctx.mocap, "--to",
             f"127.0.0.1:{port}", "--speed", "2"], capture_output=True, text=True, timeout=60)
        assert replay.returncode == 0, replay.stderr
        got, last, limited = [], {}, 0
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            got.extend(targets.take(N=1000))
            for d in status.take(N=1000):
                last = diag_values(d)
                limited += last.get("rate_limited") == "true"
            time.sleep(0.02)
        got.sort(key=lambda m: stamp_ns(m.header))
        fastest = 0.0
        for a, b in zip(got, got[1:]):
            dt = (stamp_ns(b.header) - stamp_ns(a.header)) * 1e-9
            assert dt > 0.0, "two handover/targets with the same stamp"
            for pa, pb in zip(a.poses, b.poses):
                step = math.dist([pa.position.x, pa.position.y, pa.position.z],
                                 [pb.position.x, pb.position.y, pb.position.z])
                fastest = max(fastest, step / dt)
                # 1 % and 0.02 mm: the stamp (wall clock) and the follower's clock are read
                # microseconds apart.
                assert step <= HANDOVER_MAX_SPEED_M_PER_S * dt * 1.01 + 2e-5, (step, dt)
        print(f"    {len(got)} handover/targets, fastest target {fastest:.4f} m/s; "
              f"{limited} updates rate limited; status {last.get('state')}, "
              f"{last.get('datagrams')} datagrams, {last.get('dropped')} dropped")
        ctx.report["handover_fastest_target_m_per_s"] = fastest
        assert len(got) >= 5, f"only {len(got)} handover/targets"
        # The check above bounds something: the targets moved, and the limit was reached.
        assert fastest > 0.5 * HANDOVER_MAX_SPEED_M_PER_S and limited > 0, (fastest, limited)
        for m in got:
            assert m.header.frame_id == "base", m.header.frame_id
            assert len(m.poses) == 4, len(m.poses)
            for p in m.poses:
                xyz = (p.position.x, p.position.y, p.position.z)
                for v, (lo, hi) in zip(xyz, HANDOVER_BOX):
                    assert lo - 1e-9 <= v <= hi + 1e-9, f"target {xyz} outside the workspace box"
        assert int(last.get("datagrams", "0")) > 100, last
    finally:
        assert node.stop() == 0


TESTS = [
    test_values_rate_latency_match_the_library,
    test_stalled_publisher_holds_within_one_stale_period,
    test_nan_and_wrong_frame_are_rejected_and_counted,
    test_restarted_commander_reconnects,
    test_follower_tracks_on_a_forward_command_controller,
    test_point_leader_and_empty_frames_by_configuration,
    test_twist_for_moveit_servo_matches_the_library,
    test_rula_node_scores_as_the_worksheet,
    test_rula_node_left_arm_in_a_namespace_with_a_remap,
    test_rula_node_rejects_and_counts_nan_keypoints,
    test_rula_node_depth_pipeline_scores_as_depth_pose_score,
    test_handover_node_follows_a_real_recording,
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--ew", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--mocap", required=True)
    ap.add_argument("--domain-base", type=int, default=100 + os.getpid() % 100)
    ap.add_argument("--only", default="")
    a = ap.parse_args()
    if not 0 <= a.domain_base <= 232 - len(TESTS) - 2:
        sys.exit(f"--domain-base {a.domain_base}: allowed 0 to {232 - len(TESTS) - 2}")
    ctx = Ctx(a)
    failed = []
    for test in TESTS:
        if a.only and a.only not in test.__name__:
            continue
        print(f"ros2-integration: {test.__name__} (domain {ctx.domain + 1})", flush=True)
        t0 = time.monotonic()
        try:
            test(ctx)
            print(f"    ok ({time.monotonic() - t0:.1f} s)", flush=True)
        except Exception:  # noqa: BLE001 - report every failure, run the rest
            traceback.print_exc()
            failed.append(test.__name__)
            # Domains of failed tests are not reused.
    with open(os.path.join(a.work, "ros2-latency.json"), "w") as f:
        json.dump(ctx.report, f, indent=2)
    print("ros2-integration: report " + json.dumps(ctx.report))
    if failed:
        print("ros2-integration: FAILED: " + ", ".join(failed))
        sys.exit(1)


if __name__ == "__main__":
    main()
