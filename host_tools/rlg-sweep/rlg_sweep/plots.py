"""Pictures of a sweep (matplotlib, Agg): for every 2-D slice, heat maps of
the improvement (ARW before / after), ARW after / truth floor and the
lock-in error; for every 1-D slice, the same three as line plots. Seeds are
averaged (the line plots show their spread). The paper's operating point is
marked. Each figure is written whole (output_file.write_whole)."""
from __future__ import annotations

import math
from pathlib import Path

import interrupt
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from output_file import write_whole  # noqa: E402

METRICS = [
    ("improvement", "improvement (ARW before / after)", "viridis", False),
    ("after_over_floor", "ARW after / truth floor", "magma_r", False),
    ("lockin_error_percent", "lock-in error, %", "RdBu_r", True),
]


def operating_point(sweep, points):
    """Axis values of the paper's point: the sweep's [operating_point], else the base point's own values."""
    op = dict(sweep.operating_point)
    for s in sweep.slices:
        for a in s.axes:
            if a.name in op:
                continue
            # The base document's value of the field (any point of another slice holds it).
            for p in points:
                if a.name not in p.coords:
                    if a.derived:
                        op[a.name] = p.derived["input_rate_deg_per_h"] / p.derived["dither_bias_deg_per_h"]
                    else:
                        v = p.point["scenario"]
                        for part in a.name.split("."):
                            v = v.get(part) if isinstance(v, dict) else None
                        if v is not None:
                            op[a.name] = v
                    break
    return op


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fmt(v):
    if not _num(v):
        return str(v)
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-2):
        return f"{v:.3g}"
    return f"{v:g}"


def _cells(slice_, points, rows):
    """{tuple of axis values: [rows]} for the slice's points that have rows."""
    names = [a.name for a in slice_.axes]
    out = {}
    for p in points:
        if slice_.name not in p.slices or p.key not in rows:
            continue
        k = tuple(p.coords.get(n) for n in names)
        out.setdefault(k, []).append(rows[p.key])
    return out


def _mean(rows, col):
    v = [r.get(col) for r in rows if r.get(col) is not None and not (isinstance(r.get(col), float) and math.isnan(r.get(col)))]
    return (float(np.mean(v)), float(np.min(v)), float(np.max(v))) if v else (math.nan, math.nan, math.nan)


def _flagged(rows):
    return all(r.get("records_unflagged", 0) == 0 for r in rows)


def _save(fig, path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with interrupt.held():
            write_whole(path, lambda p: fig.savefig(p, dpi=110, bbox_inches="tight", format="png"), "rlg-sweep")
    finally:
        plt.close(fig)


def _heatmaps(s, cells, op, title):
    ax_x, ax_y = s.axes[0], s.axes[1]
    xs, ys = ax_x.values, ax_y.values
    fig, axs = plt.subplots(1, 3, figsize=(16, 4.6))
    for ax, (col, label, cmap, signed) in zip(axs, METRICS):
        z = np.full((len(ys), len(xs)), np.nan)
        flag = np.zeros_like(z, dtype=bool)
        ran = np.zeros_like(z, dtype=bool)
        for (vx, vy), rows in cells.items():
            if vx in xs and vy in ys:
                z[ys.index(vy), xs.index(vx)] = _mean(rows, col)[0]
                flag[ys.index(vy), xs.index(vx)] = _flagged(rows)
                ran[ys.index(vy), xs.index(vx)] = True
        finite = z[np.isfinite(z)]
        kw = {}
        extend = "neither"
        if col == "after_over_floor" and finite.size:
            # Around 1 (the floor), saturating: one frozen or broken cell must not wash out the rest.
            kw = dict(vmin=0.8, vmax=1.5)
            lo, hi = float(np.min(finite)) < 0.8, float(np.max(finite)) > 1.5
            extend = {(True, True): "both", (True, False): "min", (False, True): "max"}.get((lo, hi), "neither")
        if signed and finite.size:
            # A few broken points must not wash out the rest: colours saturate at 20 %, the cells say the value.
            m = min(max(float(np.max(np.abs(finite))), 1e-3), 20.0)
            kw = dict(vmin=-m, vmax=m)
            extend = "both" if float(np.max(np.abs(finite))) > m else "neither"
        im = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap, **kw)
        ax.set_facecolor("#dddddd")
        fig.colorbar(im, ax=ax, shrink=0.85, extend=extend)
        for iy in range(len(ys)):
            for ix in range(len(xs)):
                v = z[iy, ix]
                if flag[iy, ix]:
                    txt, colour = "flagged", "black"
                elif not np.isfinite(v):
                    # Run, but not measurable (no -1/2 region, no calibration); blank: not run (yet).
                    txt, colour = ("n/a" if ran[iy, ix] else ""), "black"
                else:
                    r, g, b, _ = im.cmap(im.norm(v))
                    txt, colour = f"{v:.3g}", ("black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white")
                ax.text(ix, iy, txt, ha="center", va="center", fontsize=7, color=colour)
        ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs], rotation=45, fontsize=8)
        ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys], fontsize=8)
        ax.set_xlabel(ax_x.label)
        ax.set_ylabel(ax_y.label)
        ax.set_title(label, fontsize=10)
        # The paper's point, placed on the axes (interpolated between the grid's values).
        px, py = _position(xs, op.get(ax_x.name)), _position(ys, op.get(ax_y.name))
        if px is not None and py is not None:
            ax.plot(px, py, marker="*", markersize=16, color="red", markeredgecolor="white", linestyle="none",
                    label="paper's operating point")
            ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    fig.suptitle(title)
    return fig


