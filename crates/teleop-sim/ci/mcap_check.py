"""Reads a teleop-sim MCAP with the `mcap` package (an independent reader) and checks its
Foxglove channels against the CSV written beside it: frames, names, log times and values.

Usage: python mcap_check.py RUN.mcap RUN.csv SCENARIO.toml
Exits 1 with the first disagreement named.
"""

import csv
import json
import math
import sys
import tomllib

from mcap.reader import make_reader

TOL = 1e-9
JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]


def fail(message):
    print(f"mcap-check: {message}", file=sys.stderr)
    sys.exit(1)


def close(a, b, what):
    if not math.isclose(a, b, rel_tol=0.0, abs_tol=TOL):
        fail(f"{what}: MCAP {a!r} vs CSV {b!r}")


def qmul(a, b):
    (aw, ax, ay, az), (bw, bx, by, bz) = a, b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def qrot(q, v):
    w, x, y, z = qmul(qmul(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def same_rotation(q, ref, what):
    # q and -q are one rotation: compare component by component after aligning the sign (a
    # dot product would hide a small difference, being 1 to second order).
    sign = 1.0 if sum(a * b for a, b in zip(q, ref)) >= 0.0 else -1.0
    if any(abs(a - sign * b) > TOL for a, b in zip(q, ref)):
        fail(f"{what}: rotation {q} vs {ref}")


def main(mcap_path, csv_path, scenario_path):
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail("the CSV has no rows")
    with open(scenario_path, "rb") as f:
        scenario = tomllib.load(f)

    def vec(row, prefix, names=("x_m", "y_m", "z_m")):
        return tuple(float(row[f"{prefix}_{n}"]) for n in names)

    def quat(row, prefix):
        return tuple(float(row[f"{prefix}_quat_{c}"]) for c in "wxyz")

    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        origin = None
        for record in reader.iter_metadata():
            if record.name == "teleop_sim":
                origin = int(record.metadata["log_time_origin_unix_ns"])
        if origin is None:
            fail("no teleop_sim metadata with log_time_origin_unix_ns")
        expected_schemas = {
            "/tf": "foxglove.FrameTransform",
            "/leader/handle_pose": "foxglove.PoseInFrame",
            "/follower/reference_pose": "foxglove.PoseInFrame",
            "/follower/pose": "foxglove.PoseInFrame",
            "/scene": "foxglove.SceneUpdate",
            "/joint_states": "sensor_msgs/msg/JointState",
        }
        by_time = {}
        scene = None
        seen = {}
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            if topic not in expected_schemas:
                continue
            if schema.name != expected_schemas[topic] or schema.encoding != "jsonschema":
                fail(f"{topic}: schema {schema.name} ({schema.encoding})")
            if channel.message_encoding != "json":
                fail(f"{topic}: message encoding {channel.message_encoding}")
            json.loads(schema.data)  # the schema itself is JSON
            value = json.loads(message.data)
            seen[topic] = seen.get(topic, 0) + 1
            if topic == "/scene":
                scene = value
                continue
            entry = by_time.setdefault(message.log_time, {})
            if topic == "/tf":
                entry.setdefault("tf", {})[value["child_frame_id"]] = value
                stamp = value["timestamp"]
            elif topic == "/joint_states":
                entry[topic] = value
                stamp = {"sec": value["header"]["stamp"]["sec"], "nsec": value["header"]["stamp"]["nanosec"]}
            else:
                entry[topic] = value
                stamp = value["timestamp"]
            if stamp["sec"] * 1_000_000_000 + stamp["nsec"] != message.log_time:
                fail(f"{topic}: header stamp {stamp} vs log time {message.log_time}")
    for topic in expected_schemas:
        if topic not in seen:
            fail(f"no messages on {topic}")
    if seen["/scene"] != 1:
        fail(f"/scene has {seen['/scene']} messages, expected 1")
    if len(by_time) != len(rows):
        fail(f"{len(by_time)} log times in the MCAP, {len(rows)} CSV rows")

    def tf_pose(tf):
        t, r = tf["translation"], tf["rotation"]
        return (t["x"], t["y"], t["z"]), (r["w"], r["x"], r["y"], r["z"])

    def frame_pose(p):
        t, r = p["pose"]["position"], p["pose"]["orientation"]
        return (t["x"], t["y"], t["z"]), (r["w"], r["x"], r["y"], r["z"])

    for row in rows:
        t_ns = origin + round(float(row["time_s"]) * 1e9)
        entry = by_time.get(t_ns)
        if entry is None:
            fail(f"no MCAP messages at log time {t_ns} (time_s {row['time_s']})")
        tf = entry["tf"]
        checks = [
            ("follower", "world", vec(row, "follower"), quat(row, "follower")),
            ("reference", "world", vec(row, "reference"), quat(row, "reference")),
            ("handle", "device", vec(row, "leader"), quat(row, "leader")),
        ]
        for child, parent, p, q in checks:
            if child not in tf or tf[child]["parent_frame_id"] != parent:
                fail(f"/tf at {row['time_s']} s: no {parent} -> {child}")
            tp, tq = tf_pose(tf[child])
            for a, b in zip(tp, p):
                close(a, b, f"/tf {child} position at {row['time_s']} s")
            same_rotation(tq, q, f"/tf {child} at {row['time_s']} s")
        # The shoulder: its position, turned by the lean about x.
        sp, sq = tf_pose(tf["shoulder"])
        for a, b in zip(sp, vec(row, "shoulder")):
            close(a, b, f"/tf shoulder at {row['time_s']} s")
        lean = float(row["lean_forward_rad"])
        same_rotation(sq, (math.cos(-lean / 2), math.sin(-lean / 2), 0.0, 0.0), "/tf shoulder")
        # world_from_device = world_from_reference * inverse(device_from_handle), computed here.
        hq = quat(row, "leader")
        hinv = (hq[0], -hq[1], -hq[2], -hq[3])
        rq = quat(row, "reference")
        dq = qmul(rq, hinv)
        hp = qrot(hinv, tuple(-c for c in vec(row, "leader")))
        dp = tuple(a + b for a, b in zip(vec(row, "reference"), qrot(rq, hp)))
        tp, tq = tf_pose(tf["device"])
        for a, b in zip(tp, dp):
            close(a, b, f"/tf device at {row['time_s']} s")
        same_rotation(tq, dq, f"/tf device at {row['time_s']} s")
        if tf["iiwa_link_0"]["parent_frame_id"] != "world":
            fail("/tf iiwa_link_0 has no world parent")
        for topic, frame, prefix in [
            ("/leader/handle_pose", "device", "leader"),
            ("/follower/reference_pose", "world", "reference"),
            ("/follower/pose", "world", "follower"),
        ]:
            msg = entry[topic]
            if msg["frame_id"] != frame:
                fail(f"{topic}: frame {msg['frame_id']}, expected {frame}")
            p, q = frame_pose(msg)
            for a, b in zip(p, vec(row, prefix)):
                close(a, b, f"{topic} at {row['time_s']} s")
            same_rotation(q, quat(row, prefix), f"{topic} at {row['time_s']} s")
        js = entry["/joint_states"]
        if js["name"] != JOINTS:
            fail(f"/joint_states names {js['name']}")
        for i, name in enumerate(JOINTS, start=1):
            close(js["position"][i - 1], float(row[f"follower_joint_{i}_rad"]), f"{name} position")
            close(js["velocity"][i - 1], float(row[f"follower_joint_{i}_rad_per_s"]), f"{name} velocity")

    entities = {e["id"]: e for e in scene["entities"]}
    ew = entities.get("ew")
    if ew is None or ew["frame_id"] != "shoulder":
        fail("/scene: no EW entity in the shoulder frame")
    triangles = int({kv["key"]: kv["value"] for kv in ew["metadata"]}["triangles"])
    points = ew["triangles"][0]["points"]
    if triangles < 100 or len(points) != 3 * triangles:
        fail(f"/scene: EW with {triangles} triangles and {len(points)} points")
    targets = [s for s in scenario["steps"] if s["kind"] == "translate"]
    for label, step in zip("ABCDEFGH", targets):
        e = entities.get(f"target_{label}")
        if e is None or e["frame_id"] != "world":
            fail(f"/scene: no target_{label} in the world frame")
        p = e["cubes"][0]["pose"]["position"]
        for a, b in zip((p["x"], p["y"], p["z"]), step["target_m"]):
            close(a, b, f"target_{label} position")
    print(
        f"mcap-check: {len(rows)} cycles agree with the CSV "
        f"({', '.join(f'{k} {v}' for k, v in sorted(seen.items()))})"
    )


if __name__ == "__main__":
    if len(sys.argv) != 4:
        fail("usage: mcap_check.py RUN.mcap RUN.csv SCENARIO.toml")
    main(*sys.argv[1:])
