"""The performance section of the HTML report, from the JSON of ``python -m isobench.bench.perf``.

The benchmark (``bench/perf.py``) and the method matrix (``isobench run``) are separate
commands; the report joins them through a file. :func:`perf_section` looks for
``perf.json`` (:data:`PERF_FILE`) in the report's output folder, and
:func:`reports.html.render_report` shows the section when it is there. So either::

    python -m isobench.bench.perf -o out/perf.json      # first the benchmark ...
    isobench run SCENES -o out                 # ... then the run, whose report includes it

or the reverse order followed by a second ``isobench run -o out`` (cheap: its records come
from the cache). Without ``perf.json`` the report has no performance section. A ``perf.json``
that cannot be read or is not a benchmark document does not stop the report: the section is
replaced by a note that names the file and what is wrong with it.

The document (plain JSON, as ``bench.perf.main`` writes it; ``NaN`` is accepted and read as
null) has the keys:

* ``environment``: the machine (``processor``, ``machine``, ``cpus``, ``numba_threads``) and
  package versions (``python``, ``numpy``, ``numba``, ``scipy``, ``vtk``);
* ``resampling``: rows ``{S, T, method, seconds, mvox_s}``, output Mvox/s of each resampler
  and of its peers (scipy ``affine_transform``, VTK ``vtkImageReslice``); rows whose method
  starts with ``"ratio "`` (``"ratio catmull-rom / vtk cubic"``) hold a throughput ratio in
  ``mvox_s`` and null ``seconds``;
* ``frames``: rows ``{S, size, method, single_ms, per_frame_ms, build_ms, peak_mb}`` (and
  ``triangles`` for the mesh rows ``"mesh (marching cubes xF)"``, optional ``first_ms``: the
  combination's first frame in the process): one frame, and the mean per frame of an
  animation, of each resampler/tracer against the mesh pipeline;
* ``limits`` (optional): rows ``{kernel, case, ns_per_vertex, mvox_s}`` of
  :mod:`bench.perf.limits`, the resampling kernels against their limits;
* ``scaling``: rows ``{threads, S, size, resample_s, bounds_s, trace_s, shade_s, total_s}`` of
  catmull-rom/tricubic frames; the values are **milliseconds** despite the ``_s`` names (the
  render's stage keys, multiplied by 1000);
* ``sparse``: rows ``{volume, mode, resample_ms, bounds_ms, trace_ms, total_ms,
  effective_mvox_s, maxrss_mb, pixels_hit}``, ``mode`` ``"dense"`` or ``"sparse"``.

The section shows four charts (:func:`perf_figures`, matplotlib SVG in ``figures/``), the
numbers as sortable tables, the machine, and the performance floors of the project
(:func:`floors`), each computed from the data and stated as met, not met or not measured:

* catmull-rom resampling at least :data:`FLOOR_CUBIC` times VTK cubic's throughput and
  trilinear at least :data:`FLOOR_LINEAR` times VTK linear's (the ratio rows, per S size);
* one catmull-rom/tricubic frame of the largest S measured at :data:`FLOOR_FRAME_SIZE` squared
  (1024²) pixels faster than the mesh pipeline's (``"mesh (marching cubes x1)"``: marching
  cubes of S, Embree build and one trace), ``single_ms`` against ``single_ms``.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import re
from pathlib import Path

from isobench.reports.figures import RESAMPLER_COLOURS, _plain_log_ticks, _save_svg
from isobench.reports.schema import json_safe

PERF_FILE = "perf.json"
FLOOR_CUBIC = 2.0
FLOOR_LINEAR = 1.5
FLOOR_FRAME_SIZE = 1024
FRAME_METHOD = "catmull-rom/tricubic"
MESH_METHOD = "mesh (marching cubes x1)"
RATIO_FLOORS = (("catmull-rom", "vtk cubic", FLOOR_CUBIC, "VTK cubic"),
                ("trilinear", "vtk linear", FLOOR_LINEAR, "VTK linear"))

_STR, _INT, _NUM = "string", "integer", "number"
SECTIONS = {
    "resampling": {"S": _STR, "T": _STR, "method": _STR, "seconds": _NUM, "mvox_s": _NUM},
    "frames": {"S": _STR, "size": _INT, "method": _STR, "single_ms": _NUM,
               "per_frame_ms": _NUM, "build_ms": _NUM, "peak_mb": _NUM},
    "scaling": {"threads": _INT, "S": _STR, "size": _INT, "resample_s": _NUM,
                "bounds_s": _NUM, "trace_s": _NUM, "shade_s": _NUM, "total_s": _NUM},
    "sparse": {"volume": _STR, "mode": _STR, "resample_ms": _NUM, "bounds_ms": _NUM,
               "trace_ms": _NUM, "total_ms": _NUM, "effective_mvox_s": _NUM,
               "maxrss_mb": _NUM, "pixels_hit": _INT},
}
PEER_COLOURS = {"scipy order 1": "#c3cbd3", "scipy order 3": "#8593a0",
                "vtk linear": "#a9b4e0", "vtk cubic": "#44569c"}
MESH_COLOUR = "#5c5c8a"
STAGE_COLOURS = {"resample": "#00798c", "bounds": "#edae49", "trace": "#d1495b",
                 "shade": "#66a182"}


# ---------------------------------------------------------------- reading and checking

def load_perf(path) -> dict:
    """The benchmark document in the file ``path``, checked (:func:`check_perf`); a file that
    cannot be read, is not JSON or is not a benchmark document raises one ``ValueError`` that
    names the file and what was expected."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read ({exc})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc}); expected the output of "
                         "python -m isobench.bench.perf -o PATH") from None
    return check_perf(doc, name=str(path))