def _position(values, v):
    """Index-space position of value v on a categorical/numeric grid axis."""
    if v is None:
        return None
    if v in values:
        return float(values.index(v))
    if not _num(v) or not all(_num(x) for x in values) or len(values) < 2:
        return None
    xs = np.array(values, dtype=float)
    order = np.argsort(xs)
    if v < xs.min() or v > xs.max():
        return None
    return float(np.interp(v, xs[order], np.arange(len(xs))[order]))


def _lines(s, cells, op, title):
    a = s.axes[0]
    xs = [v for v in a.values if (v,) in cells]
    fig, axs = plt.subplots(1, 3, figsize=(16, 4.2))
    numeric = all(_num(v) for v in xs)
    xpos = [float(v) for v in xs] if numeric else list(range(len(xs)))
    for ax, (col, label, _, signed) in zip(axs, METRICS):
        m = np.array([_mean(cells[(v,)], col) for v in xs]) if xs else np.zeros((0, 3))
        if len(m):
            ax.errorbar(xpos, m[:, 0], yerr=[m[:, 0] - m[:, 1], m[:, 2] - m[:, 0]], marker="o", capsize=3)
            for x, v in zip(xpos, xs):
                if _flagged(cells[(v,)]):
                    ax.axvline(x, color="orange", alpha=0.35, lw=6)
        if signed:
            ax.axhline(0, color="gray", lw=0.8)
            if len(m) and np.nanmax(np.abs(m[:, 0])) > 50:
                ax.set_yscale("symlog", linthresh=10)
        if col == "improvement":
            ax.axhline(1, color="gray", lw=0.8, ls=":")
        if col == "after_over_floor":
            ax.axhline(1.1, color="gray", lw=0.8, ls=":")
            ax.axhline(0.9, color="gray", lw=0.8, ls=":")
            fin = m[np.isfinite(m[:, 0]), 0] if len(m) else m
            if len(fin) and fin.min() > 0 and fin.max() / fin.min() > 20:
                ax.set_yscale("log")
        opv = op.get(a.name)
        if opv is not None and numeric and _num(opv):
            ax.axvline(float(opv), color="red", ls="--", lw=1, label="paper's operating point")
            ax.legend(fontsize=7)
        if not numeric:
            ax.set_xticks(xpos, [str(v) for v in xs])
        ax.set_xlabel(a.label)
        ax.set_title(label + ("  (orange: every record flagged)" if col == "improvement" else ""), fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def draw(sweep, points, rows, folder):
    """Write one PNG per slice (1-D: lines, 2-D: heat maps); returns the paths."""
    op = operating_point(sweep, points)
    written = []
    for s in sweep.slices:
        cells = _cells(s, points, rows)
        if not cells:
            continue
        seeds = len(sweep.seeds or [0])
        title = f"{sweep.name}: slice {s.name} ({seeds} seed(s), {sweep.duration_s:g} s per point)"
        if len(s.axes) == 1:
            fig = _lines(s, cells, op, title)
        elif len(s.axes) == 2:
            fig = _heatmaps(s, cells, op, title)
        else:
            continue  # more than two axes: no picture (the table has every point)
        path = Path(folder) / f"{s.name}.png"
        _save(fig, path)
        written.append(path)
    return written
