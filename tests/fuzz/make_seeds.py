#!/usr/bin/python3
"""Writes the seed corpora of the fuzz targets (committed; rerun to refresh):
  corpus/command_parser/  frames in the fuzz_frames.hpp layout (flags, id u32 le, length, data):
                          every command sealed with its CRC-8/AUTOSAR, refusable variants, ACK,
                          node status, parameters, a record's seven classic frames, an FD record
                          (protocol version 2), and the same records of version 3
  corpus/node_commands/   the same frames (fuzz_node_commands reads the same layout)
  corpus/candump_reader/  candump -L logs: real firmware frames (FIXTURE_DIR/classic.log and
                          fd.log from make_canlog_fixture, if given) and every line form the
                          reader knows, good and bad
  corpus/capture_sidecar/ rlg-sim's sidecar (a 3 s paper capture) and variants at the edges
  corpus/scenario/        the built-in scenarios (sim/scenarios), a constant-rate and a profile one, bad ones
  corpus/records_csv/     records with their header (the golden paper records, a CAN log's with gaps
                          and a restart), cut and disordered ones
  corpus/calibration_json/ rlg-calib's file and variants (no a, no rate, beyond the range)
  corpus/raw_capture/     headers for fuzz_raw_capture (synthetic dithered signals, raw codes)
usage: make_seeds.py [FIXTURE_DIR]
"""
import os
import shutil
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
FD, BRS, EFF, RTR = 1, 2, 4, 8


def crc8_autosar(data):
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x2F) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def sealed(can_id, data, counter):
    data = bytearray(data)
    data[-2] = counter
    data[-1] = crc8_autosar(bytes([can_id & 0xFF, (can_id >> 8) & 0x07]) + bytes(data[:-1]))
    return bytes(data)


def frame(can_id, data, flags=0):
    return bytes([flags]) + struct.pack("<I", can_id) + bytes([len(data)]) + bytes(data)


def command(opcode, arg=b"", counter=1):
    d = bytes([opcode]) + arg + bytes(8 - 1 - len(arg))
    return frame(0x140, sealed(0x140, d, counter))


def write(folder, name, content):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(content)


def frame_seeds():
    s = {}
    s["set_a"] = command(0x01, struct.pack("<q", 150_000_000)[:5], 1)
    s["set_b_negative"] = command(0x02, struct.pack("<q", -90_000_000)[:5], 2)
    s["set_a_out_of_range"] = command(0x01, struct.pack("<q", 2_199_023_256)[:5], 3)
    s["apply_on"] = command(0x03, b"\x01", 4)
    s["apply_off"] = command(0x03, b"\x00", 5)
    s["start_calibration"] = command(0x04, struct.pack("<HB", 300, 4), 6)
    s["start_calibration_defaults"] = command(0x04, b"", 7)
    s["stop_calibration"] = command(0x05, b"", 8)
    s["reset"] = command(0x06, b"\xA5", 9)
    s["reset_no_key"] = command(0x06, b"\x00", 10)
    s["query_status"] = command(0x07, b"", 11)
    s["unknown_opcode"] = command(0x33, b"", 12)
    bad = bytearray(command(0x05, b"", 13))
    bad[6 + 7] ^= 0x5A
    s["bad_crc"] = bytes(bad)
    s["short"] = frame(0x140, sealed(0x140, b"\x07\x00\x00\x00\x00\x0e\x00", 14))
    s["fd_command"] = frame(0x140, sealed(0x140, b"\x07" + bytes(7), 15), FD)
    s["unknown_id"] = frame(0x145, sealed(0x145, b"\x07" + bytes(7), 16))
    s["extended"] = frame(0x140, sealed(0x140, b"\x07" + bytes(7), 17), EFF)
    s["sequence"] = s["set_a"] + s["set_b_negative"] + s["apply_on"] + s["query_status"]
    s["busy"] = s["start_calibration"] + s["set_a"] + s["set_b_negative"] + s["apply_on"] + s["stop_calibration"]
    s["ack"] = frame(0x141, sealed(0x141, b"\x03\x05\x02\x00\x00\x00\x00\x00", 9))
    s["node_status"] = frame(0x118, sealed(0x118, struct.pack("<HHBB", 3, 1, 0x11, 0) + b"\x00\x00", 7))
    s["param_a"] = frame(0x119, sealed(0x119, struct.pack("<q", 150_000_000)[:6] + b"\x00\x00", 8))
    # One record as seven classic frames (G, X, Y, Z, info, time, sequence), sequence 0x01012345.
    def record_classic(version):
        seq = 0x01012345
        rec = b""
        for i, v in enumerate([1 << 30, (1 << 30) + 5, -(1 << 20), 1 << 18]):
            rec += frame(0x110 + i, sealed(0x110 + i, struct.pack("<q", v)[:6] + b"\x00\x00", seq & 0xFF))
        rec += frame(0x114, sealed(0x114, struct.pack("<IH", 0x00040081, 1437) + b"\x00\x00", seq & 0xFF))
        rec += frame(0x115, sealed(0x115, struct.pack("<Q", 123_456_789)[:6] + b"\x00\x00", seq & 0xFF))
        rec += frame(0x116, sealed(0x116, struct.pack("<I", seq >> 8)[:3] + bytes([version, 0, 0, 0, 0]), seq & 0xFF))
        return rec

    def record_fd(version):
        fd = struct.pack("<qqqq", 1 << 40, (1 << 40) + 3, -7, 9) + struct.pack("<Q", 987_654_321)[:6]
        fd += struct.pack("<IIH", 70_000, 0x00010001, 1437) + bytes([version]) + bytes(15)
        return frame(0x120, sealed(0x120, fd, 70_000 & 0xFF), FD | BRS)

    s["record_classic"] = record_classic(2)
    s["record_fd"] = record_fd(2)
    s["record_classic_version3"] = record_classic(3)
    s["record_fd_version3"] = record_fd(3)
    return s


