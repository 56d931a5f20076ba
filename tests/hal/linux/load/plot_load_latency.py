#!/usr/bin/env python3
"""Latency histograms of rlg-gyrod-load (its --json output), one panel per
figure (wake-up latency: DRDY rise to the start of the block read; block age
at its read: nominal close to read), both scheduling modes overlaid, counts
on a log scale. Written atomically (a temporary file renamed over the target).

    build/venv/bin/python tests/hal/linux/load/plot_load_latency.py RESULTS.json OUT.png
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LABELS = {"default": "default scheduling (SCHED_OTHER)", "fifo": "SCHED_FIFO 50 + mlockall"}
COLOURS = {"default": "tab:red", "fifo": "tab:blue"}


def log_bins(h):
    """1-us bins regrouped on a log axis from 1 us to past the max."""
    us = np.array([b[0] for b in h["bins_1us"]], dtype=float) + 0.5
    n = np.array([b[1] for b in h["bins_1us"]], dtype=float)
    edges = np.logspace(0, np.log10(max(10.0, h["max_us"] * 1.3)), 80)
    counts, _ = np.histogram(np.clip(us, 1, None), bins=edges, weights=n)
    return edges, counts


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        doc = json.load(f)
    modes = doc["modes"]
    if not modes:
        sys.exit(f"{sys.argv[1]}: no mode ran")
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, key, title in ((axes[0], "wakeup", "wake-up latency (DRDY rise to block read)"),
                           (axes[1], "age", "block age at its read (nominal close to read)")):
        for m in modes:
            h = m[key]
            if h["count"] == 0:
                continue
            edges, counts = log_bins(h)
            ax.stairs(counts, edges, color=COLOURS.get(m["mode"], "k"),
                      label=f"{LABELS.get(m['mode'], m['mode'])}: p99.99 {h['p9999_us']:.0f} us, max {h['max_us']:.0f} us")
            ax.axvline(h["max_us"], color=COLOURS.get(m["mode"], "k"), ls=":", lw=1)
        ax.axvline(256, color="grey", ls="--", lw=1)
        ax.text(256, 1.5, " 1 block (256 us)", color="grey", fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("us")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("blocks")
    m0 = modes[0]
    fig.suptitle(f"rlg-gyrod at 2 MSPS (512-pair blocks), {m0['duration_s']:.0f} s per mode, "
                 f"{'stress-ng on every core' if m0['stress'] else 'idle machine'}, FIFO {m0['fifo_blocks']} blocks", fontsize=11)
    fig.tight_layout()
    out = sys.argv[2]
    tmp = out + ".tmp.png"
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


if __name__ == "__main__":
    main()
