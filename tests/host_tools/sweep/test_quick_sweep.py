#!/usr/bin/env python3
"""The quick sweep (host_tools/rlg-sweep/sweeps/quick.toml, 8 points x 20 s)
on a local cluster of 2 workers, and what its rows must say:
- complete: every point of the expansion has a row with its measurements;
- the paper's point equals rlg-point run directly on a point built here
  from rlg-point --show-scenario paper-noisy (same seed);
- the improvement falls where it must: well above 1 at the paper's point and
  at zero input, growing with the lock-in (40 < 109 < 300 deg/h); above the
  dither bias (1.2 x) the records are flagged above_dither_bias and
  no_turnaround_sync, no record is usable and there is no improvement;
- a second run resumes: nothing is run again, the table is unchanged;
- bad input is refused naming the field (rlg-point and rlg-sweep, exit 2).

Usage: test_quick_sweep.py RLG_POINT WORK_DIR
"""
import json
import subprocess
import sys
import time
from pathlib import Path

from sweeptest import REPO, Tally, comparable, expand, rows, sweep_cmd

ABOVE_BIAS = 0x0010
NO_SYNC = 0x0200


def main(rlg_point, work):
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    t = Tally()
    sweep = REPO / "host_tools" / "rlg-sweep" / "sweeps" / "quick.toml"
    out = work / "quick"
    for f in ("results.parquet", "results.csv"):
        (out / f).unlink(missing_ok=True)
    t0 = time.monotonic()
    r = subprocess.run(sweep_cmd(sweep, "-o", out, "--rlg-point", rlg_point, "-j", 2), capture_output=True, text=True)
    print(r.stderr[-3000:])
    t.check(r.returncode == 0, f"rlg-sweep quick.toml exits 0 ({r.returncode}) in {time.monotonic() - t0:.0f} s")
    keys = expand(sweep, rlg_point)
    table = rows(out)
    t.check(len(keys) == 8 and set(keys) == set(table), f"8 points expanded, {len(table)} rows, same keys")
    need = ["arw_before_deg_rt_h", "arw_after_deg_rt_h", "arw_floor_deg_rt_h", "improvement", "after_over_floor",
            "lockin_error_percent", "offset_angle_error_deg", "x_error_rms_counts", "status_or", "records",
            "records_unflagged", "crossings", "wall_s", "firmware_version", "flag_above_dither_bias",
            "flag_no_valid_signal", "flag_orientation_reversed", "flag_dither_frequency_off"]
    t.check(all(all(c in row for c in need) for row in table.values()), "every row has every measurement column")
    # 20 s at 10 records/s: 200 output instants; the first sets the base and
    # the last is the stream's end (sample 4e7, one past the last sample): 198 records.
    t.check(all(row["records"] == 198 for row in table.values()),
            f"198 records per point ({sorted(set(row['records'] for row in table.values()))})")
    csv_lines = (out / "results.csv").read_text().splitlines()
    t.check(len(csv_lines) == 9, f"results.csv beside it: header + 8 rows ({len(csv_lines)} lines)")

    def at(col, v):
        return [row for row in table.values() if row.get(col) == v]

    # The paper's point: the base scenario itself, in the lock-in slice at 109 deg/h.
    paper = at("lockin.rate_deg_per_h", 109.0)
    if t.check(len(paper) == 1, "the paper's point is in the table"):
        paper = paper[0]
        scen = json.loads(subprocess.run([rlg_point, "--show-scenario", "paper-noisy"], capture_output=True,
                                         text=True, check=True).stdout)
        scen["truth"]["period_s"] = 0.1
        point = {"scenario": scen, "seed": 20230157, "duration_s": 20, "firmware": {"output_rate_hz": 10},
                 "analysis": {"calibration_min_span_s": 10}}
        d = subprocess.run([rlg_point, "-q", "-"], input=json.dumps(point), capture_output=True, text=True)
        t.check(d.returncode == 0, f"rlg-point runs the point directly ({d.stderr.strip()[-200:]})")
        direct = json.loads(d.stdout) if d.returncode == 0 else {}
        mine = {k: v for k, v in comparable(paper).items() if k in direct}
        t.check(len(mine) >= 30 and mine == comparable(direct),
                f"the sweep's paper point equals rlg-point run directly ({len(mine)} fields; improvement "
                f"{paper['improvement']} vs {direct.get('improvement')})")
        t.check(paper["improvement"] is not None and paper["improvement"] > 3,
                f"paper's point: improvement {paper['improvement']} > 3 (the paper: 4.9)")
        t.check(paper["after_over_floor"] is not None and paper["after_over_floor"] < 2,
                f"paper's point: ARW after / truth floor {paper['after_over_floor']} < 2")
        t.check(abs(paper["lockin_error_percent"]) < 10 and abs(paper["offset_angle_error_deg"]) < 5,
                f"paper's point: lock-in {paper['lockin_error_percent']:+.2f} % (< 10 %), offset angle "
                f"{paper['offset_angle_error_deg']:+.2f} deg (< 5 deg) from the truth")
        t.check(paper["status_or"] & (ABOVE_BIAS | NO_SYNC) == NO_SYNC and paper["records_unflagged"] >= 190,
                f"paper's point: only start-up records flagged ({paper['records_unflagged']} of {paper['records']} unflagged)")
        t.check(paper["x_error_rms_counts"] is not None and paper["x_error_rms_counts"] < 0.05,
                f"paper's point: X - truth {paper['x_error_rms_counts']} count rms < 0.05")
    imp = {v: (at("lockin.rate_deg_per_h", v) or [{}])[0].get("improvement") for v in (40.0, 109.0, 300.0)}
    t.check(None not in imp.values() and imp[40.0] < imp[109.0] < imp[300.0],
            f"improvement grows with the lock-in: {imp}")
    zero = at("input_rate_over_dither_bias", 0.0)
    t.check(len(zero) == 1 and zero[0]["improvement"] is not None and zero[0]["improvement"] > 3,
            f"zero input: improvement {zero[0]['improvement'] if zero else None} > 3")
    above = at("input_rate_over_dither_bias", 1.2)
    if t.check(len(above) == 1, "the point at 1.2 x the dither bias is in the table"):
        a = above[0]
        t.check(a["status_or"] & ABOVE_BIAS and a["status_or"] & NO_SYNC,
                f"1.2 x bias: records flagged above_dither_bias and no_turnaround_sync (status OR 0x{a['status_or']:04x})")
        t.check(a["flag_above_dither_bias"] >= 0.9 * a["records"] and a["records_unflagged"] == 0,
                f"1.2 x bias: {a['flag_above_dither_bias']} of {a['records']} records above the bias, "
                f"{a['records_unflagged']} usable")
        t.check(a["improvement"] is None and not a["calibrated"] and a["crossings"] < 0.01 * paper["crossings"],
                f"1.2 x bias: no improvement, no calibration ({a['calibration_error']!r}), "
                f"{a['crossings']} crossings")
        t.check(a["input_rate_deg_h"] > a["dither_bias_deg_h"] * 1.19,
                f"1.2 x bias: input {a['input_rate_deg_h']:.0f} deg/h, bias {a['dither_bias_deg_h']:.0f} deg/h")

    # Resume: nothing to run, the table as it was.
    before = (out / "results.parquet").read_bytes()
    r = subprocess.run(sweep_cmd(sweep, "-o", out, "--rlg-point", rlg_point, "-j", 2, "--no-plots"),
                       capture_output=True, text=True)
    t.check(r.returncode == 0 and "8 already in" in r.stderr and "0 to run" in r.stderr,
            f"a second run resumes: {r.stderr.strip().splitlines()[0] if r.stderr.strip() else r.returncode}")
    t.check((out / "results.parquet").read_bytes() == before, "the resumed run leaves the table unchanged")
    t.check(all((out / "plots" / f"{s}.png").stat().st_size > 10000 for s in ("lockin", "input-rate", "bits")),
            "pictures: one per slice")

    # The envelope table: one row per cell, its verdict from that cell's own rows.
    env = (out / "envelope.md").read_text() if (out / "envelope.md").is_file() else ""
    cells = [ln for ln in env.splitlines() if ln.startswith("| ") and "| improvement |" not in ln]
    t.check(len(cells) == 8, f"envelope.md: 8 cells ({len(cells)})")
    above_line = [ln for ln in cells if ln.startswith("| 1.2 |")]
    t.check(len(above_line) == 1 and above_line[0].rstrip().endswith("| flagged |")
            and "| 100.0 % |" in above_line[0] and "above_dither_bias" in above_line[0], f"envelope.md, 1.2 x bias: {above_line}")
    from rlg_sweep import envelope
    if isinstance(paper, dict):
        v = envelope.classify([paper])
        t.check(v["at_floor"] == (0.90 <= paper["after_over_floor"] <= 1.10) and not v["flagged"]
                and v["calibrated"] == (abs(paper["lockin_error_percent"]) <= 1.0),
                f"envelope of the paper's point follows its row ({v['at_floor']}, {v['calibrated']}, {v['flagged']})")
    good = {"after_over_floor": 1.02, "lockin_error_percent": -0.4, "lockin_se_percent": 0.3, "records": 100,
            "records_unflagged": 100, "improvement": 5.0}
    off = dict(good, after_over_floor=1.3)
    unmeasured = dict(good, after_over_floor=None)
    flagged = dict(good, records_unflagged=0, flag_crossing_rejected=100, after_over_floor=None,
                   lockin_error_percent=None)
    frozen = dict(good, after_over_floor=0.03)  # a gyro in dynamic lock-in: its output misses the noise
    c = [envelope.classify(x) for x in ([good, good], [good, off], [good, unmeasured], [flagged, flagged],
                                        [good, dict(good, lockin_error_percent=1.5)], [frozen, good])]
    t.check([(x["at_floor"], x["calibrated"], x["flagged"], x["unflagged_off_floor"]) for x in c]
            == [(True, True, False, False), (False, True, False, True), (False, True, False, False),
                (False, False, True, False), (True, False, False, False), (False, True, False, True)]
            and c[3]["flags"] == ["crossing_rejected"],
            "envelope verdicts: every seed at the floor, one seed off (unflagged off floor), one unmeasured, "
            "all flagged, one seed's calibration 1.5 % off, one seed far below the floor (unflagged off floor)")
    # The calibration against its own statistics: 1.5 % off with a standard error of 0.6 % is within 3 of
    # them (a longer calibration would do), with 0.3 % it is 5 of them (a bias); a row without one says nothing.
    st = [envelope.classify(x) for x in ([good, dict(good, lockin_error_percent=1.5, lockin_se_percent=0.6)],
                                         [good, dict(good, lockin_error_percent=1.5)],
                                         [good, dict(good, lockin_se_percent=None)])]
    t.check([(x["calibrated"], x["within_stats"], round(x["lockin_error_sigmas_max"], 2)) for x in st]
            == [(False, True, 2.5), (False, False, 5.0), (True, False, 1.33)],
            f"envelope: calibration within 3 standard errors or not "
            f"{[(x['calibrated'], x['within_stats'], x['lockin_error_sigmas_max']) for x in st]}")

    # Bad input, named.
    bad = {"scenario": {"adc": {"bitz": 12}}, "seed": 1, "duration_s": 5}
    r = subprocess.run([rlg_point, "-"], input=json.dumps(bad), capture_output=True, text=True)
    t.check(r.returncode == 2 and "scenario.adc.bitz: unknown field" in r.stderr, f"rlg-point: {r.stderr.strip()}")
    bad = {"scenario": {}, "seed": 1, "duration_s": 5, "firmware": {"output_rate_hz": 7}}
    r = subprocess.run([rlg_point, "-"], input=json.dumps(bad), capture_output=True, text=True)
    t.check(r.returncode == 2 and "firmware.output_rate_hz" in r.stderr, f"rlg-point: {r.stderr.strip()}")
    bad_sweep = work / "bad.toml"
    bad_sweep.write_text(sweep.read_text().replace('field = "adc.bits"', 'field = "adc.bitz"'))
    r = subprocess.run(sweep_cmd(bad_sweep, "--rlg-point", rlg_point, "--dry-run"), capture_output=True, text=True)
    t.check(r.returncode == 2 and "slice 'bits'" in r.stderr and "adc.bitz: unknown field" in r.stderr,
            f"rlg-sweep: {r.stderr.strip()}")
    bad_sweep.write_text(sweep.read_text().replace("values = [12]", "values = []"))
    r = subprocess.run(sweep_cmd(bad_sweep, "--rlg-point", rlg_point, "--dry-run"), capture_output=True, text=True)
    t.check(r.returncode == 2 and "slice 'bits'.axis[0].values: expected a non-empty list" in r.stderr,
            f"rlg-sweep: {r.stderr.strip()}")

    # The sweep file's own arithmetic (no run): ranges and consistent overrides.
    from rlg_sweep import sweepfile
    f = work / "ranges.toml"
    f.write_text('name = "r"\nbase = "paper"\nduration_s = 5\n[[slice]]\nname = "a"\n'
                 '[[slice.axis]]\nfield = "adc.bits"\nrange = {start = 10, stop = 16, step = 2}\n'
                 '[[slice.axis]]\nfield = "lockin.rate_deg_per_h"\nrange = {start = 20, stop = 400, num = 3, log = true}\n')
    sw = sweepfile.load(f)
    bits, lock = sw.slices[0].axes[0].values, sw.slices[0].axes[1].values
    t.check(bits == [10, 12, 14, 16] and all(type(b) is int for b in bits), f"integer step range: {bits}")
    t.check(len(lock) == 3 and abs(lock[1] - (20 * 400) ** 0.5) < 1e-9 and lock[2] == 400,
            f"log range: {lock}")
    doc = {"input": {"kind": "earth", "latitude_deg": 28.2, "axis": "up"},
           "dither": {"peak_beat_hz": 150000.0}}
    sweepfile.set_field(doc, "input.rate_deg_per_h", 1000.0)
    sweepfile.set_field(doc, "dither.amplitude_arcsec", 100.0)
    t.check(doc == {"input": {"kind": "constant", "rate_deg_per_h": 1000.0}, "dither": {"amplitude_arcsec": 100.0}},
            f"a constant rate makes the input constant, an amplitude replaces the peak beat: {doc}")
    return t.finish()


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
