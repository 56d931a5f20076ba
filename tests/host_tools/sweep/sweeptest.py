"""Helpers of the rlg-sweep tests: processes in their own groups (stopped in
finally blocks), free loopback ports, the results table, and a tally that
ends with 'N passed, M failed'."""
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parents[3]
RLG_SWEEP = REPO / "host_tools" / "rlg-sweep" / "rlg-sweep"
sys.path.insert(0, str(RLG_SWEEP.parent))
from rlg_sweep.results import PROVENANCE  # noqa: E402


class Tally:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, ok, what):
        if ok:
            self.passed += 1
            print(f"ok: {what}", flush=True)
        else:
            self.failed += 1
            print(f"FAILED: {what}", flush=True)
        return ok

    def finish(self):
        print(f"{self.passed} passed, {self.failed} failed", flush=True)
        return 0 if self.failed == 0 and self.passed > 0 else 1


def sweep_cmd(*args):
    return [sys.executable, str(RLG_SWEEP), *map(str, args)]


def start(cmd, log_path, env=None):
    """Start `cmd` in a new session (its own process group), output to a log."""
    log = open(log_path, "w")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env)


def stop(proc, grace=5.0):
    """Stop a process started by start(): SIGTERM to its group, SIGKILL after `grace` s."""
    if proc is None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        pass
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pass


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond, timeout, what, interval=0.05):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = cond()
        if v:
            return v
        time.sleep(interval)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


def rows(folder):
    """The table as it is now. Read in one open: the sweep replaces the file
    whole (temporary file, rename) after every row, and a reader that opens
    the path twice (pyarrow's footer, then its pages) can meet two versions.

    The open file is Arrow's own (pa.OSFile), not Python bytes in a
    pa.BufferReader: Arrow's decoding tasks hold the reader and drop their
    last reference to it on a pool thread, a moment after read_table has
    returned. A reader that wraps a Python object then takes the GIL in that
    thread; if the interpreter is finalizing by then, Python ends the thread
    with pthread_exit, whose unwinding through Arrow's noexcept destructor is
    std::terminate: "terminate called without an active exception", exit 134
    after every check had passed (1 to 2 % of short scripts that read the
    table 20 times; 4 of 6 runs of rlg_sweep.dask_cluster under a loaded ctest)."""
    p = Path(folder) / "results.parquet"
    try:
        f = pa.OSFile(str(p))
    except FileNotFoundError:
        return {}
    with f:
        return {r["key"]: r for r in pq.read_table(f).to_pylist()}


def comparable(row):
    return {k: v for k, v in row.items() if k not in PROVENANCE}


def expand(sweep, rlg_point):
    """The keys rlg-sweep --dry-run lists for a sweep file."""
    out = subprocess.run(sweep_cmd(sweep, "--dry-run", "--rlg-point", rlg_point, "-o", "/nonexistent-dry-run"),
                         capture_output=True, text=True, check=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def same_tables(t, a, b, what):
    """Same keys, and every row equal but for wall time and where it ran."""
    t.check(set(a) == set(b), f"{what}: the same {len(a)} keys")
    diff = [k for k in a if k in b and comparable(a[k]) != comparable(b[k])]
    if diff:
        ra, rb = comparable(a[diff[0]]), comparable(b[diff[0]])
        cols = [c for c in ra if ra.get(c) != rb.get(c)]
        print(f"  first differing row {diff[0]}: columns {cols[:8]}")
    t.check(not diff, f"{what}: rows identical except {', '.join(PROVENANCE)} ({len(diff)} differ)")


def dump(path):
    try:
        print(f"--- {path}:\n" + Path(path).read_text()[-4000:])
    except OSError:
        pass


def point_json(row):
    return json.loads(row["point"])
