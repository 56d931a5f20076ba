"""Sweep files (TOML) and their expansion to points.

A sweep file names a base scenario (a built-in name or a scenario file) with
overrides, the seeds, the duration per point, the firmware and analysis
options, and one or more slices: each slice is a sub-grid of its own axes
around the base (the product of its axes, nothing else varied). Every point
is resolved by rlg-point itself (``rlg-point --resolve``), which refuses a
bad field with its name, so the key of a point is the hash of what the C++
program will actually run.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import subprocess
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

# Axes computed from the scenario's physics rather than set directly.
DERIVED_AXES = {
    # input rate as a fraction of the dither bias: input.kind = constant,
    # input.rate_deg_per_h = value x the bias, the bias being the peak rate of
    # the mean dither, A w_d = peak dither beat / K (rlg-point --resolve's
    # derived.dither_bias_deg_per_h, from the point's own geometry and dither).
    "input_rate_over_dither_bias": "input rate / dither bias",
}

FIRMWARE_KEYS = {"output_rate_hz", "sync", "boxcar", "window_half_width", "interpolation"}
ANALYSIS_KEYS = {"calibration_min_span_s"}
TOP_KEYS = {"name", "description", "base", "overrides", "seeds", "duration_s", "firmware", "analysis",
            "operating_point", "slice"}
SLICE_KEYS = {"name", "axis", "overrides", "description"}
AXIS_KEYS = {"field", "derived", "values", "range", "label"}
RANGE_KEYS = {"start", "stop", "num", "step", "log"}


class SweepError(Exception):
    """Invalid sweep file; the message names the file and the field."""


@dataclass
class Axis:
    name: str                 # the scenario field path, or a derived axis name
    derived: bool
    values: list
    label: str


@dataclass
class Slice:
    name: str
    axes: list[Axis]
    overrides: dict


@dataclass
class Sweep:
    path: Path
    name: str
    description: str
    base: str
    overrides: dict
    seeds: list[int] | None
    duration_s: float
    firmware: dict
    analysis: dict
    operating_point: dict
    slices: list[Slice]


@dataclass
class Point:
    key: str
    point: dict                    # the resolved point, as rlg-point takes it
    derived: dict                  # rlg-point's derived constants of the point
    slices: list[str] = field(default_factory=list)
    coords: dict = field(default_factory=dict)   # axis name -> value, over every slice that holds it


def _fail(path, where, what):
    raise SweepError(f"{path}: {where}: {what}")


def _check_keys(path, where, table, allowed):
    if not isinstance(table, dict):
        _fail(path, where, f"expected a table, got {type(table).__name__}")
    for k in table:
        if k not in allowed:
            _fail(path, f"{where}.{k}" if where else k, f"unknown field (allowed here: {', '.join(sorted(allowed))})")


# A sweep's and a slice's name become file names (out/sweep/<name>/, plots/<slice>.png): plain ones only.
_FILE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def _file_name(path, where, v):
    if not isinstance(v, str) or not _FILE_NAME.match(v) or ".." in v:
        _fail(path, where, f"{v!r} is not a plain file name (letters, digits, '.', '_', '-'; it names the results "
              "folder or a picture)")
    return v


def _number(path, where, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(path, where, f"expected a finite number, got {v!r}")
    return v


def _axis_values(path, where, a):
    if ("values" in a) == ("range" in a):
        _fail(path, where, "give either values = [...] or range = {start, stop, num | step}")
    if "values" in a:
        vals = a["values"]
        if not isinstance(vals, list) or not vals:
            _fail(path, f"{where}.values", "expected a non-empty list")
        return vals
    r = a["range"]
    _check_keys(path, f"{where}.range", r, RANGE_KEYS)
    if "start" not in r or "stop" not in r:
        _fail(path, f"{where}.range", "needs start and stop")
    start = _number(path, f"{where}.range.start", r["start"])
    stop = _number(path, f"{where}.range.stop", r["stop"])
    log = r.get("log", False)
    if not isinstance(log, bool):
        _fail(path, f"{where}.range.log", "expected true or false")
    if ("num" in r) == ("step" in r):
        _fail(path, f"{where}.range", "give either num (points, stop included) or step")
    if "num" in r:
        n = r["num"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1 or n > 10000:
            _fail(path, f"{where}.range.num", f"expected an integer in [1, 10000], got {n!r}")
        if log:
            if start <= 0 or stop <= 0:
                _fail(path, f"{where}.range", "log spacing needs start and stop > 0")
            vals = [start * (stop / start) ** (i / (n - 1)) if n > 1 else start for i in range(n)]
        else:
            vals = [start + (stop - start) * i / (n - 1) if n > 1 else start for i in range(n)]
    else:
        if log:
            _fail(path, f"{where}.range.log", "log spacing takes num, not step")
        step = _number(path, f"{where}.range.step", r["step"])
        if step == 0 or (stop - start) / step < 0:
            _fail(path, f"{where}.range.step", f"{step} does not go from {start} to {stop}")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 10000:
            _fail(path, f"{where}.range", f"{n} values (at most 10000)")
        vals = [start + i * step for i in range(n)]
    # Integer ranges stay integers (adc.bits = 12, not 12.0).
    if (all(isinstance(x, int) for x in (r["start"], r["stop"], r.get("step", 0))) and not log
            and all(abs(x - round(x)) < 1e-9 for x in vals)):
        vals = [int(round(x)) for x in vals]
    return [round(x, 12) if isinstance(x, float) else x for x in vals]


def load(path) -> Sweep:
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(f"{path}: no such sweep file") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: not valid TOML: {e}") from None
    _check_keys(path, "", doc, TOP_KEYS)
    name = _file_name(path, "name", doc.get("name", path.stem))
    base = doc.get("base")
    if not isinstance(base, str) or not base:
        _fail(path, "base", "missing: a built-in scenario name (paper, paper-noisy) or a scenario file")
    if base.endswith(".json"):
        bp = Path(base)
        base = str(bp if bp.is_absolute() else (path.parent / bp).resolve())
    overrides = doc.get("overrides", {})
    _check_keys(path, "overrides", overrides, set(overrides) if isinstance(overrides, dict) else set())
    if "duration_s" not in doc:
        _fail(path, "duration_s", "missing: simulated seconds per point")
    duration = _number(path, "duration_s", doc["duration_s"])
    seeds = doc.get("seeds")
    if seeds is not None:
        if isinstance(seeds, dict):
            _check_keys(path, "seeds", seeds, {"first", "count"})
            f, c = seeds.get("first"), seeds.get("count")
            if not isinstance(f, int) or not isinstance(c, int) or f < 0 or c < 1:
                _fail(path, "seeds", "expected {first = N >= 0, count = M >= 1}")
            seeds = list(range(f, f + c))
        elif not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
            _fail(path, "seeds", "expected a non-empty list of non-negative integers, or {first, count}")
        if len(set(seeds)) != len(seeds):
            _fail(path, "seeds", "repeated seed")
    firmware = doc.get("firmware", {})
    _check_keys(path, "firmware", firmware, FIRMWARE_KEYS)
    analysis = doc.get("analysis", {})
    _check_keys(path, "analysis", analysis, ANALYSIS_KEYS)
    op = doc.get("operating_point", {})
    _check_keys(path, "operating_point", op, set(op) if isinstance(op, dict) else set())
    raw_slices = doc.get("slice")
    if not isinstance(raw_slices, list) or not raw_slices:
        _fail(path, "slice", "missing: at least one [[slice]] with its [[slice.axis]] tables")
    slices, names = [], set()
    for i, s in enumerate(raw_slices):
        where = f"slice[{i}]"
        _check_keys(path, where, s, SLICE_KEYS)
        sname = _file_name(path, f"{where}.name", s.get("name", f"slice{i}"))
        if sname in names:
            _fail(path, f"{where}.name", f"{sname!r}: a slice needs a unique name")
        names.add(sname)
        where = f"slice {sname!r}"
        so = s.get("overrides", {})
        _check_keys(path, f"{where}.overrides", so, set(so) if isinstance(so, dict) else set())
        axes_doc = s.get("axis")
        if not isinstance(axes_doc, list) or not axes_doc:
            _fail(path, f"{where}.axis", "missing: a slice needs one or more [[slice.axis]]")
        axes = []
        for j, a in enumerate(axes_doc):
            aw = f"{where}.axis[{j}]"
            _check_keys(path, aw, a, AXIS_KEYS)
            if ("field" in a) == ("derived" in a):
                _fail(path, aw, "give either field = \"a.b.c\" (a scenario field) or derived = \"...\" "
                      f"(one of {', '.join(DERIVED_AXES)})")
            if "derived" in a:
                if a["derived"] not in DERIVED_AXES:
                    _fail(path, f"{aw}.derived", f"{a['derived']!r} is not one of {', '.join(DERIVED_AXES)}")
                aname, derived = a["derived"], True
            else:
                aname, derived = a["field"], False
                if not isinstance(aname, str) or not aname or aname.startswith(".") or aname.endswith("."):
                    _fail(path, f"{aw}.field", f"{aname!r}: expected a dotted scenario field path like adc.bits")
                if aname in ("seed", "duration_s"):
                    _fail(path, f"{aw}.field", f"{aname} is set by the sweep's seeds and duration_s, not an axis")
            if any(x.name == aname for x in axes):
                _fail(path, aw, f"{aname} is already an axis of this slice")
            axes.append(Axis(aname, derived, _axis_values(path, aw, a), a.get("label", DERIVED_AXES.get(aname, aname))))
        if len(axes) > 2:
            pass  # allowed; the pictures cover 1-D and 2-D slices
        slices.append(Slice(sname, axes, so))
    return Sweep(path, name, doc.get("description", ""), base, overrides, seeds, duration, firmware, analysis, op, slices)


# --- scenario documents -------------------------------------------------------

# Fields that exclude one another in a scenario: setting one removes the others.
_EXCLUSIVE = {
    ("input", "rate_deg_per_h"): ({"kind": "constant"}, ["latitude_deg", "axis", "file"]),
    ("input", "latitude_deg"): ({"kind": "earth"}, ["rate_deg_per_h", "file"]),
    ("input", "axis"): ({"kind": "earth"}, ["rate_deg_per_h", "file"]),
    ("input", "file"): ({"kind": "profile"}, ["latitude_deg", "axis", "rate_deg_per_h"]),
    ("dither", "peak_beat_hz"): ({}, ["amplitude_arcsec"]),
    ("dither", "amplitude_arcsec"): ({}, ["peak_beat_hz"]),
}


def set_field(doc: dict, dotted: str, value):
    """Set scenario field `dotted` (a.b.c) to `value`, keeping the document
    consistent: a constant input rate makes the input constant (and drops the
    Earth-rate fields), a dither amplitude replaces the peak beat, etc."""
    parts = dotted.split(".")
    node = doc
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    last = parts[-1]
    if len(parts) == 2 and (parts[0], last) in _EXCLUSIVE:
        sets, drops = _EXCLUSIVE[(parts[0], last)]
        for k in drops:
            node.pop(k, None)
        node.update(sets)
    if dotted == "input.kind" and value == "constant":
        for k in ("latitude_deg", "axis", "file"):
            node.pop(k, None)
        node.setdefault("rate_deg_per_h", 0.0)
    node[last] = value


def get_field(doc: dict, dotted: str):
    node = doc
    for p in dotted.split("."):
        if not isinstance(node, dict) or p not in node:
            return None
        node = node[p]
    return node


def point_key(resolved: dict) -> str:
    """The resume key: SHA-256 of the resolved point (scenario, seed, duration,
    firmware and analysis options, firmware version) as canonical JSON."""
    material = {k: resolved[k] for k in ("scenario", "seed", "duration_s", "firmware", "analysis", "firmware_version")}
    if "base_dir" in resolved:
        material["base_dir"] = resolved["base_dir"]
    text = json.dumps(material, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _failure(rlg_point, what, r):
    """rlg-point's refusal as it said it, or its exit status when it said nothing."""
    err = r.stderr.strip()
    status = f"exit status {r.returncode}" if r.returncode > 0 else f"killed by signal {-r.returncode}"
    return err if err else f"{rlg_point} {what} failed ({status}) and said nothing on stderr"


