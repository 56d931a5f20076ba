"""The DBC against the firmware: frames the firmware produced (rlg-run --candump,
read with python-can's candump log reader) decoded with cantools and the
repository's DBC give the values of the firmware's records (rlg-run's CSV),
and every frame's Counter and CRC-8/AUTOSAR check out (an independent
implementation here). Commands built from the DBC with cantools are accepted
by the firmware's parser (rlg-run does not parse commands; the C++ unit tests
do that), so here we check the encoding side: cantools' encoding of a SetA
command equals the bytes the firmware documents.

Status bits too: a raw capture of pure noise gives records flagged
no_valid_signal (bit 11) with no crossings, decoded the same.

usage: test_cantools.py RLG_RUN DBC WORKDIR
"""
import csv
import os
import random
import struct
import subprocess
import sys

import can
import cantools

Q24 = 2.0 ** 24
Q16 = 2.0 ** 16


def crc8_autosar(data: bytes) -> int:
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def frame_crc_ok(msg: can.Message) -> bool:
    body = bytes([msg.arbitration_id & 0xFF, (msg.arbitration_id >> 8) & 0x07]) + bytes(msg.data[:-1])
    return crc8_autosar(body) == msg.data[-1]


def read_records(path):
    rows = []
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    for row in csv.DictReader(lines):
        rows.append(row)
    return rows


def decode_log(db, path, fs):
    """Records from the log, as the CSV prints them."""
    out, partial = [], {}
    for msg in can.CanutilsLogReader(path):
        assert frame_crc_ok(msg), f"CRC-8 mismatch in {msg}"
        m = db.get_message_by_frame_id(msg.arbitration_id)
        raw = m.decode(msg.data, decode_choices=False, scaling=False)
        scaled = m.decode(msg.data, decode_choices=False, scaling=True)
        if m.name == "RLG_RECORD_FD":
            assert raw["ProtocolVersion"] == 2, raw["ProtocolVersion"]
            rec = {k: raw[k] for k in ("G", "X", "Y", "Z", "EndSample", "Sequence", "Status", "Crossings")}
            rec["scaled_G"] = scaled["G"]
            out.append(rec)
            continue
        counter = raw["Counter"]
        if partial.get("counter") != counter:
            partial = {"counter": counter}
        key = {"RLG_G": "G", "RLG_X": "X", "RLG_Y": "Y", "RLG_Z": "Z", "RLG_RECORD_TIME": "EndSample"}.get(m.name)
        if key:
            partial[key] = raw[key]
            if key == "G":
                partial["scaled_G"] = scaled["G"]
        elif m.name == "RLG_RECORD_INFO":
            partial["Status"] = raw["Status"]
            partial["Crossings"] = raw["Crossings"]
        elif m.name == "RLG_RECORD_SEQUENCE":
            assert raw["ProtocolVersion"] == 2, raw["ProtocolVersion"]
            partial["Sequence"] = raw["SequenceHigh"] * 256 + counter
        if len(partial) == 10:  # counter + 9 fields
            out.append(partial)
            partial = {}
    return out


def compare(records, decoded, fs):
    assert len(records) == len(decoded) > 10, (len(records), len(decoded))
    for r, d in zip(records, decoded):
        assert int(r["sequence"]) == d["Sequence"]
        assert r["t_end_s"] == f"{d['EndSample'] / fs:.9f}"
        assert r["x_counts"] == f"{d['X'] / Q24:.9f}", (r["x_counts"], d["X"])
        assert r["g_counts"] == f"{d['G'] / Q24:.9f}"
        assert r["y_samples"] == f"{d['Y'] / Q16:.6f}"
        assert r["z_samples"] == f"{d['Z'] / Q16:.6f}"
        assert int(r["status"], 16) == d["Status"]
        assert int(r["crossings"]) == d["Crossings"]
        assert abs(d["scaled_G"] - d["G"] / Q24) < 1e-9


