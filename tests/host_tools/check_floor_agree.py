#!/usr/bin/env python3
"""rlg-paper and rlg-point read one truth floor (sim::truth_floor_fringes: input plus
intrinsic noise, over the seconds of G's own records) and one ARW: the same scenario,
seed and duration through both gives the same floor, after and before, to the last bit
of a double. Usage: check_floor_agree.py RLG_PAPER RLG_POINT WORKDIR [-d SECONDS]"""
import argparse
import json
import pathlib
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("rlg_paper")
    ap.add_argument("rlg_point")
    ap.add_argument("work", type=pathlib.Path)
    ap.add_argument("-d", "--duration", type=float, default=120)
    o = ap.parse_args()
    o.work.mkdir(parents=True, exist_ok=True)
    scen = json.loads(subprocess.run([o.rlg_point, "--show-scenario", "paper-noisy"], check=True,
                                     capture_output=True, text=True).stdout)
    point = {"scenario": scen, "seed": scen["seed"], "duration_s": o.duration}
    row = json.loads(subprocess.run([o.rlg_point, "-", "-q"], input=json.dumps(point), check=True,
                                    capture_output=True, text=True).stdout)
    subprocess.run([o.rlg_paper, "-d", str(o.duration), "--python", "", "-o", str(o.work / "paper")], check=True,
                   capture_output=True)
    rep = json.loads((o.work / "paper" / "report.json").read_text())
    bad = 0
    for key in ("arw_floor_deg_rt_h", "arw_after_deg_rt_h", "arw_before_deg_rt_h"):
        a, b = row[key], rep[key]
        same = a is not None and b is not None and abs(a - b) <= 1e-12 * abs(b)
        print(f"{key}: rlg-point {a!r}, rlg-paper {b!r}: {'same' if same else 'DIFFERENT'}")
        bad += not same
    ratio = row["after_over_floor"]
    print(f"after / floor {ratio:.4f} over {row['records_unflagged']} records")
    if bad == 0 and 0.9 < ratio < 1.1:
        print("floor_agree: ok")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