LINES = """(1436509053.650713) vcan0 110#0011223344556677
(0000000012.000034) can0 7FF#
(1.5) c 123#AA
(0.000000) can0 1ABCDEF0#01
(0.000000) can0 123#R
(0.000000) can0 123#r5
(0.000000) can0 12345678#R8
(0.000000) can0 120##1{fd48}
(0.000000) can0 120##2
(0.000000) can0 1FFFFFFF##0{fd64}
(0.000000) can0 123#11.22.33.aa
(0.000000) can0 123#1122334455667788_C
(0.000000) can0 123#11 R
(0.000000) can0 123#11 T\r
  (0.000001)\tcan0\t123#11
(0.000000) can0 20000080#0000000000000000
"""

BAD = """vcan0 110#00
(12) can0 110#00
(1.0) can0 1100#00
(1.0) can0 800#00
(1.0) can0 110#0
(1.0) can0 110#001122334455667788
(1.0) can0 110##1001122334455667788
(1.0) can0 110#R9
(1.0) can0 20000080#R
(1.0) can0 110#00 extra
"""


ROOT = os.path.dirname(os.path.dirname(HERE))

SIDECAR = {
    "bits": 14, "channel_names": ["ch1", "ch2"], "channels": 2, "data_file": "capture.bin",
    "derived": {"dither_amplitude_arcsec": 173.2, "dither_peak_beat_hz": 150000.0, "fringe_arcsec": 2.4222,
                "input_rate_deg_per_h": 7.09, "lockin_beat_rad_per_s": 282.74, "scale_factor_fringes_per_rad": 85154.9},
    "format": "int16le-interleaved", "full_scale_v": 1.0, "justification": "right",
    "run": {"clipped_codes": 0, "real_time_factor": 24.0, "wall_s": 0.12}, "sample_pairs": 6000000,
    "sample_rate_hz": 2000000.0, "scenario": {"adc": {"bits": 14, "sample_rate_hz": 2000000.0},
                                              "dither": {"frequency_hz": 359.0, "peak_beat_hz": 150000.0}},
    "seed": 20230156, "source": "rlg-sim", "truth_files": {"crossings": "truth_crossings.csv", "periods": "truth_periods.csv"},
}

CALIBRATION = {"a": 8.691508436524513e-05, "a_q40": 95564146, "a_se": 2.774823463310174e-07, "b": 2.3487233723743935e-05,
               "b_q40": 25824487, "b_se": 3.0055769817353344e-07, "lockin_deg_per_h": 109.04, "offset_angle_deg": 29.878,
               "records_used": 68, "sample_rate_hz": 2000000.0, "span_s": 68.0}


