#!/usr/bin/env python3
"""Instructions per ADC sample pair of the firmware on the Cortex-M4F image,
counted exactly by a QEMU TCG plugin (insn_count_plugin.cpp) between the
markers the image calls around every pipeline_process() block.

  m4_budget.py --qemu qemu-system-arm --image rlg-mps2-an386.elf --plugin libinsn_count.so
               --nm arm-none-eabi-nm --map rlg-mps2-an386.map --capture DIR/capture.json
               [--skip-s 1.0] [--target 60] [--max N] [--profile 12] [--work DIR]

Prints:
  - instructions per sample pair in the steady state (blocks starting at or
    after --skip-s, the last partial block left out) and over the whole run
    (from the first sample: what callgrind measures on the host);
  - the per-sample path alone (the median block: most blocks hold no crossing
    analysis) and the blocks that hold one;
  - the worst block, where it is, and what it is against the block's real
    time on a 240 MHz part;
  - with 512-pair buffers (a board's DMA halves), an estimate of the worst
    buffer against its real time, and the average load;
  - RAM: .data + .bss from the map file, the pipeline state, the stack
    high-water mark the image measured (painted stack);
  - with --profile N, the N functions with the most instructions in the
    counted blocks (symbols from the image).

Runs QEMU twice (the second time with the per-address profile) and fails
unless both runs count exactly the same per block. Fails if the steady-state
figure exceeds --max; the --target (the issue's budget) is printed as met or
not, and asserted only with --assert-target.
"""
import argparse
import bisect
import collections
import json
import pathlib
import re
import statistics
import subprocess
import sys
import tempfile
import time


def symbols(nm, image):
    """(address, size, name) of every function, and a name -> (address, size) map of all symbols."""
    out = subprocess.run([nm, "-n", "-S", "-C", "--defined-only", str(image)], capture_output=True, text=True,
                         check=True).stdout
    funcs, every = [], {}
    for line in out.splitlines():
        p = line.split(None, 3)
        if len(p) == 4:
            addr, size, kind, name = int(p[0], 16), int(p[1], 16), p[2], p[3]
            every[name] = (addr, size)
            if kind in "TtWw":
                funcs.append((addr & ~1, size, name))
        elif len(p) == 3:
            every[p[2]] = (int(p[0], 16), 0)
            if p[1] in "TtWw":
                funcs.append((int(p[0], 16) & ~1, 0, p[2]))
    funcs.sort()
    return funcs, every


def section_sizes(map_file):
    sizes = {}
    for line in pathlib.Path(map_file).read_text().splitlines():
        m = re.match(r"^(\.data|\.bss|\.text|\.stack)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)", line)
        if m:
            sizes[m.group(1)] = int(m.group(3), 16)
    return sizes


