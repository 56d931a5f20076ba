#!/usr/bin/env python3
"""Turnaround estimators on the firmware's own windows, against the truth.

  study.py DUMPS_DIR [--runs NAME,...] [--out results.json] [--md results.md] [--quick]

DUMPS_DIR holds the runs fw_turnaround_study --dump wrote (<variant>_<model>/).
For every run and every estimator below: psi'' relative error rms, t0 error,
the dither-free phase error per turnaround (sd; its alternating part, the mean
difference between phase maxima and minima, half of it; and the sd without
it), and G's error per record over all 1-s windows of 10-ms records inside
the dumped span (and the 1 record/s subset), rebuilt with the firmware's sync
low-pass (linear interpolation of the turnaround samples, the accumulators
holding half of each crossing's P terms at its sample).

Estimators (float, except where noted):
  fw            the firmware's own CrossingResult (degree-6 polynomial, +-160 us, stride 2)
  poly6         the same algorithm in float on the dumped windows (a check)
  H<T>s<k>      the harmonic model c0 + c1 n + B cos(w n) + D sin(w n), n = -T..T us
                in steps of k samples, centred on the refined trigger centre
                (the extreme count's run midpoint on every sample), re-centred
                once when the vertex is more than 1.5 samples away; w from the
                half period measured on its own t0 with a gain-1/1024 IIR
                (gear-shifted from 1/2 at start-up); sync sample: the centre
                sample with c0, the dither-free phase there
  ...-wfw       the same with the firmware's half period (gain 1/32)
  ...-wtrue     the same with the true dither frequency
  ...-pull      plus the second-order lock-in correction (theory.pulling_kappa with W_L, psi'')
  ...-x<k>      central samples |n| <= k excluded
  ...-gls       generalised least squares for white + random-walk phase noise (theory)
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import theory  # noqa: E402
from turnaround_lib import (COUNT_PER_RAD, TWO_PI, float_phases, harmonic, load, poly6, rebuild_records,  # noqa: E402
                            g_error_windows, rms, truth_free_rad, wrap)


# ---------------------------------------------------------------- centring

def refined_trigger_centre(run):
    """The extreme count's run midpoint on every sample (the firmware's trigger
    runs on every 4th sample; its extreme run refined on the ring's counts).
    The count comes from the sign codes against the front end's thresholds,
    as updown_counter does. Returns the centre as an absolute sample index."""
    h, s = run.hdr, run.win
    thr1 = ((h["off1_q8"] + 128) >> 8)[:, None]
    thr2 = ((h["off2_q8"] + 128) >> 8)[:, None]
    code = ((s["ch1"] < thr1).astype(np.int64) << 1) | (s["ch2"] < thr2).astype(np.int64)
    quad = np.array([0, 1, 3, 2])[code]
    dq = np.diff(quad, axis=1) % 4
    step = np.where(dq == 1, 1, np.where(dq == 3, -1, 0))
    cnt = np.concatenate([np.zeros((len(h), 1), np.int64), np.cumsum(step, axis=1)], axis=1)
    D = s.shape[1] // 2
    near = np.abs(np.arange(-D, D + 1)) < min(300, D)
    direction = run.cross["direction"][h["index"]]
    cc = cnt * (-direction[:, None])
    cc = np.where(near[None, :], cc, np.iinfo(np.int64).min)
    mx = cc.max(axis=1)
    hit = cc == mx[:, None]
    first = np.argmax(hit, axis=1)
    last = hit.shape[1] - 1 - np.argmax(hit[:, ::-1], axis=1)
    off = (first + last) // 2 - D  # floor of the midpoint, as the trigger's integer halving
    return h["centre"] + off


def windows_at(rel, cabs, k, T):
    """Phases relative to sample D + k of each window (D the dump centre), n = -T..T."""
    nc, width = rel.shape
    D = width // 2
    k = np.asarray(k, dtype=np.int64)
    idx = D + k[:, None] + np.arange(-T, T + 1)[None, :]
    rows = np.arange(nc)[:, None]
    ref = rel[np.arange(nc), D + k]
    return rel[rows, idx] - ref[:, None], cabs + ref


# ---------------------------------------------------------------- half period

def half_period_iir(t0, h_start, gain_min=1.0 / 1024):
    """The half period in force for each crossing (before its own update):
    h += (half - h) * g, half = (t0_k - t0_{k-2}) / 2, g = max(1/(m+2), gain_min)
    over the m-th update (a running mean at first, then the IIR)."""
    out = np.empty(len(t0))
    h = h_start
    m = 0
    for k in range(len(t0)):
        out[k] = h
        if k >= 2:
            half = 0.5 * (t0[k] - t0[k - 2])
            if 0.5 * h_start < half < 2 * h_start:
                g = max(1.0 / (m + 2), gain_min)
                h += (half - h) * g
                m += 1
    return out


# ---------------------------------------------------------------- evaluation

def evaluate(run, name, t_sync, free_abs, t0, psi_dd_s, phase_t0, ok, extra=None):
    """Metrics of one estimator. t_sync, t0 in samples (absolute); free_abs,
    phase_t0 in rad (absolute); psi_dd_s in rad/sample^2."""
    fs = run.fs
    idx = run.hdr["index"]
    c = run.cross[idx]
    e_free = wrap(free_abs - truth_free_rad(run, c, t_sync / fs)) * COUNT_PER_RAD
    e = e_free[ok]
    d = c["truth_direction"][ok]
    mx, mn = e[d < 0].mean(), e[d > 0].mean()
    alt = 0.5 * (mx - mn)
    wo = np.sqrt(np.mean(np.r_[e[d < 0] - mx, e[d > 0] - mn] ** 2))
    dd_rel = psi_dd_s[ok] * fs * fs / c["truth_psi_dd"][ok] - 1
    t0e = t0[ok] - c["truth_time_s"][ok] * fs
    # P terms from the estimate (the firmware's eq. 5 form) and G over the dumped span
    S = np.sqrt(TWO_PI / np.abs(psi_dd_s))
    sh, ch = np.sin(phase_t0), np.cos(phase_t0)
    dirn = np.where(psi_dd_s < 0, -1, 1)
    p1 = np.where(dirn < 0, S * sh, S * ch)
    p2 = np.where(dirn < 0, S * ch, -S * sh)
    g = g_error_for(run, t_sync, free_abs * 4 / TWO_PI, p1, p2)
    res = dict(estimator=name, turnarounds=int(ok.sum()), psi_dd_rel_rms=rms(dd_rel), t0_mean=float(t0e.mean()),
               t0_sd=float(t0e.std()), df_sd=float(e.std()), df_alt=float(alt), df_sd_wo_alt=float(wo),
               **g)
    if extra:
        res.update(extra)
    return res


def instant_function(run, t0, phase_t0, psi_dd_s):
    """ends -> (Q1, Q2): each instant's lock-in term from the nearest turnaround
    (its t0, psi_H1 there, psi'') and the firmware's phase and rate at the instant."""
    from turnaround_lib import instant_phase_rate, instant_terms
    if not os.path.exists(os.path.join(run.path, "instants.bin")):
        return None
    ti, psi_i, W_i, _ = instant_phase_rate(run)
    order = np.argsort(t0)
    t0s, ph, dd = t0[order], phase_t0[order], psi_dd_s[order]

    def f(ends):
        pos = np.searchsorted(ti, ends)
        pos = np.clip(pos, 0, len(ti) - 1)
        good = ti[pos] == ends
        k = np.clip(np.searchsorted(t0s, ends), 1, len(t0s) - 1)
        near = np.where(np.abs(ends - t0s[k - 1]) < np.abs(ends - t0s[k]), k - 1, k)
        Q1, Q2 = instant_terms(ends.astype(np.float64), t0s[near], ph[near], dd[near], psi_i[pos], W_i[pos])
        return np.where(good, Q1, np.nan), np.where(good, Q2, np.nan)
    return f