def _resolve(rlg_point: str, points: list[dict], what: str, describe) -> list[dict]:
    text = "".join(json.dumps(p) + "\n" for p in points)
    r = subprocess.run([rlg_point, "--resolve", "-"], input=text, capture_output=True, text=True)
    if r.returncode != 0:
        msg = _failure(rlg_point, "--resolve", r)
        # "rlg-point: invalid point: <stdin>:N: field: reason" -> name the sweep point.
        m = re.match(r"rlg-point: invalid point: <stdin>:(\d+): (.*)", msg, re.S)
        if m and 1 <= int(m.group(1)) <= len(points):
            raise SweepError(f"{what}: {describe(int(m.group(1)) - 1)}: {m.group(2)}")
        raise SweepError(f"{what}: {msg}")
    out = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    if len(out) != len(points):
        raise SweepError(f"{what}: rlg-point --resolve returned {len(out)} points for {len(points)}")
    return out


def base_document(rlg_point: str, base: str) -> dict:
    """The base scenario, every field filled in (rlg-point --show-scenario)."""
    r = subprocess.run([rlg_point, "--show-scenario", base], capture_output=True, text=True)
    if r.returncode != 0:
        raise SweepError(f"base = {base!r}: {_failure(rlg_point, '--show-scenario', r)}")
    return json.loads(r.stdout)


