"""rlg-sweep: run a parameter sweep of the lock-in compensation (simulator ->
firmware -> calibration -> Allan analysis per point, through rlg-point) on
this machine or a cluster through Dask, into a resumable results table."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import sweepfile
from .results import Results, point_json

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
DEFAULT_RLG_POINT = REPO / "build" / "release" / "host_tools" / "rlg-point"
TASK_FILE = HERE.parent / "rlg_sweep_task.py"


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def _fmt_s(s):
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def _coord_text(p):
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in p.coords.items())


def make_row(p, row, sweep_name):
    out = {"key": p.key, "sweep": sweep_name, "slices": ";".join(p.slices)}
    for k, v in p.coords.items():
        out[k] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
    out.update(row)
    out["point"] = point_json(p.point)
    return out


def run_points(client, pending, rlg_point, results, sweep_name, quiet=False):
    """Submit every point as a task, write each row as it comes; returns (done, failed)."""
    from distributed import as_completed

    import rlg_sweep_task as task

    # Workers need no rlg-sweep code but this one file: ship it to them.
    # (From its place in the tree: an in-process scheduler re-imports the
    # module from its own scratch copy, which goes with that cluster.)
    client.upload_file(str(TASK_FILE), load=True)
    by_key = {}
    futures = []
    for p in pending:
        f = client.submit(task.run_point, p.point, str(rlg_point), key=f"rlg-point-{p.key}", pure=False, retries=0)
        by_key[f.key] = p
        futures.append(f)
    t0 = time.monotonic()
    done, failed = 0, []
    try:
        for f in as_completed(futures):
            p = by_key[f.key]
            if f.status == "finished":
                row = f.result()
                results.add(make_row(p, row, sweep_name))
                done += 1
                if not quiet:
                    el = time.monotonic() - t0
                    left = (len(futures) - done - len(failed)) * el / max(done, 1)
                    imp = row.get("improvement")
                    what = (f"improvement {imp:.2f}" if imp is not None
                            else f"no improvement measured (flags 0x{row['status_or']:04x})")
                    log(f"rlg-sweep: [{done + len(failed)}/{len(futures)}] {'/'.join(p.slices)}: {_coord_text(p)}, "
                        f"seed {p.point['seed']}: {what}")
                    log(f"rlg-sweep:   {row['wall_s']:.1f} s on {row['run_worker']}; {_fmt_s(el)} elapsed, "
                        f"about {_fmt_s(left)} left")
            else:
                err = f.exception()
                failed.append((p, f"{type(err).__name__}: {err}"))
                log(f"rlg-sweep: point failed: {'/'.join(p.slices)}: {_coord_text(p)}, seed {p.point['seed']}: "
                    f"{type(err).__name__}: {err}")
            f.release()
    except KeyboardInterrupt:
        client.cancel(futures)
        raise
    return done, failed


def main(argv=None):
    ap = argparse.ArgumentParser(prog="rlg-sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="sweep file (TOML), e.g. host_tools/rlg-sweep/sweeps/paper-envelope.toml")
    ap.add_argument("-o", "--out", help="results folder (default out/sweep/<sweep name>)")
    ap.add_argument("--rlg-point", default=str(DEFAULT_RLG_POINT),
                    help="the built rlg-point (the same path on every worker; default %(default)s)")
    ap.add_argument("-d", "--duration", type=float, help="override the sweep's duration per point, s")
    ap.add_argument("--seeds", type=int, help="use only the first N seeds of the sweep")
    ap.add_argument("--dry-run", action="store_true", help="expand and list the points, run nothing")
    ap.add_argument("--plot-only", action="store_true", help="draw the pictures and write envelope.md from the results, run nothing")
    ap.add_argument("--no-plots", action="store_true", help="do not draw the pictures at the end")
    ap.add_argument("-q", "--quiet", action="store_true", help="no line per point")
    ex = ap.add_argument_group("executors (default: a local cluster on all cores)")
    ex.add_argument("-j", "--workers", type=int, help="local worker processes (default: all cores)")
    ex.add_argument("--scheduler", help="an existing Dask scheduler, tcp://HOST:8786")
    ex.add_argument("--slurm", action="store_true", help="workers as Slurm jobs (dask-jobqueue SLURMCluster)")
    ex.add_argument("--partition", help="Slurm partition")
    ex.add_argument("--cores", type=int, default=1, help="Slurm: cores per job (one worker thread each; default 1)")
    ex.add_argument("--memory", default="2GB", help="Slurm: memory per job (default 2GB)")
    ex.add_argument("--walltime", default="01:00:00", help="Slurm: walltime per job (default 01:00:00)")
    ex.add_argument("--jobs", type=int, default=1, help="Slurm: jobs to submit (default 1)")
    ex.add_argument("--interface", help="Slurm: network interface for the scheduler and workers (e.g. lo, ib0)")
    ex.add_argument("--slurm-log-dir", help="Slurm: folder for the jobs' output files")
    a = ap.parse_args(argv)

    if sum(bool(x) for x in (a.scheduler, a.slurm, a.workers)) > 1:
        ap.error("give at most one of --workers, --scheduler, --slurm")
    rlg_point = Path(a.rlg_point).resolve()
    if not rlg_point.is_file():
        log(f"rlg-sweep: {rlg_point}: no rlg-point there (build it: cmake --build --preset release --target rlg-point, "
            "or give --rlg-point)")
        return 2
    try:
        sweep = sweepfile.load(a.sweep)
        if a.duration:
            sweep.duration_s = a.duration
        if a.seeds:
            if sweep.seeds is None:
                log("rlg-sweep: --seeds: the sweep file has no seeds list")
                return 2
            sweep.seeds = sweep.seeds[: a.seeds]
        points = sweepfile.expand(sweep, str(rlg_point))
    except sweepfile.SweepError as e:
        log(f"rlg-sweep: invalid sweep: {e}")
        return 2
    out = Path(a.out) if a.out else Path("out/sweep") / sweep.name
    results = Results(out).load()
    pending = [p for p in points if p.key not in results]
    log(f"rlg-sweep: {sweep.name}: {len(points)} points ({len(sweep.slices)} slices x {len(sweep.seeds or [0])} "
        f"seed(s), {sweep.duration_s:g} s each), {len(points) - len(pending)} already in {results.parquet}, "
        f"{len(pending)} to run")
    if a.dry_run:
        for p in points:
            print(f"{p.key}  {'/'.join(p.slices)}: {_coord_text(p)}, seed {p.point['seed']}"
                  f"{'  (done)' if p.key in results else ''}")
        return 0
    failed = []
    if pending and not a.plot_only:
        from .executors import ExecutorOptions, client_for

        opt = ExecutorOptions(scheduler=a.scheduler, workers=a.workers, slurm=a.slurm, slurm_partition=a.partition,
                              slurm_cores=a.cores, slurm_memory=a.memory, slurm_walltime=a.walltime,
                              slurm_jobs=a.jobs, slurm_interface=a.interface, slurm_log_dir=a.slurm_log_dir)
        t0 = time.monotonic()
        try:
            with client_for(opt, log) as client:
                done, failed = run_points(client, pending, rlg_point, results, sweep.name, a.quiet)
        except KeyboardInterrupt:
            log(f"rlg-sweep: interrupted; {results.parquet} holds every finished row, run again to resume")
            return 130
        except (OSError, TimeoutError, RuntimeError) as e:
            where = a.scheduler or ("Slurm" if a.slurm else "the local cluster")
            log(f"rlg-sweep: {where}: {type(e).__name__}: {e}; {len(results.rows)} rows in {results.parquet}, "
                "run again to resume")
            return 1
        log(f"rlg-sweep: {done} points in {_fmt_s(time.monotonic() - t0)}, {len(failed)} failed"
            + (f"; wrote {results.parquet} and {results.csv}" if done else ""))
    if results.rows:
        from . import envelope

        try:
            path = envelope.write(sweep, points, results.rows, out / "envelope.md")
            log(f"rlg-sweep: the envelope, cell by cell: {path}")
        except OSError as e:
            log(f"rlg-sweep: {out / 'envelope.md'}: cannot write it: {e}")
            return 1
    if not a.no_plots:
        from . import plots

        written = plots.draw(sweep, points, results.rows, out / "plots")
        if written:
            log(f"rlg-sweep: pictures in {out / 'plots'}: {', '.join(p.name for p in written)}")
    return 1 if failed else 0
