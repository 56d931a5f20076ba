#!/usr/bin/env python3
"""rlg-allan's overlapping Allan deviation equals allantools.oadev (PyPI,
pinned in host_tools/python/requirements.txt) within 1e-9 relative.

Usage: test_allantools.py RLG_ALLAN WORK_DIR
"""
import json
import subprocess
import sys
from pathlib import Path

import allantools
import numpy as np

HEADER = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings"


def main(rlg_allan, work):
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20230156)
    n = 3000
    # White rate noise, a random walk of the rate and a constant: several slopes.
    y = 11.8 + 0.1 * rng.standard_normal(n) + np.cumsum(0.002 * rng.standard_normal(n))
    csv = work / "records.csv"
    with open(csv, "w") as f:
        f.write("# rlg-run records: allantools cross-check; sample rate 2000000 Hz, 14 bit, dither 359.000 Hz, 1 records/s\n")
        f.write(HEADER + "\n")
        for i, v in enumerate(y):
            f.write(f"{i},{i + 2.0:.9f},{v:.9f},0.000000,0.000000,{v:.9f},0x0000,718\n")
    out = work / "allan.json"
    # 1 arcsec per count over 1 s periods: the series is in deg/h as written.
    subprocess.run([rlg_allan, str(csv), "--arcsec-per-count", "1", "-o", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    ours = json.loads(out.read_text())["X"]["adev"]
    # The CSV holds 9 decimals: compare against allantools on the same rounded values.
    data = np.array([float(f"{v:.9f}") for v in y])
    taus = [p["tau_s"] for p in ours]
    t2, ad, _, _ = allantools.oadev(data, rate=1.0, data_type="freq", taus=taus)
    worst = 0.0
    for p, tau, ref in zip(ours, t2, ad):
        assert abs(p["tau_s"] - tau) < 1e-12, (p["tau_s"], tau)
        worst = max(worst, abs(p["adev_deg_h"] / ref - 1.0))
    print(f"{len(ours)} taus from 1 to {taus[-1]:.0f} s: largest relative difference {worst:.2e}")
    if worst > 1e-9:
        print("0 passed, 1 failed")
        sys.exit(1)
    print("1 passed, 0 failed")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