def g_error_for(run, t_sync, free_counts, p1, p2, inst=None):
    """G's error over the 1-s windows inside the dumped span, rebuilding X, Y, Z
    from per-turnaround values. inst: optional function (ends) -> (Q1, Q2), the
    instants' lock-in terms added to the accumulators."""
    fs = run.fs
    P = int(run.meta["record_period_samples"])
    rec = run.records
    ends = rec["end_sample"]
    lo = t_sync[0] + 0.5 * fs
    hi = t_sync[-1] - 0.05 * fs
    sel = np.where((ends >= lo) & (ends <= hi))[0]
    if len(sel) < 2 * int(fs / P):
        return dict(g_all=float("nan"), g_1hz=float("nan"), gp_all=float("nan"), gp_1hz=float("nan"),
                    gp_odd=float("nan"), g_odd=float("nan"), x_all=float("nan"), windows=0, records_1hz=0)
    order = np.argsort(t_sync)
    dX, dY, dZ = rebuild_records(run, t_sync[order] * 65536.0, free_counts[order], p1[order], p2[order], ends[sel])
    o = g_error_windows(run, dX, dY, dZ, sel, Q=None if inst is None else inst(ends[sel]))
    return dict(g_all=rms(o["g"]), g_1hz=rms(o["g_1hz"]), gp_all=rms(o["gp"]), gp_1hz=rms(o["gp_1hz"]),
                gp_odd=rms(o["gp_odd"]), g_odd=rms(o["g_odd"]), x_all=rms(o["x"]), windows=int(len(o["g"])),
                records_1hz=int(len(o["g_1hz"])))


