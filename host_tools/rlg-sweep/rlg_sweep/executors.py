"""Executors: one code path, a dask.distributed Client, whatever made it.

- local (default): a LocalCluster of worker processes on this machine, one
  thread each, on 127.0.0.1 only; its scheduler serves no dashboard nor any
  other HTTP page (distributed would listen on 8787 with info pages even
  with dashboard_address=None) unless --dashboard asks for one;
- --scheduler tcp://HOST:8786: an existing cluster (dask scheduler + dask
  worker processes);
- --slurm: dask-jobqueue's SLURMCluster, workers as Slurm jobs.

A worker that dies while it runs a point: the scheduler gives the point to
another worker (distributed.scheduler.allowed-failures, 3 by default: a point
whose workers die more than 3 times is given up as KilledWorker and reported
as failed, not written). Failures inside rlg-point are not retried (they are
deterministic); they are reported and left out of the table, so a resumed
sweep tries them again.
"""
from __future__ import annotations

import contextlib
import logging
import os
from dataclasses import dataclass
from pathlib import Path

# The local cluster's workers ignore SIGINT (worker_signals.py says why).
WORKER_PRELOAD = Path(__file__).resolve().parent / "worker_signals.py"


# Dask's own housekeeping, slowed down: a point runs for tens of seconds, so a
# 10 ms statistical profiler, a 20 ms event-loop tick, a 100 ms memory
# monitor and 100 ms work stealing only cost processor time. Measured on an
# idle LocalCluster of one worker: 8 % of a core with the defaults, 1.3 %
# with these (tests/bench/sweep_scaling.py prints it per point).
QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing-interval": "1s",
}


def quiet_environment() -> list[str]:
    """The same settings as environment variables, for workers started elsewhere (dask worker, Slurm jobs)."""
    out = []
    for k, v in QUIET.items():
        name = "DASK_" + "__".join(part.upper().replace("-", "_") for part in k.split("."))
        out.append(f"{name}={v}")
    return out


@dataclass
class ExecutorOptions:
    scheduler: str | None = None
    workers: int | None = None          # local: worker processes (default: all cores)
    dashboard: str | None = None        # local: the dashboard's address, None for none
    slurm: bool = False
    slurm_partition: str | None = None
    slurm_cores: int = 1
    slurm_memory: str = "2GB"
    slurm_walltime: str = "01:00:00"
    slurm_jobs: int = 1
    slurm_interface: str | None = None
    slurm_extra: tuple = ()
    slurm_log_dir: str | None = None


@contextlib.contextmanager
def client_for(opt: ExecutorOptions, log=print):
    """Yield a connected distributed.Client; close what was started."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(QUIET):
        with _client_for(opt, log, Client, LocalCluster) as client:
            yield client


@contextlib.contextmanager
def _client_for(opt, log, Client, LocalCluster):
    if opt.scheduler:
        client = Client(opt.scheduler, timeout="30s")
        try:
            n = len(client.scheduler_info()["workers"])
            log(f"rlg-sweep: cluster at {opt.scheduler}, {n} workers now")
            yield client
        finally:
            client.close()
        return
    if opt.slurm:
        from dask_jobqueue import SLURMCluster
        import sys

        kw = dict(cores=opt.slurm_cores, processes=1, memory=opt.slurm_memory, walltime=opt.slurm_walltime,
                  python=sys.executable, job_extra_directives=list(opt.slurm_extra),
                  job_script_prologue=[f"export {e}" for e in quiet_environment()])
        if opt.slurm_partition:
            kw["queue"] = opt.slurm_partition
        if opt.slurm_interface:
            kw["interface"] = opt.slurm_interface
        if opt.slurm_log_dir:
            kw["log_directory"] = opt.slurm_log_dir
        cluster = SLURMCluster(**kw)
        try:
            cluster.scale(jobs=opt.slurm_jobs)
            log(f"rlg-sweep: Slurm: {opt.slurm_jobs} job(s) of {opt.slurm_cores} core(s) submitted, scheduler "
                f"{cluster.scheduler_address}")
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
        return
    n = opt.workers or os.cpu_count() or 1
    # The scheduler always starts its HTTP server (on dashboard_address, 8787 when that is None): without
    # --dashboard it gets a port of its own on 127.0.0.1 and no routes at all.
    import dask

    http = {} if opt.dashboard else {"distributed.scheduler.http.routes": []}
    with dask.config.set(http):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=opt.dashboard or "127.0.0.1:0", worker_dashboard_address=None,
                               scheduler_port=0, silence_logs=logging.CRITICAL,
                               scheduler_kwargs={"dashboard": bool(opt.dashboard)}, preload=[str(WORKER_PRELOAD)])
    try:
        client = Client(cluster)
        try:
            log(f"rlg-sweep: local cluster, {n} worker process(es) on 127.0.0.1"
                + (f", dashboard at http://{opt.dashboard}/status" if opt.dashboard else ""))
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
