"""The envelope a sweep shows, in a table a person can diff after a change
(envelope.md beside the pictures): for every cell of every slice (seeds
taken together) whether the compensated ARW is at the truth floor, whether
the calibration is within 1 % of the true lock-in, and whether the firmware
flagged its records; and the cells where none of that holds but the records
are unflagged (wrong numbers without a flag, the one outcome a user cannot
see for himself).

Criteria, per cell, over its seeds:
  at the floor   every seed's ARW after / truth floor within 10 %, 0.90 to
                 1.10 (measured: the IEEE 952 fit found a white-noise term in
                 every seed). Far below 1 is as wrong as above: the output
                 then misses the noise the gyro was given (a gyro in
                 dynamic lock-in, its output frozen between zones)
  calibrated     every seed's |lock-in error| <= 1 %
  within stats   every seed's |lock-in error| <= 3 of its own standard
                 errors (rlg-calib's, from a and b's covariance): a cell that
                 misses 1 % but is within its statistics needs a longer
                 calibration, not a better estimator; one beyond them is a
                 bias of the method
  flagged        every record of every seed carries a status bit
"""
from __future__ import annotations

import math
from pathlib import Path

import interrupt
from output_file import write_whole

FLOOR_RATIO_LOW = 0.90
FLOOR_RATIO_HIGH = 1.10
CALIBRATION_PERCENT = 1.0
CALIBRATION_SIGMAS = 3.0



def _val(r, col):
    v = r.get(col)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    return v


def classify(rows):
    """One cell's verdict from its rows (one per seed)."""
    ratios = [_val(r, "after_over_floor") for r in rows]
    errs = [_val(r, "lockin_error_percent") for r in rows]
    ses = [_val(r, "lockin_se_percent") for r in rows]
    # |error| / standard error per seed (None where either is missing: rows of an older rlg-point)
    zs = [abs(e) / se if e is not None and se is not None and se > 0 else None for e, se in zip(errs, ses)]
    recs = sum(int(r.get("records") or 0) for r in rows)
    unflagged = sum(int(r.get("records_unflagged") or 0) for r in rows)
    at_floor = all(v is not None and FLOOR_RATIO_LOW <= v <= FLOOR_RATIO_HIGH for v in ratios)
    calibrated = all(v is not None and abs(v) <= CALIBRATION_PERCENT for v in errs)
    within_stats = all(z is not None and z <= CALIBRATION_SIGMAS for z in zs)
    fz = [z for z in zs if z is not None]
    flagged = recs > 0 and unflagged == 0
    bits = sorted({c[len("flag_"):] for r in rows for c in r if c.startswith("flag_") and (r.get(c) or 0) > 0})
    fin = [v for v in ratios if v is not None]
    ferr = [abs(v) for v in errs if v is not None]
    imp = [v for v in (_val(r, "improvement") for r in rows) if v is not None]
    return {
        "seeds": len(rows),
        "improvement": sum(imp) / len(imp) if imp else None,
        "after_over_floor_min": min(fin) if fin else None,
        "after_over_floor_max": max(fin) if fin else None,
        "after_over_floor_measured": len(fin),
        "lockin_error_abs_max": max(ferr) if ferr else None,
        "lockin_error_sigmas_max": max(fz) if fz else None,
        "within_stats": within_stats,
        "records": recs,
        "flagged_fraction": (recs - unflagged) / recs if recs else None,
        "flags": bits,
        "at_floor": at_floor,
        "calibrated": calibrated,
        "flagged": flagged,
        # Neither good nor flagged: unflagged records whose compensation misses the floor.
        # (A seed the fit could not measure counts as neither; one measured seed off the floor is enough.)
        "unflagged_off_floor": (not flagged) and unflagged > 0
        and any(not (FLOOR_RATIO_LOW <= v <= FLOOR_RATIO_HIGH) for v in fin),
    }


def _fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def _span(lo, hi):
    if lo is None:
        return "n/a"
    return f"{lo:.3f}" if f"{lo:.3f}" == f"{hi:.3f}" else f"{lo:.3f}-{hi:.3f}"


def _axis_text(v):
    if isinstance(v, float):
        return f"{v:.3g}" if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-2) else f"{v:g}"
    return str(v)


