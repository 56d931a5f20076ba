#!/usr/bin/env python3
"""SIGINT / SIGTERM sent to a running program (a real child process, signalled
once it has produced something): it must stop at a record or block boundary,
keep what is whole, say how far it got and exit 130.

    test_interrupts.py BIN_DIR WORK_DIR rlg-run|rlg-sim|rlg-paper|rlg-canlog

Standard library only; prints "PROGRAM: ok ..." or "PROGRAM: FAIL ..." (exit 1).
"""
import glob
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

BIN = WORK = None
COLUMNS = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings"


class Fail(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Fail(what)


def exe(name):
    return os.path.join(BIN, name)


def records(path):
    """The record lines of a records CSV; every one must be whole (8 fields)."""
    with open(path) as f:
        text = f.read()
    check(text.endswith("\n"), f"{path} does not end with a newline")
    lines = text.split("\n")
    body = [ln for ln in lines[lines.index(COLUMNS) + 1:] if ln]
    for ln in body:
        check(len(ln.split(",")) == 8, f"{path}: a record that is not whole: {ln!r}")
    seqs = [int(ln.split(",")[0]) for ln in body]
    check(seqs == list(range(seqs[0], seqs[0] + len(seqs))) if seqs else True, f"{path}: sequence not unbroken")
    return body


class Child:
    """A program with its stderr collected in a thread (progress lines end in \\r)."""

    def __init__(self, args, **kw):
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)
        self.err = b""
        self.out = b""
        self.t_err = threading.Thread(target=self._read, args=("err",), daemon=True)
        self.t_out = threading.Thread(target=self._read, args=("out",), daemon=True)
        self.t_err.start()
        self.t_out.start()

    def _read(self, which):
        stream = self.p.stderr if which == "err" else self.p.stdout
        while True:
            b = stream.read1(65536)
            if not b:
                return
            setattr(self, which, getattr(self, which) + b)

    def wait_for(self, cond, what, timeout=120):
        t0 = time.monotonic()
        while not cond():
            if self.p.poll() is not None:
                raise Fail(f"ended (exit {self.p.returncode}) before {what}; stderr: {self.text_err()[-2000:]}")
            if time.monotonic() - t0 > timeout:
                self.p.kill()
                raise Fail(f"no {what} within {timeout} s")
            time.sleep(0.02)

    def signal_and_wait(self, sig, timeout=120):
        self.p.send_signal(sig)
        try:
            rc = self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            raise Fail(f"did not stop within {timeout} s of {sig.name}")
        self.t_err.join(5)
        self.t_out.join(5)
        return rc

    def text_err(self):
        return self.err.decode(errors="replace")

    def text_out(self):
        return self.out.decode(errors="replace")


def temp_size(folder, name):
    """The size of the temporary file OutputFile writes for `name` (0 if none yet)."""
    got = glob.glob(os.path.join(folder, f".{name}.tmp-*"))
    return max((os.path.getsize(g) for g in got), default=0)