def file_seeds():
    import json
    d = os.path.join(HERE, "corpus", "capture_sidecar")
    shutil.rmtree(d, ignore_errors=True)
    write(d, "rlg_sim.json", json.dumps(SIDECAR, indent=2).encode())
    for name, change in (("pairs_100", {"sample_pairs": 100}), ("pairs_2_62", {"sample_pairs": 2 ** 62 + 10 ** 7}),
                         ("pairs_2_63", {"sample_pairs": 2 ** 63}), ("bits_float", {"bits": 14.5}),
                         ("rate_string", {"sample_rate_hz": "2000000"}), ("rate_null", {"sample_rate_hz": None})):
        j = dict(SIDECAR)
        j.update(change)
        write(d, name + ".json", json.dumps(j).encode())
    d = os.path.join(HERE, "corpus", "scenario")
    shutil.rmtree(d, ignore_errors=True)
    for name in ("paper.json", "paper-noisy.json"):
        with open(os.path.join(ROOT, "sim", "scenarios", name), "rb") as f:
            write(d, name, f.read())
    write(d, "constant.json", b'{"input": {"kind": "constant", "rate_deg_per_h": 300}, "duration_s": 2, '
                              b'"adc": {"bits": 12, "sample_rate_hz": 1e6}, "dither": {"amplitude_arcsec": 100}}')
    write(d, "profile.json", b'{"input": {"kind": "profile", "file": "rate.csv"}}')
    write(d, "bad_types.json", b'{"adc": {"bits": 14.5}, "dither": {"frequency_hz": "359"}, "seed": -1}')
    write(d, "comments.json", b'// a comment\n{"lockin": {"rate_deg_per_h": 80, /* inline */ "drift": {"phase_deg": 10}}}')
    d = os.path.join(HERE, "corpus", "records_csv")
    shutil.rmtree(d, ignore_errors=True)
    head = ("# rlg-lockin records\n# source: rlg-run\n# sample_rate_hz: 2000000\n# adc_bits: 14\n"
            "# dither_frequency_hz: 359\n# output_rate_hz: 100\n# sync: turnaround\n# interpolation: on\n"
            "# calibration: none\n")
    with open(os.path.join(ROOT, "tests", "golden", "paper", "rlg-run.csv")) as f:
        golden = f.read().split("\n")
    body = "\n".join(golden[:40]) + "\n"
    write(d, "golden.csv", (head + body).encode())
    write(d, "gaps_restart.csv", (head + golden[0] + "\n" + "\n".join([golden[1], golden[2], golden[6], golden[1], golden[2]])
                                  + "\n").encode())
    write(d, "cut.csv", (head + body.rstrip("\n")[:-3]).encode())
    lines = golden[:12]
    lines[5], lines[6] = lines[6], lines[5]
    write(d, "swapped.csv", (head + "\n".join(lines) + "\n").encode())
    write(d, "big.csv", (head + golden[0] + "\n0,1.0,1e308,1,1,1,0x0,1\n1,2.0,-1e308,2,3,1,0x0,1\n"
                         "2,3.0,5,1e300,1,1,0x0,1\n3,4.0,5,1,-1e300,1,0x0,1\n4,5.0,5,7,1,1,0x0,1\n").encode())
    d = os.path.join(HERE, "corpus", "calibration_json")
    shutil.rmtree(d, ignore_errors=True)
    for name, change in (("rlg_calib", {}), ("no_a", None), ("no_rate", "sample_rate_hz"), ("wrap", {"a_q40": 2 ** 64 - 95564146}),
                         ("limit", {"a_q40": 2199023255, "a": 2199023255 / 2 ** 40}), ("one_mhz", {"sample_rate_hz": 1e6})):
        j = dict(CALIBRATION)
        if change is None:
            j.pop("a")
            j.pop("b")
        elif isinstance(change, str):
            j.pop(change)
        else:
            j.update(change)
        # The first byte picks the run's sample rate (1 MHz, 2 MHz, 500 kHz, none).
        write(d, name, b"\x01" + json.dumps(j).encode())
    d = os.path.join(HERE, "corpus", "raw_capture")
    shutil.rmtree(d, ignore_errors=True)
    # bits, rate, dither (u16 le), records/s, mode (1 synthetic, 2 clipped), block sizes, length; payload.
    for name, hdr in (("paper_like", bytes([6, 4, 0x35, 0x01, 1, 3, 5 | (2 << 3), 31])),
                      ("slow_1mhz", bytes([6, 3, 0x96, 0x00, 2, 3, 0 | (5 << 3), 20])),
                      ("fast_dither", bytes([4, 0, 0xC8, 0x00, 0, 3, 3 | (1 << 3), 31])),
                      ("unclipped", bytes([6, 4, 0x35, 0x01, 1, 1, 2, 8])),
                      ("raw_noise", bytes([8, 1, 0x64, 0x00, 0, 2, 4, 4]))):
        write(d, name, hdr + bytes((37 * i + 11) & 0xFF for i in range(96)))


def main():
    fixture = sys.argv[1] if len(sys.argv) > 1 else ""
    for target in ("command_parser", "node_commands"):
        d = os.path.join(HERE, "corpus", target)
        shutil.rmtree(d, ignore_errors=True)
        for name, content in frame_seeds().items():
            write(d, name, content)
    d = os.path.join(HERE, "corpus", "candump_reader")
    shutil.rmtree(d, ignore_errors=True)
    good = LINES.replace("{fd48}", "AB" * 48).replace("{fd64}", "5A" * 64)
    write(d, "forms.log", good.encode())
    write(d, "bad_lines.log", BAD.encode())
    write(d, "mixed.log", (good.splitlines()[0] + "\n" + BAD.splitlines()[2] + "\n" + good.splitlines()[7] + "\n").encode())
    if fixture:
        for name, n in (("classic.log", 24), ("fd.log", 6)):
            with open(os.path.join(fixture, name)) as f:
                lines = f.readlines()[:n]
            write(d, "firmware_" + name, "".join(lines).encode())
    file_seeds()
    print("seeds written under", os.path.join(HERE, "corpus"))


if __name__ == "__main__":
    main()
