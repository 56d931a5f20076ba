#!/usr/bin/env python3
"""Plots of a paper experiment, the way the paper shows them (Figs. 2-5).

Usage: rlg_plots.py OUT_DIR   (reads OUT_DIR/records.csv and OUT_DIR/report.json)
Writes fig2_x_before.png, fig3_y_z.png, fig4_g_after.png, fig5_allan.png, each whole or not at
all (output_file.write_whole: drawn into a temporary file beside it, flushed to disk and renamed
over it; a failure, or SIGINT from rlg-paper, removes the temporary file and leaves an existing
figure as it was).
Exit status 0 when every figure is in place, 1 (with the file and the reason) when one failed.
"""
import csv
import json
import sys
from pathlib import Path

from standard_streams import guard_standard_streams, message, write_data

guard_standard_streams()  # before anything opens a file
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from output_file import write_whole  # noqa: E402


def read_records(path):
    rows = []
    with open(path) as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    for r in csv.DictReader(lines):
        rows.append(r)
    return rows


def model_avar(c, tau):
    """IEEE Std 952-1997 Annex C: sigma^2 = 3 Q^2/tau^2 + N^2/tau + (2 ln2/pi) B^2 + K^2 tau/3 + R^2 tau^2/2,
    c = (Q^2, N^2, B^2, K^2, R^2) with the rate in deg/h and tau in s (report.json's noise_fit_*.coefficients)."""
    return (3 * c[0] / tau**2 + c[1] / tau + 2 * np.log(2) / np.pi * c[2] + c[3] * tau / 3 + c[4] * tau**2 / 2)


def main(out_dir):
    out = Path(out_dir)
    report = json.loads((out / "report.json").read_text())
    rec = [r for r in read_records(out / "records.csv") if int(r["status"], 16) == 0]
    t = np.array([float(r["t_end_s"]) for r in rec])
    x = np.array([float(r["x_counts"]) for r in rec])
    y = np.array([float(r["y_samples"]) for r in rec])
    z = np.array([float(r["z_samples"]) for r in rec])
    a, b = report["a"], report["b"]
    g = x - a * y - b * z
    arcsec = report.get("arcsec_per_count", 1.0)
    unit = "deg/h" if "arcsec_per_count" in report else "counts/s"

    def save(fig, name):
        fig.tight_layout()
        try:
            target = write_whole(out / name, lambda p: fig.savefig(p, dpi=110, format="png"), "rlg_plots.py")
        finally:
            plt.close(fig)
        write_data(f"{target}\n", "rlg_plots.py")

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, x * arcsec, lw=0.8)
    ax.set(xlabel="time (s)", ylabel=f"X ({unit})", title="Fig. 2: gyro output before lock-in compensation")
    save(fig, "fig2_x_before.png")

    fig, axs = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    axs[0].plot(t, y, lw=0.8, color="tab:orange")
    axs[0].set(ylabel="Y (samples)", title="Fig. 3: error sequences Y and Z")
    axs[1].plot(t, z, lw=0.8, color="tab:green")
    axs[1].set(xlabel="time (s)", ylabel="Z (samples)")
    save(fig, "fig3_y_z.png")

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, g * arcsec, lw=0.8, color="tab:red")
    ax.set(xlabel="time (s)", ylabel=f"G ({unit})", title="Fig. 4: gyro output after lock-in compensation")
    save(fig, "fig4_g_after.png")

    pts = report["adev_deg_h"]
    tau = np.array([p["tau_s"] for p in pts])
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for key, label, color in (("x", "before (X)", "tab:blue"), ("g", "after (G)", "tab:red")):
        v = np.array([p[key] for p in pts])
        lo = np.array([p[key + "_lo"] for p in pts])
        hi = np.array([p[key + "_hi"] for p in pts])
        ok = v > 0
        ax.errorbar(tau[ok], v[ok], yerr=[v[ok] - lo[ok], hi[ok] - v[ok]], fmt="o-", ms=3, capsize=2, color=color,
                    label=label)
    # The truth floor (simulator runs): the Allan deviation of input plus intrinsic noise, and its ARW.
    fl = np.array([p.get("floor", 0.0) for p in pts])
    if (fl > 0).any():
        ok = fl > 0
        ax.plot(tau[ok], fl[ok], "s-", ms=3, lw=1, color="tab:gray", label="truth floor (input + intrinsic)")
    if "arw_floor_deg_rt_h" in report:
        n = report["arw_floor_deg_rt_h"]
        ax.plot(tau, n * 60.0 / np.sqrt(tau), "-.", color="tab:gray", lw=1,
                label=f"floor ARW {n:.2e} deg/sqrt(h) (IEEE 952 fit)")
    # The ARW terms (N deg/sqrt(h) = 60 N deg/h sqrt(s): sigma = 60 N / sqrt(tau)) and the
    # IEEE 952 model, the sum of the fitted terms in variance, over the fitted tau range.
    for key, fit_key, color in (("arw_before_deg_rt_h", "noise_fit_before", "tab:blue"),
                                ("arw_after_deg_rt_h", "noise_fit_after", "tab:red")):
        if key in report:
            n = report[key]
            ax.plot(tau, n * 60.0 / np.sqrt(tau), "--", color=color, lw=1,
                    label=f"ARW {n:.2e} deg/sqrt(h) (IEEE 952 fit)")
        if fit_key in report:
            fit = report[fit_key]
            lo, hi = fit["tau_range_s"]
            tt = np.geomspace(lo, hi, 200)
            ax.plot(tt, np.sqrt(model_avar(fit["coefficients"], tt)), ":", color=color, lw=1.5,
                    label="fitted model (sum of terms)")
    ax.set(xscale="log", yscale="log", xlabel="tau (s)", ylabel="Allan deviation (deg/h)",
           title="Fig. 5: Allan deviation before and after compensation")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "fig5_allan.png")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        message(__doc__)
        sys.exit(2)
    try:
        main(sys.argv[1])
    except KeyboardInterrupt:
        sys.exit(130)
    except OSError as e:
        message(f"rlg_plots.py: {e.filename2 or e.filename or sys.argv[1]}: {e.strerror or e}")
        sys.exit(1)