def fresh(name):
    d = os.path.join(WORK, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def no_temp_files(d):
    left = [f for f in os.listdir(d) if ".tmp-" in f]
    check(not left, f"temporary files left in {d}: {left}")


def test_rlg_run():
    d = fresh("int_run")
    csv, log = os.path.join(d, "r.csv"), os.path.join(d, "r.log")
    c = Child([exe("rlg-run"), "--simulate", "paper", "-d", "600", "-r", "100", "-o", csv, "--candump", log])
    # Something produced: the candump log (six lines a record) has passed its first 8 kB buffer.
    c.wait_for(lambda: temp_size(d, "r.log") >= 8192, "8 kB of candump log")
    rc = c.signal_and_wait(signal.SIGINT)
    err = c.text_err()
    check(rc == 130, f"exit code {rc}, expected 130; stderr: {err[-1500:]}")
    m = re.search(r"interrupted by SIGINT after (\d+) sample pairs \(([0-9.]+) s of samples, ([0-9.]+) % of the input\): "
                  r"keeping the (\d+) records made", err)
    check(m is not None, f"how far it got: {err[-1500:]}")
    body = records(csv)
    check(len(body) == int(m.group(4)) and len(body) >= 10, f"{len(body)} records kept, it said {m.group(4)}")
    check(int(m.group(1)) < 600 * 2_000_000, "it stopped early")
    with open(log) as f:
        text = f.read()
    check(text.endswith("\n"), "the candump log ends on a whole line")
    check(len(text.split("\n")) - 1 == 7 * len(body), f"{len(text.split(chr(10))) - 1} lines for {len(body)} records")
    # rlg-canlog reads the log back to the same records, with nothing malformed or missing.
    back = os.path.join(d, "back.csv")
    p = subprocess.run([exe("rlg-canlog"), "--log", log, "-o", back, "--summary", os.path.join(d, "back.json")],
                       capture_output=True, text=True)
    check(p.returncode == 0, f"rlg-canlog on the kept log: exit {p.returncode}: {p.stderr}")
    with open(os.path.join(d, "back.json")) as f:
        s = json.load(f)
    check(s["malformed_lines"] == 0 and s["incomplete_records"] == 0 and s["missing_records"] == 0, f"summary: {s}")
    check(records(back) == body, "the log's records equal the CSV's")
    no_temp_files(d)
    return f"{len(body)} records, {len(text)} bytes of candump log, stopped at {m.group(2)} s"


def test_rlg_sim():
    d = fresh("int_sim")
    out = os.path.join(d, "cap")
    c = Child([exe("rlg-sim"), "-d", "600", "-o", out, "-q"])
    c.wait_for(lambda: os.path.isdir(out) and temp_size(out, "capture.bin") >= 24_000_000, "24 MB (3 s) of capture")
    rc = c.signal_and_wait(signal.SIGTERM)
    err = c.text_err()
    check(rc == 130, f"exit code {rc}, expected 130; stderr: {err[-1500:]}")
    m = re.search(r"interrupted by SIGTERM after (\d+) of (\d+) sample pairs", err)
    check(m is not None, f"how far it got: {err[-1500:]}")
    with open(os.path.join(out, "capture.json")) as f:
        side = json.load(f)
    pairs = side["sample_pairs"]
    check(pairs == int(m.group(1)) and pairs > 1_000_000, f"sidecar sample_pairs {pairs}, it said {m.group(1)}")
    check(os.path.getsize(os.path.join(out, "capture.bin")) == 4 * pairs, "capture.bin holds exactly sample_pairs")
    check(side["run"]["interrupted"]["signal"] == "SIGTERM", "the sidecar says it was interrupted")
    end_s = pairs / side["sample_rate_hz"]
    for name, col in (("truth_periods.csv", 1), ("truth_crossings.csv", 1)):
        with open(os.path.join(out, name)) as f:
            text = f.read()
        check(text.endswith("\n"), f"{name} ends on a whole line")
        rows = [r.split(",") for r in text.split("\n")[1:] if r]
        check(rows, f"{name} has rows")
        for r in rows:
            check(len(r) == len(rows[0]), f"{name}: a row that is not whole")
        check(float(rows[-1][col]) <= end_s + 1e-3, f"{name} runs past the samples ({rows[-1][col]} s > {end_s} s)")
        if name == "truth_periods.csv":
            check(abs(len(rows) - end_s) <= 1, f"{len(rows)} truth periods for {end_s} s")
    with open(os.path.join(out, "report.json")) as f:
        rep = json.load(f)
    check(abs(rep["duration_s"] - end_s) < 1e-9, "the report is of the pairs written")
    # The kept capture replays.
    p = subprocess.run([exe("rlg-run"), "--capture", os.path.join(out, "capture.json"), "-o", os.path.join(d, "r.csv"), "-q"],
                       capture_output=True, text=True)
    check(p.returncode == 0 and f"{pairs} sample pairs" in p.stdout, f"rlg-run on the kept capture: {p.stdout} {p.stderr}")
    no_temp_files(out)
    return f"{pairs} sample pairs ({end_s:.2f} s) kept with their sidecar and truth"


def test_rlg_paper():
    d = fresh("int_paper")
    open(os.path.join(d, "fig5_allan.png"), "w").close()  # an earlier run's figure
    c = Child([exe("rlg-paper"), "-s", "paper", "-d", "3600", "-o", d, "--python", "/nonexistent"])

    def gyro_s():
        got = re.findall(r"([0-9]+) s of gyro time", c.text_err())
        return int(got[-1]) if got else 0
    c.wait_for(lambda: gyro_s() >= 4, "4 s of gyro time")
    rc = c.signal_and_wait(signal.SIGINT)
    err = c.text_err()
    check(rc == 130, f"exit code {rc}, expected 130; stderr: {err[-1500:]}")
    m = re.search(r"interrupted by SIGINT after ([0-9.]+) s of gyro time: wrote .*records\.csv \((\d+) records\)", err)
    check(m is not None, f"how far it got: {err[-1500:]}")
    body = records(os.path.join(d, "records.csv"))
    check(len(body) == int(m.group(2)) and len(body) >= 3, f"{len(body)} records kept, it said {m.group(2)}")
    check(float(body[-1].split(",")[1]) <= float(m.group(1)) + 1e-6, "the last record is within the time said")
    with open(os.path.join(d, "report.json")) as f:
        rep = json.load(f)
    check(rep["interrupted"]["signal"] == "SIGINT" and rep["interrupted"]["records"] == len(body), f"report: {rep}")
    check(not os.path.exists(os.path.join(d, "fig5_allan.png")), "an earlier run's figure stays beside other records")
    no_temp_files(d)
    return f"{len(body)} records kept, report says interrupted"


def test_rlg_canlog():
    d = fresh("int_canlog")
    src_csv, src_log = os.path.join(d, "src.csv"), os.path.join(d, "src.log")
    subprocess.run([exe("rlg-run"), "--simulate", "paper", "-d", "3", "-r", "100", "-o", src_csv, "--candump", src_log, "-q"],
                   check=True, stdout=subprocess.DEVNULL)
    with open(src_log) as f:
        lines = f.read().split("\n")[:-1]
    fifo = os.path.join(d, "bus.fifo")
    os.mkfifo(fifo)
    out, copy, summary = os.path.join(d, "can.csv"), os.path.join(d, "copy.log"), os.path.join(d, "can.json")
    c = Child([exe("rlg-canlog"), "--log", fifo, "-o", out, "--candump-out", copy, "--summary", summary, "-q"])
    whole = 60  # records sent whole, then half of the next one; the writer stays open (candump still running)
    wr = open(fifo, "w")
    wr.write("\n".join(lines[:7 * whole + 3]) + "\n")
    wr.flush()
    # Something produced: the copy of the traffic has passed its first 8 kB buffer.
    c.wait_for(lambda: temp_size(d, "copy.log") >= 8192, "8 kB of the candump copy")
    # Everything sent is read: it waits in read(2) on the FIFO for more (the kernel says so), or give it a second.
    def waiting():  # asleep in read(2) (syscall 0 on x86_64; wchan's name changes with the kernel: anon_pipe_read)
        try:
            with open(f"/proc/{c.p.pid}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
            with open(f"/proc/{c.p.pid}/syscall") as f:
                return state == "S" and f.read().split()[0] == "0"
        except (OSError, IndexError):
            return False
    t0 = time.monotonic()
    while not waiting() and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    time.sleep(0.1 if waiting() else 1.0)
    rc = c.signal_and_wait(signal.SIGINT)
    wr.close()
    err, txt = c.text_err(), c.text_out()
    check(rc == 130, f"exit code {rc}, expected 130; stdout {txt[-1500:]} stderr: {err[-1500:]}")
    check(re.search(rf"{whole} records written to .*can\.csv \(stopped by SIGINT: every record complete by then\)", txt),
          f"how far it got: {txt[-1500:]}")
    body = records(out)
    check(body == records(src_csv)[:whole], f"{len(body)} records kept, not the first {whole} sent")
    with open(copy) as f:
        text = f.read()
    check(text.endswith("\n") and text.split("\n")[:-1] == lines[:7 * whole + 3], "the copy is every line received, whole")
    with open(summary) as f:
        s = json.load(f)
    check(s["interrupted"] == "SIGINT" and s["incomplete_records"] == 1 and s["records"] == whole, f"summary: {s}")
    no_temp_files(d)
    return f"{whole} records and {7 * whole + 3} lines kept, the half record counted incomplete"


TESTS = {"rlg-run": test_rlg_run, "rlg-sim": test_rlg_sim, "rlg-paper": test_rlg_paper, "rlg-canlog": test_rlg_canlog}


def main():
    global BIN, WORK
    if len(sys.argv) != 4 or sys.argv[3] not in TESTS:
        sys.exit(__doc__)
    BIN, WORK, prog = sys.argv[1], os.path.abspath(sys.argv[2]), sys.argv[3]
    os.makedirs(WORK, exist_ok=True)
    try:
        what = TESTS[prog]()
    except Fail as e:
        print(f"{prog}: FAIL {e}")
        sys.exit(1)
    print(f"{prog}: ok: {what}")


if __name__ == "__main__":
    main()
