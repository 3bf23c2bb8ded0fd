#!/usr/bin/python3
"""ROS1 integration tests of the drivers-ros nodes against a real rosmaster on loopback.

Run by ci/ros-integration.sh (which installs Debian's ROS packages and builds the nodes).
The checks use ROS's own clients, which nobody here wrote: rostopic (echo, pub, hz), rospy
and rosbag. Every process this script starts is stopped by its PID when it ends.

Prints one line per test and closes with "N passed, N failed".
"""

import argparse
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import traceback

import rosbag
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, String, UInt8

ARGS = None
STARTED = []  # every Popen this script started, stopped at exit


# --------------------------------------------------------------------------- processes


class Proc:
    """A child process with its output in a log file, in its own process group."""

    def __init__(self, name, argv, env=None):
        self.name = name
        self.log_path = os.path.join(ARGS.work, f"{name}-{len(STARTED)}.log")
        self.log = open(self.log_path, "w")
        self.log.write("$ " + " ".join(argv) + "\n")
        self.log.flush()
        self.popen = subprocess.Popen(
            argv,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env=env or os.environ.copy(),
            start_new_session=True,
        )
        STARTED.append(self)

    def output(self):
        self.log.flush()
        with open(self.log_path, errors="replace") as f:
            return f.read()

    def count(self, needle):
        return self.output().count(needle)

    def alive(self):
        return self.popen.poll() is None

    def stop(self, timeout=10.0):
        flange = getattr(self, "flange", None)
        if flange is not None:
            flange.stop()
        if self.popen.poll() is None:
            # The whole group: rosbag's wrapper forwards SIGINT badly to its recorder.
            try:
                os.killpg(self.popen.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5)
        self.log.flush()
        return self.popen.returncode


