#!/usr/bin/env python3
"""Noise limits of the turnaround estimators from theory.py, for the targets of issue 11.

  theory_table.py

Per-turnaround sd of the dither-free phase (count) from white phase noise and
from the intrinsic phase random walk, and G's error per record (count rms:
(4/3) var + the interpolation's Brownian bridge), for the firmware's degree-6
fit, the harmonic model at several half widths and strides, and its
generalised least squares under white + random-walk noise.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import theory  # noqa: E402

K = 85154.9  # fringes per rad (paper gyro)
FD = 359.0
WD = 2 * np.pi * FD


def scen(bits, noise_v, fs, arw):
    sc = {"adc": {"bits": bits, "full_scale_v": 1.0},
          "readout": {"ch1": {"noise_v_rms": noise_v, "amplitude_v": 0.8}, "ch2": {"noise_v_rms": noise_v, "amplitude_v": 0.78}}}
    s = theory.phase_noise_rad(sc)
    D = (2 * np.pi * K * arw * np.pi / 180 / 60) ** 2
    return s, D, fs


CASES = {
    "14 bit, 2 MHz (paper)": scen(14, 3e-4, 2e6, 0),
    "14 bit, 1 MHz": scen(14, 3e-4, 1e6, 0),
    "paper-noisy, 2 MHz": scen(14, 3e-4, 2e6, 3e-4),
    "paper-noisy, 1 MHz": scen(14, 3e-4, 1e6, 3e-4),
    "12 bit, 3 LSB, 1 MHz": scen(12, 3 * 2 / 4096, 1e6, 0),
    "12 bit, 3 LSB, 1 MHz, intrinsic": scen(12, 3 * 2 / 4096, 1e6, 3e-4),
}


def row(name, n, L, s, D, fs):
    a, b = theory.turnaround_sd_counts(n, L, s, D, fs)
    g, bridge = theory.g_error_counts(np.hypot(a, b), 0.0, D, 1 / (2 * FD))
    print(f"| {name} | {len(n)} | {a:.2e} | {b:.2e} | {g:.2e} |")


def main():
    for case, (s, D, fs) in CASES.items():
        H = fs / (2 * FD)
        w = WD / fs
        print(f"\n**{case}**: phase noise {s:.2e} rad/sample, diffusion {D:.2e} rad^2/s, "
              f"bridge alone {theory.g_error_counts(0, 0, D, 1 / (2 * FD))[1]:.2e} count\n")
        print("| estimator | points | white, count/turnaround | walk, count/turnaround | G error, count rms |")
        print("|---|---|---|---|---|")
        T6 = int(round(160e-6 * fs))
        n, L = theory.weights_poly(T6, 2 if T6 >= 128 else 1, H)
        row("firmware: degree 6, +-160 us", n, L, s, D, fs)
        for Tus in (160, 250, 300, 340):
            for st in (1, 4):
                T = int(round(Tus * 1e-6 * fs))
                T -= T % st
                n, L = theory.weights_harmonic(T, w, st)
                row(f"harmonic +-{Tus} us, stride {st}", n, L, s, D, fs)
        if D > 0:
            for st in (1, 4):
                T = int(round(340e-6 * fs))
                T -= T % st
                n = theory.grid(T, st)
                C = s**2 * np.eye(len(n)) + D / fs * theory.walk_matrix(n)
                n, L = theory.weights_harmonic(T, w, st, cov=C)
                row(f"harmonic +-340 us, stride {st}, GLS (white + walk)", n, L, s, D, fs)


if __name__ == "__main__":
    main()
