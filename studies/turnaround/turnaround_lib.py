"""Reading the instrument's dumps and the turnaround estimators of the study.

fw_turnaround_study --dump DIR writes per run DIR/<variant>_<model>/:
  windows.bin    per firmware crossing: a 64-byte header (index, centre = round(t0),
                 full x4 count at the centre, measured half period Q.16, the
                 front-end correction in force) and 2 D + 1 samples
                 (int16 ch1, int16 ch2, uint32 binary-angle phase from the
                 firmware's frontend_apply + atan2_bam) centred on round(t0)
  crossings.csv  the firmware's CrossingResult and the matched truth
  records.csv    10-ms records with their truth (X, Y, Z)
  meta.json      constants of the run

Everything here is numpy; the fixed-point emulation is in fixed_point.py.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

TWO_PI = 2 * np.pi
COUNT_PER_RAD = 2 / np.pi  # 1 count = 1/4 fringe = pi/2 rad

HEADER = np.dtype([
    ("index", "<i8"), ("centre", "<i8"), ("count_centre", "<i8"), ("half_period_q16", "<i8"),
    ("off1_q8", "<i4"), ("off2_q8", "<i4"), ("gain1", "<i4"), ("gain2", "<i4"),
    ("sec_q30", "<i4"), ("tan_q30", "<i4"), ("half", "<i4"), ("reserved", "<i4"),
])
SAMPLE = np.dtype([("ch1", "<i2"), ("ch2", "<i2"), ("bam", "<u4")])


@dataclass
class Run:
    path: str
    meta: dict
    cross: np.ndarray      # structured, all firmware crossings
    records: np.ndarray    # structured
    hdr: np.ndarray        # dumped windows' headers
    win: np.ndarray        # (n, 2D+1) SAMPLE

    @property
    def fs(self) -> float:
        return float(self.meta["fs"])

    @property
    def wd(self) -> float:
        return TWO_PI * float(self.meta["dither_frequency_hz"])


def load(path: str) -> Run:
    meta = json.load(open(os.path.join(path, "meta.json")))
    cross = np.genfromtxt(os.path.join(path, "crossings.csv"), delimiter=",", names=True)
    records = np.genfromtxt(os.path.join(path, "records.csv"), delimiter=",", names=True)
    D = int(meta["dump_half"])
    rec = np.dtype([("h", HEADER), ("s", SAMPLE, (2 * D + 1,))])
    raw = np.memmap(os.path.join(path, "windows.bin"), dtype=rec, mode="r")
    return Run(path, meta, cross, records, raw["h"], raw["s"])


# ---------------------------------------------------------------- phases

def anchored_phase_q32(count_x4, bam):
    """rlg::fw::anchored_phase_q32: absolute phase, fringes Q.32."""
    count_x4 = np.asarray(count_x4, dtype=np.int64)
    bam = np.asarray(bam, dtype=np.int64)
    target = (2 * count_x4 + 1) * (1 << 29)
    diff = target - bam
    turns = (diff + (1 << 31)) >> 32
    return bam + turns * (1 << 32)


def float_phases(run: Run, sel=slice(None)):
    """Float front-end correction + atan2 of the dumped codes: phase relative to
    the centre sample (rad, unwrapped along the window) and the centre's
    absolute phase (rad, anchored on the firmware's count)."""
    h = run.hdr[sel]
    s = run.win[sel]
    ch1 = s["ch1"].astype(np.float64)
    ch2 = s["ch2"].astype(np.float64)
    x = (ch1 * 256 - h["off1_q8"][:, None]) * h["gain1"][:, None] / 2.0**46
    y = (ch2 * 256 - h["off2_q8"][:, None]) * h["gain2"][:, None] / 2.0**46
    c = y * (h["sec_q30"][:, None] / 2.0**30) + x * (h["tan_q30"][:, None] / 2.0**30)
    ph = np.unwrap(np.arctan2(x, c), axis=1)
    D = s.shape[1] // 2
    rel = ph - ph[:, D:D + 1]
    centre_bam = np.round(np.mod(ph[:, D], TWO_PI) / TWO_PI * 2.0**32).astype(np.int64) % (1 << 32)
    centre_abs = anchored_phase_q32(h["count_centre"], centre_bam) / 2.0**32 * TWO_PI
    # the float centre phase itself (the anchoring only picks the turn)
    centre_abs = centre_abs + (np.mod(ph[:, D], TWO_PI) - centre_bam / 2.0**32 * TWO_PI)
    return rel, centre_abs


def bam_phases(run: Run, sel=slice(None)):
    """The firmware's own phases: binary angles unwrapped in int64, fringes Q.32
    relative to the centre, and the centre's absolute Q.32 phase."""
    h = run.hdr[sel]
    b = run.win[sel]["bam"].astype(np.int64)
    d = np.diff(b, axis=1)
    d = ((d + (1 << 31)) % (1 << 32)) - (1 << 31)  # int32 wrap of (b - b_prev)
    cum = np.concatenate([np.zeros((b.shape[0], 1), np.int64), np.cumsum(d, axis=1)], axis=1)
    D = b.shape[1] // 2
    rel_q32 = cum - cum[:, D:D + 1]
    centre_q32 = anchored_phase_q32(h["count_centre"], b[:, D])
    return rel_q32, centre_q32


def count_at(run: Run, k):
    """The full x4 count at sample dump-centre + k of each window: the dump
    holds the count at its centre; the counter moves by the sign-code steps
    (updown_counter's table: codes against the front end's thresholds)."""
    h, s = run.hdr, run.win
    thr1 = ((h["off1_q8"] + 128) >> 8)[:, None]
    thr2 = ((h["off2_q8"] + 128) >> 8)[:, None]
    code = ((s["ch1"] < thr1).astype(np.int64) << 1) | (s["ch2"] < thr2).astype(np.int64)
    quad = np.array([0, 1, 3, 2])[code]
    dq = np.diff(quad, axis=1) % 4
    step = np.where(dq == 1, 1, np.where(dq == 3, -1, 0))
    cnt = np.concatenate([np.zeros((len(h), 1), np.int64), np.cumsum(step, axis=1)], axis=1)
    D = s.shape[1] // 2
    rows = np.arange(len(h))
    return h["count_centre"] + cnt[rows, D + k] - cnt[rows, D]


# ---------------------------------------------------------------- truth per crossing

def truth_of(run: Run, idx):
    """Per dumped crossing: truth time, psi'', psi_H1, direction, and the firmware fields."""
    c = run.cross[idx]
    return c


def truth_free_rad(run: Run, c, t_eval):
    """The truth's dither-free phase (rad, modulo 2 pi) at t_eval (s): psi_H1 +
    psi''/w_d^2 at the zero-rate instant, moved at the input rate."""
    w_in = float(run.meta["input_beat_rad_per_s"])
    return c["truth_psi_h1"] + c["truth_psi_dd"] / run.wd**2 + w_in * (t_eval - c["truth_time_s"])


def wrap(x):
    return np.remainder(x + np.pi, TWO_PI) - np.pi


# ---------------------------------------------------------------- estimators (float)

@dataclass
class Estimate:
    free_rel: np.ndarray   # dither-free phase at the centre sample, relative to the centre's phase (rad)
    tau0: np.ndarray       # vertex, samples from the centre
    psi_dd: np.ndarray     # rad / sample^2 at the vertex
    phase_t0_rel: np.ndarray  # phase at the vertex relative to the centre (rad)
    slope: np.ndarray      # dither-free rate (rad/sample): c1


def _grid(T, stride, exclude=0):
    n = np.arange(-T, T + 1, stride)
    if exclude > 0:
        n = n[np.abs(n) > exclude]
    return n


def poly6(rel, T, stride=2):
    """The firmware's estimator in float: degree-6 least squares in u = n/T,
    vertex by Newton, psi'' there, dither-free = p(u0) + p''(u0) / w^2 (w applied by the caller)."""
    D = rel.shape[1] // 2
    n = _grid(T, stride)
    u = n / T
    V = np.vander(u, 7, increasing=True)
    coef = np.linalg.lstsq(V, rel[:, D + n].T, rcond=None)[0].T  # (nc, 7)
    u0 = -coef[:, 1] / (2 * coef[:, 2])
    for _ in range(4):
        d1 = sum(k * coef[:, k] * u0 ** (k - 1) for k in range(1, 7))
        d2 = sum(k * (k - 1) * coef[:, k] * u0 ** (k - 2) for k in range(2, 7))
        u0 = u0 - d1 / d2
    val = sum(coef[:, k] * u0 ** k for k in range(7))
    d2 = sum(k * (k - 1) * coef[:, k] * u0 ** (k - 2) for k in range(2, 7))
    return coef, u0 * T, d2 / T**2, val


def harmonic(rel, T, w, stride=1, exclude=0, weights=None):
    """c0 + c1 n + B cos(w n) + D sin(w n) on n = -T..T (every stride-th sample,
    |n| > exclude), w in rad/sample, scalar or one per crossing. Least squares
    (weights: optional per-point weights). Returns Estimate; free_rel = c0 (the
    dither-free phase at the centre sample)."""
    D_ = rel.shape[1] // 2
    n = _grid(T, stride, exclude).astype(np.float64)
    y = rel[:, D_ + n.astype(int)]
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), (rel.shape[0],))
    x = w[:, None] * n[None, :]
    # even part: {1, 1 - cos x}; odd part: {n, sin x - x}: well conditioned, and
    # even/odd separate on the symmetric grid.
    g = 1 - np.cos(x)
    h = np.sin(x) - x
    wt = np.ones_like(n) if weights is None else weights
    ye = 0.5 * (y + y[:, ::-1])
    yo = 0.5 * (y - y[:, ::-1])

    def solve2(b0, b1, yy):
        s00 = np.sum(wt * b0 * b0, axis=-1)
        s01 = np.sum(wt * b0 * b1, axis=-1)
        s11 = np.sum(wt * b1 * b1, axis=-1)
        r0 = np.sum(wt * b0 * yy, axis=-1)
        r1 = np.sum(wt * b1 * yy, axis=-1)
        det = s00 * s11 - s01 * s01
        return (s11 * r0 - s01 * r1) / det, (s00 * r1 - s01 * r0) / det

    alpha, beta = solve2(np.ones_like(g), g, ye)       # y_even = alpha + beta (1 - cos x)
    gam, dlt = solve2(np.broadcast_to(n, h.shape), h, yo)  # y_odd = gam n + dlt (sin x - x)
    # back to c0 + c1 n + B cos x + D sin x
    B = -beta
    c0 = alpha + beta
    Dd = dlt
    c1 = gam - dlt * w
    # vertex: c1 - B w sin(w t) + D w cos(w t) = 0, Newton from the linearised root
    tau = (c1 + Dd * w) / (B * w * w)
    for _ in range(3):
        f = c1 - B * w * np.sin(w * tau) + Dd * w * np.cos(w * tau)
        fp = -B * w * w * np.cos(w * tau) - Dd * w * w * np.sin(w * tau)
        tau = tau - f / fp
    psi_dd = -B * w * w * np.cos(w * tau) - Dd * w * w * np.sin(w * tau)
    ph_t0 = c0 + c1 * tau + B * np.cos(w * tau) + Dd * np.sin(w * tau)
    return Estimate(c0, tau, psi_dd, ph_t0, c1)