def expand(sweep: Sweep, rlg_point: str) -> list[Point]:
    """Every point of every slice x seed, resolved and keyed; a point that two
    slices share (the base, for instance) is one point in both."""
    base_doc = base_document(rlg_point, sweep.base)
    for k, v in sweep.overrides.items():
        set_field(base_doc, k, v)
    seeds = sweep.seeds if sweep.seeds is not None else [int(base_doc.get("seed", 1))]
    # First pass: every point without its derived axes (their values depend on the rest).
    raw = []  # (slice, coords, doc, seed)
    for s in sweep.slices:
        grids = [[]]
        for a in s.axes:
            grids = [g + [(a, v)] for g in grids for v in a.values]
        for g in grids:
            doc = copy.deepcopy(base_doc)
            for k, v in s.overrides.items():
                set_field(doc, k, v)
            for a, v in g:
                if not a.derived:
                    set_field(doc, a.name, v)
            for seed in seeds:
                raw.append((s, g, doc, seed))

    def point_of(doc, seed):
        p = {"scenario": doc, "seed": seed, "duration_s": sweep.duration_s}
        if sweep.firmware:
            p["firmware"] = dict(sweep.firmware)
        if sweep.analysis:
            p["analysis"] = dict(sweep.analysis)
        return p

    def describe(i):
        s, g, _, seed = raw[i]
        where = ", ".join(f"{a.name} = {v}" for a, v in g)
        return f"slice {s.name!r} at {where}, seed {seed}"

    first = _resolve(rlg_point, [point_of(doc, seed) for _, _, doc, seed in raw], f"{sweep.path}", describe)
    final_docs = []
    for (s, g, doc, seed), res in zip(raw, first):
        doc = copy.deepcopy(doc)
        for a, v in g:
            if a.derived and a.name == "input_rate_over_dither_bias":
                set_field(doc, "input.rate_deg_per_h", float(v) * res["derived"]["dither_bias_deg_per_h"])
        final_docs.append(point_of(doc, seed))
    resolved = _resolve(rlg_point, final_docs, f"{sweep.path}", describe)
    points: dict[str, Point] = {}
    for (s, g, _, _), res in zip(raw, resolved):
        key = point_key(res)
        pt = points.get(key)
        if pt is None:
            derived = res.pop("derived")
            pt = points[key] = Point(key, res, derived)
        if s.name not in pt.slices:
            pt.slices.append(s.name)
        for a, v in g:
            pt.coords[a.name] = v
    return list(points.values())
