#!/usr/bin/python3
"""Samples the machine while something else runs: every `--every` seconds, one line with the
share of the machine the host stole, the share idle, and the busiest programs' shares.

    python3 crates/drivers-ros/ci/cpu_sample.py --out cpu.log &   # then run the tests

Shares are of the whole machine (all CPUs together), from /proc/stat and /proc/<pid>/stat.
docs/BENCHMARKS.md ("drivers-ros") quotes such a log of the ROS integration tests; the full
entry ("Steal time, a canary, and no more dropped poses") is in that file's git history.
"""

import argparse
import collections
import os
import time

TICKS = os.sysconf("SC_CLK_TCK")
CPUS = os.cpu_count() or 1


def program(cmdline):
    """A short name: the script for python3, the program after `chrt -f N`, else argv[0]."""
    argv = cmdline.split("\0")
    if argv[:1] == ["chrt"] and len(argv) > 3:
        argv = argv[3:]
    name = os.path.basename(argv[0])
    if name.startswith("python") and len(argv) > 1:
        name = "python:" + os.path.basename(argv[1] if argv[1] != "-c" else "-c")
    return name


def snapshot():
    per_pid = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{pid}/cmdline") as f:
                name = program(f.read())
        except OSError:
            continue
        per_pid[pid] = (name, int(fields[11]) + int(fields[12]))  # utime + stime
    with open("/proc/stat") as f:
        machine = [int(x) for x in f.readline().split()[1:]]
    return per_pid, machine


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--every", type=float, default=2.0)
    args = ap.parse_args()
    before, machine_before = snapshot()
    with open(args.out, "w") as out:
        while True:
            time.sleep(args.every)
            now, machine_now = snapshot()
            delta = [b - a for a, b in zip(machine_before, machine_now)]
            total = sum(delta) or 1  # jiffies of all CPUs: user nice system idle iowait irq softirq steal
            shares = collections.Counter()
            for pid, (name, t) in now.items():
                if pid in before:
                    shares[name] += (t - before[pid][1]) / (args.every * TICKS * CPUS)
            busiest = " ".join(f"{n}={100 * v:.0f}%" for n, v in shares.most_common(8) if v >= 0.005)
            out.write(f"{time.strftime('%H:%M:%S')} steal {100 * delta[7] / total:.0f}% "
                      f"idle {100 * delta[3] / total:.0f}% {busiest}\n")
            out.flush()
            before, machine_before = now, machine_now


if __name__ == "__main__":
    main()