def table(sweep, points, rows):
    """[(slice, [(coords, verdict)])] in the sweep's order of axes and values."""
    out = []
    for s in sweep.slices:
        names = [a.name for a in s.axes]
        cells = {}
        for p in points:
            if s.name in p.slices and p.key in rows:
                cells.setdefault(tuple(p.coords.get(n) for n in names), []).append(rows[p.key])
        order = []

        def walk(i, prefix):
            if i == len(s.axes):
                if tuple(prefix) in cells:
                    order.append(tuple(prefix))
                return
            for v in s.axes[i].values:
                walk(i + 1, prefix + [v])

        walk(0, [])
        out.append((s, [(k, classify(cells[k])) for k in order]))
    return out


def render(sweep, points, rows):
    lines = [f"# Envelope of sweep {sweep.name}", "",
             f"{len(sweep.seeds or [0])} seed(s), {sweep.duration_s:g} s per point; per cell over its seeds: "
             f"at the floor = ARW after / truth floor {FLOOR_RATIO_LOW:.2f} to {FLOOR_RATIO_HIGH:.2f} in every seed; calibrated = "
             f"|lock-in error| <= {CALIBRATION_PERCENT:g} % in every seed; within its statistics = |lock-in error| <= "
             f"{CALIBRATION_SIGMAS:g} standard errors of that seed's calibration in every seed; flagged = every record carries "
             "a status bit; UNFLAGGED OFF FLOOR = unflagged records whose ARW after misses the floor (either way).", ""]
    for s, cells in table(sweep, points, rows):
        names = [a.label or a.name for a in s.axes]
        n = len(cells)
        good = sum(c["at_floor"] for _, c in cells)
        cal = sum(c["calibrated"] for _, c in cells)
        stats = sum(c["within_stats"] for _, c in cells)
        missed = [c for _, c in cells if not c["flagged"] and not c["calibrated"]]
        missed_in_stats = sum(c["within_stats"] for c in missed)
        flg = sum(c["flagged"] for _, c in cells)
        bad = sum(c["unflagged_off_floor"] for _, c in cells)
        if not cells:
            lines += [f"## Slice {s.name}", "", "No rows of this slice in the results (not run yet).", ""]
            continue
        lines += [f"## Slice {s.name}", "",
                  f"{n} cells: at the floor {good}, calibrated within {CALIBRATION_PERCENT:g} % {cal}, "
                  f"within {CALIBRATION_SIGMAS:g} standard errors {stats}, flagged {flg}, unflagged off the floor {bad}. "
                  f"Of the {len(missed)} unflagged cells that miss {CALIBRATION_PERCENT:g} %, {missed_in_stats} are within "
                  f"their statistics and {len(missed) - missed_in_stats} are not.", "",
                  "| " + " | ".join(names) + " | improvement | after/floor, range | lock-in error, max abs. % "
                  "| max abs. / standard error | records flagged | flags | verdict |",
                  "|" + "---|" * (len(names) + 7)]
        for k, c in cells:
            verdict = []
            if c["flagged"]:
                verdict.append("flagged")
            else:
                if c["at_floor"]:
                    verdict.append("at the floor")
                if c["calibrated"]:
                    verdict.append("calibrated")
                elif c["within_stats"]:
                    verdict.append("calibration within its statistics")
                elif c["lockin_error_sigmas_max"] is not None:
                    verdict.append("calibration off its statistics")
                if c["unflagged_off_floor"]:
                    verdict.append("UNFLAGGED OFF FLOOR")
                if not verdict:
                    verdict.append("-")
            ff = c["flagged_fraction"]
            lines.append("| " + " | ".join(_axis_text(v) for v in k) +
                         f" | {_fmt(c['improvement'], '.2f')} | {_span(c['after_over_floor_min'], c['after_over_floor_max'])}"
                         f"{'' if c['after_over_floor_measured'] == c['seeds'] else ' (' + str(c['after_over_floor_measured']) + '/' + str(c['seeds']) + ' measured)'}"
                         f" | {_fmt(c['lockin_error_abs_max'], '.2f')} | {_fmt(c['lockin_error_sigmas_max'], '.1f')}"
                         f" | {_fmt(None if ff is None else 100 * ff, '.1f')} %"
                         f" | {' '.join(c['flags']) or '-'} | {', '.join(verdict)} |")
        lines.append("")
    return "\n".join(lines)


def write(sweep, points, rows, path: Path):
    """envelope.md, whole or not at all (output_file.write_whole, as the results table)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = render(sweep, points, rows)
    with interrupt.held():
        write_whole(path, lambda p: Path(p).write_text(text, encoding="utf-8"), "rlg-sweep")
    return path
