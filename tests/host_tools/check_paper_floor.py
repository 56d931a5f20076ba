#!/usr/bin/env python3
"""rlg-paper's truth floor (issue 11, item 2) on a short run.

Runs rlg-paper (no plots), reads its report.json and checks that the truth
floor is reported (`arw_floor_deg_rt_h`, its slope line, the floor's Allan
deviations) and that the ARW after compensation is within --tol of it by the
IEEE 952 fit and by the -1/2 slope line (over the same taus). G and the floor share the intrinsic
noise's realisation, so their ratio is much tighter than either ARW's own
uncertainty: what is left is the firmware's angle noise at the turnarounds
and the calibration's error. The degree-6 estimator the firmware had gave
1.1-1.2 here by the fit (issue 11: 20 % over the floor).

    check_paper_floor.py RLG_PAPER OUT_DIR --tol 0.03 -- -d 180 [--set ...]
"""
import json
import pathlib
import subprocess
import sys


def main():
    args = sys.argv[1:]
    sep = args.index("--")
    exe, out = args[0], pathlib.Path(args[1])
    tol = 0.03
    if "--tol" in args[:sep]:
        tol = float(args[args.index("--tol") + 1])
    cmd = [exe, "--python", "", "-o", str(out)] + args[sep + 1:]
    p = subprocess.run(cmd, capture_output=True, text=True)
    print(p.stdout)
    if p.returncode != 0:
        print(p.stderr)
        print(f"check_paper_floor: FAIL: rlg-paper exited with {p.returncode}")
        return 1
    rep = json.loads((out / "report.json").read_text())
    ok = True
    for key in ("arw_floor_deg_rt_h", "arw_floor_slope_line_deg_rt_h", "arw_floor_slope_line_on_after_taus_deg_rt_h",
                "arw_after_deg_rt_h",
                "arw_after_slope_line_deg_rt_h", "noise_fit_floor"):
        if key not in rep:
            print(f"check_paper_floor: FAIL: report.json has no {key}")
            ok = False
    if not ok:
        return 1
    if not any("floor" in p for p in rep["adev_deg_h"]):
        print("check_paper_floor: FAIL: no floor in adev_deg_h")
        return 1
    if "truth floor (input + intrinsic)" not in p.stdout:
        print("check_paper_floor: FAIL: the table does not print the floor")
        return 1
    # The floor itself is the simulated intrinsic noise (3.0e-4 deg/sqrt(h)) within the run's statistics.
    fit = rep["arw_after_deg_rt_h"] / rep["arw_floor_deg_rt_h"]
    # The slope lines over the same taus (each curve's own -1/2 run may differ on a short run).
    line = rep["arw_after_slope_line_deg_rt_h"] / rep["arw_floor_slope_line_on_after_taus_deg_rt_h"]
    print(f"floor {rep['arw_floor_deg_rt_h']:.4e} (slope line {rep['arw_floor_slope_line_deg_rt_h']:.4e}); "
          f"after / floor: fit {fit:.4f}, slope line {line:.4f} (tolerance {tol:g})")
    if not 0.5 < rep["arw_floor_deg_rt_h"] / 3.0e-4 < 1.5:
        print("check_paper_floor: FAIL: the floor is not the simulated intrinsic noise")
        ok = False
    for name, r in (("fit", fit), ("slope line", line)):
        if abs(r - 1) > tol:
            print(f"check_paper_floor: FAIL: ARW after / floor by the {name} is {r:.4f}, beyond 1 +- {tol:g}")
            ok = False
    print("check_paper_floor: " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