def linear_weights_harmonic(T, w, stride=1, exclude=0):
    """The weights L (n -> L_n) with c0 = sum L_n phase_n (for the noise model)."""
    n = _grid(T, stride, exclude).astype(np.float64)
    g = 1 - np.cos(w * n)
    s00, s01, s11 = len(n), g.sum(), (g * g).sum()
    det = s00 * s11 - s01 * s01
    la = (s11 - s01 * g) / det
    lb = (-s01 + s00 * g) / det
    return n.astype(int), la + lb


def linear_weights_poly6(T, stride, half_period):
    n = _grid(T, stride)
    u = n / T
    V = np.vander(u, 7, increasing=True)
    pinv = np.linalg.pinv(V)
    f = (half_period / (np.pi * T)) ** 2
    return n, pinv[0] + 2 * f * pinv[2]


def var_walk(n, L):
    """sum_ij L_i L_j min(|n_i|,|n_j|) over same-side pairs (unit diffusion per sample)."""
    tot = 0.0
    for side in (1, -1):
        m = n * side > 0
        nn = (n[m] * side)
        ll = L[m]
        o = np.argsort(nn)
        nn, ll = nn[o], ll[o]
        tail = np.cumsum(ll[::-1])[::-1]
        dn = np.diff(np.concatenate([[0], nn]))
        tot += np.sum(dn * tail**2)
    return tot


