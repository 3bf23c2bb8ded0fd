#!/usr/bin/env bash
# `mvnx replay` checked against an independent decoder: a short Python program written from
# Xsens's "MVN real-time network streaming protocol specification" (rev. N, 2018) that shares
# no code with mvn-stream. It listens on 127.0.0.1, has `mvnx replay` send both real MVNX
# recordings (once whole, once split into small datagrams), decodes every datagram with
# Python's struct module, and compares the values with the MVNX files read by Python's own
# XML parser. Loopback only; a few seconds.
set -euo pipefail
cd "$(dirname "$0")/../../.."

cargo build -q -p mvnx-cli --bin mvnx
MVNX="${CARGO_TARGET_DIR:-target}/debug/mvnx"

python3 - "$MVNX" crates/mvnx/tests/data/test_mocap.mvnx crates/mvnx/tests/data/Meri-020.mvnx <<'PY'
import socket, struct, subprocess, sys, xml.etree.ElementTree as ET

mvnx_bin, files = sys.argv[1], sys.argv[2:]

# Spec 3.1, table 1: segment ID = index + 1 in this order.
SEGMENTS = ["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder",
            "RightUpperArm", "RightForeArm", "RightHand", "LeftShoulder", "LeftUpperArm",
            "LeftForeArm", "LeftHand", "RightUpperLeg", "RightLowerLeg", "RightFoot",
            "RightToe", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe"]
# Spec 2.4.1: 6-byte ID, u32 sample counter, u8 datagram counter, u8 items, u32 time code,
# u8 character, u8 body segments, u8 props, u8 finger segments, 2 reserved, u16 payload size.
HEADER = struct.Struct(">6sIBBIBBBB2xH")
assert HEADER.size == 24

def fail(msg):
    print("stream-check: FAIL:", msg)
    sys.exit(1)

def close(a, b, what):
    # The stream carries IEEE single precision: one f32 rounding step of b, plus the file's.
    tol = 2e-7 * max(1.0, abs(b)) * 4
    if abs(a - b) > tol:
        fail(f"{what}: stream {a!r} vs file {b!r}")

def read_mvnx(path):
    root = ET.parse(path).getroot()
    ns = root.tag.split("}")[0] + "}" if root.tag.startswith("{") else ""
    segs = [s.get("label") for s in root.iter(ns + "segment")
            if s.get("id") is not None and s.find(ns + "points") is not None]
    joints = []
    for j in root.iter(ns + "joint"):
        c1, c2 = j.find(ns + "connector1"), j.find(ns + "connector2")
        if c1 is None or c2 is None:
            continue
        joints.append((j.get("label"), c1.text.split("/")[0], c2.text.split("/")[0]))
    frames = []
    for f in root.iter(ns + "frame"):
        if f.get("type") != "normal" or int(f.get("index", "0")) < 0:
            continue
        get = lambda name: [float(v) for v in f.find(ns + name).text.split()] if f.find(ns + name) is not None else None
        frames.append({"index": int(f.get("index")), "time": float(f.get("time")),
                       "position": get("position"), "orientation": get("orientation"),
                       "jointAngle": get("jointAngle"), "centerOfMass": get("centerOfMass")})
    return segs, joints, frames

def decode(datagrams):
    """Reassembles and decodes per the specification: {(type, sample): (header, items)}."""
    parts = {}
    for d in datagrams:
        if len(d) < 24:
            fail("datagram shorter than its header")
        ident, sample, counter, items, tc, char, body, props, fingers, size = HEADER.unpack_from(d)
        if ident[:4] != b"MXTP":
            fail(f"ID string {ident!r}")
        if size != len(d) - 24:
            fail(f"payload size {size} for {len(d) - 24} bytes")
        kind = ident[4:].decode()
        if kind in ("12", "13"):
            # Character information: each datagram is a message of its own (spec 2.6).
            sample = ("single", len(parts))
        parts.setdefault((kind, sample), []).append(((counter & 0x7F), counter & 0x80, items, tc, char, body, d[24:]))
    messages = {}
    for (kind, sample), ps in parts.items():
        ps.sort()
        if [p[0] for p in ps] != list(range(len(ps))) or not ps[-1][1] or any(p[1] for p in ps[:-1]):
            fail(f"datagram counters of {kind}/{sample}: {[(p[0], p[1]) for p in ps]}")
        payload = b"".join(p[6] for p in ps)
        items = sum(p[2] for p in ps)
        head = dict(time=ps[0][3], char=ps[0][4], body=ps[0][5], datagrams=len(ps))
        if kind == "02":
            if len(payload) != 32 * items:
                fail("pose payload size")
            messages[(kind, sample)] = (head, [struct.unpack_from(">I3f4f", payload, 32 * i) for i in range(items)])
        elif kind == "20":
            if len(payload) != 20 * items:
                fail("joint payload size")
            messages[(kind, sample)] = (head, [struct.unpack_from(">II3f", payload, 20 * i) for i in range(items)])
        elif kind == "24":
            if len(payload) != 12:
                fail("center of mass payload size")
            messages[(kind, sample)] = (head, struct.unpack(">3f", payload))
        elif kind == "25":
            t = payload.decode("ascii")
            hh, mm, rest = t.split(":")
            ss, ms = rest.split(".")
            messages[(kind, sample)] = (head, ((int(hh) * 60 + int(mm)) * 60 + int(ss)) * 1000 + int(ms))
        elif kind == "12":
            tags = dict(line.split(":", 1) for line in payload.decode("utf-8").split("\n") if line)
            messages[(kind, sample)] = (head, tags)
        elif kind == "13":
            off = 0
            (nseg,) = struct.unpack_from(">I", payload, off); off += 4
            segs = []
            for _ in range(nseg):
                (n,) = struct.unpack_from(">i", payload, off); off += 4
                name = payload[off:off + n].decode(); off += n
                segs.append((name, struct.unpack_from(">3f", payload, off))); off += 12
            (npt,) = struct.unpack_from(">I", payload, off); off += 4
            for _ in range(npt):
                off += 4
                (n,) = struct.unpack_from(">i", payload, off); off += 4 + n + 4 + 12
            if off != len(payload):
                fail("scale information size")
            messages.setdefault(("13", "all"), []).append((segs, npt))
        else:
            fail(f"unexpected message type {kind}")
    return messages

for path in files:
    segs, joints, frames = read_mvnx(path)
    for max_bytes in (1472, 200):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(0.5)
        port = sock.getsockname()[1]
        proc = subprocess.Popen([mvnx_bin, "replay", path, "--to", f"127.0.0.1:{port}", "--speed", "10",
                                 "--character", "3", "--max-datagram-bytes", str(max_bytes)],
                                stdout=subprocess.DEVNULL)
        got = []
        while True:
            try:
                got.append(sock.recv(65536))
            except socket.timeout:
                if proc.poll() is not None:
                    break
        if proc.returncode != 0:
            fail(f"mvnx replay exited with {proc.returncode}")
        m = decode(got)
        poses = {s: v for (k, s), v in m.items() if k == "02"}
        if sorted(poses) != [f["index"] for f in frames]:
            fail(f"{path}: samples {sorted(poses)[:5]}... vs frame indices {[f['index'] for f in frames][:5]}...")
        meta = [v for (k, _), v in m.items() if k == "12"]
        if not meta or meta[0][1].get("name") is None:
            fail("no meta data with a name")
        for f in frames:
            s = f["index"]
            head, pose = poses[s]
            if head["char"] != 3 or head["body"] != 23 or head["time"] != round(f["time"]):
                fail(f"{path} sample {s}: header {head}")
            if max_bytes == 200 and head["datagrams"] < 2:
                fail("a 760-byte pose was not split at 200 bytes")
            if m[("25", s)][1] != round(f["time"]):
                fail(f"time code {m[('25', s)][1]} vs {f['time']}")
            for item in pose:
                seg_id = item[0]
                i = segs.index(SEGMENTS[seg_id - 1])
                for k in range(3):
                    close(item[1 + k], 100.0 * f["position"][3 * i + k], f"{path} {s} {SEGMENTS[seg_id - 1]} position")
                for k in range(4):
                    close(item[4 + k], f["orientation"][4 * i + k], f"{path} {s} {SEGMENTS[seg_id - 1]} quaternion")
            com = f["centerOfMass"]
            if (com is None) != (("24", s) not in m):
                fail(f"{path} {s}: center of mass in the file: {com is not None}, in the stream: {('24', s) in m}")
            if com is not None:
                for k in range(3):
                    close(m[("24", s)][1][k], 100.0 * com[k], f"{path} {s} center of mass")
            _, angles = m[("20", s)]
            if len(angles) != len(joints):
                fail(f"{len(angles)} joints sent, the file has {len(joints)}")
            by_pair = {(a[0] >> 8, a[1] >> 8): a[2:] for a in angles}
            for j, (label, parent, child) in enumerate(joints):
                v = by_pair[(SEGMENTS.index(parent) + 1, SEGMENTS.index(child) + 1)]
                for k in range(3):
                    close(v[k], f["jointAngle"][3 * j + k], f"{path} {s} {label}")
        sock.close()
        print(f"stream-check: {path} at {max_bytes} B: {len(got)} datagrams, {len(frames)} frames, every value as the file's")
print("stream-check: passed")
PY
