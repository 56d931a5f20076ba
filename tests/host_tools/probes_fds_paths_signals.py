"""The probes of issue 22: the host tools never destroy or lose data, whatever the file descriptors, pipes, paths and
signals. Each runs the real programs on real files, descriptors, pipes and process groups and fails on what the
issue found (registered in probes.py's table, run as robust.PROBE; standard-library Python, rlg-sweep's probes with
RLG_PYTHON).

  0  sweep_table_reader_exits_cleanly        the sweep tests' table reader, 100 interpreter exits, no abort
  1  signals_repeated_<program>              a second and third SIGINT / SIGTERM, and `timeout -s INT`
  2  outputs_never_replace_inputs            aliases by name, symlink, hard link, sidecar data, stdin, stdout
  3  closed_standard_streams                 <&- >&- 2>&-: refused for a data stream, else the outputs are right
  4  failing_messages_change_nothing         2>/dev/full, >/dev/full, a closed pipe: the data as always
  5  pipeline_under_ctrl_c                   the README's rlg-sim | rlg-run, process-group SIGINT, 10 tries
  6  killed_runs_leftovers_are_named         SIGKILL leaves .NAME.tmp-*; the next run names them, never a live one
  7  canlog_conflicting_duplicates           a second, different frame or record: left out, both lines named
  8  command_line_refusals_exit_2            every program, exit 2, numbers a person reads
  9  sweep_options_and_outputs               rlg-sweep: options refused, outputs checked first, names, dashboard
  10 smaller_items                           -o -, a piped WAV, --window's real range, --set input.kind
"""
import glob
import hashlib
import http.client
import json
import os
import re
import shutil
import signal
import socket
import stat
import subprocess
import sys
import time
import urllib.error
import urllib.request

import probes as P
from probes import check, fresh, guarded, has, no_temp_files, probe, read_csv_records, records_text, run, untouched, w

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP = os.path.join(REPO, "host_tools", "rlg-sweep", "rlg-sweep")
SMALL = os.path.join(REPO, "tests", "host_tools", "sweep", "small.toml")
RAW = ["--fs", "2000000", "--bits", "14", "--dither-frequency", "359"]
COLUMNS = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings"


# A record on the bus: CAN protocol version 2's seven classic frames, 0x110..0x116 (firmware/can-protocol.md).
FRAMES_PER_RECORD = 7

def exe(name):
    if name == "rlg-gyrod":  # built in a folder of its own (host_tools/rlg-gyrod/)
        return os.path.join(P.BIN, name, name)
    return os.path.join(P.BIN, name)


def cap():
    return os.path.join(P.CAPTURE, "capture.json")


def cap_bin():
    return os.path.join(P.CAPTURE, "capture.bin")


def python():
    py = os.environ.get("RLG_PYTHON", "")
    check(py and os.path.exists(py), "RLG_PYTHON (the project's venv) is needed for this probe")
    return py


def sweep(*args):
    return [python(), SWEEP, *map(str, args)]


