#!/usr/bin/env python3
"""Judge vm_gyrod_binding: compare what rlg-gyrod made inside the VM with
the in-process run (rlg-run) of the same capture.

usage: check_binding.py GUEST_OUT REF_CSV REF_CLASSIC_CANDUMP REF_FD_CANDUMP
"""
import json
import re
import sys

out, ref_csv, ref_classic, ref_fd = sys.argv[1:5]
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def text(name):
    with open(f"{out}/{name}") as f:
        return f.read()


def records(path):
    with open(path) as f:
        return [l.rstrip("\n") for l in f if l.strip() and not l.startswith("#")][1:]


def frames(path, skip_status=True):
    """'ID#DATA' of every frame, NODE_STATUS (0x118) left out. The kernel
    marks received FD frames with CANFD_FDF (0x04), which candump prints in
    the flags digit after '##'; rlg-run's log does not: it is masked."""
    res = []
    with open(path) as f:
        for l in f:
            parts = l.split()
            if len(parts) != 3 or (skip_status and parts[2].startswith("118#")):
                continue
            fr = parts[2]
            i = fr.find("##")
            if i >= 0:
                fr = fr[: i + 2] + format(int(fr[i + 2], 16) & ~4, "X") + fr[i + 3 :]
            res.append(fr)
    return res


ref = records(ref_csv)
# The emulator delivers whole 512-pair blocks only: the daemon's records stop
# at the last period it saw in full.
for run, ref_frames, per_record in (("v1_classic", ref_classic, 8), ("v2_fd", ref_fd, 2)):
    check(text(f"{run}.rc").strip() == "0", f"{run}: exit status 0")
    got = records(f"{out}/{run}.csv")
    check(len(got) >= len(ref) - 1 and got == ref[: len(got)], f"{run}: {len(got)} records equal the in-process run bit for bit")
    bus = frames(f"{out}/{run}.bus.log")
    want = frames(ref_frames)
    check(len(bus) > 0 and bus == want[: len(bus)] and len(bus) == (per_record - 1) * len(got),
          f"{run}: {len(bus)} record frames on vcan0 equal rlg-run --candump's")
    status = [l for l in frames(f"{out}/{run}.bus.log", skip_status=False) if l.startswith("118#")]
    check(len(status) == len(got), f"{run}: one NODE_STATUS per record ({len(status)})")


def summary(name):
    with open(f"{out}/{name}.canlog.json") as f:
        return json.load(f)


# The end of the chain: rlg-canlog on vcan0 writes the same records.
for run in ("v1_classic", "v2_fd", "faults"):
    got = records(f"{out}/{run}.csv")
    logged = records(f"{out}/{run}.canlog.csv")
    sm = summary(run)
    check(text(f"{run}.canlog.rc").strip() == "130", f"{run}: rlg-canlog stopped by SIGTERM: exit status 130")
    check(len(logged) == len(got) > 20 and logged == got, f"{run}: rlg-canlog's {len(logged)} records equal the daemon's bit for bit")
    check(sm["sequence_gaps"] == 0 and sm["missing_records"] == 0 and sm["crc_errors_record_frames"] == 0
          and sm["incomplete_records"] == 0, f"{run}: rlg-canlog saw no gap, CRC error or incomplete record")
    if run != "faults":
        check(logged == ref[: len(logged)], f"{run}: rlg-canlog's records equal the in-process run bit for bit")
sm = summary("faults")
check(sm["node_status_last"] and sm["node_status_last"]["adc_lost_blocks"] == 4 and sm["record_status_bits_seen"] & 0x20,
      "faults: rlg-canlog reports the 4 lost ADC blocks and the sample_gap flag")

# Commands over the real bus, then vcan0 down for 1 s and up again.
cmd = text("cmd.txt")
check(text("cmd.rc").strip() == "0" and "a_q40 = 152000000, b_q40 = -87000000" in cmd,
      "down: rlg-canlog --set-calibration --query-status accepted, a and b in force read back")
check(text("down.rc").strip() == "0", "down: daemon exit status 0")
d = text("down.log")
check("CAN vcan0 down" in d and "CAN vcan0 is back up" in d, "down: the daemon logged the outage and the recovery")
check(text("down.canlog.rc").strip() == "130", "down: rlg-canlog survived the outage (stopped by SIGTERM: exit 130)")
sm = summary("down")
daemon = {l.split(",")[0]: l for l in records(f"{out}/down.csv")}
logged = records(f"{out}/down.canlog.csv")
check(sm["interface_down_events"] >= 1, f"down: rlg-canlog saw the interface go down ({sm['interface_down_events']})")
check(sm["node_flags_seen"] & 0x8, "down: NODE_STATUS flags the bus loss (BusRecovered)")
check(all(daemon.get(l.split(",")[0]) == l for l in logged) and len(logged) > 20,
      f"down: each of the {len(logged)} records on the bus equals the daemon's own")
