"""rlg-sweep: run a parameter sweep of the lock-in compensation (simulator ->
firmware -> calibration -> Allan analysis per point, through rlg-point) on
this machine or a cluster through Dask, into a resumable results table."""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import interrupt
from output_file import UsageError, check_run_files, prepare_folder
from standard_streams import message, write_data

from . import sweepfile
from .results import Results, point_json

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
DEFAULT_RLG_POINT = REPO / "build" / "release" / "host_tools" / "rlg-point"
TASK_FILE = HERE.parent / "rlg_sweep_task.py"


def log(msg):
    message(msg)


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
    written = set()
    try:
        for f in as_completed(futures):
            p = by_key[f.key]
            if f.status == "finished":
                row = f.result()
                results.add(make_row(p, row, sweep_name))
                written.add(f.key)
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
        # Stopping: the points that finished meanwhile are kept too (later
        # signals change nothing, interrupt.py), the rest is cancelled.
        for f in futures:
            if f.key not in written and f.status == "finished":
                results.add(make_row(by_key[f.key], f.result(), sweep_name))
                done += 1
        client.cancel(futures)
        raise
    return done, failed


def _at_least(lo, kind):
    """An argparse type: a number of `kind` (int, float) that is >= lo (or > 0 when lo is 0 for a float)."""
    def check(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'a whole number' if kind is int else 'a number'}")
        if kind is float and not (v > 0 and v < float("inf")):
            raise argparse.ArgumentTypeError(f"{text} is not above 0")
        if kind is int and v < lo:
            raise argparse.ArgumentTypeError(f"{text} is below {lo}")
        return v
    return check


