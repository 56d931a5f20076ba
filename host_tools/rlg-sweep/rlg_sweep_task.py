"""What a worker runs for one point: the built rlg-point on the point's JSON.

rlg-sweep sends this one file to every worker (Client.upload_file, which
also reaches workers that join later), so a worker needs only the Python
environment (dask, distributed) and the rlg-point binary at the path given;
it imports nothing else of rlg-sweep. Standard library only. (It is a
top-level module because distributed pickles a module's function by
reference: the worker imports it by this name.)
"""
import json
import os
import signal
import socket
import subprocess
import sys


def _die_with_parent():
    # If the worker process dies (killed, out of memory), its rlg-point goes
    # too instead of running on as an orphan: Linux PR_SET_PDEATHSIG.
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


class PointFailed(Exception):
    """rlg-point exited non-zero; the message has its exit code and stderr."""


def run_point(point: dict, rlg_point: str) -> dict:
    """Run one point; return rlg-point's row plus where it ran."""
    proc = subprocess.run([rlg_point, "-q", "-"], input=json.dumps(point), capture_output=True, text=True,
                          preexec_fn=_die_with_parent)
    if proc.returncode != 0:
        status = f"exited {proc.returncode}" if proc.returncode > 0 else f"was killed by signal {-proc.returncode}"
        raise PointFailed(f"rlg-point {status} on {socket.gethostname()}: "
                          f"{proc.stderr.strip() or '(nothing on stderr)'}")
    row = json.loads(proc.stdout)
    # Where it ran (provenance, not a result: left out when rows are compared).
    row["run_host"] = socket.gethostname()
    try:
        from distributed import get_worker
        row["run_worker"] = get_worker().address
    except (ImportError, ValueError):
        row["run_worker"] = f"pid {os.getpid()}"
    return row