def main():
    rlg_run, dbc, work = sys.argv[1], sys.argv[2], sys.argv[3]
    os.makedirs(work, exist_ok=True)
    db = cantools.database.load_file(dbc)
    fs = 2e6
    passed = failed = 0
    # A 20 s calibration is needed for a and b to make G differ from X: use
    # a fixed calibration file instead (any a, b within range).
    cal = os.path.join(work, "cal.json")
    with open(cal, "w") as f:
        f.write('{"a_q40": 152000000, "b_q40": -87000000}')
    for fd in (False, True):
        name = "fd" if fd else "classic"
        rec_csv = os.path.join(work, f"records_{name}.csv")
        log = os.path.join(work, f"frames_{name}.log")
        cmd = [rlg_run, "--simulate", "paper", "-d", "6", "-r", "10", "-q", "-o", rec_csv, "--candump", log,
               "--calibration", cal] + (["--can-fd"] if fd else [])
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        try:
            records = read_records(rec_csv)
            decoded = decode_log(db, log, fs)
            compare(records, decoded, fs)
            assert any(r["x_counts"] != r["g_counts"] for r in records), "the calibration did not act"
            print(f"ok: {name}: {len(decoded)} records decoded with cantools equal the firmware's")
            passed += 1
        except AssertionError as e:
            print(f"FAIL: {name}: {e!r}")
            failed += 1
    # The plausibility bits travel in the status word like the others: a
    # capture of pure noise makes records flagged no_valid_signal (bit 11),
    # and each one decodes to the record's status.
    noise = os.path.join(work, "noise.bin")
    rng = random.Random(12)
    with open(noise, "wb") as f:
        f.write(struct.pack("<%dh" % 4_000_000, *(rng.randint(-8192, 8191) for _ in range(4_000_000))))
    for fd in (False, True):
        name = "noise fd" if fd else "noise classic"
        rec_csv = os.path.join(work, f"records_{name.replace(' ', '_')}.csv")
        log = os.path.join(work, f"frames_{name.replace(' ', '_')}.log")
        cmd = [rlg_run, "--raw", noise, "--fs", "2000000", "--bits", "14", "--dither-frequency", "359", "-r", "100", "-q",
               "-o", rec_csv, "--candump", log] + (["--can-fd"] if fd else [])
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        try:
            records = read_records(rec_csv)
            decoded = decode_log(db, log, fs)
            compare(records, decoded, fs)
            flagged = sum(1 for d in decoded if d["Status"] & 0x0800)
            assert flagged >= len(decoded) - 5, (flagged, len(decoded))
            assert all(d["Crossings"] == 0 and d["Y"] == 0 and d["Z"] == 0 for d in decoded if d["Status"] & 0x0800)
            print(f"ok: {name}: {flagged} of {len(decoded)} records decoded with no_valid_signal (bit 11), no crossings")
            passed += 1
        except AssertionError as e:
            print(f"FAIL: {name}: {e!r}")
            failed += 1
    # The 32-bit status word and the protocol version, where the firmware puts
    # them (can_protocol.cpp): a status with bits 16 and 18 set, packed as
    # the firmware's layout says, decodes whole in both formats.
    try:
        status = 0x00050801
        info = db.get_message_by_name("RLG_RECORD_INFO")
        d = info.decode(struct.pack("<IH", status, 1437) + b"\x07\x00", decode_choices=False, scaling=False)
        assert d["Status"] == status and d["Crossings"] == 1437, d
        seq = db.get_message_by_name("RLG_RECORD_SEQUENCE")
        d = seq.decode(struct.pack("<I", 0x123456 | (2 << 24)) + b"\x00\x00\x07\x00", decode_choices=False, scaling=False)
        assert d["SequenceHigh"] == 0x123456 and d["ProtocolVersion"] == 2, d
        fd = db.get_message_by_name("RLG_RECORD_FD")
        assert fd.length == 64, fd.length
        body = bytes(32) + bytes(6) + struct.pack("<IIH", 0x01020304, status, 1437) + bytes([2]) + bytes(15)
        d = fd.decode(body, decode_choices=False, scaling=False)
        assert d["Sequence"] == 0x01020304 and d["Status"] == status and d["ProtocolVersion"] == 2, d
        assert db.version == "rlg-lockin 2", db.version
        print("ok: 32-bit status and protocol version 2")
        passed += 1
    except AssertionError as e:
        print(f"FAIL: layout: {e!r}")
        failed += 1
    # The command side: cantools encodes SetA like the firmware documents.
    try:
        m = db.get_message_by_name("RLG_COMMAND")
        data = bytearray(m.encode({"Opcode": 1, "SetA_Value": -123456789 / 2.0 ** 40, "Counter": 42, "CRC": 0},
                                  scaling=True, strict=False))
        data[7] = crc8_autosar(bytes([0x40, 0x01]) + bytes(data[:7]))
        v = int.from_bytes(data[1:6], "little", signed=True)
        assert data[0] == 1 and v == -123456789 and data[6] == 42, data.hex()
        ack = db.get_message_by_name("RLG_ACK")
        choices = ack.get_signal_by_name("Result").choices
        assert str(choices[5]) == "NotStaged" and str(choices[8]) == "Busy"
        print("ok: command encoding")
        passed += 1
    except AssertionError as e:
        print(f"FAIL: commands: {e!r}")
        failed += 1
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