def main(argv=None, closed_streams=()):
    ap = argparse.ArgumentParser(prog="rlg-sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="sweep file (TOML), e.g. host_tools/rlg-sweep/sweeps/paper-envelope.toml")
    ap.add_argument("-o", "--out", help="results folder (default out/sweep/<sweep name>)")
    ap.add_argument("--rlg-point", default=str(DEFAULT_RLG_POINT),
                    help="the built rlg-point (the same path on every worker; default %(default)s)")
    ap.add_argument("-d", "--duration", type=_at_least(0, float), help="override the sweep's duration per point, s")
    ap.add_argument("--seeds", type=_at_least(1, int), help="use only the first N seeds of the sweep")
    ap.add_argument("--dry-run", action="store_true", help="expand and list the points, run nothing")
    ap.add_argument("--plot-only", action="store_true", help="draw the pictures and write envelope.md from the results, run nothing")
    ap.add_argument("--no-plots", action="store_true", help="do not draw the pictures at the end")
    ap.add_argument("-q", "--quiet", action="store_true", help="no line per point")
    ex = ap.add_argument_group("executors (default: a local cluster on all cores)")
    ex.add_argument("-j", "--workers", type=_at_least(1, int), help="local worker processes (default: all cores)")
    ex.add_argument("--dashboard", nargs="?", const="127.0.0.1:8787", metavar="ADDRESS",
                    help="local cluster: serve Dask's dashboard (default address %(const)s); none without it")
    ex.add_argument("--scheduler", help="an existing Dask scheduler, tcp://HOST:8786")
    ex.add_argument("--slurm", action="store_true", help="workers as Slurm jobs (dask-jobqueue SLURMCluster)")
    ex.add_argument("--partition", help="Slurm partition")
    ex.add_argument("--cores", type=_at_least(1, int), default=1, help="Slurm: cores per job (one worker thread each; default 1)")
    ex.add_argument("--memory", default="2GB", help="Slurm: memory per job (default 2GB)")
    ex.add_argument("--walltime", default="01:00:00", help="Slurm: walltime per job (default 01:00:00)")
    ex.add_argument("--jobs", type=_at_least(1, int), default=1, help="Slurm: jobs to submit (default 1)")
    ex.add_argument("--interface", help="Slurm: network interface for the scheduler and workers (e.g. lo, ib0)")
    ex.add_argument("--slurm-log-dir", help="Slurm: folder for the jobs' output files")
    a = ap.parse_args(argv)

    executors = [o for o, given in (("--workers", a.workers), ("--scheduler", a.scheduler), ("--slurm", a.slurm))
                 if given]
    if len(executors) > 1:
        ap.error(f"give at most one of --workers, --scheduler, --slurm (got {', '.join(executors)})")
    if a.dashboard and (a.scheduler or a.slurm):
        ap.error("--dashboard is for the local cluster (an existing scheduler or Slurm's has its own)")
    slurm_only = [o for o, v in (("--partition", a.partition), ("--interface", a.interface),
                                 ("--slurm-log-dir", a.slurm_log_dir), ("--cores", a.cores != 1),
                                 ("--memory", a.memory != "2GB"), ("--walltime", a.walltime != "01:00:00"),
                                 ("--jobs", a.jobs != 1)) if v]
    if slurm_only and not a.slurm:
        ap.error(f"{', '.join(slurm_only)}: Slurm options, given without --slurm")
    if a.dry_run and a.plot_only:
        ap.error("give --dry-run or --plot-only, not both")
    if 1 in closed_streams and a.dry_run:
        log("rlg-sweep: --dry-run: stdout is closed (started with >&-): nowhere to list the points")
        return 2
    interrupt.install()
    rlg_point = Path(a.rlg_point).resolve()
    if not rlg_point.is_file():
        log(f"rlg-sweep: {rlg_point}: no rlg-point there (build it: cmake --build --preset release --target rlg-point, "
            "or give --rlg-point)")
        return 2
    try:
        sweep = sweepfile.load(a.sweep)
        if a.duration is not None:
            sweep.duration_s = a.duration
        if a.seeds is not None:
            if sweep.seeds is None:
                log("rlg-sweep: --seeds: the sweep file has no seeds list")
                return 2
            if a.seeds > len(sweep.seeds):
                log(f"rlg-sweep: --seeds {a.seeds}: the sweep file has {len(sweep.seeds)} seeds")
                return 2
            sweep.seeds = sweep.seeds[: a.seeds]
        points = sweepfile.expand(sweep, str(rlg_point))
    except sweepfile.SweepError as e:
        log(f"rlg-sweep: invalid sweep: {e}")
        return 2
    except KeyboardInterrupt:
        log(f"rlg-sweep: interrupted by {interrupt.text()} before any point ran: nothing written")
        return 130
    out = Path(a.out) if a.out else Path("out/sweep") / sweep.name
    if not a.dry_run:
        outputs = [("--out", out / "results.parquet"), ("--out", out / "results.csv"), ("--out", out / "envelope.md")]
        outputs += [("--out", out / "plots" / f"{s.name}.png") for s in sweep.slices]
        inputs = [("the sweep file", Path(a.sweep))]
        if sweep.base.endswith(".json"):
            inputs.append(("its base", Path(sweep.base)))
        try:
            check_run_files(inputs, outputs)
            # Before any point runs: a folder the table cannot be written to would cost the points for nothing.
            prepare_folder(out, "rlg-sweep")
            if not a.no_plots:
                prepare_folder(out / "plots", "rlg-sweep")
        except UsageError as e:
            log(f"rlg-sweep: {e}")
            return 2
        except OSError as e:
            log(f"rlg-sweep: {e.filename or out}: cannot write the results there: {e.strerror or e}; nothing run")
            return 1
    try:
        results = Results(out).load()
    except RuntimeError as e:
        log(f"rlg-sweep: {e}")
        return 1
    pending = [p for p in points if p.key not in results]
    log(f"rlg-sweep: {sweep.name}: {len(points)} points ({len(sweep.slices)} slices x {len(sweep.seeds or [0])} "
        f"seed(s), {sweep.duration_s:g} s each), {len(points) - len(pending)} already in {results.parquet}, "
        f"{len(pending)} to run")
    if a.dry_run:
        listing = "".join(f"{p.key}  {'/'.join(p.slices)}: {_coord_text(p)}, seed {p.point['seed']}"
                          f"{'  (done)' if p.key in results else ''}\n" for p in points)
        return 0 if write_data(listing, "rlg-sweep") else 1
    failed = []
    if pending and not a.plot_only:
        from .executors import ExecutorOptions, client_for

        opt = ExecutorOptions(scheduler=a.scheduler, workers=a.workers, dashboard=a.dashboard, slurm=a.slurm,
                              slurm_partition=a.partition, slurm_cores=a.cores, slurm_memory=a.memory,
                              slurm_walltime=a.walltime, slurm_jobs=a.jobs, slurm_interface=a.interface,
                              slurm_log_dir=a.slurm_log_dir)
        t0 = time.monotonic()
        try:
            with client_for(opt, log) as client:
                done, failed = run_points(client, pending, rlg_point, results, sweep.name, a.quiet)
        except KeyboardInterrupt:
            log(f"rlg-sweep: interrupted by {interrupt.text()}; {results.parquet} holds every finished row "
                f"({results.on_disk}), run again to resume")
            return 130
        except OSError as e:
            if e.filename and Path(e.filename).parent in (out, out / "plots"):
                log(f"rlg-sweep: {e.filename}: cannot write: {e.strerror or e}; {results.on_disk} rows in "
                    f"{results.parquet}, run again to resume")
                return 1
            where = a.scheduler or ("Slurm" if a.slurm else "the local cluster")
            log(f"rlg-sweep: {where}: {type(e).__name__}: {e}; {results.on_disk} rows in {results.parquet}, "
                "run again to resume")
            return 1
        except (TimeoutError, RuntimeError) as e:
            where = a.scheduler or ("Slurm" if a.slurm else "the local cluster")
            log(f"rlg-sweep: {where}: {type(e).__name__}: {e}; {results.on_disk} rows in {results.parquet}, "
                "run again to resume")
            return 1
        log(f"rlg-sweep: {done} points in {_fmt_s(time.monotonic() - t0)}, {len(failed)} failed"
            + (f"; wrote {results.parquet} and {results.csv}" if done else ""))
    try:
        if results.rows:
            from . import envelope

            path = envelope.write(sweep, points, results.rows, out / "envelope.md")
            log(f"rlg-sweep: the envelope, cell by cell: {path}")
        if not a.no_plots:
            from . import plots

            written = plots.draw(sweep, points, results.rows, out / "plots")
            if written:
                log(f"rlg-sweep: pictures in {out / 'plots'}: {', '.join(p.name for p in written)}")
    except KeyboardInterrupt:
        log(f"rlg-sweep: interrupted by {interrupt.text()} while drawing; the table is whole, the envelope and the "
            "pictures finished before it are in place")
        return 130
    except OSError as e:
        log(f"rlg-sweep: {e.filename or out}: cannot write it: {e.strerror or e}")
        return 1
    return 1 if failed else 0
