#!/usr/bin/env python3
"""Calibration against its length (issue 11, item 4).

Takes the records of one or more runs (rlg-paper's records.csv: 1 record/s,
no calibration in force), calibrates on the first L seconds of each with
rlg-calib for a range of L, and plots the lock-in and offset-angle errors
against L (each run, and their rms). Writes calibration_convergence.png and
calibration_convergence.json into --out.

    calibration_convergence.py --rlg-calib build/release/host_tools/rlg-calib/rlg-calib \
        --arcsec-per-count 0.6 --lockin 150 --offset 75 --out DIR run1/records.csv run2/records.csv
"""
import argparse
import json
import math
import pathlib
import subprocess
import tempfile


def split_records(path):
    lines = pathlib.Path(path).read_text().splitlines(keepends=True)
    head = [l for l in lines if l.startswith("#")]
    body = [l for l in lines if not l.startswith("#")]
    return head + body[:1], body[1:]


def calibrate(rlg_calib, head, rows, apc, work):
    rec = work / "records.csv"
    rec.write_text("".join(head + rows))
    out = work / "cal.json"
    subprocess.run([rlg_calib, str(rec), "-o", str(out), "--arcsec-per-count", repr(apc), "--min-span", "1"],
                   check=True, capture_output=True, text=True)
    return json.loads(out.read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("records", nargs="+")
    ap.add_argument("--rlg-calib", required=True)
    ap.add_argument("--arcsec-per-count", type=float, required=True)
    ap.add_argument("--lockin", type=float, required=True, help="true lock-in, deg/h")
    ap.add_argument("--offset", type=float, required=True, help="true offset angle, deg")
    ap.add_argument("--lengths", default="30,60,90,120,150,180,240,300")
    ap.add_argument("--out", required=True)
    ap.add_argument("--label", default="")
    o = ap.parse_args()
    out = pathlib.Path(o.out)
    out.mkdir(parents=True, exist_ok=True)
    lengths = [int(x) for x in o.lengths.split(",")]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for path in o.records:
            head, body = split_records(path)
            pts = []
            for L in lengths:
                if L > len(body):  # a 300 s run has a record or two fewer (start-up): its whole length
                    if L - len(body) > 5:
                        break
                    L = len(body)
                c = calibrate(o.rlg_calib, head, body[:L], o.arcsec_per_count, work)
                pts.append({"length_s": L, "lockin_deg_h": c["lockin_deg_per_h"], "offset_deg": c["offset_angle_deg"],
                            "lockin_err_pct": 100 * (c["lockin_deg_per_h"] / o.lockin - 1),
                            "offset_err_deg": c["offset_angle_deg"] - o.offset})
            runs.append({"records": str(path), "points": pts})
    rms = []
    for i, L in enumerate(lengths):
        vals = [r["points"][i] for r in runs if i < len(r["points"])]
        L = max(v["length_s"] for v in vals) if vals else L
        if not vals:
            break
        rms.append({"length_s": L,
                    "lockin_err_pct_rms": math.sqrt(sum(v["lockin_err_pct"] ** 2 for v in vals) / len(vals)),
                    "offset_err_deg_rms": math.sqrt(sum(v["offset_err_deg"] ** 2 for v in vals) / len(vals)),
                    "runs": len(vals)})
    doc = {"lockin_true_deg_h": o.lockin, "offset_true_deg": o.offset, "runs": runs, "rms": rms, "label": o.label}
    (out / "calibration_convergence.json").write_text(json.dumps(doc, indent=2) + "\n")
    for r in rms:
        print(f"  {r['length_s']:4d} s: lock-in error {r['lockin_err_pct_rms']:.3f} % rms, "
              f"offset angle error {r['offset_err_deg_rms']:.3f} deg rms ({r['runs']} runs)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for r in runs:
        L = [p["length_s"] for p in r["points"]]
        axs[0].plot(L, [abs(p["lockin_err_pct"]) for p in r["points"]], "o-", ms=3, lw=0.8, alpha=0.6)
        axs[1].plot(L, [abs(p["offset_err_deg"]) for p in r["points"]], "o-", ms=3, lw=0.8, alpha=0.6)
    L = [r["length_s"] for r in rms]
    axs[0].plot(L, [r["lockin_err_pct_rms"] for r in rms], "k-", lw=2, label="rms over the runs")
    axs[1].plot(L, [r["offset_err_deg_rms"] for r in rms], "k-", lw=2, label="rms over the runs")
    axs[0].axhline(0.5, color="tab:red", ls="--", lw=1, label="issue 11 bound at 5 min (0.5 %)")
    axs[1].axhline(0.3, color="tab:red", ls="--", lw=1, label="issue 11 bound at 5 min (0.3 deg)")
    axs[0].set(xscale="log", yscale="log", xlabel="calibration length (s)", ylabel="|lock-in error| (%)",
               title=f"lock-in error vs calibration length {o.label}")
    axs[1].set(xscale="log", yscale="log", xlabel="calibration length (s)", ylabel="|offset angle error| (deg)",
               title="offset angle error")
    for a in axs:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "calibration_convergence.png", dpi=120)


if __name__ == "__main__":
    main()