FULL_GRID = ("paper_angle", "fs1MHz_angle", "paper_noisy_angle", "target12_angle")


def run_study(path, quick=False):
    run = load(path)
    fs = run.fs
    meta = run.meta
    sc = meta["scenario"]
    idx = run.hdr["index"]
    c = run.cross[idx]
    ok = np.isfinite(c["truth_time_s"]) & (c["truth_time_s"] > 1.0)
    rel, cabs = float_phases(run)
    D = rel.shape[1] // 2
    wd = run.wd
    H_true = fs / (2 * float(meta["dither_frequency_hz"]))
    WL = float(meta["lockin_beat_rad_per_s"])
    s_rad = theory.phase_noise_rad(sc)
    Dn = float(meta["intrinsic_beat_rad_per_rt_s"]) ** 2
    out = dict(run=os.path.basename(path), fs=fs, phase_noise_rad=s_rad, diffusion_rad2_per_s=Dn, results=[])

    # --- the firmware itself, and its rebuild check
    t0_fw = c["t0_q16"] / 65536.0
    free_fw = c["dither_free_q32"] / 2.0**32 * TWO_PI
    W = int(meta["fw_half_width"])
    dd_fw = TWO_PI * (c["curvature_q24"] / 2.0**24) / (W * W)
    ph_fw = c["phase_q32"] / 2.0**32 * TWO_PI
    r = evaluate(run, "fw", t0_fw, free_fw, t0_fw, dd_fw, ph_fw, ok)
    # the rebuild against the firmware's own records (float interpolation vs the integer one)
    rec = run.records
    sel = np.where((rec["end_sample"] >= t0_fw[0] + 0.5 * fs) & (rec["end_sample"] <= t0_fw[-1] - 0.05 * fs))[0]
    dX, dY, dZ = rebuild_records(run, c["t0_q16"], c["dither_free_q32"] / 2.0**30, c["p1_q16"] / 65536.0,
                                 c["p2_q16"] / 65536.0, rec["end_sample"][sel])
    okr = rec["ok"][sel[1:]] > 0
    r["rebuild_vs_records_x_max"] = float(np.max(np.abs(dX - rec["x_counts"][sel[1:]])[okr]))
    r["rebuild_vs_records_y_max"] = float(np.max(np.abs(dY - rec["y_samples"][sel[1:]])[okr]))
    out["results"].append(r)

    # --- the firmware's algorithm in float
    T6 = int(round(160e-6 * fs))
    coef, tau6, dd6, val6 = poly6(rel, T6, 2 if T6 >= 128 else 1)
    H_fw = run.hdr["half_period_q16"] / 65536.0
    free6 = cabs + val6 + dd6 / (np.pi / H_fw) ** 2
    out["results"].append(evaluate(run, "poly6", run.hdr["centre"] + tau6, free6, run.hdr["centre"] + tau6, dd6,
                                   cabs + val6, ok))

    # --- harmonic variants
    centre0 = refined_trigger_centre(run)
    k0 = centre0 - run.hdr["centre"]
    out["refined_centre_err_sd"] = float(np.std((centre0 - c["truth_time_s"] * fs)[ok]))

    # The zero-rate instant's offset from the dither extreme, from the alternating
    # spacing of the turnarounds: t0_k - t0_(k-1) = H +- 2 theta H / pi.
    dt = np.diff(t0_fw)
    theta_off = float(np.pi / 2 * np.median(np.abs(dt - np.median(H_fw))) / np.median(H_fw))
    out["theta_off_deg"] = np.degrees(theta_off)

    def harmonic_design(Tus, stride, wmode="iir", exclude=0, pull=False, gls=False, label=None):
        if Tus == "adaptive":
            # stay inside +-45 deg of the dither extreme, 8 us from its edge
            Tus = (np.pi / 4 - theta_off) / wd * 1e6 - 8
            Tus = min(340.0, Tus)
            label = f"Hadapt{Tus:.0f}s{stride}"
        T = int(round(Tus * 1e-6 * fs))
        T -= T % stride
        margin = D - T - 2
        if margin < 0:
            return None
        k = np.clip(k0, -margin, margin)
        win, ca = windows_at(rel, cabs, k, T)
        w_fw = np.pi / H_fw

        def fit(win_, w_):
            if gls:
                n = theory.grid(T, stride, exclude)
                C = s_rad**2 * np.eye(len(n)) + Dn / fs * theory.walk_matrix(n)
                return gls_fit(win_, T, stride, exclude, w_, C)
            return harmonic(win_, T, w_, stride, exclude)

        est = fit(win, w_fw)
        recentred = np.abs(est.tau0) > 1.5
        if recentred.any():
            k2 = np.clip(k + np.round(est.tau0).astype(np.int64), -margin, margin)
            k = np.where(recentred, k2, k)
            win, ca = windows_at(rel, cabs, k, T)
            est = fit(win, w_fw)
        t0 = run.hdr["centre"] + k + est.tau0
        if wmode == "true":
            w = np.full(len(t0), wd / fs)
        elif wmode == "fw":
            w = w_fw
        else:
            w = np.pi / half_period_iir(t0, H_fw[0])
        est = fit(win, w)
        t0 = run.hdr["centre"] + k + est.tau0
        free = ca + est.free_rel
        if pull:
            # c0 carries sign(psi'') kappa W_L^2 / |psi''|: take it out.
            kap = np.array([theory.pulling_kappa(*theory.grid_weights(T, np.pi / H_true, stride, exclude), fs,
                                                 sgn * 2.1e9, wd, T) for sgn in (+1, -1)])
            dd_si = est.psi_dd * fs * fs
            free = free - np.where(dd_si > 0, kap[0], kap[1]) * WL**2 * (2.1e9 / np.abs(dd_si))
        name = label or f"H{Tus}s{stride}" + ("" if wmode == "iir" else f"-w{wmode}") + (f"-x{exclude}" if exclude else "") + \
            ("-pull" if pull else "") + ("-gls" if gls else "")
        res = evaluate(run, name, (run.hdr["centre"] + k).astype(np.float64), free, t0, est.psi_dd,
                       ca + est.phase_t0_rel, ok, extra=dict(recentred=float(np.mean(recentred)), T_us=Tus,
                                                              stride=stride))
        n, L = theory.grid_weights(T, np.pi / H_true, stride, exclude)
        a, b = theory.turnaround_sd_counts(n, L, s_rad, Dn, fs)
        res["noise_turn_white"] = a
        res["noise_turn_walk"] = b
        res["noise_g"], res["bridge_g"] = theory.g_error_counts(np.hypot(a, b), 0.0, Dn, H_true / fs)
        return res

    # --- the recommended design in the firmware's arithmetic (numpy int64 + double solve), and
    # the C++ kernel (harmonic_crossing.cpp) on the same windows when its replay program is there
    for pull in (False, True):
        r = design_eval(run, ok, pull=pull, which="fx")
        if r is not None:
            out["results"].append(r)
    r = design_eval(run, ok, pull=True, which="cpp")
    if r is not None:
        out["results"].append(r)
    # near the dither bias: the window shrunk to stay within +-45 deg of the dither extreme
    dt0 = np.diff(t0_fw)
    Hm = np.median(run.hdr["half_period_q16"] / 65536.0)
    th = float(np.pi / 2 * np.median(np.abs(dt0 - Hm)) / Hm)
    if np.degrees(th) > 2:
        import fixed_point as fx
        T0, s0 = fx.design_params(fs)
        Ta = int(((np.pi / 4 - th) / wd - 8e-6) * fs)
        Ta = max(s0, min(T0, Ta - Ta % s0))
        r = design_eval(run, ok, pull=True, which="fx", T=Ta, s=s0)
        if r is not None:
            r["estimator"] = f"design-fx-pull-adaptive (H{Ta}s{s0})"
            out["results"].append(r)

    strides = (1, 2, 4)
    design_stride = 4
    plan = []
    if quick:
        plan = [(340, design_stride, "iir", 0, False, False), (340, design_stride, "iir", 0, True, False)]
    elif os.path.basename(path) not in FULL_GRID:
        plan = [(160, design_stride, "iir", 0, False, False), (340, 1, "iir", 0, False, False),
                (340, design_stride, "iir", 0, False, False), (340, design_stride, "fw", 0, False, False),
                (340, design_stride, "true", 0, False, False)]
        if Dn > 0:
            plan += [(340, design_stride, "iir", 0, True, True)]
        if out["theta_off_deg"] > 2:
            plan += [("adaptive", design_stride, "iir", 0, True, False), ("adaptive", 1, "iir", 0, True, False)]
    else:
        for Tus in (160, 250, 300, 340):
            for st in strides:
                plan.append((Tus, st, "iir", 0, False, False))
        plan += [(340, 1, "true", 0, False, False), (340, 1, "fw", 0, False, False),
                 (340, design_stride, "true", 0, False, False), (340, design_stride, "fw", 0, False, False),
                 (340, 1, "iir", 0, True, False), (340, design_stride, "iir", 0, True, False),
                 (340, design_stride, "iir", int(round(55e-6 * fs)), True, False)]
        if Dn > 0:
            plan += [(340, design_stride, "iir", 0, True, True)]
        if out["theta_off_deg"] > 2:
            plan += [("adaptive", design_stride, "iir", 0, True, False), ("adaptive", 1, "iir", 0, True, False)]
    for p in plan:
        r = harmonic_design(*p)
        if r is not None:
            out["results"].append(r)
    return out


