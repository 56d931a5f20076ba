#!/usr/bin/env python3
"""The probes of issue 12 (no silent loss in the host tools) and, in
probes_fds_paths_signals.py, of issue 22 (nor whatever the file descriptors,
pipes, paths and signals): each a test that fails on the behaviour its issue
found: the programs run as a user runs them, and what they print, their exit
codes and the files they leave are checked.

    probes.py BIN_DIR WORK_DIR CAPTURE_DIR fixture     # records, logs and captures the probes share
    probes.py BIN_DIR WORK_DIR CAPTURE_DIR PROBE        # one probe (ctest: robust.PROBE)
    probes.py BIN_DIR WORK_DIR CAPTURE_DIR --list       # the probe names

CAPTURE_DIR is rlg_sim.capture_for_replay's 3 s capture. Standard library
only. Prints "PROBE: ok" or "PROBE: FAIL ..." (exit 1).
"""
import filecmp
import json
import os
import re
import shutil
import subprocess
import sys

BIN = WORK = CAPTURE = None
PROBES = {}
sys.modules.setdefault("probes", sys.modules[__name__])  # the other probe module registers here, run as a script


def probe(fn):
    PROBES[fn.__name__] = fn
    return fn


class Fail(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Fail(what)


def run(*args, expect=None, timeout=300, stdin=None):
    """Run a program of BIN_DIR (args[0] is its name); returns (rc, stdout, stderr)."""
    cmd = [os.path.join(BIN, args[0])] + [str(a) for a in args[1:]]
    p = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout, stdin=stdin)
    if expect is not None and p.returncode != expect:
        raise Fail(f"{' '.join(cmd)}: exit code {p.returncode}, expected {expect}\nstdout: {p.stdout[-2000:]}\n"
                   f"stderr: {p.stderr[-2000:]}")
    return p.returncode, p.stdout, p.stderr


def has(text, pattern, what):
    check(re.search(pattern, text, re.S) is not None, f"{what}: /{pattern}/ not in:\n{text[-3000:]}")


def w(*parts):
    return os.path.join(WORK, *parts)