def _voxels(s: str) -> int | None:
    """The number of voxels of an S size written ``"N^3"`` or ``"NxNxN"``; None otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*\^\s*3\s*", s)
    if m:
        return int(m.group(1)) ** 3
    m = re.fullmatch(r"\s*\d+(\s*x\s*\d+)+\s*", s)
    if m:
        return math.prod(int(x) for x in re.findall(r"\d+", s))
    return None


def check_perf(doc, name: str = PERF_FILE) -> dict:
    """``doc`` with non-finite numbers as None, after checking that it is a benchmark document
    (module docstring): an ``environment`` object and the four row lists (each may be empty),
    every row with its fields of the right type (numbers may be null; extra fields are kept).
    Raises ``ValueError`` naming the first offending field and what was expected."""
    if not isinstance(doc, dict):
        raise ValueError(f"{name}: expected a JSON object with the keys environment, "
                         f"{', '.join(SECTIONS)} (python -m isobench.bench.perf), "
                         f"got {type(doc).__name__}")
    missing = [k for k in ("environment", *SECTIONS) if k not in doc]
    if missing:
        raise ValueError(f"{name}: missing {', '.join(missing)}; expected the keys "
                         f"environment, {', '.join(SECTIONS)} (python -m isobench.bench.perf)")
    doc = json_safe(doc)
    if not isinstance(doc["environment"], dict):
        raise ValueError(f"{name}: environment: expected an object, "
                         f"got {type(doc['environment']).__name__}")
    for section, fields in SECTIONS.items():
        rows = doc[section]
        if not isinstance(rows, list):
            raise ValueError(f"{name}: {section}: expected a list of rows, "
                             f"got {type(rows).__name__}")
        for i, row in enumerate(rows):
            where = f"{name}: {section}[{i}]"
            if not isinstance(row, dict):
                raise ValueError(f"{where}: expected an object, got {type(row).__name__}")
            for key, kind in fields.items():
                if key not in row:
                    raise ValueError(f"{where}: missing {key!r}")
                v = row[key]
                ok = (isinstance(v, str) if kind == _STR else
                      isinstance(v, int) and not isinstance(v, bool) if kind == _INT else
                      v is None or isinstance(v, (int, float)) and not isinstance(v, bool))
                if not ok:
                    raise ValueError(f"{where}.{key}: expected {'a ' if kind != _INT else 'an '}"
                                     f"{kind}{' or null' if kind == _NUM else ''}, got {v!r}")
            if "S" in fields and _voxels(row["S"]) is None:
                raise ValueError(f"{where}.S: expected a size like '64^3', got {row['S']!r}")
            if section == "sparse" and row["mode"] not in ("dense", "sparse"):
                raise ValueError(f"{where}.mode: expected 'dense' or 'sparse', "
                                 f"got {row['mode']!r}")
    return doc


# ---------------------------------------------------------------- the floors

def _x(v: float) -> str:
    return f"{v:.2f}×" if v < 10 else f"{v:.3g}×"


def _s(text: str) -> str:
    """An S size for display: ``64^3`` as ``64³``."""
    return re.sub(r"\s*\^\s*3", "³", text)


def _ms_text(v) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def floors(doc: dict) -> list[dict]:
    """The performance floors (module docstring) evaluated on a checked document: one entry
    ``{"floor", "status", "text", "value", "target"}`` per floor and S size, ``status`` one of
    ``"met"``, ``"not met"``, ``"not measured"``; ``text`` says it in one line, e.g.
    ``"catmull-rom resampling at 64³: 0.62× VTK cubic (floor 2×: not met)"``."""
    out = []
    ratios = {}
    for r in doc["resampling"]:
        if r["method"].startswith("ratio "):
            ratios.setdefault(r["method"], []).append(r)
    for mine, peer, target, peer_name in RATIO_FLOORS:
        key = f"ratio {mine} / {peer}"
        floor = f"{mine} resampling ≥ {target:g}× {peer_name} throughput"
        rows = sorted(ratios.get(key, []), key=lambda r: _voxels(r["S"]))
        if not rows:
            out.append({"floor": floor, "status": "not measured", "value": None,
                        "target": target,
                        "text": f"{mine} resampling: no ratio to {peer_name} in the data "
                                f"(VTK not installed when the benchmark ran?) (floor "
                                f"{target:g}×: not measured)"})
        for r in rows:
            v = r["mvox_s"]
            if v is None:
                status, shown = "not measured", "ratio not measured"
            else:
                status, shown = ("met" if v >= target else "not met"), f"{_x(v)} {peer_name}"
            out.append({"floor": floor, "status": status, "value": v, "target": target,
                        "text": f"{mine} resampling at {_s(r['S'])}: {shown} "
                                f"(floor {target:g}×: {status})"})
    out.append(_frame_floor(doc["frames"]))
    return out


def _frame_floor(rows: list[dict]) -> dict:
    n = FLOOR_FRAME_SIZE
    floor = f"{FRAME_METHOD} frame of the largest S at {n}² faster than the mesh pipeline"
    base = {"floor": floor, "target": None}
    at = [r for r in rows if r["size"] == n]
    if not at:
        text = (f"{FRAME_METHOD} frame at {n}²: no frame measured at {n}² "
                "(a --quick run measures small sizes only)")
        pairs = _frame_pair(rows, None)
        if pairs:
            (s, size), cr, mesh = pairs
            text += (f"; at the largest measured, {_s(s)} at {size}²: {_ms_text(cr)} ms against "
                     f"the mesh pipeline's {_ms_text(mesh)} ms")
        return {**base, "status": "not measured", "value": None,
                "text": text + " (floor: faster than the mesh: not measured)"}
    pair = _frame_pair(at, n)
    s_big = max((r["S"] for r in at), key=_voxels)
    if pair is None or pair[0][0] != s_big:
        return {**base, "status": "not measured", "value": None,
                "text": f"{FRAME_METHOD} frame at {_s(s_big)}, {n}²: {FRAME_METHOD} or "
                        f"{MESH_METHOD} not measured there "
                        "(floor: faster than the mesh: not measured)"}
    (s, _), cr, mesh = pair
    status = "met" if cr < mesh else "not met"
    speed = mesh / cr if cr > 0 else math.inf
    rel = f"{_x(speed)} faster" if speed >= 1 else f"{_x(1 / speed)} slower"
    return {**base, "status": status, "value": speed,
            "text": f"{FRAME_METHOD} frame at {_s(s)}, {n}²: {_ms_text(cr)} ms against the "
                    f"mesh pipeline's {_ms_text(mesh)} ms ({MESH_METHOD[6:-1]}: build and "
                    f"trace), {rel} (floor: faster than the mesh: {status})"}


def _frame_pair(rows, size):
    """((S, size), catmull-rom/tricubic single_ms, mesh x1 single_ms) at the largest S (and,
    with ``size`` None, the largest image) where both were measured; None if nowhere."""
    cells = {}
    for r in rows:
        if r["method"] in (FRAME_METHOD, MESH_METHOD) and r["single_ms"] is not None:
            cells.setdefault((r["S"], r["size"]), {})[r["method"]] = r["single_ms"]
    both = [k for k, v in cells.items() if len(v) == 2 and (size is None or k[1] == size)]
    if not both:
        return None
    k = max(both, key=lambda k: (_voxels(k[0]), k[1]))
    return k, cells[k][FRAME_METHOD], cells[k][MESH_METHOD]


# ---------------------------------------------------------------- the charts

def _figure(ncols, nrows=1, w=3.6, h=3.0):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(w * ncols, h * nrows + 0.5), layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False).ravel()


def _style(ax, title, xlabel):
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel, fontsize=8.5)
    ax.tick_params(labelsize=7.5)
    ax.grid(True, axis="x", lw=0.4, alpha=0.4)
    ax.spines[["top", "right"]].set_visible(False)


def _legend(fig, ax):
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=7.5,
               frameon=False)


def _log_if_wide(ax, values, axis="x"):
    vals = [v for v in values if v is not None and v > 0]
    if vals and max(vals) / min(vals) > 20:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        _plain_log_ticks(ax.xaxis if axis == "x" else ax.yaxis)


def _by_s(rows):
    groups: dict[str, list] = {}
    for r in rows:
        groups.setdefault(r["S"], []).append(r)
    return dict(sorted(groups.items(), key=lambda kv: _voxels(kv[0])))


def resampling_figure(rows: list[dict], path) -> str | None:
    """Output Mvox/s of isobench's resamplers beside scipy's and VTK's, one panel per S size,
    and a last panel of the ratios to VTK with the floors dashed; None without rows."""
    plain = [r for r in rows if not r["method"].startswith("ratio ") and r["mvox_s"] is not None]
    ratio = [r for r in rows if r["method"].startswith("ratio ") and r["mvox_s"] is not None]
    if not plain and not ratio:
        return None
    groups = _by_s(plain)
    fig, axes = _figure(len(groups) + (1 if ratio else 0), w=3.4, h=2.9)
    for ax, (s, g) in zip(axes, groups.items()):
        names = [r["method"] for r in g][::-1]
        vals = [r["mvox_s"] for r in g][::-1]
        cols = [RESAMPLER_COLOURS.get(m) or PEER_COLOURS.get(m, "#999") for m in names]
        ax.barh(names, vals, color=cols, edgecolor="white", height=0.7)
        for y, v in enumerate(vals):
            ax.annotate(f"{v:.3g}", (v, y), xytext=(3, 0), textcoords="offset points",
                        va="center", fontsize=6.5, color="#444")
        _log_if_wide(ax, vals)
        t = g[0]["T"]
        _style(ax, f"S {_s(s)}" + (f" → T {t.replace('x', '×')}" if t else ""),
               "output Mvox/s (higher is better)")
        ax.margins(x=0.18)
    if ratio:
        ax = axes[len(groups)]
        sizes = list(_by_s(ratio))
        width = 0.38
        for j, (mine, peer, target, peer_name) in enumerate(RATIO_FLOORS):
            key = f"ratio {mine} / {peer}"
            vals = {r["S"]: r["mvox_s"] for r in ratio if r["method"] == key}
            xs = [i + (j - 0.5) * width for i, s in enumerate(sizes) if s in vals]
            ys = [vals[s] for s in sizes if s in vals]
            colour = RESAMPLER_COLOURS.get(mine, "#777")
            ax.bar(xs, ys, width, color=colour,
                   label=f"{mine} / {peer_name} (floor {target:g}×, dashed)")
            for x, y in zip(xs, ys):
                ax.annotate(f"{y:.2f}", (x, y), xytext=(0, 2), textcoords="offset points",
                            ha="center", fontsize=6.5, color="#444")
            ax.axhline(target, ls="--", lw=1.0, color=colour, alpha=0.9)
        ax.axhline(1.0, lw=0.6, color="#999")
        ax.set_xticks(range(len(sizes)), [f"S {_s(s)}" for s in sizes])
        _style(ax, "throughput ratio to VTK", "")
        ax.grid(True, axis="y", lw=0.4, alpha=0.4)
        ax.grid(False, axis="x")
        ax.set_ylabel("× VTK (higher is better)", fontsize=8.5)
        ax.legend(fontsize=7, frameon=False, loc="upper left")
        ax.set_ylim(0, max([r["mvox_s"] for r in ratio] + [FLOOR_CUBIC]) * 1.4)
    fig.suptitle("Resampling throughput (factor 2, one oblique view)", fontsize=11)
    return _save_svg(fig, Path(path))


def frames_figure(rows: list[dict], path) -> str | None:
    """Per (S, image size): one frame and the mean per frame of the animation of every
    resampler/tracer and of the mesh pipeline, horizontal bars; None without rows."""
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault((r["S"], r["size"]), []).append(r)
    if not groups:
        return None
    keys = sorted(groups, key=lambda k: (_voxels(k[0]), k[1]))
    fig, axes = _figure(len(keys), w=4.6, h=0.42 * max(len(g) for g in groups.values()) + 1.2)
    for ax, k in zip(axes, keys):
        g = groups[k][::-1]
        names = [r["method"] for r in g]
        ys = range(len(g))
        h = 0.38
        for off, field, alpha, lab in ((h / 2, "single_ms", 1.0, "one frame"),
                                       (-h / 2, "per_frame_ms", 0.45, "per frame of the "
                                                                      "animation")):
            vals = [r[field] or 0 for r in g]
            cols = [MESH_COLOUR if r["method"].startswith("mesh") else
                    RESAMPLER_COLOURS.get(r["method"].split("/")[0], "#999") for r in g]
            ax.barh([y + off for y in ys], vals, h, color=cols, alpha=alpha, label=lab,
                    edgecolor="white", linewidth=0.4)
        mesh = [r["single_ms"] for r in g if r["method"] == MESH_METHOD]
        if mesh and mesh[0]:
            ax.axvline(mesh[0], ls="--", lw=0.9, color=MESH_COLOUR)
        ax.set_yticks(list(ys), names)
        _log_if_wide(ax, [r[f] for r in g for f in ("single_ms", "per_frame_ms")])
        _style(ax, f"S {_s(k[0])}, {k[1]}² pixels", "ms (lower is better)")
    _legend(fig, axes[0])
    fig.suptitle("Frame time: each resampler/tracer against the mesh pipeline "
                 "(dashed: one mesh frame, marching cubes ×1)", fontsize=11)
    return _save_svg(fig, Path(path))


def scaling_figure(rows: list[dict], path) -> str | None:
    """catmull-rom/tricubic frame time against image size (one line per S and thread count),
    and its time per stage; None without rows."""
    if not rows:
        return None
    fig, (ax, ax2) = _figure(2, w=4.6, h=0.32 * len(rows) + 2.2)
    sizes = sorted({r["size"] for r in rows})
    palette = ("#00798c", "#d1495b", "#edae49", "#66a182", "#2e4057")
    s_order = list(_by_s(rows))
    lines: dict[tuple, list] = {}
    if len(sizes) > 1:          # total against image size, one line per S and thread count
        for r in rows:
            lines.setdefault((r["S"], r["threads"]), []).append(r)
        for (s, th), g in sorted(lines.items(), key=lambda kv: (_voxels(kv[0][0]), kv[0][1])):
            g.sort(key=lambda r: r["size"])
            ax.plot([r["size"] for r in g], [r["total_s"] for r in g],
                    "-" if th == 1 else "--", marker="o" if th == 1 else "s", ms=4,
                    color=palette[s_order.index(s) % len(palette)],
                    label=f"S {_s(s)}, {th} thread{'s' if th != 1 else ''}")
        ax.set_xscale("log", base=2)
        ax.set_xticks(sizes, [f"{n}²" for n in sizes])
        ax.set_xlim(sizes[0] / 1.4, sizes[-1] * 1.4)
        _style(ax, "total per frame against image size (dashed: 2 threads)",
               "image size (pixels)")
    else:                       # one image size: total against the thread count, per S
        ths = sorted({r["threads"] for r in rows})
        for r in rows:
            lines.setdefault((r["S"],), []).append(r)
        for (s,), g in sorted(lines.items(), key=lambda kv: _voxels(kv[0][0])):
            g.sort(key=lambda r: r["threads"])
            ax.plot([r["threads"] for r in g], [r["total_s"] for r in g], "-o", ms=4,
                    color=palette[s_order.index(s) % len(palette)], label=f"S {_s(s)}")
        ax.set_xticks(ths, [str(t) for t in ths])
        ax.set_xlim(ths[0] - 0.5, ths[-1] + 0.5)
        _style(ax, f"total per frame against threads ({sizes[0]}² only)", "numba threads")
    _log_if_wide(ax, [r["total_s"] for r in rows], axis="y")
    ax.set_ylabel("ms (lower is better)", fontsize=8.5)
    ax.set_ylim(bottom=0 if ax.get_yscale() == "linear" else None)
    ax.grid(True, axis="y", lw=0.4, alpha=0.4)
    ax.legend(fontsize=7, frameon=False)
    order = sorted(rows, key=lambda r: (r["threads"], _voxels(r["S"]), r["size"]))[::-1]
    labels = [f"{r['threads']} thr · S {_s(r['S'])} · {r['size']}²" for r in order]
    left = [0.0] * len(order)
    for stage, colour in STAGE_COLOURS.items():
        vals = [r[f"{stage}_s"] or 0 for r in order]
        ax2.barh(labels, vals, left=left, color=colour, label=stage, height=0.7)
        left = [a + b for a, b in zip(left, vals)]
    _style(ax2, "time per stage", "ms (lower is better)")
    _legend(fig, ax2)
    fig.suptitle("Scaling of catmull-rom/tricubic with image size and threads", fontsize=11)
    return _save_svg(fig, Path(path))


def sparse_figure(rows: list[dict], path) -> str | None:
    """Dense against sparse T: time per stage and peak resident memory per volume; None
    without rows."""
    if not rows:
        return None
    fig, (ax, ax2) = _figure(2, w=4.4, h=0.42 * len(rows) + 1.6)
    order = rows[::-1]
    labels = [f"{_s(r['volume'])} · {r['mode']}" for r in order]
    left = [0.0] * len(order)
    for stage in ("resample", "bounds", "trace"):
        vals = [r[f"{stage}_ms"] or 0 for r in order]
        ax.barh(labels, vals, left=left, color=STAGE_COLOURS[stage], label=stage, height=0.7)
        left = [a + b for a, b in zip(left, vals)]
    for y, r in enumerate(order):
        ax.annotate(f"{_ms_text(r['total_ms'])} ms", (left[y], y), xytext=(3, 0),
                    textcoords="offset points", va="center", fontsize=6.5, color="#444")
    ax.margins(x=0.2)
    _style(ax, "time per frame", "ms (lower is better)")
    _legend(fig, ax)
    mem = [r["maxrss_mb"] or 0 for r in order]
    ax2.barh(labels, mem, height=0.7,
             color=["#00798c" if r["mode"] == "sparse" else "#8593a0" for r in order])
    for y, v in enumerate(mem):
        ax2.annotate(f"{v:.0f}", (v, y), xytext=(3, 0), textcoords="offset points",
                     va="center", fontsize=6.5, color="#444")
    ax2.margins(x=0.15)
    ax2.set_yticks(range(len(order)), [""] * len(order))
    _style(ax2, "peak resident memory of the process", "MiB (lower is better)")
    fig.suptitle("Dense against sparse T (catmull-rom/tricubic, one frame)", fontsize=11)
    return _save_svg(fig, Path(path))


def perf_figures(doc: dict, fig_dir) -> dict[str, str | None]:
    """Write the four charts of a checked document into ``fig_dir`` (``perf-*.svg``);
    returns ``{"resampling" | "frames" | "scaling" | "sparse": path or None}``."""
    fig_dir = Path(fig_dir)
    return {"resampling": resampling_figure(doc["resampling"], fig_dir / "perf-resampling.svg"),
            "frames": frames_figure(doc["frames"], fig_dir / "perf-frames.svg"),
            "scaling": scaling_figure(doc["scaling"], fig_dir / "perf-scaling.svg"),
            "sparse": sparse_figure(doc["sparse"], fig_dir / "perf-sparse.svg")}


# ---------------------------------------------------------------- the tables

def _cell(v, kind="num", text=None):
    """A table cell ``{"text", "v"}``; ``v`` (the sort key, ``data-v``) None for a text cell
    that sorts by its text, "" for a missing number."""
    if kind in ("text", "label"):
        return {"text": v, "v": None, "cls": "label" if kind == "label" else "txt"}
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return {"text": "–", "v": "", "cls": None}
    if text is None:
        if kind == "ms":
            text = _ms_text(v)
        elif kind == "int":
            text = str(v)
        else:
            text = f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return {"text": text, "v": v, "cls": None}


def _size_cell(s):
    return {"text": _s(s), "v": _voxels(s), "cls": None}


def _tables(doc):
    res = [r for r in doc["resampling"] if not r["method"].startswith("ratio ")]
    ratio = [r for r in doc["resampling"] if r["method"].startswith("ratio ")]
    t = {}
    t["resampling"] = {
        "id": "perf-resampling",
        "head": [("S", "source grid"), ("T", "resampled grid (z × y × x)"),
                 ("method", "resampler (isobench) or peer (scipy, VTK)"),
                 ("seconds", "best of the repeats"), ("Mvox/s", "output voxels per second")],
        "rows": [[_size_cell(r["S"]), _cell(r["T"].replace("x", " × "), "text"),
                  _cell(r["method"], "label"), _cell(r["seconds"]), _cell(r["mvox_s"])]
                 for r in res]}
    t["ratios"] = {
        "id": "perf-ratios",
        "head": [("S", "source grid"), ("ratio", "throughput of isobench's resampler over "
                                                 "the peer's"), ("value", "× the peer")],
        "rows": [[_size_cell(r["S"]), _cell(r["method"][6:], "label"),
                  _cell(r["mvox_s"], text=None if r["mvox_s"] is None else _x(r["mvox_s"]))]
                 for r in ratio]}
    t["frames"] = {
        "id": "perf-frames",
        "head": [("S", "source grid"), ("image", "pixels per side"),
                 ("method", "resampler/tracer, or the mesh pipeline"),
                 ("first (ms)", "the first frame of the combination in the process: "
                                "cached kernels load, frame buffers are new"),
                 ("one frame (ms)", "one frame from S (the mesh: build + trace)"),
                 ("per frame (ms)", "mean per frame of the animation (the mesh is built once)"),
                 ("mesh build (ms)", "marching cubes + Embree scene"),
                 ("peak MiB", "tracemalloc peak"), ("triangles", "mesh triangles")],
        "rows": [[_size_cell(r["S"]), _cell(r["size"], "int"), _cell(r["method"], "label"),
                  _cell(r.get("first_ms"), "ms"), _cell(r["single_ms"], "ms"),
                  _cell(r["per_frame_ms"], "ms"),
                  _cell(r["build_ms"], "ms") if r["method"].startswith("mesh") else
                  _cell(None), _cell(r["peak_mb"]), _cell(r.get("triangles"), "int")]
                 for r in doc["frames"]]}
    t["scaling"] = {
        "id": "perf-scaling",
        "head": [("threads", "numba threads"), ("S", "source grid"), ("image", "pixels per side"),
                 ("resample (ms)", ""), ("bounds (ms)", ""), ("trace (ms)", ""),
                 ("shade (ms)", ""), ("total (ms)", "")],
        "rows": [[_cell(r["threads"], "int"), _size_cell(r["S"]), _cell(r["size"], "int"),
                  *(_cell(r[f"{k}_s"], "ms") for k in ("resample", "bounds", "trace", "shade",
                                                        "total"))]
                 for r in doc["scaling"]]}
    t["sparse"] = {
        "id": "perf-sparse",
        "head": [("volume", ""), ("mode", "dense T or sparse T (methods.casting.sparse)"),
                 ("resample (ms)", ""), ("bounds (ms)", ""), ("trace (ms)", ""),
                 ("total (ms)", ""),
                 ("effective Mvox/s", "T's dense voxel count over the resampling time"),
                 ("peak RSS MiB", "peak resident memory of the process (ru_maxrss)"),
                 ("pixels hit", "")],
        "rows": [[_cell(_s(r["volume"]), "label"), _cell(r["mode"], "text"),
                  *(_cell(r[f"{k}_ms"], "ms") for k in ("resample", "bounds", "trace", "total")),
                  _cell(r["effective_mvox_s"]), _cell(r["maxrss_mb"], text=_ms_text(
                      r["maxrss_mb"])), _cell(r["pixels_hit"], "int")]
                 for r in doc["sparse"]]}
    limits = [r for r in doc.get("limits") or [] if isinstance(r, dict)]
    t["limits"] = {
        "id": "perf-limits",
        "head": [("kernel", ""), ("case", "arithmetic: the per-vertex work on an S in L1; "
                                          "kernel: the whole kernel on S of that size; memory: "
                                          "a streaming write (a T vertex is 4 bytes)"),
                 ("ns per vertex", "one thread, per computed T vertex"), ("Mvox/s", "")],
        "rows": [[_cell(str(r.get("kernel")), "label"), _cell(str(r.get("case")), "text"),
                  _cell(r.get("ns_per_vertex")), _cell(r.get("mvox_s"))] for r in limits]}
    return t


def machine(env: dict) -> str:
    """One line naming the machine and the packages of a benchmark's ``environment``."""
    parts = [env.get("processor") or env.get("machine") or "unknown processor"]
    if env.get("machine") and env.get("machine") != parts[0]:
        parts.append(str(env["machine"]))
    if env.get("cpus") is not None:
        parts.append(f"{env['cpus']} CPUs")
    if env.get("numba_threads") is not None:
        parts.append(f"{env['numba_threads']} numba threads")
    pk = [f"{k} {env[k]}" for k in ("python", "numpy", "numba", "scipy") if env.get(k)]
    pk.append(f"VTK {env['vtk']}" if env.get("vtk") else "no VTK")
    return ", ".join(parts) + "; " + ", ".join(pk)