# The C++ copy's replay program (removed with studies/turnaround/m4: the firmware now runs the design); where an
# old build still has it, the comparison runs, otherwise design_eval(which="cpp") gives None.
REPLAY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "release", "tests", "firmware",
                      "fw_harmonic_replay")


def design_eval(run, ok, pull=True, which="fx", T=None, s=None, theta_off=0.0):
    """The recommended estimator as the firmware would run it: the refined
    trigger centre (re-centred once when the vertex is more than 1.5 samples
    away), the half period from its own t0 (gain 1/1024, gear-shifted), the
    second-order lock-in correction with the true W_L (the calibration's in the
    firmware), the integer arithmetic. which: 'fx' numpy emulation, 'cpp' the
    C++ kernel through fw_harmonic_replay."""
    import subprocess
    import tempfile
    import fixed_point as fx
    fs = run.fs
    if T is None:
        T, s = fx.design_params(fs)
    D = run.win.shape[1] // 2
    margin = D - T - 2
    if margin < 0:
        return None
    H_fw = run.hdr["half_period_q16"].astype(np.int64)
    k = np.clip(refined_trigger_centre(run) - run.hdr["centre"], -margin, margin)
    a = fx.analyse_windows(run, T, s, k, H_fw)
    n0 = a["t0"] - a["centre"]
    rec = np.abs(n0) > 1.5
    k = np.where(rec, np.clip(k + np.round(n0).astype(np.int64), -margin, margin), k)
    a = fx.analyse_windows(run, T, s, k, H_fw)
    H = np.round(half_period_iir(a["t0"], H_fw[0] / 65536.0) * 65536.0).astype(np.int64)
    pull_q32 = 0.0
    if pull:
        wl = float(run.meta["lockin_beat_rad_per_s"])
        kap = theory.pulling_kappa(*theory.grid_weights(T, run.wd / fs, s, 0), fs, 2.1e9, run.wd, T)  # rad/(rad/s)^2
        # c0's bias is kap W_L^2 (2.1e9 / |psi''|) with the sign of psi'' (kap: for psi'' = +2.1e9 rad/s^2);
        # in fringes Q.32 x rad/sample^2, taken off with sign(psi'') / |psi''|
        pull_q32 = kap * wl**2 * (2.1e9 / fs**2) / TWO_PI * 2.0**32
    # the unwrap's prediction: the previous turnaround's |psi''|
    dd_prev = np.r_[0.0, np.abs(a["psi_dd"][:-1])]
    if which == "fx":
        a = fx.analyse_windows(run, T, s, k, H, pull_q32, dd_prev=dd_prev)
        t0, centre, free, dd, ph = a["t0"], a["centre"], a["free"], a["psi_dd"], a["phase_t0"]
    else:
        if not os.path.exists(REPLAY):
            return None
        from turnaround_lib import count_at
        plan = np.zeros(len(k), dtype=[("k", "<i4"), ("dir", "<i4"), ("count", "<i8"), ("h", "<i8"), ("pull", "<f8")])
        plan["k"] = k
        plan["dir"] = run.cross["direction"][run.hdr["index"]]
        plan["count"] = count_at(run, k)
        plan["h"] = H
        plan["pull"] = pull_q32
        with tempfile.TemporaryDirectory() as tmp:
            plan.tofile(os.path.join(tmp, "plan.bin"))
            subprocess.run([REPLAY, run.path, os.path.join(tmp, "plan.bin"), os.path.join(tmp, "out.bin"), str(T), str(s),
                            str(int(run.meta["adc_bits"]))], check=True)
            o = np.fromfile(os.path.join(tmp, "out.bin"), dtype=[
                ("t0", "<i8"), ("centre", "<i8"), ("dir", "<i4"), ("valid", "<i4"), ("dd", "<f8"), ("s", "<i8"),
                ("ph", "<i8"), ("free", "<i8"), ("p1", "<i8"), ("p2", "<i8")])
        ok = ok & (o["valid"] > 0)
        t0, centre = o["t0"] / 65536.0, o["centre"].astype(np.float64)
        free, dd, ph = o["free"] / 2.0**32, o["dd"], o["ph"] / 2.0**32
        fxa = fx.analyse_windows(run, T, s, k, H, pull_q32, dd_prev=dd_prev)
        diff = (free - fxa["free"]) * 4
        extra_cpp = dict(cpp_vs_fx_free_counts_max=float(np.max(np.abs(diff[ok]))),
                         cpp_vs_fx_t0_samples_max=float(np.max(np.abs((t0 - fxa["t0"])[ok]))))
    name = f"design-{which}" + ("-pull" if pull else "") + f" (H{T}s{s})"
    res = evaluate(run, name, centre, free * TWO_PI, t0, dd, ph * TWO_PI, ok,
                   extra=dict(recentred=float(np.mean(rec)), T_samples=int(T), stride=int(s)))
    if which == "cpp":
        res.update(extra_cpp)
    return res