# ---------------------------------------------------------------- X, Y, Z and G from per-turnaround values

def rebuild_records(run: Run, t_q16, free_counts, p1, p2, ends):
    """The sync low-pass of the firmware (boxcar 1): X, acc1, acc2 sampled at each
    turnaround (acc before it + half its P terms), linearly interpolated to the
    record instants `ends` (samples); returns the increments X, Y, Z per record
    (float, counts and samples)."""
    t = np.asarray(t_q16, dtype=np.float64) / 65536.0
    acc1 = np.cumsum(p1) - p1 / 2
    acc2 = np.cumsum(p2) - p2 / 2
    e = np.asarray(ends, dtype=np.float64)
    X = np.interp(e, t, free_counts)
    Y = np.interp(e, t, acc1)
    Z = np.interp(e, t, acc2)
    return np.diff(X), np.diff(Y), np.diff(Z)


def g_error_windows(run: Run, dX, dY, dZ, sel, Q=None):
    """G's error over 1-s windows of 10-ms record increments. sel: the
    records.csv rows of the len(dX) + 1 instants (increment i ends at sel[i+1]).
    Q: optional (Q1, Q2) per instant: the instant's own lock-in phase is
    a Q1 + b Q2 (instant_terms); R holds it, so G is given it too (the
    accumulators take -Q: G = X - a Y - b Z then contains + a Q1 + b Q2). Returns a dict of arrays: 'g' (against R, issue
    11), 'gp' (against R' = R less the instants' lock-in terms), 'x' (X against
    X_true), and the same three for the windows ending on whole seconds."""
    r = run.records[sel[1:]]
    rp = run.records[sel[:-1]]
    a = float(run.meta["a_counts_per_sample"])
    b = float(run.meta["b_counts_per_sample"])
    R = r["x_true"] - a * r["y_true"] - b * r["z_true"]
    if Q is not None:
        dY = dY - np.diff(Q[0])
        dZ = dZ - np.diff(Q[1])
    G = dX - a * dY - b * dZ
    ok = r["ok"] > 0
    eg = G - R
    egp = eg + (r["inst_lockin_counts"] - rp["inst_lockin_counts"])
    ex = dX - r["x_true"]
    per_s = int(round(run.fs / float(run.meta["record_period_samples"])))
    out = {}
    end_of = r["end_sample"][per_s - 1:]
    whole = (end_of % int(round(run.fs))) == 0
    for key, v in (("g", eg), ("gp", egp), ("x", ex)):
        v = np.where(ok, v, np.nan)
        cv = np.convolve(v, np.ones(per_s), mode="valid")
        good = np.isfinite(cv)
        out[key] = cv[good]
        out[key + "_1hz"] = cv[good & whole]
        # windows of 1 s + one record: not a whole number of dither periods (359 Hz is an
        # integer: over exactly 1 s an error alternating with the turnaround direction cancels)
        cv = np.convolve(v, np.ones(per_s + 1), mode="valid")
        out[key + "_odd"] = cv[np.isfinite(cv)]
    return out


