#!/usr/bin/env python3
"""Vectorised numpy peer of ew-builder's sweep (benches/build.rs runs it in the same run).

The same configurations as the default profile: Fibonacci elbow points on the sphere of
radius 0.30 m, the thesis's filter (eq. A.1), elbow bend 0..150 deg in 2.5 deg steps,
upper-arm rotation -180..180 deg in 5 deg steps, forearm 0.29 m, the arm-only RULA of
every configuration (neutral wrist, RULA Table A as published). Prints one JSON line:
configurations, best-of-N seconds, configurations per second and the per-score histogram
(which the Rust bench compares with its own).
"""
import json
import sys
import time

import numpy as np

UPPER, FORE = 0.30, 0.29
ELBOWS = int(sys.argv[1]) if len(sys.argv) > 1 else 6000
REPEATS = int(sys.argv[2]) if len(sys.argv) > 2 else 3
# RULA Table A at wrist 1, twist 1: rows upper arm 1..6, columns lower arm 1..3.
TABLE_A = np.array([[1, 2, 2], [2, 3, 3], [3, 3, 4], [4, 4, 4], [5, 5, 6], [7, 8, 9]], dtype=np.uint8)


def elbows():
    i = np.arange(ELBOWS, dtype=np.float64)
    z = 1.0 - 2.0 * (i + 0.5) / ELBOWS
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a = i * np.pi * (3.0 - np.sqrt(5.0))
    e = UPPER * np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)
    x, y, zz = e[:, 0], e[:, 1], e[:, 2]
    keep = ((y > -x) & (zz < 0)) | (((x > 0) | (y > -x)) & (zz > 0) & (y >= -0.2))
    return e[keep]


def sweep(e):
    u = e / np.linalg.norm(e, axis=1, keepdims=True)
    n = np.cross(e, np.array([0.0, 0.0, 1.0]))
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(norm > 1e-12 * UPPER, n / np.where(norm > 0, norm, 1.0), np.array([1.0, 0.0, 0.0]))
    v = np.cross(n, u)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    n = np.cross(u, v)
    pitch = np.degrees(np.arctan2(e[:, 1], -e[:, 2]))
    abduction = np.degrees(np.arctan2(e[:, 0], -e[:, 2]))
    pitch_score = np.select([pitch < -20, pitch <= 20, pitch <= 45, pitch <= 90], [2, 1, 2, 3], 4)
    upper = pitch_score + (abduction >= 20)
    bend = np.arange(0.0, 150.0 + 1e-9, 2.5)
    rot = np.radians(np.arange(-180.0, 180.0 - 1e-9, 5.0))
    cb, sb = np.cos(np.radians(bend)), np.sin(np.radians(bend))
    cr, sr = np.cos(rot), np.sin(rot)
    bend_score = np.where((bend >= 60) & (bend <= 100), 1, 2)
    # Only x is needed for the score; the full wrist is computed as the sweep does.
    w = (e[:, None, None, :]
         + FORE * cb[None, :, None, None] * u[:, None, None, :]
         + FORE * sb[None, :, None, None] * (cr[None, None, :, None] * v[:, None, None, :]
                                              + sr[None, None, :, None] * n[:, None, None, :]))
    wx = w[..., 0]
    midline = (wx < -0.15) | (wx > 0.10)
    lower = bend_score[None, :, None] + midline
    score = TABLE_A[upper[:, None, None] - 1, lower - 1]
    return w, score


def main():
    e = elbows()
    best = float("inf")
    hist = None
    for _ in range(REPEATS):
        start = time.perf_counter()
        count = 0
        h = np.zeros(10, dtype=np.int64)
        for chunk in range(0, len(e), 256):
            w, score = sweep(e[chunk:chunk + 256])
            count += score.size
            h += np.bincount(score.ravel(), minlength=10)[:10]
        best = min(best, time.perf_counter() - start)
        hist = h
    print(json.dumps({"peer": "numpy " + np.__version__, "configurations": int(count), "seconds": best,
                      "configurations_per_second": count / best, "per_score": [int(x) for x in hist]}))


if __name__ == "__main__":
    main()
