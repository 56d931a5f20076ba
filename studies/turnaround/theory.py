"""Noise limits and systematic terms of the turnaround estimators, from first principles.

Every estimator of the study is linear in the window's phases near the truth:
c0 = sum_n L_n phi_n (c0 the dither-free phase at the window centre, sum L = 1).
Then
  white phase noise s (rad/sample):  var = s^2 sum L^2
  phase random walk D (rad^2/s):     var = (D/fs) sum_ij L_i L_j min(|n_i|,|n_j|) [same side of the centre]
  (the estimand includes the walk's value at the centre, so two independent
  walks start there).
Per-sample phase noise from the ADC: phi = atan2(x/A1, y/A2) with white noise
sigma_k (input noise and quantisation, sigma^2 = noise^2 + LSB^2/12) on each
channel: var = cos^2 phi sigma1^2/A1^2 + sin^2 phi sigma2^2/A2^2, averaged over
phi (the window sweeps many fringes): s^2 = (sigma1^2/A1^2 + sigma2^2/A2^2)/2.

G's error per record from per-turnaround errors e_k: the record's X is the
difference of two interpolated values, each (1-f) e_a + f e_b with f uniform,
so var = 2 * (2/3) var(e) = (4/3) var(e) for independent e_k; an alternating
part +-m (sign of psi'') adds 2 m^2 / 3. With intrinsic noise the linear
interpolation also misses the walk between turnarounds (a Brownian bridge):
D T_h f (1-f) per instant, 2 D T_h / 6 per record.

Second-order lock-in ("frequency pulling"): with the lock-in phase psi0 random,
the mean second-order phase is E[d2'] = -(W_L^2/2) Im(g conj(F)), g = exp(i theta(t)),
F = int_{-t_p}^t g, theta the unperturbed beat phase about the turnaround
(t_p the rate peak before it). Far from t0 this is -(W_L^2 / 2 psi'') ln|t|:
even about t0, so a symmetric window does not remove it; it biases c0 by
kappa W_L^2 / |psi''| with the sign of psi'' (an alternating error).
"""
from __future__ import annotations

import numpy as np

TWO_PI = 2 * np.pi
COUNT_PER_RAD = 2 / np.pi


def phase_noise_rad(sc: dict) -> float:
    bits = sc["adc"]["bits"]
    lsb = 2 * sc["adc"]["full_scale_v"] / 2.0**bits
    r = sc["readout"]
    v1 = r["ch1"]["noise_v_rms"] ** 2 + lsb * lsb / 12
    v2 = r["ch2"]["noise_v_rms"] ** 2 + lsb * lsb / 12
    return float(np.sqrt(0.5 * (v1 / r["ch1"]["amplitude_v"] ** 2 + v2 / r["ch2"]["amplitude_v"] ** 2)))


def grid(T, stride=1, exclude=0):
    n = np.arange(-T, T + 1, stride)
    return n[np.abs(n) > exclude] if exclude > 0 else n


def harmonic_design(n, w):
    """Columns 1, n, cos(w n), sin(w n)."""
    n = np.asarray(n, dtype=np.float64)
    return np.c_[np.ones_like(n), n, np.cos(w * n), np.sin(w * n)]


def weights_harmonic(T, w, stride=1, exclude=0, cov=None):
    """L for c0 (the dither-free phase at the centre: the coefficient of 1 in
    c0 + c1 n + B cos wn + D sin wn), ordinary or generalised least squares."""
    n = grid(T, stride, exclude)
    X = harmonic_design(n, w)
    # scale columns for conditioning
    sc = np.max(np.abs(X), axis=0)
    Xs = X / sc
    if cov is None:
        P = np.linalg.solve(Xs.T @ Xs, Xs.T)
    else:
        Ci = np.linalg.inv(cov)
        P = np.linalg.solve(Xs.T @ Ci @ Xs, Xs.T @ Ci)
    return n, P[0] / sc[0]


def weights_poly(T, stride, half_period, degree=6):
    """The firmware's estimate: p(0) + p''(0) (H / (pi T))^2 in u = n/T."""
    n = grid(T, stride)
    u = n / T
    V = np.vander(u, degree + 1, increasing=True)
    P = np.linalg.pinv(V)
    f = (half_period / (np.pi * T)) ** 2
    return n, P[0] + 2 * f * P[2]


def walk_matrix(n):
    n = np.asarray(n)
    same = np.sign(n)[:, None] * np.sign(n)[None, :] > 0
    return np.where(same, np.minimum(np.abs(n)[:, None], np.abs(n)[None, :]), 0).astype(np.float64)


def var_white(L):
    return float(np.sum(L * L))


def var_walk(n, L):
    tot = 0.0
    for side in (1, -1):
        m = n * side > 0
        nn, ll = n[m] * side, L[m]
        o = np.argsort(nn)
        nn, ll = nn[o], ll[o]
        tail = np.cumsum(ll[::-1])[::-1]
        dn = np.diff(np.concatenate([[0], nn]))
        tot += float(np.sum(dn * tail**2))
    return tot


def turnaround_sd_counts(n, L, s_rad, d_rad2_per_s, fs):
    vw = var_white(L) * s_rad**2
    vr = var_walk(n, L) * d_rad2_per_s / fs
    return np.sqrt(vw) * COUNT_PER_RAD, np.sqrt(vr) * COUNT_PER_RAD


def g_error_counts(turn_sd_counts, alt_counts, d_rad2_per_s, half_period_s):
    bridge = 2 * d_rad2_per_s * half_period_s / 6 * COUNT_PER_RAD**2
    return float(np.sqrt(4 / 3 * turn_sd_counts**2 + 2 / 3 * alt_counts**2 + bridge)), float(np.sqrt(bridge))


# ---------------------------------------------------------------- second-order lock-in

def pulling_profile(fs, psi_dd, wd, T, sub=8):
    """The psi0-averaged second-order lock-in phase d2(n) / W_L^2 at the samples
    n = -T..T (rad per (rad/s)^2), for a harmonic dither turnaround of curvature
    psi_dd (rad/s^2, sign = direction) and dither w_d (rad/s)."""
    tp = np.pi / (2 * wd)  # turnaround to rate peak
    dt = 1.0 / (fs * sub)
    t = np.arange(-tp, T / fs + dt / 2, dt)
    theta = -psi_dd / wd**2 * (np.cos(wd * t) - 1)  # beat phase about the turnaround
    g = np.exp(1j * theta)
    F = np.concatenate([[0], np.cumsum(0.5 * (g[1:] + g[:-1]) * dt)])
    d2p = -0.5 * np.imag(g * np.conj(F))
    d2 = np.concatenate([[0], np.cumsum(0.5 * (d2p[1:] + d2p[:-1]) * dt)])
    ns = np.arange(-T, T + 1)
    ts = ns / fs
    return ns, np.interp(ts, t, d2)


def pulling_kappa(n, L, fs, psi_dd, wd, T):
    """c0's bias per W_L^2 (rad / (rad/s)^2) for the estimator L on samples n."""
    ns, prof = pulling_profile(fs, psi_dd, wd, T)
    # the truth's phase at the centre holds d2(0) too
    return float(np.sum(L * (prof[n + T] - prof[T])))


def grid_weights(T, w, stride=1, exclude=0):
    """(n, L) of the ordinary least-squares harmonic estimate of c0."""
    return weights_harmonic(T, w, stride, exclude)
