#!/usr/bin/env python3
"""rlg-paper's calibration against the truth (issue 11, item 4).

Runs rlg-paper (no plots) with the given arguments, reads report.json and
checks the calibrated lock-in against the true one within --lockin-pct and
the offset angle within --offset-deg. The degree-6 estimator the firmware had
was 1.1 % and 0.74 deg off on 5 min of the 12-bit gyro (issue 11).

    check_paper_calibration.py RLG_PAPER OUT_DIR --lockin-pct 0.5 --offset-deg 0.3 -- -d 300 --set ...
"""
import json
import pathlib
import subprocess
import sys


def main():
    args = sys.argv[1:]
    sep = args.index("--")
    exe, out = args[0], pathlib.Path(args[1])
    opts = dict(zip(args[2:sep:2], args[3:sep:2]))
    lock_tol = float(opts.get("--lockin-pct", 0.5))
    off_tol = float(opts.get("--offset-deg", 0.3))
    p = subprocess.run([exe, "--python", "", "-o", str(out)] + args[sep + 1:], capture_output=True, text=True)
    print(p.stdout)
    if p.returncode != 0:
        print(p.stderr)
        print(f"check_paper_calibration: FAIL: rlg-paper exited with {p.returncode}")
        return 1
    r = json.loads((out / "report.json").read_text())
    lock = 100 * (r["lockin_deg_h"] / r["lockin_true_deg_h"] - 1)
    off = r["offset_angle_deg"] - r["offset_angle_true_deg"]
    print(f"lock-in {r['lockin_deg_h']:.3f} deg/h (true {r['lockin_true_deg_h']:g}): {lock:+.3f} %; "
          f"offset angle {r['offset_angle_deg']:.3f} deg (true {r['offset_angle_true_deg']:g}): {off:+.3f} deg; "
          f"{r['span_s']:.0f} s of records")
    ok = abs(lock) <= lock_tol and abs(off) <= off_tol
    print("check_paper_calibration: " + ("passed" if ok else f"FAILED (bounds {lock_tol:g} %, {off_tol:g} deg)"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