def fresh(name):
    d = w(name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def no_temp_files(d):
    left = [f for f in os.listdir(d) if ".tmp-" in f]
    check(not left, f"temporary files left in {d}: {left}")


def read_csv_records(path):
    """The record lines of a records CSV (after the column line)."""
    with open(path) as f:
        lines = f.read().split("\n")
    i = lines.index("sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings")
    return [ln for ln in lines[i + 1:] if ln]


def records_text(path):
    with open(path) as f:
        return f.read()


def write(path, text):
    with open(path, "w") as f:
        f.write(text)


def sidecar():
    with open(os.path.join(CAPTURE, "capture.json")) as f:
        return json.load(f)


def sidecar_variant(name, change):
    """A copy of the fixture capture's sidecar with `change(j)` applied, beside its data."""
    d = fresh(name)
    j = sidecar()
    change(j)
    os.symlink(os.path.join(CAPTURE, "capture.bin"), os.path.join(d, "capture.bin"))
    with open(os.path.join(d, "capture.json"), "w") as f:
        f.write(j if isinstance(j, str) else json.dumps(j))
    return os.path.join(d, "capture.json")


GOOD = "good records: must not be touched\n"


def guarded(d, name="out.csv"):
    """An existing output with known contents (a refusal must leave it so)."""
    p = os.path.join(d, name)
    write(p, GOOD)
    return p


def untouched(p):
    check(records_text(p) == GOOD, f"{p} was touched: {records_text(p)[:200]!r}")


# ---------------------------------------------------------------- fixture

@probe
def fixture():
    os.makedirs(WORK, exist_ok=True)
    cap = os.path.join(CAPTURE, "capture.json")
    # 3 s at 100 records/s: 299 records (the first ~35 flagged front_end_not_ready), and the CAN frames.
    run("rlg-run", "--capture", cap, "-r", "100", "-o", w("rec100.csv"), "--candump", w("bus.log"), "-q", expect=0)
    # The same at 10 records/s for the calibration probes (--min-span 1).
    run("rlg-run", "--capture", cap, "-r", "10", "-o", w("rec10.csv"), "-q", expect=0)
    run("rlg-calib", w("rec10.csv"), "--capture", cap, "--min-span", "1", "-o", w("cal.json"), expect=0)
    run("rlg-canlog", "--log", w("bus.log"), "-o", w("bus.csv"), expect=0)


# ---------------------------------------------------------------- outputs and faults

@probe
def run_out_dev_full():
    rc, out, err = run("rlg-run", "--capture", os.path.join(CAPTURE, "capture.json"), "--out", "/dev/full", "-q", expect=1)
    has(err, r"/dev/full: write failed: No space left on device", "the file and errno")
    check("wrote" not in out, "it must not say it wrote")


@probe
def run_candump_dev_full():
    d = fresh("run_candump_dev_full")
    rc, out, err = run("rlg-run", "--capture", os.path.join(CAPTURE, "capture.json"), "-r", "100", "-o",
                       os.path.join(d, "r.csv"), "--candump", "/dev/full", "-q", expect=1)
    has(err, r"/dev/full: write failed: No space left on device", "the file and errno")
    check(not os.path.exists(os.path.join(d, "r.csv")), "no records file after a failed run")
    no_temp_files(d)


@probe
def calib_missing_folder():
    d = fresh("calib_missing_folder")
    target = os.path.join(d, "missing_dir", "cal.json")
    rc, out, err = run("rlg-calib", w("rec10.csv"), "--capture", os.path.join(CAPTURE, "capture.json"), "--min-span", "1",
                       "-o", target, expect=1)
    has(err, r"missing_dir/cal\.json: cannot create a temporary file in .*missing_dir: No such file or directory",
        "the file and errno")
    check("wrote" not in out, "it must not say it wrote")
    check(not os.path.exists(os.path.join(d, "missing_dir")), "no folder made")


@probe
def calib_dev_full():
    rc, out, err = run("rlg-calib", w("rec10.csv"), "--min-span", "1", "-o", "/dev/full", expect=1)
    has(err, r"/dev/full: write failed: No space left on device", "the file and errno")
    check("wrote" not in out, "it must not say it wrote")


@probe
def allan_dev_full():
    rc, out, err = run("rlg-allan", w("rec100.csv"), "--capture", os.path.join(CAPTURE, "capture.json"), "-o", "/dev/full",
                       expect=1)
    has(err, r"/dev/full: write failed: No space left on device", "the file and errno")
    check("wrote" not in out, "it must not say it wrote")


@probe
def allan_missing_folder():
    rc, out, err = run("rlg-allan", w("rec100.csv"), "--capture", os.path.join(CAPTURE, "capture.json"), "-o",
                       w("no_such_dir", "allan.json"), expect=1)
    has(err, r"no_such_dir/allan\.json: cannot create a temporary file .*No such file or directory", "the file and errno")


@probe
def canlog_dev_full():
    csv = w("canlog_devfull.csv")
    for opts in (["-o", "/dev/full"], ["-o", csv, "--summary", "/dev/full"], ["-o", csv, "--candump-out", "/dev/full"]):
        rc, out, err = run("rlg-canlog", "--log", w("bus.log"), *opts, expect=1)
        has(err, r"/dev/full: write failed: No space left on device", f"{opts}: the file and errno")


@probe
def sim_refusal_keeps_the_capture():
    d = fresh("sim_keep")
    run("rlg-sim", "-d", "0.2", "-o", d, "-q", expect=0)
    before = {f: records_text(os.path.join(d, f)) if not f.endswith(".bin") else None for f in os.listdir(d)}
    size = os.path.getsize(os.path.join(d, "capture.bin"))
    rc, out, err = run("rlg-sim", "-d", "0.3", "--set", "adc.bits=14.5", "-o", d, "-q", expect=2)
    has(err, r"adc\.bits: expected an integer in \[8, 16\], got number \(14\.5\)", "the field and the value")
    rc, out, err = run("rlg-sim", "-d", "1000000", "-o", d, "-q", expect=1)  # does not fit on the disk
    check(os.path.getsize(os.path.join(d, "capture.bin")) == size, "capture.bin was touched")
    for f, text in before.items():
        if text is not None:
            check(records_text(os.path.join(d, f)) == text, f"{f} was touched")
    no_temp_files(d)


@probe
def sim_free_space_is_checked_first():
    d = w("sim_space", "out")
    shutil.rmtree(w("sim_space"), ignore_errors=True)
    rc, out, err = run("rlg-sim", "-d", "1000000", "-o", d, "-q", expect=1, timeout=120)
    m = re.search(r"not enough free disk space: the capture \(capture\.bin and the truth files\) needs (\d+) bytes "
                  r"\(([0-9.e+]+) GB\), the file system has (\d+) bytes \(([0-9.e+]+) GB\) free", err)
    check(m is not None, f"the refusal with the numbers: {err}")
    need, free = int(m.group(1)), int(m.group(3))
    check(need >= 8_000_000_000_000, f"1e6 s at 2 MHz is at least 8e12 bytes of samples, said {need}")
    st = os.statvfs(WORK)
    check(abs(free - st.f_bavail * st.f_frsize) < 2e9, f"free {free} is not the file system's {st.f_bavail * st.f_frsize}")
    check(not os.path.exists(d), "nothing made before the refusal")


@probe
def run_refusals_keep_the_output():
    d = fresh("run_keep")
    out = guarded(d)
    cap = os.path.join(CAPTURE, "capture.json")
    cases = [
        (["--capture", cap, "--output-rate", "7"], r"output rate: 7 records/s gives an output period of 285714 samples"),
        (["--raw", os.path.join(CAPTURE, "capture.bin"), "--fs", "1e8", "--bits", "14", "--dither-frequency", "359"],
         r"sample rate: 100000000 Hz is outside \[100000, 20000000\] Hz"),
        (["--capture", cap, "--dither-frequency", "1e9"], r"dither frequency: 1000000000 Hz is outside \[50, 2000\] Hz"),
    ]
    for args, msg in cases:
        rc, o, err = run("rlg-run", *args, "-o", out, "--candump", os.path.join(d, "out.log"), "-q", expect=2)
        has(err, msg, " ".join(args))
        untouched(out)
        check(not os.path.exists(os.path.join(d, "out.log")), "no candump log after a refusal")
    no_temp_files(d)


@probe
def run_late_bad_code_leaves_no_records():
    d = fresh("late_code")
    with open(os.path.join(CAPTURE, "capture.bin"), "rb") as f:
        data = bytearray(f.read())
    data[-4:-2] = (0x7FFF).to_bytes(2, "little")  # the last pair's ch1: far outside 14 bits
    with open(os.path.join(d, "capture.bin"), "wb") as f:
        f.write(data)
    j = sidecar()
    with open(os.path.join(d, "capture.json"), "w") as f:
        json.dump(j, f)
    out = guarded(d)
    rc, o, err = run("rlg-run", "--capture", os.path.join(d, "capture.json"), "-r", "10", "-o", out, "-q", expect=2)
    pairs = len(data) // 4
    has(err, rf"sample pair {pairs - 1} holds code 32767 outside the 14-bit range", "the pair and the code")
    untouched(out)
    fresh_out = os.path.join(d, "new.csv")
    run("rlg-run", "--capture", os.path.join(d, "capture.json"), "-r", "10", "-o", fresh_out, "-q", expect=2)
    check(not os.path.exists(fresh_out), "partial records appeared")
    no_temp_files(d)


@probe
def paper_plots_failure_is_an_error():
    d = fresh("paper_plots")
    rc, out, err = run("rlg-paper", "-s", "paper", "-d", "65", "-o", d, "--python", "/bin/false", expect=1, timeout=600)
    has(err, r"rlg-paper: the plots failed \(/bin/false .*exit status 1\)", "the failure and its status")
    check(os.path.exists(os.path.join(d, "records.csv")) and os.path.exists(os.path.join(d, "report.json")),
          "the records and the report are whole and in place")
    no_temp_files(d)
    # The plot script itself (with the project's Python): each figure drawn into a temporary file and
    # renamed; one that cannot be put in place fails the script (exit 1, naming it), no temporary file stays.
    python, script = os.environ.get("RLG_PYTHON", ""), os.environ.get("RLG_PLOTS_SCRIPT", "")
    if not (python and os.path.exists(python)):
        print("(no RLG_PYTHON: the plot script is not run)")
        return
    os.makedirs(os.path.join(d, "fig5_allan.png"))  # a folder where the last figure goes
    p = subprocess.run([python, script, d], capture_output=True, text=True, timeout=300)
    check(p.returncode == 1, f"plot script exit {p.returncode}: {p.stderr[-1500:]}")
    has(p.stderr, r"rlg_plots\.py: .*fig5_allan\.png", "the figure it could not write")
    for f in ("fig2_x_before.png", "fig3_y_z.png", "fig4_g_after.png"):
        check(os.path.getsize(os.path.join(d, f)) > 10000, f"{f} in place")
    no_temp_files(d)
    os.rmdir(os.path.join(d, "fig5_allan.png"))
    p = subprocess.run([python, script, d], capture_output=True, text=True, timeout=300)
    check(p.returncode == 0 and os.path.getsize(os.path.join(d, "fig5_allan.png")) > 10000, f"plots: {p.stderr[-1500:]}")
    no_temp_files(d)


@probe
def paper_refusal_keeps_the_folder():
    d = fresh("paper_keep")
    rec = guarded(d, "records.csv")
    rep = guarded(d, "report.json")
    # 20 s is too short to calibrate (60 s): refused after the run, before anything is written.
    rc, out, err = run("rlg-paper", "-s", "paper", "-d", "20", "-o", d, "--python", "/bin/false", expect=1, timeout=300)
    has(err, r"too short: at least 60 s are needed", "the refusal")
    untouched(rec)
    untouched(rep)


# ---------------------------------------------------------------- numbers

@probe
def run_options_never_wrap():
    cap = os.path.join(CAPTURE, "capture.json")
    for args, msg in [
        (["--output-rate", "4294968.296"], r"output rate: 4294968\.296 records/s is outside \[0\.001, 1000\]"),
        (["--dither-frequency", "4295326.296"], r"dither frequency: 4295326\.296 Hz is outside \[50, 2000\] Hz"),
        (["--window", "65696"], r"window half width: 65696 samples is outside \[16, 1528\] samples"),
        (["--window", "4294967312"], r"--window"),
        (["--estimate", "4294967896"], r"--estimate"),
        (["--boxcar", "65537"], r"boxcar: 65537 turnarounds is outside \[1, 16\]"),
        (["--dither-frequency", "-359"], r"--dither-frequency"),
    ]:
        d = fresh("wrap")
        out = guarded(d)
        rc, o, err = run("rlg-run", "--capture", cap, *args, "-o", out, "-q")
        check(rc == 2, f"{args}: exit code {rc}, expected 2")  # CLI11's own refusals included
        has(err, msg, " ".join(args))
        untouched(out)


@probe
def other_options_are_checked():
    # Each was taken before without a word (a negative duration meant "the default", a negative seed wrapped).
    shutil.rmtree(w("neg"), ignore_errors=True)
    for args, msg in [(["rlg-sim", "-d", "-5", "-o", w("neg"), "-q"], r"--duration"),
                      (["rlg-sim", "--seed", "-1", "-d", "0.1", "-o", w("neg"), "-q"], r"--seed"),
                      (["rlg-run", "--simulate", "paper", "-d", "-5", "-o", w("neg.csv"), "-q"], r"--duration"),
                      (["rlg-paper", "-d", "-5", "-o", w("negp")], r"--duration"),
                      (["rlg-paper", "-d", "70", "--arcsec-per-count", "-1", "-o", w("negp")], r"--arcsec-per-count"),
                      (["rlg-canlog", "-i", "rlgnone0", "-d", "-5"], r"--duration"),
                      (["rlg-calib", w("rec10.csv"), "--fs", "-2e6", "-o", w("neg.json")], r"--fs"),
                      (["rlg-calib", w("rec10.csv"), "--fs", "1e6", "--min-span", "1", "-o", w("neg.json")],
                       r"--fs 1000000 Hz, but .*rec10\.csv says its records were made at 2000000 Hz")]:
        rc, o, err = run(*args)
        check(rc != 0, f"{args}: accepted")
        has(err + o, msg, " ".join(args))
    check(not os.path.exists(w("neg")) and not os.path.exists(w("neg.json")), "nothing written")


@probe
def sidecar_sample_pairs_beyond_the_size_check():
    for value, text in [(2 ** 62 + 10 ** 7, "4611686018437387904"), (2 ** 63, "9223372036854775808"),
                        (-5, "-5")]:
        side = sidecar_variant("pairs", lambda j: j.update(sample_pairs=value))
        rc, o, err = run("rlg-run", "--capture", side, "-o", w("pairs.csv"), "-q", expect=2)
        has(err, rf"capture\.json: sidecar field \"sample_pairs\": {text} pairs is out of range \[0, 2305843009213693952\]",
            f"sample_pairs = {value}")
        check("negative" not in err, "2^63 is not negative")


@probe
def sidecar_bits_and_types():
    cases = [
        (lambda j: j.update(bits=14.5), r"sidecar field \"bits\": expected an integer in \[2, 16\] bits, got number \(14\.5\)"),
        (lambda j: j.update(bits=-14), r"sidecar field \"bits\": -14 bits is out of range \[2, 16\]"),
        (lambda j: j.update(sample_pairs=6e6), r"sidecar field \"sample_pairs\": expected an integer .*got number \(6000000\.0\)"),
        (lambda j: j.update(sample_rate_hz=None), r"sidecar field \"sample_rate_hz\": expected a number in .*got null"),
        (lambda j: j.update(sample_rate_hz="2000000"), r"sidecar field \"sample_rate_hz\": expected a number .*got string"),
        (lambda j: j["scenario"]["dither"].update(frequency_hz="359"),
         r"sidecar field \"scenario\.dither\.frequency_hz\": expected a number .*got string"),
        (lambda j: j.update(channels=2.0), r"sidecar field \"channels\": expected an integer .*got number \(2\.0\)"),
    ]
    for change, msg in cases:
        side = sidecar_variant("types", change)
        rc, o, err = run("rlg-run", "--capture", side, "-o", w("types.csv"), "-q", expect=2)
        has(err, r"types/capture\.json: " + msg, msg)
        check("json.exception" not in err and "type_error" not in err, f"raw library text: {err}")


@probe
def capture_is_a_folder():
    for prog, args in [("rlg-run", ["--capture", CAPTURE, "-q"]), ("rlg-paper", ["--capture", CAPTURE, "-o", w("pfold")]),
                       ("rlg-sim", ["-s", CAPTURE, "-o", w("sfold"), "-q"]), ("rlg-run", ["--simulate", CAPTURE, "-q"]),
                       ("rlg-allan", [w("rec100.csv"), "--capture", CAPTURE]),
                       ("rlg-calib", [w("rec10.csv"), "--capture", CAPTURE, "--min-span", "1", "-o", w("fold.json")])]:
        rc, o, err = run(prog, *args)
        check(rc in (1, 2), f"{prog}: exit code {rc}")
        has(err, re.escape(CAPTURE) + r": is a folder", prog)
        check("underflow" not in err and "json.exception" not in err, f"{prog}: raw library text: {err}")


def calibration_variant(name, change):
    with open(w("cal.json")) as f:
        j = json.load(f)
    change(j)
    p = w(name + ".json")
    write(p, j if isinstance(j, str) else json.dumps(j))
    return p


@probe
def calibration_q40_never_wraps():
    cap = os.path.join(CAPTURE, "capture.json")
    p = calibration_variant("cal_wrap", lambda j: j.update(a_q40=2 ** 64 - 95564146))
    d = fresh("calwrap")
    out = guarded(d)
    rc, o, err = run("rlg-run", "--capture", cap, "--calibration", p, "-o", out, "-q", expect=2)
    has(err, r"cal_wrap\.json: a_q40: 18446744073613987470 is beyond \+-2199023255", "the value as written")
    untouched(out)
    rc, o, err = run("rlg-allan", w("rec100.csv"), "--capture", cap, "--calibration", p, "-o", w("cw.json"), expect=2)
    has(err, r"a_q40: 18446744073613987470 is beyond", "rlg-allan too")
    rc, o, err = run("rlg-canlog", "-i", "rlgnone0", "--set-calibration", p, expect=2)
    has(err, r"bad calibration: .*a_q40: 18446744073613987470 is beyond", "rlg-canlog too")


@probe
def calibration_fields_must_agree():
    cap = os.path.join(CAPTURE, "capture.json")
    with open(w("cal.json")) as f:
        good = json.load(f)
    cases = [
        (lambda j: j.update(a_q40=j["a_q40"] + 2), r"a_q40: -?\d+ disagrees with a = .*: round\(a x 2\^40\) = "),
        (lambda j: j.update(b=j["b"] * 1.5), r"b_q40: -?\d+ disagrees with b = "),
        (lambda j: j.update(a_q40=2199023256, a=2199023256 / 2 ** 40), r"a_q40: 2199023256 is beyond \+-2199023255"),
        (lambda j: j.update(a_q40=str(j["a_q40"])), r"a_q40: expected an integer .*got string"),
        (lambda j: j.update(b_q40=None), r"b_q40: expected an integer .*got null"),
        (lambda j: j.update(a_q40=float(j["a_q40"])), r"a_q40: expected an integer .*got number"),
        (lambda j: j.update(sample_rate_hz=1e6), r"sample_rate_hz: made at 1000000 Hz, this run samples at 2000000 Hz"),
        (lambda j: j.update(sample_rate_hz="2e6"), r"sample_rate_hz: expected a number .*got string"),
    ]
    for change, msg in cases:
        p = calibration_variant("cal_bad", change)
        rc, o, err = run("rlg-run", "--capture", cap, "--calibration", p, "-o", w("calbad.csv"), "-q", expect=2)
        has(err, r"bad calibration: .*cal_bad\.json: " + msg, msg)
    # The good one is accepted, and one without sample_rate_hz (written by hand) with a warning.
    run("rlg-run", "--capture", cap, "--calibration", w("cal.json"), "-o", w("calgood.csv"), "-q", expect=0)
    p = calibration_variant("cal_norate", lambda j: j.pop("sample_rate_hz"))
    rc, o, err = run("rlg-run", "--capture", cap, "--calibration", p, "-o", w("calnorate.csv"), "-q", expect=0)
    has(err, r"warning: .*cal_norate\.json: no sample_rate_hz: cannot check that it was made at this run's 2000000 Hz", "")
    check(good["sample_rate_hz"] == 2e6, "rlg-calib writes the sample rate it used")


@probe
def calib_refuses_a_non_finite_result():
    d = fresh("nonfinite")
    lines = records_text(w("rec10.csv")).split("\n")
    i = lines.index("sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings")
    cells = lines[i + 10].split(",")
    cells[2] = "1e308"
    lines[i + 10] = ",".join(cells)
    write(os.path.join(d, "rec.csv"), "\n".join(lines))
    out = guarded(d, "cal.json")
    rc, o, err = run("rlg-calib", os.path.join(d, "rec.csv"), "--min-span", "1", "-o", out, expect=2)
    has(err, r"cannot calibrate: the regression gives a = -?(nan|inf): the records' X, Y, Z overflow the covariance sums "
             r"\(largest \|X\| 1e\+308", "the refusal")
    untouched(out)


# ---------------------------------------------------------------- readers

def records_variant(name, edit):
    lines = records_text(w("rec10.csv")).split("\n")
    i = lines.index("sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings")
    text = edit(lines, i)
    p = w(name + ".csv")
    write(p, text)
    return p


@probe
def records_cut_in_the_last_field():
    def cut(lines, i):
        body = "\n".join(lines).rstrip("\n")
        last = body.rfind(",")
        return body[:last + 2]  # crossings 718 -> 7, no newline
    p = records_variant("cut", cut)
    n = len(read_csv_records(w("rec10.csv")))
    rc, o, err = run("rlg-calib", p, "--min-span", "1", "-o", w("cut.json"), expect=2)
    has(err, rf"cut\.csv:\d+: the last record has no newline: the file was cut short", "the cut line")
    check(not os.path.exists(w("cut.json")), "no calibration from a cut file")
    rc, o, err = run("rlg-allan", p, "--arcsec-per-count", "0.6", "-o", w("cut_allan.json"), expect=2)
    has(err, r"the last record has no newline", "rlg-allan too")
    check(n > 5, "fixture")


@probe
def records_sequence_must_be_whole_and_rising():
    for bad, msg in [("1e20", r"field sequence is not a whole number \(decimal digits\): \"1e20\""),
                     ("30.5", r"field sequence is not a whole number \(decimal digits\): \"30.5\""),
                     ("-1", r"field sequence is not a whole number"),
                     ("4294967296", r"field sequence = 4294967296 is beyond 32 bits")]:
        def edit(lines, i, bad=bad):
            cells = lines[i + 5].split(",")
            cells[0] = bad
            lines[i + 5] = ",".join(cells)
            return "\n".join(lines)
        p = records_variant("seq", edit)
        rc, o, err = run("rlg-calib", p, "--min-span", "1", "-o", w("seq.json"), expect=2)
        has(err, r"seq\.csv:\d+: " + msg, bad)

    def backwards(lines, i):
        a, b = lines[i + 5], lines[i + 6]
        ca, cb = a.split(","), b.split(",")
        cb[0], ca[0] = ca[0], cb[0]  # the sequence numbers swapped (times in order): 5 after 6
        lines[i + 5], lines[i + 6] = ",".join(ca), ",".join(cb)
        return "\n".join(lines)
    p = records_variant("seqback", backwards)
    rc, o, err = run("rlg-calib", p, "--min-span", "1", "-o", w("seq.json"), expect=2)
    has(err, r"sequence \d+ does not follow \d+ \(out of order\)", "a sequence going back")


@probe
def records_time_must_increase():
    def edit(lines, i):
        a, b = lines[i + 5].split(","), lines[i + 6].split(",")
        b[1] = a[1]  # t_end_s does not move
        lines[i + 6] = ",".join(b)
        return "\n".join(lines)
    p = records_variant("tback", edit)
    rc, o, err = run("rlg-calib", p, "--min-span", "1", "-o", w("t.json"), expect=2)
    has(err, r"tback\.csv:\d+: t_end_s [0-9.]+ does not increase \(the previous record ends at ", "t_end_s")

    def edit2(lines, i):
        b = lines[i + 8].split(",")
        b[1] = "0.5"
        lines[i + 8] = ",".join(b)
        return "\n".join(lines)
    p = records_variant("tback2", edit2)
    rc, o, err = run("rlg-allan", p, "--arcsec-per-count", "0.6", "-o", w("t2.json"), expect=2)
    has(err, r"t_end_s 0\.5 does not increase", "rlg-allan too")


@probe
def allan_never_joins_across_flagged_records():
    lines = records_text(w("rec100.csv")).split("\n")
    i = lines.index("sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings")
    body = [ln for ln in lines[i + 1:] if ln]
    status = [int(ln.split(",")[6], 16) for ln in body]
    first_clean = status.index(0)
    mid = (first_clean + len(body)) // 2
    for k in range(mid, mid + 20):  # 20 flagged records in mid-series
        c = body[k].split(",")
        c[6] = "0x0040"
        body[k] = ",".join(c)
        status[k] = 0x40
    p = w("flagged.csv")
    write(p, "\n".join(lines[:i + 1] + body) + "\n")
    # The longest unflagged run, computed here.
    best, run_start, best_span = 0, None, None
    for k, s in enumerate(status + [1]):
        if s == 0 and run_start is None:
            run_start = k
        if s != 0 and run_start is not None:
            if k - run_start > best:
                best, best_span = k - run_start, (run_start, k - 1)
            run_start = None
    rc, out, err = run("rlg-allan", p, "--arcsec-per-count", "0.6", "-o", w("flagged.json"), expect=0)
    seq = lambda k: int(body[k].split(",")[0])
    flagged = sum(1 for s in status if s != 0)
    has(out, rf"{flagged} flagged records in \d+ runs; analysing the longest unflagged run, records "
             rf"{seq(best_span[0])}\.\.{seq(best_span[1])} .* {best} records\); {len(body) - best} records left out", "the span")
    with open(w("flagged.json")) as f:
        j = json.load(f)
    check(j["records_used"] == best, f"records_used {j['records_used']}, the longest clean run is {best}")
    check(j["records_used"] < len(body) - flagged, "it joined the halves")
    check(j["span"]["first_sequence"] == seq(best_span[0]) and j["span"]["last_sequence"] == seq(best_span[1]), "span")
    rc, out, err = run("rlg-allan", p, "--arcsec-per-count", "0.6", "--refuse-flagged", "-o", w("flagged2.json"), expect=2)
    first_flagged = next(k for k, s in enumerate(status) if s != 0)
    has(err, rf"record {seq(first_flagged)} has status 0x", "the first flagged record")
    check(not os.path.exists(w("flagged2.json")), "nothing written on a refusal")


def bus_lines():
    with open(w("bus.log")) as f:
        return f.read().split("\n")[:-1]


@probe
def canlog_skips_and_reports_malformed_lines():
    lines = bus_lines()
    bad = {
        10: "this is not a candump line",
        20: lines[20].replace("#", "#G", 1),          # a bad hex digit in the data
        30: lines[30][:12] + "\0" + lines[30][13:],   # a NUL in the timestamp
        40: "(" + "9" * (1 << 20),                    # a 1 MB line
    }
    out_lines = []
    numbers = []
    for k, ln in enumerate(lines):
        if k in bad:
            out_lines.append(bad[k])
            numbers.append(len(out_lines))
        out_lines.append(ln)
    p = w("malformed_bus.log")
    with open(p, "w", newline="") as f:
        f.write("\n".join(out_lines) + "\n")
    rc, out, err = run("rlg-canlog", "--log", p, "-o", w("malformed_bus.csv"), "--summary", w("malformed_bus.json"), expect=0)
    has(out, rf"malformed lines skipped: 4\n    line {numbers[0]}: expected the timestamp .*\n    line {numbers[1]}: .*"
             rf"\n    line {numbers[2]}: .*\\x00.*\n    line {numbers[3]}: line is longer than 512 characters", "the lines")
    has(out, r"sequence gaps: 0 \(0 records missing", "no record lost")
    with open(w("malformed_bus.json")) as f:
        j = json.load(f)
    check(j["malformed_lines"] == 4 and [m["line"] for m in j["malformed"]] == numbers,
          f"summary malformed {j['malformed_lines']} {[m['line'] for m in j['malformed']]}, expected {numbers}")
    check(read_csv_records(w("malformed_bus.csv")) == read_csv_records(w("bus.csv")), "every record as from the clean log")


@probe
def canlog_reports_swapped_records_as_out_of_order():
    lines = bus_lines()
    # Records are seven classic frames each on ids 0x110..0x116; swap records 50 and 51.
    rec_starts = [k for k, ln in enumerate(lines) if re.search(r" 110#", ln)]
    a, b = rec_starts[50], rec_starts[51]
    c = rec_starts[52]
    rec_a = [ln for ln in lines[a:b] if re.search(r" 11[0-6]#", ln)]
    rec_b = [ln for ln in lines[b:c] if re.search(r" 11[0-6]#", ln)]
    others = [ln for ln in lines[a:c] if not re.search(r" 11[0-6]#", ln)]
    check(len(rec_a) == 7 and len(rec_b) == 7, "seven frames a record")
    swapped = lines[:a] + rec_b + rec_a + others + lines[c:]
    p = w("swapped_bus.log")
    write(p, "\n".join(swapped) + "\n")
    rc, out, err = run("rlg-canlog", "--log", p, "-o", w("swapped_bus.csv"), "--summary", w("swapped_bus.json"), expect=0)
    has(out, r"sequence gaps: 0 \(0 records missing", "not reported missing")
    has(out, r"out of order: 1 records arrived after a later one and were put back in their place: 50 after 51", "as such")
    with open(w("swapped_bus.json")) as f:
        j = json.load(f)
    check(j["missing_records"] == 0 and j["out_of_order_records"] == 1, f"summary {j['missing_records']} missing")
    check(read_csv_records(w("swapped_bus.csv")) == read_csv_records(w("bus.csv")), "records back in sequence order")
    run("rlg-calib", w("swapped_bus.csv"), "--min-span", "1", "-o", w("swapped_cal.json"), expect=0)


import probes_fds_paths_signals  # noqa: E402,F401  (issue 22's probes)


def main():
    global BIN, WORK, CAPTURE
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    BIN, WORK, CAPTURE, name = sys.argv[1:5]
    BIN, WORK, CAPTURE = os.path.abspath(BIN), os.path.abspath(WORK), os.path.abspath(CAPTURE)
    if name == "--list":
        print(";".join(k for k in PROBES if k != "fixture"))
        return
    if name not in PROBES:
        sys.exit(f"no probe {name}; known: {', '.join(PROBES)}")
    os.makedirs(WORK, exist_ok=True)
    try:
        PROBES[name]()
    except Fail as e:
        print(f"{name}: FAIL {e}")
        sys.exit(1)
    except subprocess.TimeoutExpired as e:
        print(f"{name}: FAIL timeout: {e}")
        sys.exit(1)
    print(f"{name}: ok")


if __name__ == "__main__":
    main()