def run_qemu(o, args, begin, end, counts, profile=None):
    plugin = f"file={o.plugin},begin={begin:#x},end={end:#x},out={counts}"
    if profile:
        plugin += f",profile={profile}"
    semi = ",".join(["enable=on", "target=native", "chardev=semi", "arg=rlg-mps2-an386"] + [f"arg={a}" for a in args])
    cmd = [o.qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none", "-chardev",
           "stdio,id=semi", "-semihosting-config", semi, "-plugin", plugin, "-kernel", str(o.image)]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"m4_budget: QEMU failed (exit code {p.returncode}): {p.stdout}{p.stderr}\n{' '.join(cmd)}")
    lines = pathlib.Path(counts).read_text().split()
    if len(lines) < 4 or lines[-2] != "total":
        sys.exit(f"m4_budget: {counts}: no counts from the plugin")
    return [int(x) for x in lines[:-2]], int(lines[-1]), p.stdout + p.stderr, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for a in ("qemu", "image", "plugin", "nm", "map", "capture"):
        ap.add_argument(f"--{a}", required=True)
    ap.add_argument("--skip-s", type=float, default=1.0, help="start of the steady state, s")
    ap.add_argument("--target", type=float, default=60.0, help="the budget, instructions per sample pair")
    ap.add_argument("--assert-target", action="store_true")
    ap.add_argument("--max", type=float, help="fail above this many instructions per pair (steady state)")
    ap.add_argument("--max-worst-percent", type=float,
                    help="fail when the worst steady-state block takes more than this share of the block's real time")
    ap.add_argument("--clock-mhz", type=float, default=240.0)
    ap.add_argument("--profile", type=int, default=0, help="print the N costliest functions")
    ap.add_argument("--work", help="folder for the plugin's files (default: a temporary one)")
    o = ap.parse_args()

    info = json.loads(pathlib.Path(o.capture).read_text())
    fs = int(info["sample_rate_hz"])
    bits = info["bits"]
    total_pairs = info["sample_pairs"]
    dither_millihz = round(info["scenario"]["dither"]["frequency_hz"] * 1000)
    data = pathlib.Path(o.capture).parent / info["data_file"]

    funcs, every = symbols(o.nm, o.image)
    begin = every["rlg_bench_block_begin"][0] & ~1
    end = every["rlg_bench_block_end"][0] & ~1
    work = pathlib.Path(o.work or tempfile.mkdtemp(prefix="m4_budget_"))
    work.mkdir(parents=True, exist_ok=True)
    args = [f"capture={data}", f"records={work / 'records.csv'}", f"fs={fs}", f"bits={bits}",
            f"dither_millihz={dither_millihz}", "rate_millihz=100000"]
    c1, total1, text, wall1 = run_qemu(o, args, begin, end, work / "counts1.txt")
    c2, total2, _, wall2 = run_qemu(o, args, begin, end, work / "counts2.txt",
                                    profile=work / "profile.txt" if o.profile else None)
    ok = True
    if c1 != c2:
        diff = next(i for i, (a, b) in enumerate(zip(c1 + [None], c2 + [None])) if a != b)
        print(f"m4_budget: FAIL: the two runs count differently (first at interval {diff})")
        ok = False

    # Interval 0 is the image's empty begin/end pair: the markers' own cost.
    overhead = c1[0]
    blocks = [c - overhead for c in c1[1:]]
    block = 1024
    n_blocks = (total_pairs + block - 1) // block
    if len(blocks) != n_blocks:
        sys.exit(f"m4_budget: {len(blocks)} counted blocks, expected {n_blocks} for {total_pairs} pairs")
    if overhead > 8:
        print(f"m4_budget: FAIL: the empty marker interval costs {overhead} instructions (expected a few)")
        ok = False
    pairs = [block] * (n_blocks - 1) + [total_pairs - block * (n_blocks - 1)]
    first_steady = -(-int(o.skip_s * fs) // block)
    steady = blocks[first_steady:-1]
    if not steady:
        sys.exit(f"m4_budget: the capture ({total_pairs} pairs) is too short for a steady state after {o.skip_s} s")
    per_pair = sum(steady) / (block * len(steady))
    whole = sum(blocks) / total_pairs
    median = statistics.median(steady)
    heavy = [b for b in steady if b > 1.3 * median]
    worst = max(steady)
    wi = first_steady + steady.index(worst)
    block_us = block / fs * 1e6
    worst_us = worst / o.clock_mhz

    print(f"Cortex-M4F (QEMU mps2-an386, exact TCG instruction count), {total_pairs} sample pairs at {fs} Hz, "
          f"{bits} bit, blocks of {block} pairs; QEMU {wall1:.2f} s (with the profile {wall2:.2f} s)")
    print(f"  instructions per sample pair, steady state (t >= {o.skip_s:g} s, {len(steady)} blocks): {per_pair:.2f}"
          f"  [target <= {o.target:g}: {'met' if per_pair <= o.target else 'NOT met'}]")
    print(f"  instructions per sample pair, whole run from the first sample: {whole:.2f}")
    print(f"  per-sample path (median block, no crossing analysis): {median / block:.2f} per pair")
    print(f"  blocks holding a crossing analysis: {len(heavy)} of {len(steady)}, mean {statistics.mean(heavy):.0f} "
          f"instructions ({statistics.mean(heavy) - median:.0f} above the median block)" if heavy else
          "  no block holds a crossing analysis")
    print(f"  worst block: {worst} instructions = {worst / block:.1f} per pair (block {wi}, samples {wi * block}.."
          f"{wi * block + block - 1}, t = {wi * block / fs:.4f} s); at {o.clock_mhz:g} MHz and one instruction per "
          f"cycle {worst_us:.0f} us of the block's {block_us:.0f} us ({100 * worst_us / block_us:.0f} %)")
    # A board with 512-pair DMA buffers: half a block of the per-sample path
    # plus the heaviest block's extra work (a crossing analysis is not split).
    half = block // 2
    half_us = half / fs * 1e6
    worst_half = worst - median / 2
    print(f"  with {half}-pair buffers (estimate: the worst block less half a median block): {worst_half:.0f} "
          f"instructions = {worst_half / o.clock_mhz:.0f} us of the buffer's {half_us:.0f} us "
          f"({100 * worst_half / o.clock_mhz / half_us:.0f} %); average load {100 * per_pair * fs / (o.clock_mhz * 1e6):.0f} %")
    print(f"  markers: {overhead} instructions per block subtracted; all instructions the image executed: {total1}")

    secs = section_sizes(o.map)
    m = re.search(r"stack high-water (\d+) of (\d+) bytes", text)
    pipeline = every.get("rlg::hal::capture_runner::(anonymous namespace)::g_pipeline", (0, 0))[1]
    node = every.get("rlg::hal::capture_runner::(anonymous namespace)::g_node", (0, 0))[1]
    print(f"  RAM: .data {secs.get('.data', 0)} + .bss {secs.get('.bss', 0)} = "
          f"{secs.get('.data', 0) + secs.get('.bss', 0)} bytes static (pipeline state {pipeline}, CAN node {node}); "
          f"stack high-water {m.group(1) if m else '?'} of {m.group(2) if m else '?'} bytes")
    print(f"  code: .text {secs.get('.text', 0)} bytes")

    if o.profile:
        addrs = [f[0] for f in funcs]
        agg = collections.Counter()
        for line in (work / "profile.txt").read_text().splitlines():
            a, c = line.split()
            a, c = int(a, 16), int(c)
            i = bisect.bisect_right(addrs, a) - 1
            name = funcs[i][2] if i >= 0 and (funcs[i][1] == 0 or a < funcs[i][0] + funcs[i][1]) else f"{a:#x}"
            agg[re.sub(r"\(.*", "", name.replace("(anonymous namespace)", "{anon}"))] += c
        counted = sum(agg.values())
        mc = re.search(r"(\d+) crossings", text)
        crossings = int(mc.group(1)) if mc else 0
        print(f"  costliest functions over the whole run (instructions per sample pair, per crossing analysed "
              f"({crossings}), share):")
        for name, c in agg.most_common(o.profile):
            # The per-sample passes (pipeline_process, count_run): per crossing means nothing there.
            per_crossing = "-" if name.endswith(("pipeline_process", "count_run")) else f"{c / max(crossings, 1):.0f}"
            print(f"    {c / total_pairs:8.2f} {per_crossing:>10}  {100 * c / counted:5.1f} %  {name}")

    if o.max is not None and per_pair > o.max:
        print(f"m4_budget: FAIL: {per_pair:.2f} instructions per pair, above the bound {o.max:g}")
        ok = False
    worst_percent = 100 * worst_us / block_us
    if o.max_worst_percent is not None and worst_percent > o.max_worst_percent:
        print(f"m4_budget: FAIL: the worst block takes {worst_percent:.1f} % of its {block_us:.0f} us, above "
              f"{o.max_worst_percent:g} %")
        ok = False
    if o.assert_target and per_pair > o.target:
        print(f"m4_budget: FAIL: {per_pair:.2f} instructions per pair, above the target {o.target:g}")
        ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
