#!/usr/bin/env python3
"""How rlg-paper's work splits over its threads, measured in processor time.

A benchmark, not a test: it asserts nothing and prints its figures.

The wall-time ratio of `--threads 2` to `--threads 1` (tests/bench/hour_runs.sh)
measures the neighbours as much as rlg-paper when other jobs share the two
cores. The processor time of each thread does not depend on them (to the
cache's share), and on an idle 2-core machine the wall time of a pipelined
run is bounded below by its busiest thread and by half its total. So this
runs rlg-paper once with each setting, samples every thread's user + system
time (psutil, every 0.2 s; the last sample before the process ends is kept),
and prints:
  - the one-thread run's processor time (its wall time on an idle core),
  - each thread of the two-thread run (sim-integrate: the simulator's
    integration; rlg-paper: its readout, the firmware and the analysis), and
    the bound max(busiest thread, total / 2)
    over the one-thread time: the wall-time ratio an idle 2-core machine can
    reach (goal of issue 14: <= 0.6).
Usage: build/venv/bin/python tests/bench/thread_split.py [build/release] [seconds (120)]
"""
import os
import subprocess
import sys
import tempfile
import time

import psutil


def run(cmd):
    """Run cmd, sampling its threads' CPU times; return ({tid: (name, cpu_s)}, wall_s, process cpu_s)."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    proc = psutil.Process(p.pid)
    threads = {}
    total = 0.0
    while p.poll() is None:
        try:
            for th in proc.threads():
                try:
                    with open(f"/proc/{p.pid}/task/{th.id}/comm") as f:
                        name = f.read().strip()
                except OSError:
                    name = "?"
                threads[th.id] = (name, th.user_time + th.system_time)
            ct = proc.cpu_times()
            total = ct.user + ct.system
        except (psutil.NoSuchProcess, psutil.ZombieProcess):
            break
        time.sleep(0.2)
    wall = time.monotonic() - t0
    if p.wait() != 0:
        sys.exit(f"{' '.join(cmd)}: exit {p.returncode}")
    return threads, wall, total


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build/release"
    seconds = sys.argv[2] if len(sys.argv) > 2 else "120"
    exe = os.path.join(build, "host_tools", "rlg-paper")
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    with tempfile.TemporaryDirectory() as out:
        one, wall1, cpu1 = run([exe, "-d", seconds, "--threads", "1", "--python", "", "-o", f"{out}/t1"])
        two, wall2, cpu2 = run([exe, "-d", seconds, "--threads", "2", "--python", "", "-o", f"{out}/t2"])
        same = open(f"{out}/t1/records.csv", "rb").read() == open(f"{out}/t2/records.csv", "rb").read()
    print(f"rlg-paper -d {seconds} --threads 1: {cpu1:.1f} s CPU, {wall1:.1f} s wall")
    print(f"rlg-paper -d {seconds} --threads 2: {cpu2:.1f} s CPU, {wall2:.1f} s wall; records "
          f"{'identical' if same else 'DIFFERENT'}")
    # The main thread (the firmware) is the one whose id is the process's; the
    # others are named by their order of creation.
    for tid, (name, cpu) in sorted(two.items(), key=lambda kv: -kv[1][1]):
        print(f"  thread {tid} ({name}): {cpu:7.1f} s CPU, {100 * cpu / cpu2:5.1f} % of the run")
    busiest = max(cpu for _, cpu in two.values())
    bound = max(busiest, cpu2 / 2)
    print(f"idle 2-core bound on the wall time: max(busiest thread {busiest:.1f} s, half the total {cpu2 / 2:.1f} s) "
          f"= {bound:.1f} s = {bound / cpu1:.3f} of the one-thread run (goal <= 0.6)")
    print(f"measured wall ratio here: {wall2 / wall1:.3f} (load average {os.getloadavg()[0]:.1f} at the end)")


if __name__ == "__main__":
    main()