last = sm["node_status_last"] or {}
# Records the gyro's queue dropped are counted in RecordsDropped (whole
# records); frames the kernel had accepted when the interface went down are
# lost on the way (at most the record in flight) and show as a gap only.
# Either way rlg-canlog reports the gap and the records after the outage arrive.
drops = last.get("records_dropped", -1)
in_flight = sm["missing_records"] - drops
check(len(logged) + sm["missing_records"] == len(daemon) and drops >= 0 and 0 <= in_flight <= 1
      and sm["last_sequence"] == len(daemon) - 1,
      f"down: {sm['missing_records']} records missing on the bus = {drops} dropped by the queue (RecordsDropped) "
      f"+ {in_flight} in flight at the outage; the records after it arrive (last {sm['last_sequence']})")
comp = [l for l in logged if l.split(",")[2] != l.split(",")[5]]
check(len(comp) > 5, f"down: {len(comp)} records after the pushed calibration carry G != X")

log = text("v1_classic.log")
check("libgpiod 1." in log and "(v1 API)" in log, "v1_classic: DRDY through libgpiod 1")
check("(v2 API)" in text("v2_fd.log") and "as CAN FD frames" in text("v2_fd.log"), "v2_fd: libgpiod 2 and CAN FD")
check("(0 lost, 0 corrupt, 0 out of range, 0 spurious reads, 0 gaps" in text("v2_fd.log"), "v2_fd: no block lost")

# Faults: 3 blocks dropped at frame 150 + frame 300 corrupt = 4 lost, 2 gaps.
# The records whose period holds missing samples carry sample_gap, no
# other; before the first gap everything equals the reference. (After it
# the front end's estimates saw fewer samples, so later records may differ.)
check(text("faults.rc").strip() == "0", "faults: exit status 0")
check("(4 lost, 1 corrupt, 0 out of range, 0 spurious reads, 2 gaps" in text("faults.log"), "faults: 4 lost, 1 corrupt, 2 gaps counted")
got = records(f"{out}/faults.csv")
gaps = [(150 * 512, 153 * 512), (300 * 512, 301 * 512)]
period = 20000  # samples per record at 100 records/s and 2 MHz
bad = []
for line in got:
    f = line.split(",")
    end = round(float(f[1]) * 2e6)
    spans_gap = any(a < end and b > end - period for a, b in gaps)
    if bool(int(f[6], 16) & 0x20) != spans_gap:
        bad.append(line)
check(not bad and len(got) == len(records(f"{out}/v1_classic.csv")), f"faults: sample_gap on exactly the records spanning the 2 gaps ({len(bad)} wrong)")
before = [l for l in got if round(float(l.split(",")[1]) * 2e6) <= gaps[0][0]]
check(len(before) >= 2 and before == ref[: len(before)], f"faults: the {len(before)} records before the first gap are bit-exact")
check([int(l.split(",")[0]) for l in got] == list(range(len(got))), "faults: the record sequence has no gap")
lost = [int(l[8:10], 16) | int(l[10:12], 16) << 8 for l in frames(f"{out}/faults.bus.log", skip_status=False) if l.startswith("118#")]
check(lost and lost[-1] == 4, f"faults: NODE_STATUS reports 4 lost ADC blocks (last: {lost[-1] if lost else None})")

# Interface deleted and re-created: keeps running, re-opens, nothing lost.
g = text("gone.log")
check(text("gone.rc").strip() == "0", "gone: exit status 0")
check("CAN vcan0 closed: No such device" in g and "CAN vcan0 is back up" in g, "gone: closed when deleted, back up when re-created")
m = re.search(r"stopped \(end of data\).*CAN up: (\d+) frames sent, (\d+) records and (\d+) other frames dropped, "
              r"(\d+) records queued", g)
check(m is not None and m.group(2) == "0" and m.group(3) == "0" and m.group(4) == "0", "gone: every frame sent in the end")

check(text("mtu.rc").strip() == "3" and "MTU 16 does not carry CAN FD frames" in text("mtu.log"), "mtu: CAN FD refused on MTU 16, exit 3")
check(text("line_v1.rc").strip() == "3" and "line 99: Invalid argument" in text("line_v1.log"), "line_v1: missing line refused, exit 3")
check(text("line_v2.rc").strip() == "3" and "'rlg-sim'" in text("line_v2.log") and "line 99" in text("line_v2.log"),
      "line_v2: chip found by label, missing line refused, exit 3")
s = text("sigterm.log")
check(text("sigterm.rc").strip() == "0" and "stopped (SIGTERM/SIGINT)" in s, "sigterm: exit 0 while the interface is down")
check("CAN vcan0 down" in s, "sigterm: the outage was logged")

print(f"{len(failures)} failed" if failures else "all checks passed")
sys.exit(1 if failures else 0)
