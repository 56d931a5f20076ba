#!/usr/bin/env python3
"""The fixed-point emulation (fixed_point.py) against the float prototype on the same windows.

  compare_fixed.py RUN_DIR [RUN_DIR...] [--json FILE]

For every dumped turnaround: the float prototype (float front-end correction
and atan2, turnaround_lib.harmonic on the same decimated grid and centre, the
same w) and the integer design (the firmware's binary-angle phases, int64
fold and projections, the double 2x2 solve). Prints the differences of the
dither-free phase (count), psi'' (relative) and the vertex (samples), and each
one's error against the truth, so the arithmetic's share can be read against
the estimator's and the targets.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fixed_point as fx  # noqa: E402
import study  # noqa: E402
from turnaround_lib import (COUNT_PER_RAD, TWO_PI, anchored_phase_q32, count_at, float_phases, harmonic, load,  # noqa: E402
                            truth_free_rad, wrap)


def compare(path):
    run = load(path)
    fs = run.fs
    T, s = fx.design_params(fs)
    tb = fx.make_tables(T, s)
    idx = run.hdr["index"]
    c = run.cross[idx]
    ok = np.isfinite(c["truth_time_s"]) & (c["truth_time_s"] > 1.0)
    D = run.win.shape[1] // 2
    centre = study.refined_trigger_centre(run)
    k = np.clip(centre - run.hdr["centre"], -(D - T - 2), D - T - 2)
    # w: the half period in force (the firmware's own, Q.16), as the firmware would hand it over
    w = np.pi / (run.hdr["half_period_q16"] / 65536.0)

    # integer design: the firmware's phases of every s-th sample around the centre
    cols = D + k[:, None] + np.arange(-T, T + 1, s)[None, :]
    bam = run.win["bam"][np.arange(len(k))[:, None], cols].astype(np.int64)
    rel24, maxstep = fx.unwrap_q24(bam, tb.J)
    P, O = fx.projections(rel24, tb)
    alpha, B, n0, dd, ph0, g1 = fx.solve(P, O, tb, w)
    centre_q32 = anchored_phase_q32(count_at(run, k), bam[:, tb.J])
    free_fx = centre_q32 / 2.0**32 + alpha - B  # fringes

    # float prototype on the same grid
    rel, cabs = float_phases(run)
    win, ca = study.windows_at(rel, cabs, k, T)
    est = harmonic(win, T, w, s)
    free_fl = (ca + est.free_rel) / TWO_PI  # fringes

    t_sync = (run.hdr["centre"] + k) / fs
    e_fx = wrap((free_fx * TWO_PI) - truth_free_rad(run, c, t_sync)) * COUNT_PER_RAD
    e_fl = wrap((free_fl * TWO_PI) - truth_free_rad(run, c, t_sync)) * COUNT_PER_RAD
    diff = (free_fx - free_fl) * 4  # counts
    diff -= np.round(diff / 4) * 4  # the anchoring may pick a turn differently only if broken
    out = dict(run=os.path.basename(path), T=T, stride=s, points=2 * tb.J + 1,
               free_diff_counts_rms=float(np.sqrt(np.mean(diff[ok] ** 2))),
               free_diff_counts_max=float(np.max(np.abs(diff[ok]))),
               psi_dd_rel_diff_rms=float(np.sqrt(np.mean((dd[ok] / est.psi_dd[ok] - 1) ** 2))),
               vertex_diff_samples_max=float(np.max(np.abs(n0[ok] - est.tau0[ok]))),
               err_fixed_sd_counts=float(np.std(e_fx[ok])), err_float_sd_counts=float(np.std(e_fl[ok])),
               max_step_rad=float(np.max(maxstep) / 2.0**32 * TWO_PI))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    res = []
    for p in a.runs:
        r = compare(p)
        res.append(r)
        print(f"{r['run']:28s} T {r['T']} s {r['stride']} ({r['points']} points): dither-free fixed - float "
              f"{r['free_diff_counts_rms']:.2e} rms / {r['free_diff_counts_max']:.2e} max count; psi'' "
              f"{r['psi_dd_rel_diff_rms']:.1e} rel; vertex {r['vertex_diff_samples_max']:.1e} samples max; "
              f"error vs truth: fixed {r['err_fixed_sd_counts']:.3e}, float {r['err_float_sd_counts']:.3e} count sd; "
              f"largest step between points {r['max_step_rad']:.2f} rad")
    if a.json:
        json.dump(res, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