def perf_section(out_dir, run_environment: dict | None = None) -> dict | None:
    """The performance section's template data for the report in ``out_dir``: None when
    ``out_dir/perf.json`` does not exist; ``{"error": message}`` when it cannot be used (the
    report shows the message in place of the section); otherwise the machine, the floors
    (:func:`floors`), the chart paths relative to ``out_dir`` (written to
    ``out_dir/figures/perf-*.svg``) and the tables. ``run_environment`` (the results'
    environment) is compared with the benchmark's to say whether both ran on one machine."""
    out_dir = Path(out_dir)
    path = out_dir / PERF_FILE
    if not path.exists():
        return None
    try:
        doc = load_perf(path)
    except ValueError as exc:
        return {"error": str(exc).replace(str(path), PERF_FILE), "file": PERF_FILE}
    env = doc["environment"]
    figs = perf_figures(doc, out_dir / "figures")
    fl = floors(doc)
    counts = {s: sum(f["status"] == s for f in fl) for s in ("met", "not met", "not measured")}
    same = None
    if run_environment:
        same = all(env.get(k) == run_environment.get(k) for k in ("processor", "cpus"))
    written = _dt.datetime.fromtimestamp(path.stat().st_mtime, _dt.UTC)
    view = doc.get("view")
    return {"error": None, "file": PERF_FILE, "machine": machine(env), "same_machine": same,
            "written": written.strftime("%Y-%m-%d %H:%M UTC"),
            "view": ", ".join(f"{v:g}" for v in view) if isinstance(view, list) else None,
            "factor": doc.get("factor"), "floors": fl, "counts": counts,
            "figures": {k: (Path(v).relative_to(out_dir).as_posix() if v else None)
                        for k, v in figs.items()},
            "tables": _tables(doc)}
