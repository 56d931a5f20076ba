"""The proposed turnaround estimator in the firmware's arithmetic (numpy int64).

Design (DESIGN.md): the harmonic model c0 + c1 n + B cos(w n) + D sin(w n) on
n = -T..T in steps of s samples, folded about the centre, with w-independent
integer weights: the even part's projections on u^0, u^2, u^4, u^6, u^8 and the
odd part's on u, u^3 (u = n/T), then per crossing a 2x2 solve in double with
the measured w (cos(kappa u) - 1 by its Taylor series to u^8, kappa = w T).

Per crossing, in the firmware's formats:
  phase     binary angles (uint32, one turn = 2^32) from frontend_apply + atan2_bam
            of every s-th sample; unwrapped from the centre in Q.32 fringes,
            stored as int32 Q.24 fringes relative to the centre (|phi| < 128 fringes)
  fold      e_j = phi(+j) + phi(-j), d_j = phi(+j) - phi(-j): int32 (|phi| < 2^30, 64 fringes)
  weights   U_k[j] = round(u_j^(2k) 2^24) (k = 1..4), V_1[j] = round(u_j 2^24),
            V_3[j] = round(u_j^3 2^24): int32, computed once at start-up
  sums      P_0 = sum e_j, P_k = sum e_j U_k[j], O_1 = sum d_j V_1[j], O_3 = sum d_j V_3[j]:
            int64; |e_j U| < 2^30 2^24 = 2^54, J <= 256 terms: < 2^62
  solve     double (IEEE, no fused multiply-add: bit-exact host and target):
            v_k = (-1)^k kappa^(2k) / (2k)!, R1 = sum v_k P_k 2^-24, the 2x2
            normal equations of {1, g = cos(kappa u) - 1} with the Gram sums of
            the integer weights themselves (so the fit is exact least squares for
            the basis the weights represent), the odd 2x2 with {u, u^3}
  results   free = phi_c + alpha - B (fringes), B, the vertex n0 = gamma_1 / (T B w^2),
            psi'' = -B w^2 cos(w n0), phase(t0) = phi_c + alpha + B (cos w n0 - 1) + gamma_1 n0 / T
"""
from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np

Q24 = 1 << 24


@dataclass
class Tables:
    T: int          # window half width, samples
    s: int          # stride
    J: int          # folded points per side (T / s)
    U: np.ndarray   # (4, J) int64 (int32 values): u^2, u^4, u^6, u^8 in Q.24
    V: np.ndarray   # (2, J): u, u^3 in Q.24
    M0: np.ndarray  # (5,) sum_j U_k / 2^24 (k = 0..4, U_0 = 1)
    M: np.ndarray   # (5, 5) sum_j U_k U_l / 2^48
    Oinv: np.ndarray  # (2, 2) inverse Gram of {u, u^3} over the unfolded grid


def make_tables(T: int, s: int) -> Tables:
    assert T % s == 0
    J = T // s
    j = np.arange(1, J + 1, dtype=np.float64)
    u = j / J
    U = np.stack([np.round(u ** (2 * k) * Q24) for k in range(1, 5)]).astype(np.int64)
    V = np.stack([np.round(u * Q24), np.round(u**3 * Q24)]).astype(np.int64)
    Uf = np.vstack([np.full(J, float(Q24)), U.astype(np.float64)]) / Q24  # k = 0..4
    M0 = Uf.sum(axis=1)
    M = Uf @ Uf.T
    Vf = V.astype(np.float64) / Q24
    G = 2 * (Vf @ Vf.T)  # both sides
    return Tables(T, s, J, U, V, M0, M, np.linalg.inv(G))


