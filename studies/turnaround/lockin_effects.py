#!/usr/bin/env python3
"""What the lock-in does to the turnaround estimators, on noise-free windows.

  lockin_effects.py CLEAN_DIR [--json FILE]

CLEAN_DIR holds runs of the paper gyro without ADC input noise (14-bit
quantisation only) at lock-in 0, 109 and 300 deg/h:
  for L in 0 109 300; do fw_turnaround_study --variant paper --model angle -d 6 \\
     --dump CLEAN_DIR/L$L --dump-seconds 6 --set readout.ch1.noise_v_rms=0 \\
     --set readout.ch2.noise_v_rms=0 --set lockin.rate_deg_per_h=$L; done
Measured, with the true dither frequency (so nothing else moves):
  1. first order: the crossing's own step is odd about t0; a window centred
     delta samples off t0 lets it into the even coefficients. Dither-free
     phase error (sd without the alternating part) against delta, for the
     harmonic model at +-160 and +-340 us, and for the degree-6 fit;
  2. central exclusion: the same with |n| <= k left out;
  3. second order: the alternating error (maxima minus minima, half) against
     W_L^2 and the theory (theory.pulling_kappa);
  4. the output instants' own lock-in term (the floor of issue 11's R):
     G's error over all 1-s windows against R and against R'.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study  # noqa: E402
import theory  # noqa: E402
from turnaround_lib import COUNT_PER_RAD, float_phases, harmonic, load, poly6, truth_free_rad, wrap  # noqa: E402


def split(e, d):
    mx, mn = e[d < 0].mean(), e[d > 0].mean()
    return 0.5 * (mx - mn), float(np.sqrt(np.mean(np.r_[e[d < 0] - mx, e[d > 0] - mn] ** 2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("clean")
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    out = {}
    for L in (0, 109, 300):
        path = os.path.join(a.clean, f"L{L}", "paper_angle")
        run = load(path)
        fs, wd = run.fs, run.wd
        c = run.cross[run.hdr["index"]]
        ok = np.isfinite(c["truth_time_s"]) & (c["truth_time_s"] > 1.0)
        d = c["truth_direction"][ok]
        rel, cabs = float_phases(run)
        D = rel.shape[1] // 2
        # the window centre nearest the truth's zero-rate instant, then moved by delta
        k_true = np.round(c["truth_time_s"] * fs - run.hdr["centre"]).astype(np.int64)
        k_true = np.where(ok, k_true, 0)
        res = dict(shift={}, exclude={}, lockin_deg_h=L)
        for name, Tus in (("H160", 160), ("H340", 340), ("poly6", 160)):
            T = int(round(Tus * 1e-6 * fs))
            for delta in (0, 1, 2, 5, 10):
                k = np.clip(k_true + delta, -(D - T - 2), D - T - 2)
                win, ca = study.windows_at(rel, cabs, k, T)
                tc = (run.hdr["centre"] + k) / fs
                if name == "poly6":
                    coef, tau, dd, val = poly6(win, T, 2)
                    free = ca + val + dd / (wd / fs) ** 2
                    tc = (run.hdr["centre"] + k + tau) / fs
                else:
                    est = harmonic(win, T, wd / fs, 1)
                    free = ca + est.free_rel
                e = wrap(free - truth_free_rad(run, c, tc))[ok] * COUNT_PER_RAD
                alt, sd = split(e, d)
                res["shift"][f"{name} delta {delta}"] = dict(alt=alt, sd_wo_alt=sd)
        T = int(round(340e-6 * fs))
        S = np.sqrt(2 * np.pi / 2.1e9) * fs
        for kx in (0, int(S / 2), int(S), int(2 * S)):
            for delta in (0, 2, 5):
                k = np.clip(k_true + delta, -(D - T - 2), D - T - 2)
                win, ca = study.windows_at(rel, cabs, k, T)
                est = harmonic(win, T, wd / fs, 1, exclude=kx)
                e = wrap(ca + est.free_rel - truth_free_rad(run, c, (run.hdr["centre"] + k) / fs))[ok] * COUNT_PER_RAD
                alt, sd = split(e, d)
                n, Lw = theory.grid_weights(T, wd / fs, 1, kx)
                res["exclude"][f"exclude {kx} delta {delta}"] = dict(alt=alt, sd_wo_alt=sd,
                                                                      white_gain=float(np.sqrt(np.sum(Lw * Lw))))
        wl = float(run.meta["lockin_beat_rad_per_s"])
        for name, Tus in (("H160", 160), ("H340", 340)):
            T = int(round(Tus * 1e-6 * fs))
            kap = theory.pulling_kappa(*theory.grid_weights(T, wd / fs, 1, 0), fs, 2.1e9, wd, T)
            res[f"theory alt {name}"] = float(-kap * wl**2 * COUNT_PER_RAD)  # maxima (psi'' < 0) minus minima, half
        # 4. the instants' floor: G with the true turnarounds (float H340, true w)
        k = np.clip(k_true, -(D - T - 2), D - T - 2)
        win, ca = study.windows_at(rel, cabs, k, T)
        est = harmonic(win, T, wd / fs, 1)
        t_sync = (run.hdr["centre"] + k).astype(np.float64)
        g = study.g_error_for(run, t_sync, (ca + est.free_rel) * 4 / (2 * np.pi), c["p1_q16"] / 65536.0,
                              c["p2_q16"] / 65536.0)
        res["G_vs_R_all"], res["G_vs_Rp_all"], res["G_vs_R_1hz"] = g["g_all"], g["gp_all"], g["g_1hz"]
        out[f"L{L}"] = res
        print(f"== lock-in {L} deg/h (W_L {wl:.1f} rad/s)")
        for kname, v in res["shift"].items():
            print(f"  {kname:18s} alternating {v['alt']:+.2e}  sd without it {v['sd_wo_alt']:.2e} count")
        for kname, v in res["exclude"].items():
            print(f"  {kname:18s} alternating {v['alt']:+.2e}  sd without it {v['sd_wo_alt']:.2e} count "
                  f"(white-noise gain {v['white_gain']:.3f})")
        print(f"  theory alternating: H160 {res['theory alt H160']:+.2e}, H340 {res['theory alt H340']:+.2e} count")
        print(f"  G over all 1-s windows with H340 (true w): against R {res['G_vs_R_all']:.2e}, against R' "
              f"{res['G_vs_Rp_all']:.2e} count (1 record/s: {res['G_vs_R_1hz']:.2e})")
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