def sha(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def proc(cmd, timeout=300, **kw):
    """Run `cmd` (a list); stdout and stderr captured as text unless given."""
    kw.setdefault("stdout", subprocess.PIPE)
    kw.setdefault("stderr", subprocess.PIPE)
    return subprocess.run(cmd, text=True, errors="replace", timeout=timeout, **kw)


def closing(*fds):
    """A preexec_fn that closes `fds` in the child (`<&-`, `>&-`, `2>&-`)."""
    def close():
        for fd in fds:
            os.close(fd)
    return close


def whole_records(path):
    """The record lines of a records CSV: every one whole, the sequence unbroken."""
    text = records_text(path)
    check(text.endswith("\n"), f"{path} does not end with a newline")
    body = [ln for ln in text.split("\n")[text.split("\n").index(COLUMNS) + 1:] if ln]
    for ln in body:
        check(len(ln.split(",")) == 8, f"{path}: a record that is not whole: {ln!r}")
    seqs = [int(ln.split(",")[0]) for ln in body]
    check(seqs == list(range(seqs[0], seqs[0] + len(seqs))) if seqs else True, f"{path}: sequence not unbroken")
    return body


def temp_files(d, name):
    return glob.glob(os.path.join(d, f".{name}.tmp-*"))


def wait_for(cond, what, timeout=60, p=None):
    t0 = time.monotonic()
    while not cond():
        if p is not None and p.poll() is not None:
            raise P.Fail(f"ended (exit {p.returncode}) before {what}")
        if time.monotonic() - t0 > timeout:
            raise P.Fail(f"no {what} within {timeout} s")
        time.sleep(0.02)


SYSCALLS = {"read": "0", "write": "1"}  # x86_64 numbers, as /proc/PID/syscall gives them


def blocked_in(pid, call):
    """The process (its main thread) sleeps in read(2) or write(2): waiting for a pipe's data or room. (wchan's
    names change with the kernel: pipe_read, anon_pipe_read.)"""
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
        with open(f"/proc/{pid}/syscall") as f:
            return state == "S" and f.read().split()[0] == SYSCALLS[call]
    except (OSError, IndexError):
        return False


def signal_like_timeout(p, sig=signal.SIGINT):
    """What `timeout -s SIG` does when its time is up: the child, then its whole process group (the child leads it:
    start_new_session), so the child gets the signal twice."""
    os.kill(p.pid, sig)
    os.killpg(p.pid, sig)


def later_signals(err):
    m = re.search(r"interrupted by SIG(?:INT|TERM) \(and (\d+) more signals? while it stopped\)", err)
    return int(m.group(1)) if m else 0


# ---------------------------------------------------------------- 0: the sweep tests' exit


@probe
def sweep_table_reader_exits_cleanly():
    # The reader rlg_sweep's tests poll the table with (sweeptest.rows), read 20 times in a short script that then
    # exits, 100 times: an Arrow pool thread still holding a Python-owned buffer when the interpreter finalizes
    # ended 36 of 300 such scripts with "terminate called without an active exception" (the pa.BufferReader it
    # replaced). Every one must exit 0 with the table's rows.
    d = fresh("reader_exit")
    table = os.path.join(d, "results.parquet")
    script = os.path.join(d, "read.py")
    with open(script, "w") as f:
        f.write("import sys\nsys.path.insert(0, sys.argv[1])\nfrom sweeptest import rows\n"
                "import pyarrow as pa, pyarrow.parquet as pq\n"
                "if sys.argv[3] == 'write':\n"
                "    pq.write_table(pa.table({'key': [f'k{i}' for i in range(50)], 'v': [float(i) for i in range(50)]}),"
                " sys.argv[2] + '/results.parquet')\n"
                "else:\n"
                "    for _ in range(20):\n"
                "        r = rows(sys.argv[2])\n"
                "    print(len(r))\n")
    sweep_tests = os.path.join(REPO, "tests", "host_tools", "sweep")
    p = proc([python(), script, sweep_tests, d, "write"])
    check(p.returncode == 0 and os.path.exists(table), f"the table: {p.stderr[-500:]}")
    bad = []
    for i in range(100):
        p = proc([python(), script, sweep_tests, d, "read"], timeout=120)
        if p.returncode != 0 or p.stdout.strip() != "50":
            bad.append((i, p.returncode, p.stderr.strip()[-200:]))
    check(not bad, f"{len(bad)} of 100 exits went wrong, the first: {bad[:1]}")


# ---------------------------------------------------------------- 1: repeated signals


@probe
def signals_repeated_rlg_run():
    d = fresh("sig_run")
    # From a script: no terminal, its own session; timeout signals the child, then its whole group (two SIGINTs).
    out = os.path.join(d, "a.csv")
    p = proc(["setsid", "timeout", "-s", "INT", "4", exe("rlg-run"), "--simulate", "paper", "-d", "600", "-r", "100",
              "-o", out, "-q"], stdin=subprocess.DEVNULL, timeout=120)
    check(p.returncode == 124, f"timeout -s INT: exit {p.returncode}, expected 124 (timeout's own): {p.stderr[-800:]}")
    m = re.search(r"keeping the (\d+) records made", p.stderr)
    body = whole_records(out)
    check(m is not None and int(m.group(1)) == len(body) and len(body) >= 1, f"{len(body)} records: {p.stderr}")
    no_temp_files(d)
    # Three signals while it waits for samples (SA_RESTART: the read goes on), then the samples: it stops at the
    # next block with every record, and says it had three.
    fifo = os.path.join(d, "adc.fifo")
    os.mkfifo(fifo)
    out, log = os.path.join(d, "b.csv"), os.path.join(d, "b.log")
    c = subprocess.Popen([exe("rlg-run"), "--raw", fifo, *RAW, "-r", "100", "-o", out, "--candump", log, "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with open(cap_bin(), "rb") as f:
        data = f.read()
    with open(fifo, "wb") as wr:
        wr.write(data[:4 * 2_000_000])  # 1 s of samples
        wr.flush()
        wait_for(lambda: blocked_in(c.pid, "read"), "rlg-run waiting for more samples", p=c)
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM):
            c.send_signal(sig)
            time.sleep(0.1)
        check(c.poll() is None, f"rlg-run died of a later signal (exit {c.returncode})")
        try:
            wr.write(data[4 * 2_000_000:4 * 2_100_000])  # what ends its block (then it stops reading)
            wr.flush()
        except BrokenPipeError:
            pass
    o, err = c.communicate(timeout=60)
    check(c.returncode == 130, f"exit {c.returncode}, expected 130: {err}")
    check(later_signals(err) == 2, f"it says it had 3 signals: {err}")
    body = whole_records(out)
    with open(log) as f:
        lines = f.read().split("\n")[:-1]
    check(len(body) >= 90 and len(lines) == FRAMES_PER_RECORD * len(body), f"{len(body)} records, {len(lines)} candump lines")
    no_temp_files(d)


@probe
def signals_repeated_rlg_sim():
    d = fresh("sig_sim")
    meta = os.path.join(d, "meta")
    r, wfd = os.pipe()
    c = subprocess.Popen([exe("rlg-sim"), "-d", "600", "--out", "-", "--meta", meta, "-q"], stdout=wfd,
                         stderr=subprocess.PIPE, text=True)
    os.close(wfd)
    # Nobody reads: it blocks writing to the full pipe; three signals reach it there.
    wait_for(lambda: blocked_in(c.pid, "write"), "rlg-sim blocked on the full pipe", p=c)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):
        c.send_signal(sig)
        time.sleep(0.1)
    check(c.poll() is None, f"rlg-sim died of a later signal (exit {c.returncode})")
    taken = 0
    while True:
        chunk = os.read(r, 1 << 20)
        if not chunk:
            break
        taken += len(chunk)
    os.close(r)
    err = c.stderr.read()
    c.wait(60)
    check(c.returncode == 130, f"exit {c.returncode}, expected 130: {err[-800:]}")
    check(later_signals(err) == 2, f"it says it had 3 signals: {err[-500:]}")
    with open(os.path.join(meta, "capture.json")) as f:
        side = json.load(f)
    check(side["sample_pairs"] * 4 == taken and side["run"]["interrupted"]["signals_received"] == 3,
          f"sidecar: {side['sample_pairs']} pairs for {taken} bytes read, {side['run']['interrupted']}")
    no_temp_files(meta)


def _blocked_reader(prog, records, args, out, d):
    """`prog` reading its records from a FIFO: three signals while it waits, then the records. It must not die,
    must write nothing (the signal came first) and must leave an existing output as it was."""
    fifo = os.path.join(d, "records.fifo")
    os.mkfifo(fifo)
    c = subprocess.Popen([exe(prog), fifo, *args, "-o", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    with open(fifo, "w") as wr:
        text = records_text(records)
        wr.write(text[:len(text) // 2])
        wr.flush()
        wait_for(lambda: blocked_in(c.pid, "read"), f"{prog} waiting for the rest of its records", p=c)
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM):
            c.send_signal(sig)
            time.sleep(0.1)
        check(c.poll() is None, f"{prog} died of a later signal (exit {c.returncode})")
        wr.write(text[len(text) // 2:])
    o, err = c.communicate(timeout=60)
    check(c.returncode == 130, f"{prog}: exit {c.returncode}, expected 130: {err}")
    has(err, rf"{prog}: interrupted by SIGINT \(and 2 more signals while it stopped\) before .* was written: nothing "
             "written", prog)
    untouched(out)
    no_temp_files(d)


@probe
def signals_repeated_rlg_calib():
    d = fresh("sig_calib")
    _blocked_reader("rlg-calib", w("rec10.csv"), ["--min-span", "1"], guarded(d, "cal.json"), d)


@probe
def signals_repeated_rlg_allan():
    d = fresh("sig_allan")
    _blocked_reader("rlg-allan", w("rec100.csv"), ["--capture", cap()], guarded(d, "allan.json"), d)


@probe
def signals_repeated_rlg_canlog():
    d = fresh("sig_canlog")
    with open(w("bus.log")) as f:
        lines = f.read().split("\n")[:-1]
    fifo = os.path.join(d, "bus.fifo")
    os.mkfifo(fifo)
    out, copy, summary = os.path.join(d, "c.csv"), os.path.join(d, "c.log"), os.path.join(d, "c.json")
    c = subprocess.Popen([exe("rlg-canlog"), "--log", fifo, "-o", out, "--candump-out", copy, "--summary", summary,
                          "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    whole = 100
    with open(fifo, "w") as wr:
        wr.write("\n".join(lines[:FRAMES_PER_RECORD * whole]) + "\n")
        wr.flush()
        wait_for(lambda: blocked_in(c.pid, "read"), "rlg-canlog waiting for frames", p=c)
        time.sleep(0.2)
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM):
            c.send_signal(sig)  # the first ends the wait (EINTR), the others come while it writes
        o, err = c.communicate(timeout=60)
    check(c.returncode == 130, f"exit {c.returncode}, expected 130: {o[-500:]} {err[-500:]}")
    check(whole_records(out) == read_csv_records(w("bus.csv"))[:whole], "the records sent")
    with open(copy) as f:
        check(f.read().split("\n")[:-1] == lines[:FRAMES_PER_RECORD * whole], "the candump copy: every line received")
    with open(summary) as f:
        s = json.load(f)
    check(s["interrupted"] == "SIGINT" and s["records"] == whole, f"summary: {s['interrupted']}, {s['records']}")
    no_temp_files(d)


@probe
def signals_repeated_rlg_paper():
    d = fresh("sig_paper")
    err_file = os.path.join(d, "paper.err")
    with open(err_file, "w") as err:
        c = subprocess.Popen([exe("rlg-paper"), "-s", "paper", "-d", "3600", "-o", d, "--python", ""],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
                             env=dict(os.environ, RLG_PROGRESS_INTERVAL_S="0.1"))

        def gyro_s():
            got = re.findall(r"([0-9]+) s of gyro time", records_text(err_file))
            return int(got[-1]) if got else 0
        wait_for(lambda: gyro_s() >= 4, "4 s of gyro time", timeout=300, p=c)
        signal_like_timeout(c)
        c.wait(120)
    text = records_text(err_file)
    check(c.returncode == 130, f"exit {c.returncode}, expected 130: {text[-800:]}")
    m = re.search(r"wrote .*records\.csv \((\d+) records\)", text)
    body = whole_records(os.path.join(d, "records.csv"))
    check(m is not None and int(m.group(1)) == len(body) >= 2, f"{len(body)} records: {text[-500:]}")
    with open(os.path.join(d, "report.json")) as f:
        rep = json.load(f)
    check(rep["interrupted"]["records"] == len(body), f"report: {rep}")
    no_temp_files(d)


@probe
def signals_repeated_rlg_sweep():
    d = fresh("sig_sweep")
    out = os.path.join(d, "out")
    c = subprocess.Popen(sweep(SMALL, "-o", out, "--rlg-point", exe("rlg-point"), "-j", "2", "--no-plots"),
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    wait_for(lambda: os.path.exists(os.path.join(out, "results.parquet")), "the first row", timeout=300, p=c)
    signal_like_timeout(c)
    err = c.communicate(timeout=180)[1]
    check(c.returncode == 130, f"exit {c.returncode}, expected 130: {err[-1500:]}")
    m = re.search(r"interrupted by SIGINT.*holds every finished row \((\d+)\)", err)
    check(m is not None, f"how far it got: {err[-1500:]}")
    check("Traceback" not in err, f"a traceback: {err[-1500:]}")
    rows = proc([python(), "-c", "import sys, pyarrow.parquet as pq; print(pq.read_table(sys.argv[1]).num_rows)",
                 os.path.join(out, "results.parquet")])
    check(rows.returncode == 0 and int(rows.stdout) == int(m.group(1)) >= 1, f"{rows.stdout} rows, said {m.group(1)}")
    no_temp_files(out)


# ---------------------------------------------------------------- 2: outputs that are inputs


@probe
def outputs_never_replace_inputs():
    d = fresh("aliases")
    c = os.path.join(d, "c")
    shutil.copytree(P.CAPTURE, c)
    side, data = os.path.join(c, "capture.json"), os.path.join(c, "capture.bin")
    rec, cal, bus = os.path.join(d, "r.csv"), os.path.join(d, "cal.json"), os.path.join(d, "x.log")
    for src, dst in ((w("rec10.csv"), rec), (w("cal.json"), cal), (w("bus.log"), bus)):
        shutil.copy(src, dst)
    os.symlink(data, os.path.join(d, "link.bin"))
    os.link(side, os.path.join(d, "hard.json"))
    scen = os.path.join(d, "scen")
    os.makedirs(scen)
    with open(os.path.join(scen, "report.json"), "w") as f:
        f.write(proc([exe("rlg-sim"), "--show-scenario", "paper"]).stdout)
    inputs = [side, data, rec, cal, bus, os.path.join(scen, "report.json")]
    before = {f: sha(f) for f in inputs}
    cases = [
        (["rlg-run", "--raw", data, *RAW, "-o", data], r"--out .*c/capture\.bin is the same file as --raw"),
        (["rlg-run", "--capture", side, "-o", os.path.join(d, "link.bin")],
         r"link\.bin is the same file as .*capture\.bin \(the data of --capture"),
        (["rlg-run", "--capture", side, "-o", os.path.join(d, "hard.json")], r"hard\.json is the same file as --capture"),
        (["rlg-run", "--capture", side, "-o", os.path.join(d, "o.csv"), "--crossings", os.path.join(d, "o.csv"),
          "--candump", os.path.join(d, "o.csv")], r"--out .*o\.csv and --crossings .*o\.csv are the same file"),
        (["rlg-run", "--capture", side, "-o", os.path.join(d, "n.csv"), "--crossings", side],
         r"--crossings .*capture\.json is the same file as --capture"),
        (["rlg-run", "--capture", side, "--calibration", cal, "-o", os.path.join(d, "n.csv"), "--candump", cal],
         r"--candump .*cal\.json is the same file as --calibration"),
        (["rlg-calib", rec, "--min-span", "1", "-o", rec], r"--out .*r\.csv is the same file as .*r\.csv"),
        (["rlg-allan", rec, "--capture", side, "-o", side], r"--out .*capture\.json is the same file as --capture"),
        (["rlg-canlog", "--log", bus, "-o", bus], r"--out .*x\.log is the same file as --log"),
        (["rlg-canlog", "--log", bus, "-o", os.path.join(d, "k.csv"), "--candump-out", bus], r"--candump-out .* --log"),
        (["rlg-canlog", "--log", bus, "-o", os.path.join(d, "k.csv"), "--summary", os.path.join(d, "k.csv")],
         r"--out .*k\.csv and --summary .*k\.csv are the same file"),
        (["rlg-sim", "-s", os.path.join(scen, "report.json"), "-d", "0.1", "-o", scen, "-q"],
         r"--out .*report\.json is the same file as --scenario"),
        (["rlg-paper", "--capture", os.path.join(d, "pc", "capture.json"), "-o", os.path.join(d, "pc"), "--python", ""],
         r"--out .*pc/records\.csv is the same file as .*records\.csv \(the data of --capture"),
    ]
    pc = os.path.join(d, "pc")  # a capture whose data file is named as rlg-paper's records
    os.makedirs(pc)
    shutil.copy(data, os.path.join(pc, "records.csv"))
    with open(side) as f:
        j = json.load(f)
    j["data_file"] = "records.csv"
    with open(os.path.join(pc, "capture.json"), "w") as f:
        json.dump(j, f)
    inputs.append(os.path.join(pc, "records.csv"))
    before[inputs[-1]] = sha(inputs[-1])
    for args, msg in cases:
        p = proc([exe(args[0]), *args[1:]])
        check(p.returncode == 2, f"{' '.join(args)}: exit {p.returncode}, expected 2: {p.stderr}")
        has(p.stderr, msg, " ".join(args))
    # The standard streams are files of the run too: stdin as the input, stdout as an output.
    with open(data, "rb") as fin:
        p = proc([exe("rlg-run"), "--raw", "-", *RAW, "-o", data], stdin=fin)
    check(p.returncode == 2 and "same file as --raw /dev/stdin" in p.stderr, f"stdin: {p.stderr}")
    meta = os.path.join(d, "meta")
    os.makedirs(meta)
    with open(os.path.join(meta, "capture.json"), "wb") as fout:
        p = proc([exe("rlg-sim"), "-d", "0.1", "--out", "-", "--meta", meta, "-q"], stdout=fout)
    check(p.returncode == 2 and re.search(r"--out - \(stdout\) /dev/stdout and --meta .*capture\.json", p.stderr),
          f"stdout: {p.stderr}")
    # rlg-gyrod: its records log on top of its calibration.
    if os.path.exists(exe("rlg-gyrod")):
        p = proc([exe("rlg-gyrod"), "--calibration", cal, "--records", cal, "--check-config"])
        check(p.returncode == 2 and "output.records" in p.stderr and "same file" in p.stderr, f"gyrod: {p.stderr}")
    for f, h in before.items():
        check(sha(f) == h, f"{f} was changed")
    for f in ("o.csv", "n.csv", "k.csv"):
        check(not os.path.exists(os.path.join(d, f)), f"{f} appeared after a refusal")
    no_temp_files(d)
    no_temp_files(c)
    # rlg-sweep: a sweep file where an output goes.
    sw = os.path.join(d, "sw")
    os.makedirs(sw)
    shutil.copy(SMALL, os.path.join(sw, "envelope.md"))
    p = proc(sweep(os.path.join(sw, "envelope.md"), "-o", sw, "--rlg-point", exe("rlg-point")))
    check(p.returncode == 2 and "envelope.md is the same file as the sweep file" in p.stderr, f"sweep: {p.stderr}")
    check(sha(os.path.join(sw, "envelope.md")) == sha(SMALL), "the sweep file was changed")


# ---------------------------------------------------------------- 3: closed standard descriptors


@probe
def closed_standard_streams():
    d = fresh("closed")
    keep = os.path.join(d, "keep.csv")
    shutil.copy(w("rec100.csv"), keep)
    before = sha(keep)
    # The data stream closed: refused, nothing written (it read its own temporary output as stdin, 298 -> 0).
    p = proc([exe("rlg-run"), "--raw", "-", *RAW, "-r", "100", "-o", keep, "-q"], preexec_fn=closing(0))
    check(p.returncode == 2 and "--raw -: stdin is closed" in p.stderr, f"<&-: exit {p.returncode}: {p.stderr}")
    check(sha(keep) == before, "keep.csv was changed")
    meta = os.path.join(d, "meta")
    p = proc([exe("rlg-sim"), "-d", "1", "--out", "-", "--meta", meta, "-q"], stdout=None, preexec_fn=closing(1))
    check(p.returncode == 2 and "stdout is closed" in p.stderr, f">&-: exit {p.returncode}: {p.stderr}")
    check(not os.path.exists(meta), "the meta folder was made")
    p = proc([exe("rlg-point"), "-"], preexec_fn=closing(0))
    check(p.returncode == 2 and "stdin is closed" in p.stderr, f"rlg-point <&-: {p.returncode} {p.stderr}")
    # The other streams closed: the outputs are what they are with them open (a closed fd never becomes one).
    out = os.path.join(d, "r.csv")
    p = proc([exe("rlg-run"), "--capture", cap(), "-r", "100", "-o", out], stdout=None, stderr=None,
             preexec_fn=closing(0, 1, 2))
    check(p.returncode == 0 and read_csv_records(out) == read_csv_records(w("rec100.csv")), f"rlg-run: {p.returncode}")
    sim = os.path.join(d, "sim")
    p = proc([exe("rlg-sim"), "-d", "0.5", "-o", sim], stdout=None, stderr=None, preexec_fn=closing(0, 1, 2))
    check(p.returncode == 0, f"rlg-sim: exit {p.returncode}")
    with open(os.path.join(sim, "capture.json")) as f:
        pairs = json.load(f)["sample_pairs"]
    check(pairs == 1_000_000 and os.path.getsize(os.path.join(sim, "capture.bin")) == 4 * pairs,
          f"{pairs} pairs, capture.bin {os.path.getsize(os.path.join(sim, 'capture.bin'))} bytes")
    with open(os.path.join(sim, "truth_periods.csv")) as f:
        check(f.readline().startswith("index,t_end_s"), "truth_periods.csv holds the truth (not samples)")
    can = os.path.join(d, "can.csv")
    p = proc([exe("rlg-canlog"), "--log", w("bus.log"), "-o", can], stdout=None, stderr=None,
             preexec_fn=closing(0, 1, 2))
    check(p.returncode == 0 and read_csv_records(can) == read_csv_records(w("bus.csv")), f"rlg-canlog: {p.returncode}")
    cal = os.path.join(d, "cal.json")
    p = proc([exe("rlg-calib"), w("rec10.csv"), "--capture", cap(), "--min-span", "1", "-o", cal], stdout=None,
             stderr=None, preexec_fn=closing(0, 1, 2))
    with open(cal) as f, open(w("cal.json")) as g:
        a, b = json.load(f), json.load(g)
    check(p.returncode == 0 and a["a_q40"] == b["a_q40"] and a["b_q40"] == b["b_q40"], f"rlg-calib: {p.returncode}")
    no_temp_files(d)
    out = os.path.join(d, "sweep")
    p = proc(sweep(SMALL, "-o", out, "--rlg-point", exe("rlg-point"), "-j", "2", "-d", "2", "--no-plots"),
             stdout=None, stderr=None, preexec_fn=closing(0, 1, 2), timeout=180)
    check(p.returncode == 0 and len(read_csv_rows(os.path.join(out, "results.csv"))) == 6, f"rlg-sweep: {p.returncode}")


def read_csv_rows(path):
    with open(path) as f:
        return [ln for ln in f.read().split("\n")[1:] if ln]


# ---------------------------------------------------------------- 4: failing messages


@probe
def failing_messages_change_nothing():
    d = fresh("messages")
    r, wfd = os.pipe()
    os.close(r)  # a pipe whose reader is gone: `| true`, `| head` after it has quit
    full = open("/dev/full", "w")
    try:
        # stderr (progress, messages) to a full disk, stdout (the summary) to the closed pipe: the data as always.
        out = os.path.join(d, "r.csv")
        env = dict(os.environ, RLG_PROGRESS_INTERVAL_S="0.05")
        p = proc([exe("rlg-run"), "--capture", cap(), "-r", "100", "-o", out], stdout=wfd, stderr=full, env=env)
        check(p.returncode == 0 and read_csv_records(out) == read_csv_records(w("rec100.csv")), f"rlg-run {p.returncode}")
        cal = os.path.join(d, "cal.json")
        p = proc([exe("rlg-calib"), w("rec10.csv"), "--capture", cap(), "--min-span", "1", "-o", cal], stdout=wfd,
                 stderr=full)
        check(p.returncode == 0 and os.path.getsize(cal) > 100, f"rlg-calib {p.returncode}")
        allan = os.path.join(d, "allan.json")
        p = proc([exe("rlg-allan"), w("rec100.csv"), "--capture", cap(), "-o", allan], stdout=full, stderr=wfd)
        with open(allan) as f:
            check(p.returncode == 0 and "X" in json.load(f), f"rlg-allan {p.returncode}")
        can, summ = os.path.join(d, "c.csv"), os.path.join(d, "c.json")
        p = proc([exe("rlg-canlog"), "--log", w("bus.log"), "-o", can, "--summary", summ], stdout=wfd, stderr=full)
        check(p.returncode == 0 and read_csv_records(can) == read_csv_records(w("bus.csv")), f"rlg-canlog {p.returncode}")
        sim = os.path.join(d, "sim")
        p = proc([exe("rlg-sim"), "-d", "3", "-o", sim], stdout=wfd, stderr=full, env=env)
        check(p.returncode == 0 and sha(os.path.join(sim, "capture.bin")) == sha(cap_bin()), f"rlg-sim {p.returncode}")
        paper = os.path.join(d, "paper")
        p = proc([exe("rlg-paper"), "-s", "paper", "-d", "65", "-o", paper, "--python", ""], stdout=full, stderr=wfd,
                 env=env, timeout=600)
        check(p.returncode == 0 and len(whole_records(os.path.join(paper, "records.csv"))) >= 60, f"rlg-paper {p.returncode}")
        p = proc([exe("rlg-run"), "--capture", cap(), "-o", os.path.join(d, "x.csv"), "--bogus"], stderr=full)
        check(p.returncode == 2, f"a refusal with its message lost is still exit 2 ({p.returncode})")
        out = os.path.join(d, "sweep")
        p = proc(sweep(SMALL, "-o", out, "--rlg-point", exe("rlg-point"), "-j", "2", "-d", "2", "--no-plots"),
                 stdout=full, stderr=wfd, timeout=180)
        check(p.returncode == 0 and len(read_csv_rows(os.path.join(out, "results.csv"))) == 6, f"rlg-sweep {p.returncode}")
        # Data on stdout that cannot go: exit 1, the reason on stderr.
        with open(os.path.join(d, "point.json"), "w") as f:
            f.write('{"scenario": {}, "seed": 1, "duration_s": 2}')
        p = proc([exe("rlg-point"), "-q", os.path.join(d, "point.json")], stdout=full)
        check(p.returncode == 1 and "stdout: the row could not be written: No space left on device" in p.stderr,
              f"rlg-point >/dev/full: {p.returncode} {p.stderr}")
        p = proc([exe("rlg-sim"), "--show-scenario", "paper"], stdout=full)
        check(p.returncode == 1 and "stdout: the scenario could not be written: No space left on device" in p.stderr,
              f"rlg-sim --show-scenario >/dev/full: {p.returncode} {p.stderr}")
        p = proc([exe("rlg-sim"), "-d", "1", "--out", "-", "--meta", os.path.join(d, "m"), "-q"], stdout=full)
        check(p.returncode == 1 and "stdout: write failed after 0 sample pairs: No space left on device" in p.stderr,
              f"rlg-sim --out - >/dev/full: {p.returncode} {p.stderr}")
        p = proc(sweep(SMALL, "--dry-run", "--rlg-point", exe("rlg-point")), stdout=full)
        check(p.returncode == 1 and "No space left on device" in p.stderr, f"rlg-sweep --dry-run >/dev/full: {p.stderr}")
    finally:
        os.close(wfd)
        full.close()
    no_temp_files(d)


# ---------------------------------------------------------------- 5: the README pipeline under Ctrl-C


def _pipeline(d, delay):
    """rlg-sim --out - --meta M | rlg-run --raw - in a session of its own; SIGINT to the process group after
    `delay` s of records. Returns (rlg-sim's exit, rlg-run's exit, their stderr)."""
    meta = os.path.join(d, "meta")
    shutil.rmtree(meta, ignore_errors=True)
    for f in ("sim.err", "run.err", "rcs"):
        if os.path.exists(os.path.join(d, f)):
            os.unlink(os.path.join(d, f))
    os.makedirs(meta)  # as the README does: rlg-run's records go into the folder rlg-sim is about to make
    script = (f"{exe('rlg-sim')} -s paper -d 3600 --out - --meta {meta} -q 2> {d}/sim.err | "
              f"{exe('rlg-run')} --raw - {' '.join(RAW)} -o {meta}/records.csv 2> {d}/run.err; "
              f"echo ${{PIPESTATUS[@]}} > {d}/rcs")
    sh = subprocess.Popen(["bash", "-c", script], start_new_session=True, stdin=subprocess.DEVNULL,
                          stdout=subprocess.DEVNULL, env=dict(os.environ, RLG_PROGRESS_INTERVAL_S="0.05"))

    def records_made():  # rlg-run's progress lines: "... N records [t s wall]"
        got = re.findall(r"(\d+) records \[", records_text(f"{d}/run.err")) if os.path.exists(f"{d}/run.err") else []
        return int(got[-1]) if got else 0
    wait_for(lambda: records_made() >= 1, "rlg-run's first record", timeout=300, p=sh)
    time.sleep(delay)
    os.killpg(sh.pid, signal.SIGINT)
    sh.wait(120)
    with open(f"{d}/rcs") as f:
        sim_rc, run_rc = map(int, f.read().split())
    with open(f"{d}/sim.err") as f, open(f"{d}/run.err") as g:
        return sim_rc, run_rc, f.read() + g.read(), meta


@probe
def pipeline_under_ctrl_c():
    d = fresh("pipeline")
    for k in range(10):
        sim_rc, run_rc, err, meta = _pipeline(d, 0.1 * k)
        what = f"try {k}"
        check(sim_rc == 130 and run_rc == 130, f"{what}: exits {sim_rc} | {run_rc}, expected 130 | 130: {err[-1500:]}")
        with open(os.path.join(meta, "capture.json")) as f:
            side = json.load(f)
        pairs, fs = side["sample_pairs"], side["sample_rate_hz"]
        check(side["data_stream"] == "stdout" and side["run"]["interrupted"]["signal"] == "SIGINT" and pairs > 0,
              f"{what}: sidecar {side.get('run')}")
        end_s = pairs / fs
        for name in ("truth_periods.csv", "truth_crossings.csv"):
            with open(os.path.join(meta, name)) as f:
                rows = [r.split(",") for r in f.read().split("\n")[1:] if r]
            check(rows and float(rows[-1][1]) <= end_s + 1e-12, f"{what}: {name} past the {pairs} pairs written")
        body = whole_records(os.path.join(meta, "records.csv"))
        check(len(body) >= 1 and float(body[-1].split(",")[1]) <= end_s, f"{what}: {len(body)} records, end {end_s}")
        no_temp_files(meta)
    # Its reader interrupted alone: rlg-sim keeps its files, marked, and says the stream closed (exit 1).
    meta = os.path.join(d, "alone")
    os.makedirs(meta)
    r, wfd = os.pipe()
    sim = subprocess.Popen([exe("rlg-sim"), "-d", "600", "--out", "-", "--meta", meta, "-q"], stdout=wfd,
                           stderr=subprocess.PIPE, text=True)
    os.close(wfd)
    reader = subprocess.Popen([exe("rlg-run"), "--raw", "-", *RAW, "-r", "100", "-q", "-o", os.path.join(d, "alone.csv")],
                              stdin=r,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    os.close(r)
    wait_for(lambda: temp_files(d, "alone.csv") and os.path.getsize(temp_files(d, "alone.csv")[0]) > 0,
             "the reader's records", timeout=300, p=reader)
    reader.send_signal(signal.SIGINT)
    check(reader.wait(60) == 130, f"reader: exit {reader.returncode}")
    err = sim.stderr.read()
    check(sim.wait(60) == 1, f"rlg-sim: exit {sim.returncode}, expected 1: {err[-800:]}")
    with open(os.path.join(meta, "capture.json")) as f:
        side = json.load(f)
    i = side["run"]["interrupted"]
    check(i["signal"] is None and "broken pipe" in i["stream_closed"] and i["sample_pairs_written"] == side["sample_pairs"],
          f"sidecar: {i}")


# ---------------------------------------------------------------- 6: leftovers of killed runs


@probe
def killed_runs_leftovers_are_named():
    d = fresh("leftovers")
    c = subprocess.Popen([exe("rlg-run"), "--simulate", "paper", "-d", "600", "-r", "100", "-o",
                          os.path.join(d, "r.csv"), "--candump", os.path.join(d, "r.log"), "-q"])
    wait_for(lambda: temp_files(d, "r.log") and os.path.getsize(temp_files(d, "r.log")[0]) >= 8192,
             "8 kB of candump log", p=c)
    c.kill()
    c.wait()
    left = sorted(temp_files(d, "r.csv") + temp_files(d, "r.log"))
    check(len(left) == 2, f"SIGKILL leaves its two temporary files: {left}")
    sizes = {f: os.path.getsize(f) for f in left}
    # A run alive in the same folder: its temporary file is not a leftover.
    live = subprocess.Popen([exe("rlg-run"), "--simulate", "paper", "-d", "600", "-o", os.path.join(d, "live.csv"), "-q"],
                            stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: temp_files(d, "live.csv"), "the live run's temporary file", p=live)
        p = proc([exe("rlg-run"), "--capture", cap(), "-o", os.path.join(d, "new.csv"), "-q"])
        check(p.returncode == 0, f"the next run: exit {p.returncode}: {p.stderr}")
        for f in left:
            has(p.stderr, rf"rlg-run: warning: {re.escape(f)}: {sizes[f]} bytes, last written [0-9: -]+, the unfinished "
                          rf"r\.(csv|log) of a run that was killed \(not an output", f"{f} named with its size")
        check("live.csv" not in p.stderr and p.stderr.count("warning:") == 2, f"only the two leftovers: {p.stderr}")
        check(all(os.path.getsize(f) == s for f, s in sizes.items()), "the leftovers are left as they were")
        check(not os.path.exists(os.path.join(d, "r.csv")) and not os.path.exists(os.path.join(d, "r.log")),
              "a leftover is never put in place as the output")
        # rlg-sweep names them in its folder too, and the C++ programs name rlg-sweep's.
        out = os.path.join(d, "sweep")
        os.makedirs(out)
        py_left = os.path.join(out, ".results.parquet.tmp-ab12_xyz")
        with open(py_left, "wb") as f:
            f.write(b"PAR1" * 10)
        p = proc(sweep(SMALL, "-o", out, "--rlg-point", exe("rlg-point"), "-j", "1", "-d", "2", "--no-plots", "-q"),
                 timeout=180)
        check(p.returncode == 0, f"rlg-sweep: exit {p.returncode}: {p.stderr[-800:]}")
        has(p.stderr, rf"rlg-sweep: warning: {re.escape(py_left)}: 40 bytes, last written .* the unfinished "
                      r"results\.parquet of a run that was killed", "rlg-sweep names it")
        p = proc([exe("rlg-calib"), w("rec10.csv"), "--min-span", "1", "-o", os.path.join(out, "cal.json")])
        has(p.stderr, rf"rlg-calib: warning: {re.escape(py_left)}: 40 bytes", "rlg-calib names rlg-sweep's leftover")
    finally:
        live.kill()
        live.wait()


# ---------------------------------------------------------------- 7: conflicting duplicates on the bus


def crc8(frame_id, data):
    """The frames' CRC-8/AUTOSAR (firmware/can-protocol.md): over the id's 11 bits and the data before the CRC."""
    crc = 0xFF
    for b in [frame_id & 0xFF, (frame_id >> 8) & 0x07] + list(data[:-1]):
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def frame_line(line, new_data):
    """A candump line of `line`'s frame with other data and a good CRC."""
    head, frame = line.rsplit(" ", 1)
    fid = frame.split("#")[0]
    data = list(new_data)
    data[-1] = crc8(int(fid, 16), data)
    return f"{head} {fid}#{bytes(data).hex().upper()}"


def data_of(line):
    return bytes.fromhex(line.rsplit("#", 1)[1])


@probe
def canlog_conflicting_duplicates():
    lines = records_text(w("bus.log")).split("\n")[:-1]
    starts = [k for k, ln in enumerate(lines) if " 110#" in ln]
    out = []
    conflicts = {}  # sequence -> (first line, second line), 1-based
    for k, ln in enumerate(lines):
        out.append(ln)
        if k == starts[40] + 1 and " 111#" in ln:  # record 40's X frame, and a second, different one after it
            changed = bytearray(data_of(ln))
            changed[0] ^= 0x55
            out.append(frame_line(ln, changed))
            conflicts[40] = (len(out) - 1, len(out))
        if k == starts[60] + 1 and " 111#" in ln:  # record 60's X frame twice, the same: a harmless repeat
            out.append(ln)
        if k == starts[81] - 1:  # record 80 again, whole, after itself: its X different
            rec80 = [x for x in lines[starts[80]:starts[81]] if re.search(r" 11[0-6]#", x)]
            again = [frame_line(x, bytearray(data_of(x)[:1]) + bytearray([data_of(x)[1] ^ 1]) + data_of(x)[2:])
                     if " 111#" in x else x for x in rec80]
            out += again
            conflicts[80] = (starts[80] + 2 + FRAMES_PER_RECORD, len(out))  # where each copy completed (its last frame)
    log = w("conflict_bus.log")
    with open(log, "w") as f:
        f.write("\n".join(out) + "\n")
    csv, summ = w("conflict_bus.csv"), w("conflict_bus.json")
    rc, o, err = run("rlg-canlog", "--log", log, "-o", csv, "--summary", summ, expect=0)
    with open(summ) as f:
        s = json.load(f)
    got = {c["sequence"]: c for c in s["conflicts"]}
    check(s["conflicting_duplicates"] == 2 and set(got) == {40, 80}, f"conflicts {s['conflicting_duplicates']}: {got}")
    check(got[40]["frame_id"] == "0x111" and got[40]["lines"] == list(conflicts[40]), f"record 40: {got[40]}")
    check(got[80]["frame_id"] is None and got[80]["lines"] == list(conflicts[80]) and not got[80]["first_copy_in_records"],
          f"record 80: {got[80]}, expected lines {conflicts[80]}")
    has(o, rf"ERRORS: 2 conflicting duplicates .*\n    record 40, frame 0x111: lines {conflicts[40][0]} and "
           rf"{conflicts[40][1]}\n    record 80: lines {conflicts[80][0]} and {conflicts[80][1]}", "the summary text")
    want = [r for r in read_csv_records(w("bus.csv")) if int(r.split(",")[0]) not in (40, 80)]
    check(read_csv_records(csv) == want, "every other record as from the clean log (60's repeat kept once)")
    check(s["missing_records"] == 2 and s["duplicate_records_left_out"] == 0, f"gaps {s['missing_records']}")


# ---------------------------------------------------------------- 8: exit 2 and readable refusals


@probe
def command_line_refusals_exit_2():
    cases = [
        ("rlg-run", ["--capture", cap(), "--bogus"], r"The following argument was not expected: --bogus"),
        ("rlg-run", ["--raw", "x", "--fs", "0"], r"--fs: 0 is not above 0"),
        ("rlg-run", ["--raw", "x", "--fs", "abc"], r'--fs: "abc" is not a number'),
        ("rlg-run", ["--capture", "a", "--raw", "b"], r"Exactly 1 option"),
        ("rlg-run", ["--capture", cap(), "--bits", "17"], r"--bits: 17 is outside \[2, 16\]"),
        ("rlg-sim", ["-d", "-5"], r"--duration: -5 is not above 0"),
        ("rlg-sim", ["--threads", "3"], r"--threads: 3 is outside \[1, 2\]"),
        ("rlg-sim", ["--seed", "-1"], r"--seed: -1 is below 0"),
        ("rlg-calib", [], r"records is required"),
        ("rlg-calib", [w("rec10.csv"), "--fs", "5"], r"--fs: 5 is outside \[1000, 100000000\]"),
        ("rlg-allan", [w("rec100.csv"), "--fit-tau-max", "0"], r"--fit-tau-max: 0 is not above 0"),
        ("rlg-canlog", ["--log", w("bus.log"), "-d", "-1"], r"--duration: -1 is outside \[0, 1000000000\]"),
        ("rlg-paper", ["--threads", "0"], r"--threads: 0 is outside \[1, 2\]"),
        ("rlg-point", ["--bogus"], r"--bogus"),
        ("rlg-gyrod", ["--bogus"], r"--bogus"),
    ]
    for prog, args, msg in cases:
        if not os.path.exists(exe(prog)):
            continue
        p = proc([exe(prog), *args])
        check(p.returncode == 2, f"{prog} {args}: exit {p.returncode}, expected 2: {p.stderr}")
        has(p.stderr, msg, f"{prog} {args}")
        check(not re.search(r"\d{20}", p.stderr), f"{prog} {args}: a number no one reads: {p.stderr}")
    for prog in ("rlg-run", "rlg-sim", "rlg-canlog"):
        p = proc([exe(prog), "--help"])
        check(p.returncode == 0 and "Usage" in p.stdout, f"{prog} --help: exit {p.returncode}")


# ---------------------------------------------------------------- 9: rlg-sweep


def _listening_ports(pids):
    """TCP ports in LISTEN that the processes `pids` hold."""
    inodes = set()
    for pid in pids:
        for fd in glob.glob(f"/proc/{pid}/fd/*"):
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            m = re.match(r"socket:\[(\d+)\]", target)
            if m:
                inodes.add(m.group(1))
    ports = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for ln in f.read().split("\n")[1:]:
                c = ln.split()
                if len(c) > 9 and c[3] == "0A" and c[9] in inodes:
                    ports.add(int(c[1].split(":")[1], 16))
    return ports


def _tree(pid):
    """`pid` and its descendants."""
    children = {}
    for d in glob.glob("/proc/[0-9]*/stat"):
        try:
            with open(d) as f:
                s = f.read()
            ppid = int(s[s.rindex(")") + 2:].split()[1])
            children.setdefault(ppid, []).append(int(d.split("/")[2]))
        except (OSError, ValueError):
            pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _pages(port):
    """The HTTP status of a dashboard's pages on `port` (None: no HTTP answer)."""
    got = {}
    for page in ("/status", "/info/main/workers.html"):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=2) as r:
                got[page] = r.status
        except urllib.error.HTTPError as e:
            got[page] = e.code
        except (OSError, http.client.HTTPException):
            got[page] = None
    return got


def _running_point(pid):
    """A process below `pid` runs a point (rlg-point -q -, not --resolve)."""
    for p in _tree(pid)[1:]:
        try:
            with open(f"/proc/{p}/cmdline") as f:
                args = f.read().split("\0")
        except OSError:
            continue
        if any("rlg-point" in a for a in args) and "-q" in args:
            return True
    return False


def _sweep_servers(d, extra):
    """Run the small sweep (points slowed to 10 s) and, while it runs, the HTTP answers of every port its process
    tree listens on."""
    slow = os.path.join(d, "slow-rlg-point")
    with open(slow, "w") as f:
        f.write(f'#!/bin/sh\ncase "$1" in -q) sleep 3;; esac\nexec {exe("rlg-point")} "$@"\n')
    os.chmod(slow, 0o755)
    out = os.path.join(d, f"out{len(extra)}")
    c = subprocess.Popen(sweep(SMALL, "-o", out, "--rlg-point", slow, "-j", "1", "-d", "2", "--no-plots", *extra),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: _running_point(c.pid), "a point running", timeout=120, p=c)
        # Every port of the sweep and its workers; the pages asked of the sweep's own (the scheduler's).
        return _listening_ports(_tree(c.pid)), {port: _pages(port) for port in _listening_ports([c.pid])}
    finally:
        c.kill()
        c.wait()


@probe
def sweep_options_and_outputs():
    d = fresh("sweep_opts")
    point = exe("rlg-point")
    for args, msg in [(["-d", "0"], r"-d/--duration: 0 is not above 0"), (["--seeds", "0"], r"--seeds: 0 is below 1"),
                      (["--seeds", "5"], r"--seeds 5: the sweep file has 2 seeds"), (["-j", "0"], r"0 is below 1"),
                      (["--cores", "2"], r"--cores: Slurm options, given without --slurm"),
                      (["--dashboard", "--slurm"], r"--dashboard is for the local cluster")]:
        p = proc(sweep(SMALL, "-o", os.path.join(d, "x"), "--rlg-point", point, *args))
        check(p.returncode == 2, f"{args}: exit {p.returncode}, expected 2: {p.stderr[-500:]}")
        has(p.stderr, msg, " ".join(args))
    check(not os.path.exists(os.path.join(d, "x")), "a refusal made the output folder")
    # An output that cannot be written: said before any point runs.
    p = proc(sweep(SMALL, "-o", "/proc/rlg-sweep-probe", "--rlg-point", point, "-j", "1"))
    check(p.returncode == 1 and "cannot write the results there" in p.stderr and "nothing run" in p.stderr
          and "[1/" not in p.stderr, f"read-only output: exit {p.returncode}: {p.stderr[-800:]}")
    # The sweep's name is a file name, not a path.
    for name in ("../../escape", "/tmp/rlg-sweep-escape", ".hidden", "a/b"):
        bad = os.path.join(d, "named.toml")
        with open(SMALL) as f, open(bad, "w") as g:
            g.write(re.sub(r'(?m)^name = .*$', f'name = "{name}"', f.read()))
        p = proc(sweep(bad, "--rlg-point", point), cwd=d)
        check(p.returncode == 2 and "is not a plain file name" in p.stderr, f"name {name!r}: {p.stderr[-500:]}")
    check(not os.path.exists(os.path.join(d, "escape")) and not os.path.exists("/tmp/rlg-sweep-escape"),
          "a name went up the tree")
    # A failing rlg-point, at resolve time and at run time, reported with what it said.
    p = proc(sweep(SMALL, "-o", os.path.join(d, "f"), "--rlg-point", "/bin/false"))
    check(p.returncode == 2 and "failed (exit status 1) and said nothing on stderr" in p.stderr, f"/bin/false: {p.stderr}")
    fails = os.path.join(d, "failing-rlg-point")
    with open(fails, "w") as f:
        f.write(f'#!/bin/sh\ncase "$1" in -q) echo "no licence for point" >&2; exit 3;; esac\nexec {point} "$@"\n')
    os.chmod(fails, 0o755)
    p = proc(sweep(SMALL, "-o", os.path.join(d, "f"), "--rlg-point", fails, "-j", "1", "--no-plots"), timeout=180)
    check(p.returncode == 1 and p.stderr.count("rlg-point exited 3 on") == 6 and "no licence for point" in p.stderr,
          f"failing points: {p.stderr[-800:]}")
    # The local cluster serves no page unless asked.
    ports, pages = _sweep_servers(d, [])
    check(8787 not in ports and all(s != 200 for pp in pages.values() for s in pp.values()),
          f"no dashboard: {pages}")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ports, pages = _sweep_servers(d, ["--dashboard", f"127.0.0.1:{port}"])
    check(port in ports and pages[port]["/info/main/workers.html"] == 200, f"--dashboard: {pages}")


# ---------------------------------------------------------------- 10: the smaller items


@probe
def smaller_items():
    d = fresh("smaller")
    # -o - is refused, no file named "-".
    p = proc([exe("rlg-run"), "--capture", cap(), "-o", "-", "-q"], cwd=d)
    check(p.returncode == 2 and "--out -: an output is a file put in place whole" in p.stderr, f"-o -: {p.stderr}")
    check(not os.path.exists(os.path.join(d, "-")), "a file named - appeared")
    # A piped WAV: refused naming the stream and --raw, not "Operation not supported".
    wav = os.path.join(d, "x.wav")
    with open(cap_bin(), "rb") as f:
        pcm = f.read(4 * 100000)
    with open(wav, "wb") as f:
        f.write(b"RIFF" + (36 + len(pcm)).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
                + (1).to_bytes(2, "little") + (2).to_bytes(2, "little") + (2000000).to_bytes(4, "little")
                + (8000000).to_bytes(4, "little") + (4).to_bytes(2, "little") + (16).to_bytes(2, "little")
                + b"data" + len(pcm).to_bytes(4, "little") + pcm)
    with open(wav, "rb") as fin:  # a file on stdin is a file: read as one
        p = proc([exe("rlg-run"), "--capture", "/dev/stdin", "--bits", "14", "--dither-frequency", "359", "-o",
                  os.path.join(d, "p.csv"), "-q"], stdin=fin)
    check(p.returncode == 0, f"--capture /dev/stdin < x.wav: exit {p.returncode}: {p.stderr}")
    with open(wav, "rb") as fin:
        cat = subprocess.Popen(["cat"], stdin=fin, stdout=subprocess.PIPE)
        p = proc([exe("rlg-run"), "--capture", "/dev/stdin", "--bits", "14", "-o", os.path.join(d, "p.csv"), "-q"],
                 stdin=cat.stdout)
        cat.stdout.close()
        cat.wait()
    check(p.returncode == 2 and "a stream (pipe, FIFO or device), not a capture file" in p.stderr and "--raw" in p.stderr
          and "not supported" not in p.stderr, f"piped WAV: {p.stderr}")
    # --window: the range the refusal gives is the one the firmware takes at 2 MHz and 359 Hz.
    p = proc([exe("rlg-run"), "--capture", cap(), "--window", "1000", "-o", os.path.join(d, "win.csv"), "-q"])
    m = re.search(r"(\d+) to (\d+) samples at 2000000 Hz and 359 Hz", p.stderr)
    check(p.returncode == 2 and m is not None, f"--window 1000: {p.stderr}")
    lo, hi = int(m.group(1)), int(m.group(2))
    for width, ok in ((lo, True), (lo - 1, False), (hi, True), (hi + 1, False)):
        p = proc([exe("rlg-run"), "--simulate", "paper", "-d", "0.5", "--window", str(width), "-o",
                  os.path.join(d, "win.csv"), "-q"])
        check((p.returncode == 0) == ok, f"--window {width}: exit {p.returncode} (range {lo} to {hi}): {p.stderr}")
    help_text = proc([exe("rlg-run"), "--help"]).stdout
    check(f"{lo} to {hi} at 2 MHz and 359 Hz" in " ".join(help_text.split()), f"--help says {lo} to {hi}")
    # --set input.kind with the fields of the new kind: the base's Earth fields go.
    sim = os.path.join(d, "sim")
    run("rlg-sim", "--set", "input.kind=constant", "--set", "input.rate_deg_per_h=300", "-d", "0.1", "-o", sim, "-q",
        expect=0)
    with open(os.path.join(sim, "capture.json")) as f:
        side = json.load(f)
    check(side["scenario"]["input"] == {"kind": "constant", "rate_deg_per_h": 300.0}
          and abs(side["derived"]["input_rate_deg_per_h"] - 300.0) < 1e-9, f"input: {side['scenario']['input']}")
    p = proc([exe("rlg-sim"), "--set", "input.rate_deg_per_h=300", "-d", "0.1", "--no-capture"])
    check(p.returncode == 2 and "input.rate_deg_per_h" in p.stderr and "input.axis" not in p.stderr,
          f"a constant rate on an Earth input names the field set: {p.stderr}")
    no_temp_files(d)