def rms(x):
    x = np.asarray(x)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")


# ---------------------------------------------------------------- output instants

def load_instants(run: Run):
    """instants.bin: a header (as windows.bin; centre = the record end) and
    +-4 samples around every record end of the dumped span."""
    half = int(run.meta.get("instant_half", 4))
    rec = np.dtype([("h", HEADER), ("s", SAMPLE, (2 * half + 1,))])
    raw = np.fromfile(os.path.join(run.path, "instants.bin"), dtype=rec)
    return raw["h"], raw["s"]


def instant_phase_rate(run: Run):
    """Per record end: sample index, psi_H1 there (rad, modulo 2 pi: the firmware's
    binary angle) and the beat rate W (rad/sample, least-squares slope over the
    +-4 samples), from the firmware's own phases."""
    h, s = load_instants(run)
    b = s["bam"].astype(np.int64)
    d = np.diff(b, axis=1)
    d = ((d + (1 << 31)) % (1 << 32)) - (1 << 31)
    cum = np.concatenate([np.zeros((b.shape[0], 1), np.int64), np.cumsum(d, axis=1)], axis=1) / 2.0**32 * TWO_PI
    half = b.shape[1] // 2
    k = np.arange(-half, half + 1)
    W = cum @ k / np.sum(k * k)
    psi = np.mod(b[:, half] / 2.0**32 * TWO_PI, TWO_PI)
    return h["centre"], psi, W, h["reserved"] > 0


def fresnel_f(x):
    """C(x) + i S(x) - sign(x) (1 + i)/2: the part of int_0^x exp(i pi u^2/2) du
    that is not the half step (the Fresnel zone and the ripple tails)."""
    from scipy.special import fresnel
    S, C = fresnel(x)
    return C + 1j * S - np.sign(x) * (1 + 1j) / 2


def instant_terms(t_inst, t0, phase0, psi_dd_s, psi_inst, W_inst, zone=2.0, model="hybrid"):
    """Each output instant's share of the nearest crossing's lock-in term, beyond
    the half step the sync sample assumes, as eq.-5-like terms Q1, Q2 (samples):
    the lock-in phase there is a Q1 + b Q2 with the a, b of G. t_inst, t0 in
    samples; phase0 = psi_H1 at t0 (rad); psi_dd_s (rad/sample^2); psi_inst,
    W_inst the phase and rate at the instant (rad, rad/sample).
    Inside |tau| < zone sigma (sigma = sqrt(pi/|psi''|)): the Fresnel function of
    the quadratic phase; outside: the ripple -i e^{i theta} / W (1 - psi''/W^2)."""
    tau = t_inst - t0
    sigma = np.sqrt(np.pi / np.abs(psi_dd_s))
    x = tau / sigma
    f = fresnel_f(x)
    f = np.where(psi_dd_s > 0, f, np.conj(f))
    K_fz = sigma * f
    theta = psi_inst - phase0
    with np.errstate(divide="ignore", invalid="ignore"):
        K_rip = -1j * np.exp(1j * theta) / W_inst * (1 - psi_dd_s / W_inst**2)
    if model == "fresnel":
        K = K_fz
    elif model == "ripple":
        K = K_rip
    else:
        K = np.where(np.abs(x) < zone, K_fz, K_rip)
    M = np.exp(1j * (phase0 + np.pi / 4)) * K
    return np.imag(M), np.real(M)