def unwrap_q24(bam_rows: np.ndarray, centre_col: int, dd_pred_bam=None, s: int = 1):
    """int32 Q.24 phases relative to the centre from binary angles (uint32 as int64):
    the differences wrap as int32 against the step a curvature dd_pred_bam
    (binary angle per sample^2, per crossing; None: no prediction) predicts,
    accumulate in Q.32 (int64), then >> 8 (as harmonic_crossing.cpp)."""
    b = bam_rows.astype(np.int64)
    d = np.diff(b, axis=1)
    if dd_pred_bam is None:
        pred = np.zeros_like(d)
    else:
        J = b.shape[1] // 2
        inc = np.asarray(dd_pred_bam, dtype=np.int64)[:, None] * s * s
        pred = (inc * (1 - 2 * J)) // 2 + inc * np.arange(d.shape[1])[None, :]
        # C++ divides towards zero
        pred = np.where(inc * (1 - 2 * J) < 0, -((-inc * (1 - 2 * J)) // 2), (inc * (1 - 2 * J)) // 2) + \
            inc * np.arange(d.shape[1])[None, :]
    d = (((d - pred) + (1 << 31)) & 0xFFFFFFFF) - (1 << 31) + pred
    cum = np.concatenate([np.zeros((b.shape[0], 1), np.int64), np.cumsum(d, axis=1)], axis=1)
    rel32 = cum - cum[:, centre_col:centre_col + 1]
    rel24 = rel32 >> 8  # arithmetic shift (floor), as the firmware
    assert np.all(np.abs(rel24) < (1 << 30)), "phase excursion beyond 64 fringes"
    return rel24, np.abs(d).max(axis=1)


def projections(rel24: np.ndarray, tb: Tables):
    """Fold and the seven integer sums (int64 per crossing)."""
    J = tb.J
    c = rel24.shape[1] // 2
    plus = rel24[:, c + 1:c + J + 1]
    minus = rel24[:, c - 1::-1][:, :J] if c - 1 >= 0 else None
    e = plus + minus
    d = plus - minus
    assert np.all(np.abs(e) < (1 << 31)) and np.all(np.abs(d) < (1 << 31))
    P = np.empty((rel24.shape[0], 5), dtype=np.int64)
    P[:, 0] = e.sum(axis=1)
    for k in range(4):
        P[:, k + 1] = (e * tb.U[k][None, :]).sum(axis=1)  # each product < 2^54, sums < 2^62
    O = np.stack([(d * tb.V[0][None, :]).sum(axis=1), (d * tb.V[1][None, :]).sum(axis=1)], axis=1)
    return P, O


def solve(P: np.ndarray, O: np.ndarray, tb: Tables, w: np.ndarray):
    """The per-crossing double solve. w: rad/sample (measured). Returns
    (alpha, B, n0, psi_dd, phase_t0_rel, gamma1), phases in fringes, psi'' in rad/sample^2."""
    w = np.asarray(w, dtype=np.float64)
    kappa2 = (w * tb.T) ** 2
    v = np.stack([(-1) ** k * kappa2**k / factorial(2 * k) for k in range(1, 5)], axis=-1)  # (n, 4)
    N = 2 * tb.J + 1
    # g_j = sum_k v_k u_j^(2k): sum over both sides
    Sg = 2 * (v @ tb.M0[1:])
    Sgg = 2 * np.einsum("nk,kl,nl->n", v, tb.M[1:, 1:], v)
    R0 = P[:, 0].astype(np.float64) / Q24  # fringes
    R1 = np.einsum("nk,nk->n", v, P[:, 1:].astype(np.float64)) / (Q24 * float(Q24))
    det = N * Sgg - Sg * Sg
    B = (N * R1 - Sg * R0) / det
    alpha = (R0 - Sg * B) / N
    # odd: d_j / 2 = gamma1 u + gamma3 u^3; the normal equations over both sides
    r = O.astype(np.float64) / (Q24 * float(Q24))  # sum d_j u^k = sum_n phi_n u_n^k (both sides)
    gam = r @ tb.Oinv.T
    g1, g3 = gam[:, 0], gam[:, 1]
    # vertex: phi'(n) = g1/T + 3 g3 n^2/T^3 - B w sin(w n) = 0 (B in fringes: phase in fringes)
    n0 = g1 / (tb.T * B * w * w)
    for _ in range(2):
        f = g1 / tb.T + 3 * g3 * n0**2 / tb.T**3 - B * w * np.sin(w * n0)
        fp = 6 * g3 * n0 / tb.T**3 - B * w * w * np.cos(w * n0)
        n0 = n0 - f / fp
    psi_dd = -B * w * w * np.cos(w * n0) * 2 * np.pi  # rad / sample^2
    ph_t0 = alpha + B * (np.cos(w * n0) - 1) + g1 * n0 / tb.T + g3 * (n0 / tb.T) ** 3
    return alpha, B, n0, psi_dd, ph_t0, g1


def design_params(fs: float):
    """The recommended window: T the largest multiple of the stride within
    340 us, stride 4 samples (341 points at 2 MHz, 171 at 1 MHz: the cost per
    sample pair stays the same at every rate); below 1 MHz the stride shrinks
    to keep ~171 points."""
    s = 4 if fs >= 1e6 else max(1, int(round(4 * fs / 1e6)))
    T = s * int(np.floor(340e-6 * fs / s))
    return T, s


def analyse_windows(run, T, s, k, half_period_q16, pull_q32=0.0, dd_prev=None):
    """The integer design on every dumped window centred at dump centre + k,
    with the half period (Q.16) handed over per crossing. Returns a dict of
    per-crossing arrays: t0 (samples), centre (samples), free (fringes,
    absolute), psi_dd (rad/sample^2), phase_t0 (fringes, absolute)."""
    from turnaround_lib import anchored_phase_q32, count_at
    tb = make_tables(T, s)
    D = run.win.shape[1] // 2
    cols = D + k[:, None] + np.arange(-T, T + 1, s)[None, :]
    bam = run.win["bam"][np.arange(len(k))[:, None], cols].astype(np.int64)
    dd_bam = None
    if dd_prev is not None:
        direction = run.cross["direction"][run.hdr["index"]]
        dd_bam = (direction * dd_prev * (2.0**32 / (2 * np.pi))).astype(np.int64)  # C++: truncation towards zero
    rel24, _ = unwrap_q24(bam, tb.J, dd_bam, s)
    P, O = projections(rel24, tb)
    w = np.pi / (np.asarray(half_period_q16, dtype=np.float64) / 65536.0)
    alpha, B, n0, dd, ph0, g1 = solve(P, O, tb, w)
    centre_q32 = anchored_phase_q32(count_at(run, k), bam[:, tb.J])
    centre_f = centre_q32 / 2.0**32
    free = centre_f + alpha - B
    if pull_q32:
        free = free - np.sign(dd) * pull_q32 / np.abs(dd) / 2.0**32
    centre = run.hdr["centre"] + k
    return dict(t0=centre + n0, centre=centre.astype(np.float64), free=free, psi_dd=dd, phase_t0=centre_f + ph0)