def gls_fit(win, T, stride, exclude, w, C):
    """Generalised least squares of the harmonic model (per crossing w)."""
    from turnaround_lib import Estimate
    n = theory.grid(T, stride, exclude)
    y = win[:, T + n]
    Ci = np.linalg.inv(C)
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), (win.shape[0],))
    out = np.empty((win.shape[0], 4))
    # w varies a little per crossing: solve in blocks of equal rounded w
    wq = np.round(w * 1e12) / 1e12
    for wv in np.unique(wq):
        m = wq == wv
        X = theory.harmonic_design(n, wv)
        sc = np.max(np.abs(X), axis=0)
        Xs = X / sc
        Pm = np.linalg.solve(Xs.T @ Ci @ Xs, Xs.T @ Ci) / sc[:, None]
        out[m] = y[m] @ Pm.T
    c0, c1, B, Dd = out.T
    tau = (c1 + Dd * w) / (B * w * w)
    for _ in range(3):
        f = c1 - B * w * np.sin(w * tau) + Dd * w * np.cos(w * tau)
        fp = -B * w * w * np.cos(w * tau) - Dd * w * w * np.sin(w * tau)
        tau = tau - f / fp
    psi_dd = -B * w * w * np.cos(w * tau) - Dd * w * w * np.sin(w * tau)
    ph = c0 + c1 * tau + B * np.cos(w * tau) + Dd * np.sin(w * tau)
    return Estimate(c0, tau, psi_dd, ph, c1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dumps")
    ap.add_argument("--runs", default="")
    ap.add_argument("--out", default="")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    names = [n for n in a.runs.split(",") if n] or sorted(d for d in os.listdir(a.dumps)
                                                         if os.path.exists(os.path.join(a.dumps, d, "meta.json")))
    allres = []
    for n in names:
        res = run_study(os.path.join(a.dumps, n), quick=a.quick)
        allres.append(res)
        print(f"== {n}: phase noise {res['phase_noise_rad']:.2e} rad/sample, D {res['diffusion_rad2_per_s']:.2e} rad^2/s,"
              f" refined trigger centre sd {res['refined_centre_err_sd']:.2f} samples, t0 {res['theta_off_deg']:.1f} deg"
              " from the dither extreme")
        print(f"{'estimator':24s} {'psi rel':>9s} {'t0 mean':>8s} {'t0 sd':>7s} {'df sd':>9s} {'alt':>10s} {'sd-alt':>9s}"
              f" {'G(R) all':>9s} {'G(R) 1Hz':>9s} {'G(Rp) all':>9s} {'G(Rp)1Hz':>9s} {'G(Rp)1.01':>9s} {'X all':>9s} {'noise G':>9s}")
        for r in res["results"]:
            print(f"{r['estimator']:24s} {r['psi_dd_rel_rms']:9.2e} {r['t0_mean']:8.3f} {r['t0_sd']:7.3f} {r['df_sd']:9.2e}"
                  f" {r['df_alt']:+10.2e} {r['df_sd_wo_alt']:9.2e} {r['g_all']:9.2e} {r['g_1hz']:9.2e} {r['gp_all']:9.2e}"
                  f" {r['gp_1hz']:9.2e} {r.get('gp_odd', float('nan')):9.2e} {r['x_all']:9.2e} {r.get('noise_g', float('nan')):9.2e}")
        sys.stdout.flush()
    if a.out:
        json.dump(allres, open(a.out, "w"), indent=1)


if __name__ == "__main__":
    main()