def yaml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(yaml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        # A flow mapping: rosrust loads `_name:=` values as YAML, a mapping as a struct.
        return "{" + ", ".join(f"{k}: {yaml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, str):
        return v
    return repr(float(v)) if isinstance(v, float) else str(v)


def realtime_prefix():
    """`chrt -f 40` where allowed: the nodes run under SCHED_FIFO, as a lab runs control nodes
    (MoveIt Servo's default thread priority is 40), so that rates and message counts do not
    depend on what else loads the machine."""
    if not hasattr(realtime_prefix, "cached"):
        ok = shutil.which("chrt") and subprocess.run(["chrt", "-f", "40", "true"], capture_output=True).returncode == 0
        realtime_prefix.cached = ["chrt", "-f", "40"] if ok else []
    return realtime_prefix.cached


def node(binary, name, params=None, remaps=None):
    # A fresh node name each time: private parameters persist on the parameter server, so a
    # reused name would inherit the previous test's settings.
    name = f"{name}_{len(STARTED)}"
    argv = realtime_prefix() + [os.path.join(ARGS.bin_dir, binary), f"__name:={name}"]
    for k, v in (params or {}).items():
        argv.append(f"_{k}:={yaml_value(v)}")
    for k, v in (remaps or {}).items():
        argv.append(f"{k}:={v}")
    proc = Proc(name, argv)
    proc.node_name = name
    return proc


def start_master():
    master = Proc("rosmaster", ["/usr/bin/python3", "/usr/bin/rosmaster", "--core", "-p", str(ARGS.port)])
    wait_for(lambda: subprocess.run(["/usr/bin/python3", "/usr/bin/rosparam", "list"],
                                    capture_output=True, timeout=10).returncode == 0,
             20, "rosmaster answers")
    return master


def tool(*argv, timeout=30):
    """Runs a ROS command-line tool with Debian's python3; returns its stdout."""
    r = subprocess.run(["/usr/bin/python3", f"/usr/bin/{argv[0]}", *argv[1:]],
                       capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise AssertionError(f"{' '.join(argv)} failed ({r.returncode}): {r.stderr[-2000:]}")
    return r.stdout


def wait_for(predicate, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            if predicate():
                return
        except Exception:  # noqa: BLE001 -- keep polling until the deadline
            pass
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for: {what}")


def check(condition, message):
    if not condition:
        raise AssertionError(message)


# --------------------------------------------------------------------------- rospy helpers


class Collector:
    """Keeps every message of a topic with its arrival time."""

    def __init__(self, topic, msg_type):
        self.lock = threading.Lock()
        self.items = []
        self.sub = rospy.Subscriber(topic, msg_type, self._on, queue_size=10000, tcp_nodelay=True)

    def _on(self, msg):
        with self.lock:
            self.items.append((time.time(), msg))

    def clear(self):
        with self.lock:
            self.items = []

    def msgs(self):
        with self.lock:
            return [m for _, m in self.items]

    def last(self):
        with self.lock:
            return self.items[-1][1] if self.items else None

    def at(self, t, timeout=10):
        """The last message stamped at or before `t` (seconds), once one stamped after `t` has
        arrived: this subscriber has caught up with the sender. A Python subscriber on a loaded
        machine runs behind a 1 kHz stream, so `last()` may be an older message."""
        def newer():
            m = self.last()
            return m is not None and m.header.stamp.to_sec() > t
        wait_for(newer, timeout, f"a message on {self.sub.name} stamped after {t:.3f}")
        with self.lock:
            return next(m for _, m in reversed(self.items) if m.header.stamp.to_sec() <= t)

    def arrived_by(self, t):
        """The last message that arrived by `t`: for a topic without stamps, sent on change."""
        with self.lock:
            return next(m for arrived, m in reversed(self.items) if arrived <= t)

    def wait_count(self, n, timeout):
        wait_for(lambda: len(self.msgs()) >= n, timeout, f"{n} messages on {self.sub.name}")

    def close(self):
        self.sub.unregister()


def leader_pose(x=0.0, y=0.0, z=0.0, yaw_deg=0.0, stamp=None, frame="leader_base"):
    m = PoseStamped()
    m.header.stamp = stamp if stamp is not None else rospy.Time.now()
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
    half = math.radians(yaw_deg) / 2
    m.pose.orientation.z, m.pose.orientation.w = math.sin(half), math.cos(half)
    return m


def stream(pub, poses, rate_hz):
    """Publishes poses (callables of the time) at a fixed rate."""
    period = 1.0 / rate_hz
    t0 = time.time()
    for i, make in enumerate(poses):
        due = t0 + i * period
        delay = due - time.time()
        if delay > 0:
            time.sleep(delay)
        pub.publish(make())


def wait_connected(pub, timeout=10):
    wait_for(lambda: pub.get_num_connections() > 0, timeout, f"a subscriber on {pub.name}")


def publish_rate(msgs):
    """The sender's rate over these messages, from their headers: messages sent (the sequence
    numbers rosrust's publisher gives each) per second of stamps. Messages lost between the
    node and this Python subscriber do not lower it: what is measured is the node's loop."""
    first, last = msgs[0].header, msgs[-1].header
    return (last.seq - first.seq) / (last.stamp.to_sec() - first.stamp.to_sec())


# A 1 kHz loop in Python, under the nodes' scheduling (`chrt -f 40`): how many of its deadlines
# the machine let a real-time thread keep. Missed deadlines are skipped, as the nodes' pacer
# skips them. Prints "ticks seconds".
CANARY = r"""
import sys, time
period, duration = 1e-3, float(sys.argv[1])
start = time.monotonic()
due, ticks = start, 0
while True:
    due += period
    now = time.monotonic()
    if now - start >= duration:
        break
    if due > now:
        time.sleep(due - now)
    ticks += 1
    now = time.monotonic()
    if now - due > period:
        due = now
print(ticks, time.monotonic() - start)
"""


class Canary:
    """The rate a 1 kHz real-time loop could keep on this machine over the next `duration_s`.

    The nodes' rates are checked against it, not against 1000 Hz alone: a 2-vCPU VM with steal
    time, running three 1 kHz nodes, rosmaster, rosbag and this script, stalls even a SCHED_FIFO
    thread for tens of milliseconds (up to 28 ms seen; 1 kHz loops ran at 545-875 Hz there). A
    node is then required to keep what the canary kept, less the same 10 % margin as on an idle
    machine, where the canary keeps 1000 Hz and the requirement is the plain 900 Hz."""

    def __init__(self, duration_s):
        self.started = time.time()
        self.proc = subprocess.Popen(realtime_prefix() + ["/usr/bin/python3", "-c", CANARY, str(duration_s)],
                                     stdout=subprocess.PIPE, text=True)

    def window(self, msgs):
        """The messages stamped while the canary ran."""
        return [m for m in msgs if m.header.stamp.to_sec() >= self.started]

    def rate_hz(self):
        out, _ = self.proc.communicate(timeout=60)
        ticks, seconds = out.split()
        return int(ticks) / float(seconds)


def check_rate(what, rate_hz, canary_hz):
    floor = min(900.0, canary_hz - 100.0)
    print(f"     {what}: {rate_hz:.1f} Hz; a real-time 1 kHz canary kept {canary_hz:.1f} Hz", flush=True)
    check(floor < rate_hz < 1050, f"{what} {rate_hz:.1f} Hz, expected above {floor:.1f} "
                                  f"(a real-time canary kept {canary_hz:.1f} Hz)")


def diag_values(array):
    return {kv.key: kv.value for kv in array.status[0].values}


# Where the fake follower's flange is (in the iiwa's base frame, tool down): inside the default
# safety box, as the iiwa's start flange (0.673, 0, 0.576) is.
FLANGE_XYZ = (0.6, 0.0, 0.5)
FLANGE_XYZW = (1.0, 0.0, 0.0, 0.0)


class FlangePublisher:
    """A fake follower: publishes a measured flange pose on follower/flange_pose at 50 Hz from a
    thread (the commander's reference starts there), until stopped."""

    def __init__(self, xyz=FLANGE_XYZ, xyzw=FLANGE_XYZW):
        self.xyz, self.xyzw = xyz, xyzw
        self.pub = rospy.Publisher("/follower/flange_pose", PoseStamped, queue_size=10)
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def message(self):
        m = PoseStamped()
        m.header.stamp = rospy.Time.now()
        m.header.frame_id = "iiwa_link_0"
        m.pose.position.x, m.pose.position.y, m.pose.position.z = self.xyz
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w) = self.xyzw
        return m

    def _run(self):
        while self.running:
            self.pub.publish(self.message())
            time.sleep(0.02)

    def stop(self):
        if self.running:
            self.running = False
            self.thread.join(5)
            self.pub.unregister()


def commander(name="commander", flange=True, **params):
    """A commander with the fixture EW and, unless `flange=False`, a fake follower's flange pose
    (stopped with it)."""
    p = {"ew_file": os.path.join(ARGS.fixtures, "ew_box.json")}
    p.update(params)
    proc = node("commander_node", name, p)
    proc.flange = FlangePublisher() if flange else None
    return proc


# --------------------------------------------------------------------------- iiwa forward kinematics


# Standard DH of the iiwa 14 R820 (a = 0; d and alpha from the Drake URDF's joint origins),
# written here independently of the kinematics crate's URDF chain.
IIWA_D = [0.36, 0.0, 0.42, 0.0, 0.40, 0.0, 0.126]
IIWA_ALPHA = [-math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def iiwa_flange(q):
    t = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    for qi, d, al in zip(q, IIWA_D, IIWA_ALPHA):
        ct, st, ca, sa = math.cos(qi), math.sin(qi), math.cos(al), math.sin(al)
        t = matmul(t, [[ct, -st * ca, st * sa, 0.0], [st, ct * ca, -ct * sa, 0.0], [0.0, sa, ca, d], [0, 0, 0, 1.0]])
    return (t[0][3], t[1][3], t[2][3])


# --------------------------------------------------------------------------- tests


def test_refuses_to_start_without_a_valid_ew_file():
    cases = [
        ({}, "parameter `~ew_file` is required"),
        ({"ew_file": "/nonexistent/ew.json"}, "ew file /nonexistent/ew.json"),
    ]
    corrupt = os.path.join(ARGS.work, "ew_corrupt.json")
    with open(os.path.join(ARGS.fixtures, "ew_box.json")) as f:
        text = f.read()
    # Move one vertex without updating the checksum.
    with open(corrupt, "w") as f:
        f.write(text.replace("-0.05", "-0.06", 1))
    cases.append(({"ew_file": corrupt}, "checksum mismatch"))
    # The constant start is gone: the reference starts at the follower's measured flange pose.
    cases.append(({"ew_file": os.path.join(ARGS.fixtures, "ew_box.json"), "initial_reference_xyz": "[0.5,0,0.5]"},
                  "parameter `~initial_reference_xyz` is set, allowed unset (removed: the reference starts at the follower's measured flange pose"))
    for i, (params, needle) in enumerate(cases):
        argv = [os.path.join(ARGS.bin_dir, "commander_node"), f"__name:=refuse{i}"]
        argv += [f"_{k}:={v}" for k, v in params.items()]
        p = Proc(f"refuse{i}", argv)
        try:
            p.popen.wait(20)
        except subprocess.TimeoutExpired:
            p.stop()
            raise AssertionError(f"commander with {params} did not exit")
        out = p.output()
        check(p.popen.returncode == 2, f"exit code {p.popen.returncode}, expected 2: {out[-500:]}")
        check("commander refuses to start" in out and needle in out, f"missing {needle!r} in: {out[-800:]}")


def test_rates_frames_and_modes_with_the_leader_simulator():
    cmd = commander()
    sim = node("leader_sim_node", "leader_sim", {"period_s": 2.0})
    refs = Collector("/follower/reference", PoseStamped)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    modes = Collector(f"/{cmd.node_name}/modes", String)
    diags = Collector("/diagnostics", DiagnosticArray)
    try:
        refs.wait_count(100, 20)
        canary = Canary(4.5)
        time.sleep(4.5)  # two periods of the script: out past the EW and back, both ways
        got = refs.msgs()
        canary_hz = canary.rate_hz()
        # Deadlines a loaded machine misses are skipped, never bunched: at least 90 % of what
        # the machine allows a real-time loop.
        check_rate("reference rate from the headers", publish_rate(canary.window(got)), canary_hz)
        check(all(m.header.frame_id == "iiwa_link_0" for m in got), "reference frame_id")
        ws = wrenches.msgs()
        check(all(w.header.frame_id == "leader_base" for w in ws), "wrench frame_id")
        forces = [math.sqrt(w.wrench.force.x ** 2 + w.wrench.force.y ** 2 + w.wrench.force.z ** 2) for w in ws]
        check(max(forces) > 1.0, f"no guidance force seen (max {max(forces):.3f} N)")
        check(max(forces) <= 12.0 + 1e-9, f"force above the 12 N saturation: {max(forces)}")
        check(any(f == 0.0 for f in forces), "no zero force in pose mode")
        lines = set(m.data for m in modes.msgs())
        check("translation=pose rotation=pose" in lines, f"modes seen: {sorted(lines)[:10]}")
        check(any(line.startswith("translation=velocity") for line in lines), f"no translation velocity mode: {sorted(lines)[:10]}")
        check(any("rotation=velocity" in line for line in lines), f"no rotation velocity mode: {sorted(lines)[:10]}")
        # ROS's own tools: rostopic echo and rostopic hz.
        echo = tool("rostopic", "echo", "-n", "1", "/follower/reference")
        check('frame_id: "iiwa_link_0"' in echo, echo)
        d = [a for a in diags.msgs() if a.status and a.status[0].name == "commander"]
        check(d, "no commander diagnostics")
        values = diag_values(d[-1])
        # Each diagnostics message (10 Hz) reports the loop since the one before: the last 4 s.
        own = [float(diag_values(a)["loop_rate_hz"]) for a in d[-40:]]
        check_rate("the commander's own loop rate (diagnostics)", sum(own) / len(own), canary_hz)
        check(values["ew_checksum"].startswith("fnv1a64:"), str(values))
    finally:
        for c in (refs, wrenches, modes, diags):
            c.close()
        sim.stop()
        cmd.stop()


def test_rostopic_hz_sees_one_kilohertz():
    cmd = commander()
    sim = node("leader_sim_node", "leader_sim", {"amplitude_xyz": [0.01, 0, 0], "yaw_amplitude_deg": 0.0})
    try:
        time.sleep(2)
        p = subprocess.Popen(["/usr/bin/python3", "/usr/bin/rostopic", "hz", "-w", "2000", "/follower/reference"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        time.sleep(6)
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate(timeout=10)
        rates = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", out)]
        check(rates, f"rostopic hz printed no rate: {out[-500:]}")
        # rostopic hz is a Python subscriber timing arrivals: on a loaded 2-core machine it falls
        # behind a 1 kHz stream (about 570 Hz seen while four builds ran), never ahead; the exact
        # rate is checked from the stamps in the test above.
        check(400 < rates[-1] < 1050, f"rostopic hz says {rates[-1]} Hz")
    finally:
        sim.stop()
        cmd.stop()


# The leader streams of the tests below come from this Python script, which a VM with steal
# time stalls for tens of milliseconds now and then; the commander's watchdog would take each
# stall for a silent leader (the stale limit's floor, `~min_stale_after_s`, is 20 ms, and a
# 500 Hz stream's 2.5 intervals are below it). These tests give it 100 ms:
# the watchdog is still tested (the leader goes silent for 300 ms), the stalls are not.
STREAMED = {"min_stale_after_s": 0.1}


def test_pose_mode_velocity_mode_and_the_watchdog():
    cmd = commander(**STREAMED)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    refs = Collector("/follower/reference", PoseStamped)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    modes = Collector(f"/{cmd.node_name}/modes", String)
    try:
        wait_connected(pub)
        refs.wait_count(10, 20)
        start = refs.last().pose.position
        # Hold at the centre, then move 2 cm along x in 200 ms, inside the EW: 1:1.
        stream(pub, [lambda: leader_pose()] * 100, 500)
        stream(pub, [lambda i=i: leader_pose(x=0.02 * i / 100) for i in range(101)], 500)
        # The output catches up with the 1:1 law within the 2.5 m/s² acceleration limit.
        stream(pub, [lambda: leader_pose(x=0.02)] * 250, 500)
        # The outputs as they were when the last sample was sent (the hold starts 100 ms later).
        t = time.time()
        r = refs.at(t).pose.position
        check(abs(r.x - start.x - 0.02) < 1e-6 and abs(r.y - start.y) < 1e-9 and abs(r.z - start.z) < 1e-9,
              f"pose mode not 1:1: {start} -> {r}")
        check(modes.arrived_by(t).data == "translation=pose rotation=pose", modes.arrived_by(t).data)
        # 3 cm past the +x face for 0.6 s: 3 N back along -x, the follower moves on along +x.
        stream(pub, [lambda: leader_pose(x=0.08)] * 300, 500)
        t = time.time()
        w = wrenches.at(t).wrench.force
        check(abs(w.x + 3.0) < 1e-6 and abs(w.y) < 1e-9, f"wrench {w}")
        check(modes.arrived_by(t).data.startswith("translation=velocity"), modes.arrived_by(t).data)
        moved = refs.at(t).pose.position.x - r.x
        check(moved > 0.01, f"velocity mode moved the follower only {moved} m")
        # The leader goes silent: hold, zero wrench, said once.
        before = cmd.count("watchdog: no fresh leader sample")
        time.sleep(0.3)
        t = time.time()
        w = wrenches.at(t).wrench
        check(modes.last().data == "translation=held rotation=held fault=stale", modes.last().data)
        check((w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z) == (0,) * 6, f"wrench not zero: {w}")
        held = refs.at(t).pose.position
        time.sleep(0.3)
        later = refs.at(time.time()).pose.position
        check((held.x, held.y, held.z) == (later.x, later.y, later.z), "the reference moved while held")
        check(cmd.count("watchdog: no fresh leader sample") == before + 1, cmd.output()[-1000:])
        check("holding the follower reference and zeroing the leader wrench" in cmd.output(), "hold not said")
        # It comes back elsewhere: re-anchored, no jump.
        refs.clear()
        stream(pub, [lambda: leader_pose(x=-0.02)] * 50, 500)
        last = refs.at(time.time()).pose.position
        first = refs.msgs()[0].pose.position
        check(abs(first.x - held.x) < 1e-12, f"jump on resume: {held.x} -> {first.x}")
        check(abs(last.x - held.x) < 1e-12, "resumed reference moved without handle motion")
        # Said once the fault has stayed away for 0.1 s.
        wait_for(lambda: "fresh leader samples again" in cmd.output(), 5, "resume said")
    finally:
        for c in (refs, wrenches, modes):
            c.close()
        pub.unregister()
        cmd.stop()


def test_the_ew_moves_with_the_operators_shoulder():
    cmd = commander(**STREAMED)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    shoulder = rospy.Publisher("/operator/shoulder_pose", PoseStamped, queue_size=10)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    modes = Collector(f"/{cmd.node_name}/modes", String)
    try:
        wait_connected(pub)
        wait_connected(shoulder)
        stream(pub, [lambda: leader_pose()] * 200, 500)
        t = time.time()
        wrenches.at(t)  # caught up
        check(modes.arrived_by(t).data == "translation=pose rotation=pose", modes.arrived_by(t).data)
        # Appendix E: the shoulder (the cube's centre) moves 11 cm along -x; the handle, still at
        # the device's origin, is now 6 cm outside the +x face: 6 N back along -x.
        shoulder.publish(leader_pose(x=-0.11))
        stream(pub, [lambda: leader_pose()] * 200, 500)
        t = time.time()
        w = wrenches.at(t).wrench.force
        check(modes.arrived_by(t).data.startswith("translation=velocity"), modes.arrived_by(t).data)
        check(abs(w.x + 6.0) < 1e-6, f"wrench {w}")
    finally:
        wrenches.close()
        modes.close()
        pub.unregister()
        shoulder.unregister()
        cmd.stop()


def test_malformed_nan_and_out_of_order_messages_are_rejected_with_one_line_each():
    cmd = commander()
    refs = Collector("/follower/reference", PoseStamped)
    diags = Collector("/diagnostics", DiagnosticArray)
    try:
        refs.wait_count(10, 20)
        good = "{header: {stamp: {secs: 100, nsecs: 0}, frame_id: leader_base}, pose: {position: {x: 0.01}, orientation: {w: 1.0}}}"
        bad = [
            ("{header: {stamp: {secs: 101, nsecs: 0}, frame_id: leader_base}, pose: {position: {x: .nan}, orientation: {w: 1.0}}}",
             "pose.position.x is not finite"),
            ("{header: {stamp: {secs: 102, nsecs: 0}, frame_id: world}, pose: {orientation: {w: 1.0}}}",
             'header.frame_id is "world", expected "leader_base"'),
            ("{header: {stamp: {secs: 50, nsecs: 0}, frame_id: leader_base}, pose: {orientation: {w: 1.0}}}",
             "header.stamp 50.000000000 is not later than the last accepted 100.000000000"),
            ("{header: {stamp: {secs: 103, nsecs: 0}, frame_id: leader_base}, pose: {orientation: {w: 0.0}}}",
             "orientation quaternion has norm 0"),
            ("{header: {stamp: {secs: 0, nsecs: 0}, frame_id: leader_base}, pose: {orientation: {w: 1.0}}}",
             "header.stamp is zero"),
            ("{header: {stamp: {secs: 104, nsecs: 0}, frame_id: leader_base}, pose: {position: {y: .inf}, orientation: {w: 1.0}}}",
             "pose.position.y is not finite"),
        ]
        tool("rostopic", "pub", "-1", "/leader/pose", "geometry_msgs/PoseStamped", good)
        for text, _ in bad:
            tool("rostopic", "pub", "-1", "/leader/pose", "geometry_msgs/PoseStamped", text)
        time.sleep(0.5)
        out = cmd.output()
        for _, reason in bad:
            n = sum(1 for line in out.splitlines() if "rejected message on leader/pose" in line and reason in line)
            check(n == 1, f"{n} log lines for {reason!r}:\n{out[-2000:]}")
        check(out.count("rejected message on leader/pose") == len(bad), "extra rejection lines")
        for m in refs.msgs():
            p = m.pose.position
            check(all(math.isfinite(v) for v in (p.x, p.y, p.z)), "a non-finite reference was published")
        values = diag_values([a for a in diags.msgs() if a.status[0].name == "commander"][-1])
        counts = (values["leader_accepted"], values["leader_rejected_non_finite"],
                  values["leader_rejected_malformed"], values["leader_rejected_out_of_order"])
        check(counts == ("1", "2", "3", "1"), f"diagnostic counts {counts}")
    finally:
        refs.close()
        diags.close()
        cmd.stop()


def stop_recorder(rec, bag_path):
    """Stops `rosbag record` and waits for its bag. The recorder writes `<bag>.active` and
    renames it when it has flushed; Debian's `rosbag` wrapper can exit first (its SIGINT
    handler raises a TypeError), so the wrapper's exit does not mean the bag is there."""
    rec.stop()
    wait_for(lambda: os.path.exists(bag_path) and not os.path.exists(bag_path + ".active"), 30,
             f"rosbag record to finish {bag_path}")


def read_poses(bag_path, topic):
    with rosbag.Bag(bag_path) as bag:
        return [(m.pose.position.x, m.pose.position.y, m.pose.position.z,
                 m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
                for _, m, _ in bag.read_messages(topics=[topic])]


def distinct(seq):
    out = []
    for v in seq:
        if not out or v != out[-1]:
            out.append(v)
    return out


def record_and_replay(attempt):
    """One session recorded with rosbag and its replay into a fresh commander; returns how many
    leader messages each commander took and the two reference streams, or None where the
    recorder's bag lacks some of the leader's messages."""
    bag1 = os.path.join(ARGS.work, f"session{attempt}.bag")
    bag2 = os.path.join(ARGS.work, f"replay{attempt}.bag")
    # sync=leader steps once per leader message, in order, with the stamps' time steps. The
    # follower limits never bind: where they do, the reference's catch-up depends on when timer steps
    # fall between messages, which no replay reproduces; without them each reference is a
    # function of the messages so far (a real robot's limits cannot be switched off from ROS:
    # here they are set far above anything the log asks, 1000 m/s and rad/s, so they never
    # bind). The loop's own (timer) steps are pushed out of the way:
    # sync=leader runs one when a message is 1.5 periods late, and in velocity mode it moves the
    # reference on with the last velocity, so the output would depend on which messages came late,
    # which no replay reproduces (a VM with steal time delays some by 2-30 ms). At 20 Hz a timer
    # step needs a 75 ms gap, and the watchdog (100 ms here) sees none either.
    never_binding = {"max_linear_velocity_m_per_s": 1000.0, "max_linear_acceleration_m_per_s2": 1.0e6,
                     "max_angular_velocity_rad_per_s": 1000.0, "max_angular_acceleration_rad_per_s2": 1.0e6}
    unlimited = {"sync": "leader", "settings": {"limits": never_binding}, "rate_hz": 20.0, "min_stale_after_s": 0.1}
    cmd = commander(**unlimited)
    rec = Proc("rosbag-record", ["/usr/bin/python3", "/usr/bin/rosbag", "record", "-O", bag1,
                                 "/leader/pose", "/follower/reference"])
    try:
        time.sleep(2.0)
        sim = node("leader_sim_node", "leader_sim",
                   {"log_file": os.path.join(ARGS.fixtures, "leader_log.csv"), "at_end": "exit",
                    "wait_for_subscribers": 2})
        try:
            sim.popen.wait(30)
        except subprocess.TimeoutExpired:
            sim.stop()
            raise AssertionError("the leader simulator did not finish; commander: " + cmd.output()[-800:])
        time.sleep(0.5)
    finally:
        # Whatever failed, nothing of this session (the fake flange publisher above all) outlives it.
        stop_recorder(rec, bag1)
        cmd.stop()
    session_log = cmd.output()
    check("replaying" in sim.output() and "published 1100 poses" in sim.output(), sim.output()[-500:])
    n = len(read_poses(bag1, "/leader/pose"))
    if n != 1100:
        # Debian's Python `rosbag record` (not ours) dropped some under load: no replay to compare.
        print(f"     rosbag attempt {attempt + 1}: the bag holds {n} of the 1100 leader poses; again", flush=True)
        return None
    # A fresh commander, fed by the bag alone.
    cmd = commander(**unlimited)
    rec = Proc("rosbag-record", ["/usr/bin/python3", "/usr/bin/rosbag", "record", "-O", bag2, "/follower/reference"])
    time.sleep(2.0)
    tool("rosbag", "play", "--quiet", "--wait-for-subscribers", "--queue=2000", bag1, "--topics", "/leader/pose",
         timeout=60)
    time.sleep(0.5)
    stop_recorder(rec, bag2)
    cmd.stop()
    accepted = [int(a) for a, _ in re.findall(r"([0-9]+) accepted, ([0-9]+) rejected", session_log + cmd.output())]
    return accepted, read_poses(bag1, "/follower/reference"), read_poses(bag2, "/follower/reference")


def test_rosbag_record_plays_back_into_the_commander_with_the_same_output():
    # A run in which either commander, or the recorder, lost a message says nothing about the
    # output and is repeated, up to 3 times. Upstream rosrust dropped messages whenever a connection's reader
    # got 8 ahead of its joining thread (vendor/rosrust/PATCHES.md, the second patch); since it
    # waits instead, all 1100 arrive the first time, on the slow VM too.
    accepted, session, replay = None, [], []
    for attempt in range(3):
        run = record_and_replay(attempt)
        if run is None:
            continue
        accepted, session, replay = run
        if accepted == [1100, 1100]:
            break
        print(f"     rosbag attempt {attempt + 1}: the commanders took {accepted} of 1100 messages; again", flush=True)
    check(accepted == [1100, 1100], f"leader messages lost in every attempt (the bag or a commander): {accepted}")
    a, b = distinct(session), distinct(replay)
    check(len(a) > 900, f"only {len(a)} distinct references in the session")
    check(len(a) == len(b), f"{len(a)} distinct references in the session, {len(b)} in the replay")
    worst = max(max(abs(x - y) for x, y in zip(u, v)) for u, v in zip(a, b))
    check(worst < 1e-12, f"the replay differs from the session by {worst}")


def test_follower_turns_references_into_iiwa_joint_commands():
    fol = node("follower_node", "follower")
    wait_for(lambda: "flange at" in fol.output(), 20, "the follower's start line")
    flange = [float(x) for x in re.search(r"flange at \[([^\]]+)\]", fol.output()).group(1).split(",")]
    home = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
    # The independent DH model agrees with the node's URDF chain at the start posture.
    fk = iiwa_flange(home)
    check(max(abs(u - v) for u, v in zip(fk, flange)) < 1e-9, f"DH {fk} vs node {flange}")
    joints = Collector("/follower/joint_command", JointState)
    flanges = Collector("/follower/flange_pose", PoseStamped)
    refs = Collector("/follower/reference", PoseStamped)
    # The commander starts its reference at the follower's measured flange pose, which it reads
    # from follower/flange_pose: no initial reference to configure.
    flange_msg = rospy.wait_for_message("/follower/flange_pose", PoseStamped, timeout=20)
    cmd = commander(flange=False)
    sim = node("leader_sim_node", "leader_sim", {"amplitude_xyz": [0.03, 0.0, 0.0], "yaw_amplitude_deg": 0.0, "period_s": 2.0})
    try:
        refs.wait_count(200, 20)
        # The commander says where it started (this subscriber may connect after its first
        # references): exactly the flange the follower published, the values printed in full.
        wait_for(lambda: "follower measured at" in cmd.output(), 10, "the commander's start line")
        start = re.search(r"follower measured at \[([^\]]+)\] m \(quaternion xyzw \[([^\]]+)\]", cmd.output())
        xyz = [float(v) for v in start.group(1).split(",")]
        xyzw = [float(v) for v in start.group(2).split(",")]
        p, q = flange_msg.pose.position, flange_msg.pose.orientation
        check(math.dist(xyz, (p.x, p.y, p.z)) < 1e-9, f"the reference started at {xyz}, not at the follower's flange {p}")
        dot = abs(xyzw[0] * q.x + xyzw[1] * q.y + xyzw[2] * q.z + xyzw[3] * q.w)
        check(dot > 1 - 1e-12, f"the reference started at orientation {xyzw}, not at the flange's {q}")
        canary = Canary(3.0)
        time.sleep(3)
        js = joints.msgs()
        check(js[-1].name == [f"iiwa_joint_{i}" for i in range(1, 8)], f"names {js[-1].name}")
        check(len(js[-1].position) == 7 and len(js[-1].velocity) == 7, "7 positions and velocities")
        check_rate("joint command rate from the headers", publish_rate(canary.window(js)), canary.rate_hz())
        check("braking" not in fol.output().split("tracking the reference")[-1], fol.output()[-800:])
        # The commanded joints put the flange (independent DH) on the reference of the same
        # moment, within the tracker's lag at the reference's speed (up to 9.4 cm/s here).
        by_stamp = sorted((m.header.stamp.to_sec(), m.pose.position) for m in refs.msgs())
        stamps = [t for t, _ in by_stamp]
        worst = 0.0
        import bisect
        for m in js[-500:]:
            i = max(0, bisect.bisect_right(stamps, m.header.stamp.to_sec()) - 1)
            r = by_stamp[i][1]
            worst = max(worst, math.dist(iiwa_flange(m.position), (r.x, r.y, r.z)))
        check(worst < 0.005, f"flange {worst:.4f} m from the reference")
        # Each tick's joint command and flange pose carry the tick's stamp: pair them by it
        # (this subscriber's two queues run behind by different amounts).
        flange_at = {m.header.stamp.to_nsec(): m.pose.position for m in flanges.msgs()}
        pairs = [(j.position, flange_at[j.header.stamp.to_nsec()]) for j in joints.msgs()[-500:]
                 if j.header.stamp.to_nsec() in flange_at]
        check(len(pairs) > 100, f"only {len(pairs)} ticks with both a joint command and a flange pose")
        worst = max(math.dist(iiwa_flange(q), (f.x, f.y, f.z)) for q, f in pairs)
        check(worst < 1e-3, f"flange_pose {worst} m from the DH FK of the same tick's joints")
        # The commander stops (its reference stream with it): the follower brakes and says so.
        cmd.stop()
        wait_for(lambda: "follower: no fresh reference for" in fol.output(), 5, "the follower brakes when the references stop")
        time.sleep(0.5)
        v = joints.at(time.time()).velocity
        check(max(abs(x) for x in v) < 1e-9, f"the follower has not come to rest: {v}")
    finally:
        for c in (joints, flanges, refs):
            c.close()
        sim.stop()
        cmd.stop()
        fol.stop()


def test_the_reference_starts_at_the_published_flange_pose_and_holds_without_one():
    cmd = commander(flange=False, **STREAMED)
    refs = Collector("/follower/reference", PoseStamped)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    flange = None
    try:
        # No follower state: nothing sent to the follower, zero wrench, said in the log.
        wait_for(lambda: "waiting for the follower's measured pose on follower/flange_pose" in cmd.output(), 20,
                 "the commander says it waits for the follower")
        wait_connected(pub)
        stream(pub, [lambda: leader_pose(x=0.01)] * 250, 500)
        wrenches.wait_count(100, 10)
        check(not refs.msgs(), f"{len(refs.msgs())} references sent without a measured follower pose")
        check(all(w.wrench.force.x == w.wrench.force.y == w.wrench.force.z == 0.0 for w in wrenches.msgs()),
              "a non-zero wrench without a measured follower pose")
        # A follower at an arbitrary pose (30 deg about z from tool-down): the first reference is exactly there.
        xyz, xyzw = (0.55, 0.12, 0.43), (math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0, 0.0)
        flange = FlangePublisher(xyz, xyzw)
        refs.wait_count(10, 20)
        first = refs.msgs()[0].pose
        got = (first.position.x, first.position.y, first.position.z)
        check(math.dist(got, xyz) < 1e-9, f"the first reference {got} is not the measured flange {xyz}")
        o = first.orientation
        dot = abs(o.x * xyzw[0] + o.y * xyzw[1] + o.z * xyzw[2] + o.w * xyzw[3])
        check(dot > 1 - 1e-12, f"the first reference's orientation {o} is not the flange's {xyzw}")
        wait_for(lambda: "follower measured at" in cmd.output(), 5, "the start said")
    finally:
        refs.close()
        wrenches.close()
        pub.unregister()
        if flange is not None:
            flange.stop()
        cmd.stop()


def test_the_reference_never_leaves_the_safety_box_with_the_default_placement():
    # The run: the default shoulder placement (identity), the handle far outside the EW
    # (12 N, velocity mode) for 4 s. At the 0.25 m/s speed limit the reference would run 1 m,
    # past the box's +x face 0.3 m from the start: the supervisor holds it inside.
    cmd = commander(**STREAMED)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    refs = Collector("/follower/reference", PoseStamped)
    modes = Collector(f"/{cmd.node_name}/modes", String)
    try:
        wait_connected(pub)
        refs.wait_count(10, 20)
        stream(pub, [lambda: leader_pose()] * 100, 500)
        stream(pub, [lambda: leader_pose(x=0.4)] * 2000, 500)
        refs.at(time.time())
        xs = [m.pose.position for m in refs.msgs()]
        lo, hi = (0.2, -0.6, 0.1), (0.9, 0.6, 1.1)
        outside = [p for p in xs if not all(a <= v <= b for a, v, b in zip(lo, (p.x, p.y, p.z), hi))]
        check(not outside, f"{len(outside)} references outside the safety box, e.g. {outside[:1]}")
        top = max(p.x for p in xs)
        print(f"     the reference stopped at x = {top:.4f} m (the box's face at 0.9 m)", flush=True)
        check(top > 0.85, f"the reference stopped at x = {top}, short of the box's face")
        check(any("fault=safety_box" in m.data for m in modes.msgs()), f"modes: {[m.data for m in modes.msgs()][-5:]}")
        check("reference reached the safety box (x = " in cmd.output(), cmd.output()[-1500:])
    finally:
        refs.close()
        modes.close()
        pub.unregister()
        cmd.stop()


def test_a_ten_hertz_leader_is_followed_and_a_slower_one_is_reported():
    cmd = commander()
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    refs = Collector("/follower/reference", PoseStamped)
    try:
        wait_connected(pub)
        refs.wait_count(10, 20)
        # 10 Hz: three samples at rest (the rate is measured), a 1 cm ramp in 20, 5 at its end.
        ramp = [0.0] * 3 + [0.01 * i / 20 for i in range(1, 21)] + [0.01] * 5
        stream(pub, [lambda x=x: leader_pose(x=x) for x in ramp], 10)
        moved = refs.at(time.time()).pose.position.x - FLANGE_XYZ[0]
        print(f"     a 10 Hz leader's 1 cm ramp moved the reference {moved * 1e3:.3f} mm", flush=True)
        check(abs(moved - 0.01) < 1e-6, f"a 10 Hz leader moved the reference {moved} m, commanded 0.01")
        check("too slow" not in cmd.output(), cmd.output()[-1000:])
        # 4 Hz: slower than the stale limit's ceiling (0.3 s): reported, not silently frozen.
        stream(pub, [lambda: leader_pose(x=0.01)] * 8, 4)
        wait_for(lambda: "too slow for the stale limit's ceiling" in cmd.output(), 5, "the slow leader reported")
    finally:
        refs.close()
        pub.unregister()
        cmd.stop()


def test_rosparam_set_is_applied_or_refused_with_a_log_line():
    cmd = commander(**STREAMED)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    name = cmd.node_name
    try:
        wait_connected(pub)
        wait_for(lambda: "follower measured at" in cmd.output(), 20, "the commander started")
        stream(pub, [lambda: leader_pose()] * 100, 500)
        # A controller setting: applied at a cycle boundary (polled once a second), and it acts.
        # One field of the `~settings` table, as a lab sets it (the poller reads the node's
        # whole namespace in one getParam).
        tool("rosparam", "set", f"/{name}/settings/guidance/max_force_n", "5.0")
        wait_for(lambda: "parameter ~settings changed at run time: applied" in cmd.output(), 5,
                 "the change applied and said")
        stream(pub, [lambda: leader_pose(x=0.4)] * 300, 500)
        f = wrenches.at(time.time()).wrench.force
        norm = math.sqrt(f.x ** 2 + f.y ** 2 + f.z ** 2)
        check(abs(norm - 5.0) < 1e-6, f"guidance force {norm} N after ~settings/guidance/max_force_n := 5")
        # A typo in the table: refused with the path and the keys allowed there.
        tool("rosparam", "set", f"/{name}/settings/guidance/max_forse_n", "3.0")
        wait_for(lambda: "~settings/guidance/max_forse_n" in cmd.output(), 5, "the typo named")
        check("max_force_n" in cmd.output().split("~settings/guidance/max_forse_n", 1)[1][:2000],
              cmd.output()[-1500:])
        tool("rosparam", "delete", f"/{name}/settings/guidance/max_forse_n")
        # A flat parameter of an earlier release: refused with where it went.
        tool("rosparam", "set", f"/{name}/max_force_n", "5.0")
        wait_for(lambda: "parameter ~max_force_n changed at run time: refused: no longer read: moved to "
                 "~settings/guidance/max_force_n" in cmd.output(), 5, "the moved parameter said")
        tool("rosparam", "delete", f"/{name}/max_force_n")
        # A start-up parameter: refused, named, with the reason.
        tool("rosparam", "set", f"/{name}/rate_hz", "500")
        wait_for(lambda: "parameter ~rate_hz changed at run time: refused: read only at start-up" in cmd.output(), 5,
                 "the refusal said")
        # A safety box the current reference is outside: refused by the supervisor.
        tool("rosparam", "set", f"/{name}/safety_box_min_xyz", "[0.8, -0.6, 0.1]")
        wait_for(lambda: "parameter ~safety_box_min_xyz changed at run time: refused" in cmd.output(), 5,
                 "the box refusal said")
        check("outside the new box" in cmd.output(), cmd.output()[-1500:])
    finally:
        wrenches.close()
        pub.unregister()
        cmd.stop()


def test_explicit_arming_waits_for_the_arm_topic():
    # The handle rests inside the EW, but with `~arming:=explicit` nothing moves until the
    # operator's arming step (a std_msgs/Empty on ~arm).
    cmd = commander(arming="explicit", **STREAMED)
    refs = Collector("/follower/reference", PoseStamped)
    wrenches = Collector("/leader/wrench", WrenchStamped)
    pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=1000, tcp_nodelay=True)
    arm = rospy.Publisher(f"/{cmd.node_name}/arm", Empty, queue_size=1, latch=True)
    try:
        wait_connected(pub)
        wait_for(lambda: "zero wrench until the arming step on ~arm" in cmd.output(), 20,
                 "the commander says it waits for the arming step")
        stream(pub, [lambda: leader_pose(x=0.01)] * 250, 500)
        check("armed:" not in cmd.output(), cmd.output()[-1500:])
        held = refs.msgs()
        check(held and all(math.dist((r.pose.position.x, r.pose.position.y, r.pose.position.z),
                                     (held[0].pose.position.x, held[0].pose.position.y, held[0].pose.position.z)) == 0.0
                           for r in held), "the reference moved before the arming step")
        wait_connected(arm)
        arm.publish(Empty())
        wait_for(lambda: "armed: the arming step on ~arm, control running" in cmd.output(), 5, "armed on ~arm")
        before = refs.msgs()[-1].pose.position.x
        stream(pub, [lambda: leader_pose(x=0.03)] * 250, 500)
        after = refs.msgs()[-1].pose.position.x
        check(abs((after - before) - 0.02) < 1e-3, f"the reference moved {after - before} m for a 2 cm handle step")
    finally:
        refs.close()
        wrenches.close()
        arm.unregister()
        pub.unregister()
        cmd.stop()


def test_handover_node_follows_a_replayed_worker_inside_the_box_and_the_speed_limit():
    # A real recording (test_mocap.mvnx, GPL-3.0, crates/mvnx/tests/data) streamed as MVN's
    # network protocol by `mvnx replay` to the node's UDP port on loopback: the node publishes
    # the Sawyer's targets; each lies in the task's workspace box and no target moves faster
    # than the follower's limit between two messages (checked here on the published poses).
    import socket
    text = subprocess.run([os.path.join(ARGS.bin_dir, "handover"), "example-task"], check=True,
                          capture_output=True, text=True).stdout
    # The recording is an upper-body suit (toes not tracked): h is the task's measured hand
    # height. Its worker keeps the hand 0.13-0.15 m in front of the pelvis, so with the thesis's
    # d range and a pelvis 1.2 m from the base every target is clamped and never moves; a wider
    # d range and a nearer worker (the same workspace box) let the targets follow the hand.
    for old, new in [("# hand_height_m = 1.05", "hand_height_m = 1.05"),
                     ("d_range_m = [0.5, 0.8]", "d_range_m = [0.05, 0.8]"),
                     ("pelvis_distance_from_base_m = 1.2", "pelvis_distance_from_base_m = 0.95")]:
        check(old in text, f"the example task has no {old!r}")
        text = text.replace(old, new)
    task = os.path.join(ARGS.work, "handover-task.toml")
    with open(task, "w") as f:
        f.write(text)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    speed = 0.02
    # The optimal frame of the last 0.2 s and no deadband: the targets follow the hand as it
    # moves, so the rate limit is what bounds them.
    node_proc = node("handover_node", "handover",
                     {"task": task, "bind": "127.0.0.1", "port": port, "max_speed_m_per_s": speed,
                      "configuration": "upper_body", "optimal_window_s": 0.2, "hysteresis_m": 0.0,
                      "stale_after_s": 5.0})
    targets = Collector("/handover/targets", PoseArray)
    try:
        wait_for(lambda: "handover: following the worker on" in node_proc.output(), 20,
                 "the handover node started")
        recording = os.path.join(os.path.dirname(ARGS.fixtures), "..", "..", "mvnx", "tests", "data",
                                 "test_mocap.mvnx")
        subprocess.run([os.path.join(ARGS.bin_dir, "mvnx"), "replay", recording, "--to", f"127.0.0.1:{port}",
                        "--speed", "2"], check=True, capture_output=True, timeout=120)
        wait_for(lambda: len(targets.msgs()) >= 5, 20, "targets published")
        with targets.lock:
            items = list(targets.items)
        box = {"x": (0.0, 0.85), "y": (-0.8, 0.8), "z": (-0.6, 1.0)}
        for _, m in items:
            check(m.header.frame_id == "base", f"frame {m.header.frame_id!r}")
            check(len(m.poses) == 4, f"{len(m.poses)} targets, the task has 4")
            for p in m.poses:
                for axis, (lo, hi) in box.items():
                    v = getattr(p.position, axis)
                    check(lo - 1e-9 <= v <= hi + 1e-9, f"target {axis} = {v} outside [{lo}, {hi}]")
        worst = 0.0
        for (_, a), (_, b) in zip(items, items[1:]):
            dt = (b.header.stamp - a.header.stamp).to_sec()
            if dt <= 0:
                continue
            for pa, pb in zip(a.poses, b.poses):
                d = math.dist((pa.position.x, pa.position.y, pa.position.z), (pb.position.x, pb.position.y, pb.position.z))
                worst = max(worst, d / dt)
        print(f"     {len(items)} target messages; fastest target motion {worst * 1000:.1f} mm/s (limit {speed * 1000:.0f})",
              flush=True)
        # Stamps are taken after the follower's update: allow 1 % and 0.02 mm of their jitter.
        check(worst <= speed * 1.01 + 2e-5, f"a target moved at {worst} m/s, above the {speed} m/s limit")
        # The bound can fail: the targets did move, at more than half the limit.
        check(worst > speed / 2, f"the targets hardly moved ({worst} m/s): the check proves nothing")
    finally:
        targets.sub.unregister()
        node_proc.stop()


def keypoints(points, stamp=None, frame="operator_body"):
    m = PoseArray()
    m.header.stamp = stamp if stamp is not None else rospy.Time.now()
    m.header.frame_id = frame
    for x, y, z in points:
        p = Pose()
        p.position.x, p.position.y, p.position.z = x, y, z
        p.orientation.w = 1.0
        m.poses.append(p)
    return m


def test_rula_node_scores_the_arm_with_its_components():
    rula = node("rula_node", "rula")
    handle = rospy.Publisher("/leader/pose", PoseStamped, queue_size=10)
    kp = rospy.Publisher("/operator/arm_keypoints", PoseArray, queue_size=10)
    scores = Collector("/operator/rula_score", UInt8)
    details = Collector("/operator/rula", DiagnosticArray)
    try:
        wait_connected(handle)
        wait_connected(kp)
        # Without a handle pose the wrist is unknown: no score, said.
        kp.publish(keypoints([(0.2, 0.1, 1.4), (0.2, 0.1, 1.1), (0.2, 0.39, 1.1)]))
        wait_for(lambda: "wrist scores unknown" in rula.output(), 10, "unknown wrist said")
        check(not scores.msgs(), "a score was published without a handle pose")
        handle.publish(leader_pose(yaw_deg=0.0))
        time.sleep(0.2)
        # Upper arm down, forearm forward and level: 1 in every component.
        kp.publish(keypoints([(0.2, 0.1, 1.4), (0.2, 0.1, 1.1), (0.2, 0.39, 1.1)]))
        scores.wait_count(1, 10)
        check(scores.last().data == 1, f"score {scores.last().data}")
        wait_for(lambda: any(diag_values(a).get("score") == "1" for a in details.msgs() if a.status[0].values), 5, "details")
        v = [diag_values(a) for a in details.msgs() if a.status[0].values][-1]
        check((v["upper_arm"], v["lower_arm"], v["wrist"], v["wrist_twist"]) == ("1", "1", "1", "1"), str(v))
        check(abs(float(v["elbow_bend_deg"]) - 90.0) < 1e-3, str(v))
        # Arm 60° forward, straight, handle yawed 20°: upper 3, lower 2, wrist 3 -> Table A 4.
        handle.publish(leader_pose(yaw_deg=20.0))
        time.sleep(0.2)
        s, c = math.sin(math.radians(60)), math.cos(math.radians(60))
        kp.publish(keypoints([(0, 0, 0), (0, 0.3 * s, -0.3 * c), (0, 0.59 * s, -0.59 * c)]))
        scores.wait_count(2, 10)
        check(scores.last().data == 4, f"score {scores.last().data}")
        # Two keypoints instead of three: rejected, one line.
        kp.publish(keypoints([(0, 0, 0), (0, 0, -0.3)]))
        wait_for(lambda: "poses has 2 elements, expected 3" in rula.output(), 10, "rejection line")
        check(rula.count("rejected message on operator/arm_keypoints") == 1, rula.output()[-800:])
    finally:
        scores.close()
        details.close()
        handle.unregister()
        kp.unregister()
        rula.stop()


# --------------------------------------------------------------------------- depth-pose pipeline


def depth_sequence(work, frames=48):
    """A sequence written by `depth-pose synth` (a ray-cast seated operator at 1.6 m, 20 deg to
    the side, raw Z16 depth), with a few keypoints spoiled as a detector spoils them: a right
    wrist of low score, a right elbow whose score is null, a right elbow MMPose's Python
    writer spells `NaN`. Returns the folder; its `timestamps.csv` gives frame i the time
    100 + i/32 s (dyadic, so the node's stamp, seconds and nanoseconds, is the same number)."""
    import json
    seq = os.path.join(work, "depth-seq")
    shutil.rmtree(seq, ignore_errors=True)
    subprocess.run([os.path.join(ARGS.bin_dir, "depth-pose"), "synth", "--out", seq, "--frames", str(frames),
                    "--distance-m", "1.6", "--azimuth-deg", "20", "--z16", "--seed", "7"],
                   check=True, capture_output=True, timeout=600)
    spoil = {20: ("score", 10, 0.1), 21: ("score", 10, 0.1), 30: ("null", 8, None), 36: ("nan", 8, None)}
    for i, (how, joint, value) in spoil.items():
        path = os.path.join(seq, "keypoints", f"frame_{i:06d}.json")
        with open(path) as f:
            instances = json.load(f)
        if how == "score":
            instances[0]["keypoint_scores"][joint] = value
        elif how == "null":
            instances[0]["keypoint_scores"][joint] = None
        else:
            instances[0]["keypoints"][joint] = [float("nan"), float("nan")]
        with open(path, "w") as f:
            json.dump(instances, f)  # allow_nan: `NaN` tokens, as MMPose writes them
    with open(os.path.join(seq, "timestamps.csv"), "w") as f:
        f.write("frame,time_s\n")
        for i in range(frames):
            f.write(f"frame_{i:06d},{100 + i / 32!r}\n")
    return seq


def read_csv_rows(path):
    import csv
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def handle_pose(yaw_deg, roll_deg):
    """The leader handle at this yaw (about z) and roll (about y): Rz(yaw) Ry(roll), which the
    node reads back as its Euler angles."""
    m = PoseStamped()
    m.header.stamp = rospy.Time.now()
    m.header.frame_id = "leader_base"
    cy, sy = math.cos(math.radians(yaw_deg) / 2), math.sin(math.radians(yaw_deg) / 2)
    cr, sr = math.cos(math.radians(roll_deg) / 2), math.sin(math.radians(roll_deg) / 2)
    # qz(yaw) * qy(roll), (w, x, y, z)
    w, x, y, z = cy * cr, -sy * sr, cy * sr, sy * cr
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = x, y, z, w
    return m


FULL_RULA_PARTS = ["upper_arm", "lower_arm", "wrist", "wrist_twist", "table_a", "neck", "trunk", "legs", "table_b"]


def compare_with_depth_pose_score(rows, diags, poses, scores):
    """Every frame's published full RULA (score, parts, or the unknown reason), occluded
    keypoints and shoulder pose against `depth-pose score`'s CSV row of that frame. Returns
    (known frames, distinct scores, unknown reasons)."""
    known, distinct, reasons = 0, set(), []
    for row in rows:
        t = float(row["time_s"])
        d = diags.get(round(t * 32))
        check(d is not None, f"no operator/rula for frame {row['frame']} (t = {t})")
        if row["right_full_rula"]:
            known += 1
            # the score with its parts: a node that published one constant would differ
            distinct.add(tuple(row[f"right_full_{k}"] for k in ["rula"] + FULL_RULA_PARTS))
            check(d.get("score") == row["right_full_rula"], f"{row['frame']}: score {d} vs {row['right_full_rula']}")
            for part in FULL_RULA_PARTS:
                check(d.get(part) == row[f"right_full_{part}"],
                      f"{row['frame']}: {part} {d.get(part)} vs depth-pose score's {row[f'right_full_{part}']}")
        else:
            check("score" not in d, f"{row['frame']}: the node scored {d} where depth-pose score did not")
            check(d.get("unknown") == row["right_full_rula_reason"],
                  f"{row['frame']}: unknown {d.get('unknown')!r} vs {row['right_full_rula_reason']!r}")
            reasons.append(row["right_full_rula_reason"])
        check(d.get("occluded", "") == row["occluded_keypoints"], f"{row['frame']}: occluded {d.get('occluded')!r}")
        pose = poses.get(round(t * 32))
        if row["right_shoulder_x_m"]:
            check(pose is not None, f"{row['frame']}: no shoulder pose")
            p, q = pose.pose.position, pose.pose.orientation
            for got, col, tol in [(p.x, "x_m", 6e-5), (p.y, "y_m", 6e-5), (p.z, "z_m", 6e-5),
                                  (q.w, "qw", 6e-7), (q.x, "qx", 6e-7), (q.y, "qy", 6e-7), (q.z, "qz", 6e-7)]:
                check(abs(got - float(row[f"right_shoulder_{col}"])) <= tol,
                      f"{row['frame']}: shoulder {col} {got} vs {row[f'right_shoulder_{col}']}")
        else:
            check(pose is None, f"{row['frame']}: a shoulder pose where depth-pose score has none")
    check(len(scores) == known, f"{len(scores)} operator/rula_score messages for {known} known frames")
    return known, distinct, reasons


def test_rula_node_depth_pipeline_scores_as_depth_pose_score():
    # The same frames two ways: `depth-pose score` reading the files, and the node reading them
    # as ROS messages (CameraInfo, a 16UC1 Image, MMPose JSON in a std_msgs/String, the handle's
    # PoseStamped) from a real rosmaster. Both with the sequence's settings file.
    from sensor_msgs.msg import CameraInfo, Image
    import json
    seq = depth_sequence(ARGS.work)
    csv_path = os.path.join(ARGS.work, "depth-seq-rula.csv")
    subprocess.run([os.path.join(ARGS.bin_dir, "depth-pose"), "score", "--keypoints", os.path.join(seq, "keypoints"),
                    "--depth", os.path.join(seq, "depth"), "--intrinsics", os.path.join(seq, "intrinsics.json"),
                    "--settings", os.path.join(seq, "settings.json"), "--handle", os.path.join(seq, "handle.csv"),
                    "--timestamps", os.path.join(seq, "timestamps.csv"), "-o", csv_path],
                   check=True, capture_output=True, timeout=600)
    rows = read_csv_rows(csv_path)
    with open(os.path.join(seq, "intrinsics.json")) as f:
        k = json.load(f)
    handles = {r["frame"]: (float(r["yaw_deg"]), float(r["roll_deg"])) for r in read_csv_rows(os.path.join(seq, "handle.csv"))}
    # realsense-ros labels the D435 colour stream's inverse Brown-Conrady coefficients plumb_bob.
    rula = node("rula_node", "rula_depth", {"pipeline": "depth_pose", "settings_file": os.path.join(seq, "settings.json"),
                                            "plumb_bob_as": "inverse_brown_conrady", "depth_max_skew_s": 0.001})
    info_pub = rospy.Publisher("/camera/color/camera_info", CameraInfo, queue_size=10)
    depth_pub = rospy.Publisher("/camera/aligned_depth_to_color/image_raw", Image, queue_size=10)
    handle_pub = rospy.Publisher("/leader/pose", PoseStamped, queue_size=10)
    kp_pub = rospy.Publisher("/operator/keypoints", String, queue_size=10)
    details = Collector("/operator/rula", DiagnosticArray)
    shoulder = Collector("/operator/shoulder_pose", PoseStamped)
    scores = Collector("/operator/rula_score", UInt8)
    try:
        for pub in (info_pub, depth_pub, handle_pub, kp_pub):
            wait_connected(pub)
        info = CameraInfo()
        info.header.frame_id = "camera_color_optical_frame"
        info.width, info.height, info.distortion_model = k["width"], k["height"], "plumb_bob"
        info.D = list(k["coeffs"])
        info.K = [k["fx"], 0.0, k["ppx"], 0.0, k["fy"], k["ppy"], 0.0, 0.0, 1.0]
        for i, row in enumerate(rows):
            stamp = rospy.Time(100 + i // 32, (i % 32) * 31_250_000)
            info.header.stamp = stamp
            info_pub.publish(info)
            img = Image()
            img.header.stamp, img.header.frame_id = stamp, info.header.frame_id
            img.width, img.height, img.encoding, img.is_bigendian, img.step = k["width"], k["height"], "16UC1", 0, 2 * k["width"]
            with open(os.path.join(seq, "depth", f"{row['frame']}.raw"), "rb") as f:
                img.data = f.read()
            depth_pub.publish(img)
            handle_pub.publish(handle_pose(*handles[row["frame"]]))
            time.sleep(0.15)  # the depth image and the handle before the keypoints
            with open(os.path.join(seq, "keypoints", f"{row['frame']}.json")) as f:
                instances = f.read()
            kp_pub.publish(String(data=f'{{"stamp": {100 + i / 32!r}, "instances": {instances}}}'))
            wait_for(lambda: any(round(a.header.stamp.to_sec() * 32) == 3200 + i for a in details.msgs()), 10,
                     f"operator/rula of frame {i}")
        time.sleep(0.3)
        diags = {round(a.header.stamp.to_sec() * 32) - 3200: diag_values(a) for a in details.msgs()}
        poses = {round(m.header.stamp.to_sec() * 32) - 3200: m for m in shoulder.msgs()}
        rows_by_index = [dict(r, time_s=str(i / 32)) for i, r in enumerate(rows)]
        known, distinct, reasons = compare_with_depth_pose_score(rows_by_index, diags, poses, scores.msgs())
        check(not any("rejected" in line for line in rula.output().splitlines()), rula.output()[-1500:])
        print(f"     {len(rows)} frames: {known} scored alike (scores {sorted({d[0] for d in distinct})}, "
              f"{len(distinct)} score-and-parts combinations), {len(reasons)} unknown alike: "
              f"{sorted(set(reasons))}", flush=True)
        # Not vacuous: scores with parts that differ, and the spoiled keypoints' reasons. At least 9 frames
        # scored: 11 of the 48 have every keypoint the right arm and the neck need clear (the
        # renderer's truth) and unspoiled, all scored but the two whose clear right wrist the
        # forearm check flags (depth-pose's tests/occlusion.rs asserts this, with the torso
        # occlusion check on and off; the others have the right arm or the head truly hidden).
        check(known >= 9 and len(distinct) >= 2, f"{known} known, scores {distinct}")
        check(any("right_wrist" in r and "confidence" in r for r in reasons), str(reasons))
        # The spoiled elbows (frame 30: a null score; 36: a `NaN` token) are missing keypoints,
        # not broken frames: both unknown, the reason the elbow unless the torso check reports
        # the right shoulder hidden there as well (the reason names the first joint missing).
        for i in (30, 36):
            r = rows_by_index[i]
            check(not r["right_full_rula"] and ("right_elbow" in r["right_full_rula_reason"]
                  or "right_shoulder" in r["occluded_keypoints"].split(";")), f"frame {i}: {r}")
        check(any(r == "right_elbow not detected" for r in reasons), str(reasons))
        check(all(p.header.frame_id == "camera_color_optical_frame" for p in shoulder.msgs()), "shoulder frame")
    finally:
        for c in (details, shoulder, scores):
            c.close()
        for pub in (info_pub, depth_pub, handle_pub, kp_pub):
            pub.unregister()
        rula.stop()


def test_master_restart_keeps_the_graph_running_and_nodes_reregister(master):
    cmd = commander()
    sim = node("leader_sim_node", "leader_sim", {"amplitude_xyz": [0.01, 0, 0], "yaw_amplitude_deg": 0.0})
    refs = Collector("/follower/reference", PoseStamped)
    modes = Collector(f"/{cmd.node_name}/modes", String)
    try:
        refs.wait_count(500, 20)
        # A crash: rosmaster takes its time over SIGINT.
        master.popen.kill()
        master.popen.wait(10)
        time.sleep(1.5)
        n = len(refs.msgs())
        time.sleep(1.0)
        check(len(refs.msgs()) > n + 500, "references stopped flowing without the master")
        check(modes.last().data == "translation=pose rotation=pose", f"commander lost its leader: {modes.last().data}")
        wait_for(lambda: "ROS master not reachable" in cmd.output(), 5, "the commander says the master is gone")
        master = start_master()
        wait_for(lambda: "ROS master restarted: re-registered" in cmd.output(), 10, "the commander re-registers")
        wait_for(lambda: "ROS master restarted: re-registered" in sim.output(), 10, "the leader simulator re-registers")
        # A subscriber that only the new master can introduce.
        echo = tool("rostopic", "echo", "-n", "1", "/follower/reference", timeout=30)
        check('frame_id: "iiwa_link_0"' in echo, echo)
        echo = tool("rostopic", "echo", "-n", "1", "/leader/pose", timeout=30)
        check('frame_id: "leader_base"' in echo, echo)
    finally:
        refs.close()
        modes.close()
        sim.stop()
        cmd.stop()
    return master


# --------------------------------------------------------------------------- driver


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--fixtures", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--port", type=int, default=11411)
    ap.add_argument("--only", default="")
    ARGS = ap.parse_args()
    os.makedirs(ARGS.work, exist_ok=True)
    # Everything here talks to the master this script starts, on loopback only.
    os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{ARGS.port}"
    os.environ["ROS_IP"] = "127.0.0.1"
    os.environ["ROS_HOSTNAME"] = "127.0.0.1"
    os.environ.setdefault("ROS_HOME", os.path.join(ARGS.work, "ros_home"))
    os.environ.setdefault("ROS_LOG_DIR", os.path.join(ARGS.work, "ros_log"))
    passed, failed = 0, 0
    master = start_master()
    try:
        rospy.init_node("drivers_ros_itest", anonymous=True, disable_signals=True)
        tests = [
            test_refuses_to_start_without_a_valid_ew_file,
            test_rates_frames_and_modes_with_the_leader_simulator,
            test_rostopic_hz_sees_one_kilohertz,
            test_pose_mode_velocity_mode_and_the_watchdog,
            test_the_ew_moves_with_the_operators_shoulder,
            test_malformed_nan_and_out_of_order_messages_are_rejected_with_one_line_each,
            test_rosbag_record_plays_back_into_the_commander_with_the_same_output,
            test_follower_turns_references_into_iiwa_joint_commands,
            test_the_reference_starts_at_the_published_flange_pose_and_holds_without_one,
            test_the_reference_never_leaves_the_safety_box_with_the_default_placement,
            test_a_ten_hertz_leader_is_followed_and_a_slower_one_is_reported,
            test_rosparam_set_is_applied_or_refused_with_a_log_line,
            test_explicit_arming_waits_for_the_arm_topic,
            test_handover_node_follows_a_replayed_worker_inside_the_box_and_the_speed_limit,
            test_rula_node_scores_the_arm_with_its_components,
            test_rula_node_depth_pipeline_scores_as_depth_pose_score,
        ]
        for test in tests:
            if ARGS.only and ARGS.only not in test.__name__:
                continue
            t0 = time.time()
            try:
                test()
                passed += 1
                print(f"ok   {test.__name__} ({time.time() - t0:.1f} s)", flush=True)
            except Exception:  # noqa: BLE001 -- report every failure and go on
                failed += 1
                print(f"FAIL {test.__name__} ({time.time() - t0:.1f} s)\n{traceback.format_exc()}", flush=True)
        # Last: it replaces the master, which rospy's own registrations do not survive.
        if not ARGS.only or ARGS.only in "test_master_restart":
            t0 = time.time()
            try:
                master = test_master_restart_keeps_the_graph_running_and_nodes_reregister(master)
                passed += 1
                print(f"ok   test_master_restart_keeps_the_graph_running_and_nodes_reregister ({time.time() - t0:.1f} s)", flush=True)
            except Exception:  # noqa: BLE001
                failed += 1
                print(f"FAIL test_master_restart_keeps_the_graph_running_and_nodes_reregister\n{traceback.format_exc()}", flush=True)
    finally:
        for p in reversed(STARTED):
            p.stop()
        rospy.signal_shutdown("done")
    print(f"ros-integration: {passed} passed, {failed} failed", flush=True)
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
