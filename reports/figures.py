"""The report's charts (matplotlib, SVG), drawn from plain results data (:mod:`reports.schema`).

* :func:`pareto_figure`: per scene, time per frame (``timings.total_s``, the median over
  frames and repeats) against each error metric, one small multiple per metric. Every record
  is a point (colour: resampler; marker: tracer) with a horizontal bar from the min to the max
  of its time samples (``timings.spread.total_s``). Points on the *Pareto front with its
  spread* (:func:`pareto_front`: no other method is at least as accurate and faster beyond the
  spread, nor equally fast and more accurate) are joined by a step line and ringed; points
  whose place the measurements do not decide (:func:`front_status`: *within the spread of the
  front*) have a dashed grey ring instead. Point
  labels are placed so that no two overlap (:func:`place_labels`). The sweeps are their own
  series, joined in parameter order: the T factor (``factor``), Hardy's R^2 (``r2``), the
  adaptive degree's TOL (``tol``) and the marching-cubes competitor's factor (``mesh``).
* :func:`resampling_figure`: per scene, the resampling error (paper Sec. 8,
  ``resample_*`` metrics) against the T factor: relative RMS at T's vertices, relative RMS at
  the hit points and the mean depth shift, vs the truth (solid) and vs S's own interpolant of
  the scheme (dashed); one line per ray-cast method measured at several factors (the factor
  sweep), single points for the others.
* :func:`colorbar_figure`: a horizontal colour bar of a scale
  ``{"cmap", "vmin", "vmax", "label"}``, the same numbers the runner used for its heat maps.

SVGs are written deterministically (fixed hash salt, no date), atomically.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

from isobench.reports.files import atomic_write

PARETO_METRICS = ("sobel_energy", "flicker", "depth_err_mean", "normal_err_deg_mean",
                  "delta_e_mean", "flip_mean")
METRIC_LABELS = {
    "sobel_energy": "Sobel artifact energy ((L*/px)²)",
    "flicker": "flicker (L*)",
    "flicker_free": "reference-free flicker (°)",
    "depth_err_mean": "mean depth error (voxels)",
    "depth_err_p95": "p95 depth error (voxels)",
    "normal_err_deg_mean": "mean normal error (°)",
    "delta_e_mean": "mean ΔE2000",
    "delta_e_p95": "p95 ΔE2000",
    "flip_mean": "mean FLIP",
    "coverage_fp": "false-positive coverage",
    "coverage_fn": "false-negative coverage",
    "pinholes": "pinholes",
}
METRIC_LABELS.update({
    f"resample_{key}_vs_{ref}": f"resampling error vs {ref}: {text}"
    for ref in ("scheme", "truth")
    for key, text in (("rms", "RMS at T vertices"), ("max", "max at T vertices"),
                      ("rms_rel", "RMS at T vertices / range"),
                      ("max_rel", "max at T vertices / range"),
                      ("hit_rms_rel", "RMS at hits / range"),
                      ("depth_shift_mean", "mean depth shift (voxels)"))})
RESAMPLING_PANELS = (("resample_rms_rel_vs", "at T's vertices: RMS / data range"),
                     ("resample_hit_rms_rel_vs", "at the hits: RMS / data range"),
                     ("resample_depth_shift_mean_vs", "depth shift, mean (voxels)"))
RESAMPLING_STYLE = {"truth": ("-", "vs truth"), "scheme": ("--", "vs S's own interpolant")}
RESAMPLER_COLOURS = {"trilinear": "#d1495b", "catmull-rom": "#00798c", "hardy": "#edae49",
                     "marching-cubes": "#5c5c8a"}
EXTRA_COLOURS = ("#66a182", "#8d6a9f", "#2e4057", "#c97b84")
TRACER_MARKERS = {"trilinear": "s", "tricubic": "o", "embree": "^"}
EXTRA_MARKERS = ("D", "v", "P", "X")
SERIES_STYLE = {"factor": ("--", "T factor"), "r2": (":", "Hardy R²"),
                "mesh": ("-.", "mesh factor"), "tol": ("-", "adaptive TOL")}
#: how a sweep's end points are tagged (its parameter's value)
SERIES_TAGS = {"r2": "R²={:.2g}", "tol": "TOL={:.3g}"}


def _colour(name, cache={}):  # noqa: B006 - a deliberate per-process memo
    if name in RESAMPLER_COLOURS:
        return RESAMPLER_COLOURS[name]
    if name not in cache:
        cache[name] = EXTRA_COLOURS[len(cache) % len(EXTRA_COLOURS)]
    return cache[name]


def _marker(name, cache={}):  # noqa: B006
    if name in TRACER_MARKERS:
        return TRACER_MARKERS[name]
    if name not in cache:
        cache[name] = EXTRA_MARKERS[len(cache) % len(EXTRA_MARKERS)]
    return cache[name]


def prime_styles(records: list[dict]) -> None:
    """Give every resampler and tracer of ``records`` its colour and marker now, in the
    records' order (those outside :data:`RESAMPLER_COLOURS` and :data:`TRACER_MARKERS` take
    the next of :data:`EXTRA_COLOURS` / :data:`EXTRA_MARKERS`), so that every chart of a
    report, whichever process draws it (:mod:`reports.figure_pool`), shows a method alike."""
    for r in records:
        _colour(r["resample"])
        _marker(r["trace"])


def dominates(a, b) -> bool:
    """Whether point ``a`` dominates point ``b`` beyond the timing spread; points are
    ``(time, t_min, t_max, error, item)``.

    ``a`` dominates ``b`` when it is at least as accurate (``error_a <= error_b``), not slower
    beyond the spread (``t_min_a <= t_max_b``: the ranges overlap or ``a`` is faster), and
    better in one of the two: faster beyond the spread (``t_max_a < t_min_b``) or strictly
    more accurate. So an ordering in time is claimed only where the min-max ranges do not
    overlap; where they overlap the two are equally fast and the more accurate one wins.
    """
    _, lo_a, hi_a, ya, _ = a
    _, lo_b, hi_b, yb, _ = b
    return ya <= yb and lo_a <= hi_b and (hi_a < lo_b or ya < yb)


def pareto_front(points: list[tuple]) -> list:
    """The points ``(time, t_min, t_max, error, item)`` that no other point
    :func:`dominates` (the front with its spread), sorted by (time, error); points with a
    non-finite time or error are left out.

    A method is on the front only if no other method is both at least as accurate and faster
    by more than the spread (its ``t_max`` below this one's ``t_min``), nor equally fast
    (overlapping ranges) and strictly more accurate. The relation has no cycles, so a
    non-empty set of points has a non-empty front. Among front points, a faster one (beyond
    the spread) is strictly less accurate, and overlapping ones are equally accurate, so
    sorted by time their errors do not increase (a step line).
    """
    pts = [p for p in points if all(_finite(v) for v in p[:4])]
    front = [p for p in pts if not any(q is not p and dominates(q, p) for q in pts)]
    return sorted(front, key=lambda p: (p[0], p[3]))


#: a point's place with respect to the front (:func:`front_status`)
ON_FRONT, WITHIN_SPREAD, OFF_FRONT = "on", "within", "off"


def beaten_beyond_spread(a, b) -> bool:
    """Whether ``a`` beats ``b`` with an ordering claimed beyond the timing spread: at least as
    accurate and faster beyond the spread (``t_max_a < t_min_b``). It implies
    :func:`dominates` (``t_min_a <= t_max_a < t_min_b <= t_max_b``), not the reverse."""
    return a[3] <= b[3] and a[2] < b[1]


def front_status(points: list[tuple]) -> dict:
    """``id(item)`` -> :data:`ON_FRONT`, :data:`WITHIN_SPREAD` or :data:`OFF_FRONT` for the
    points ``(time, t_min, t_max, error, item)`` with a finite time and error.

    * *on the front*: better than every other point in a way the measurements decide: strictly
      more accurate, or faster beyond the spread (``t_max`` below the other's ``t_min``);
    * *off the front beyond the spread*: some other point is at least as accurate and faster
      beyond the spread (:func:`beaten_beyond_spread`);
    * *within the spread of the front*: neither (a point tied with another in error whose time
      range overlaps its own, or beaten only by a more accurate point as fast within the spread).

    The tiers are disjoint, and "on" implies :func:`pareto_front`. A verdict can only reverse
    between two runs of the same methods (on the front in one, off it beyond the spread in the
    other) if the runs claim opposite speed orderings beyond the spread for some pair of methods:
    off means some ``q`` at least as accurate was faster beyond the spread, on means this point
    was faster than that ``q`` beyond the spread (it cannot be more accurate). The spread's own
    guarantee (:func:`bench.perf.stability.orderings` counts the reversed orderings) is thus
    the fronts' guarantee; a point may move between a decided tier and "within the spread" as
    the spreads widen and narrow.
    """
    pts = [p for p in points if all(_finite(v) for v in p[:4])]
    out = {}
    for p in pts:
        others = [q for q in pts if q is not p]
        if all(p[3] < q[3] or p[2] < q[1] for q in others):
            out[id(p[4])] = ON_FRONT
        elif any(beaten_beyond_spread(q, p) for q in others):
            out[id(p[4])] = OFF_FRONT
        else:
            out[id(p[4])] = WITHIN_SPREAD
    return out


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _plain_log_ticks(axis) -> None:
    """Log axis with plain-number labels at 1-2-5 steps and unlabelled minor ticks."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _series_key(rec, series):
    p = rec["params"]
    return p.get(series) if series in SERIES_TAGS else p.get("factor")


def hover_title(artist, text: str) -> None:
    """Give ``artist`` an SVG ``<title>`` (a browser's hover tooltip): its gid names it, and
    :func:`_save_svg` writes ``text`` into its group."""
    fig = artist.figure
    titles = fig.__dict__.setdefault("_isobench_titles", {})
    gid = f"hover-{len(titles)}"
    artist.set_gid(gid)
    titles[gid] = text


def _save_svg(fig, path: Path) -> str:
    from xml.sax.saxutils import escape

    import matplotlib as mpl
    buf = io.BytesIO()
    with mpl.rc_context({"svg.hashsalt": "isobench", "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": "isobench"},
                    bbox_inches="tight")
    svg = buf.getvalue()
    for gid, text in fig.__dict__.get("_isobench_titles", {}).items():
        tag = f'<g id="{gid}">'.encode()
        svg = svg.replace(tag, tag + f"<title>{escape(text)}</title>".encode(), 1)
    _atomic_write(path, svg)
    return str(path)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` (its folders created) atomically, with the user's file mode
    (:func:`reports.files.atomic_write`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, data)


def _timed_points(records: list[dict], metric: str) -> list[tuple]:
    """``(ms, ms_min, ms_max, error, record)`` of the records with a finite time and error."""
    pts = []
    for r in records:
        t, y = r["timings"].get("total_s"), r["metrics"].get(metric)
        sp = (r["timings"].get("spread") or {}).get("total_s") or {}
        lo, hi = sp.get("min", t), sp.get("max", t)
        if all(_finite(v) for v in (t, lo, hi, y)):
            pts.append((1000.0 * t, 1000.0 * lo, 1000.0 * hi, y, r))
    return pts


def _draw_series(ax, pts) -> None:
    """The sweeps (module docstring): each joined in parameter order, its ends tagged."""
    for series, (ls, _) in SERIES_STYLE.items():
        groups: dict[tuple, list] = {}
        for x, _, _, y, r in pts:
            if series in r["series"]:
                base = (r["resample"], r["trace"]) if series != "factor" else \
                    (r["resample"], r["trace"], r["params"].get("r2"))
                groups.setdefault(base, []).append((_series_key(r, series), x, y, r))
        for g in groups.values():
            if len(g) < 2:
                continue
            g.sort(key=lambda t: (t[0] is None, t[0]))
            ax.plot([t[1] for t in g], [t[2] for t in g], ls, lw=1.0,
                    color=_colour(g[0][3]["resample"]), alpha=0.8, zorder=1)
            ends = g if series not in SERIES_TAGS else [g[0], g[-1]]    # these points crowd
            for k, x, y, _ in ends:
                tag = SERIES_TAGS[series].format(k) if series in SERIES_TAGS else f"×{k:g}"
                ax.annotate(tag, (x, y), xytext=LABEL_OFFSETS[0], textcoords="offset points",
                            fontsize=6.5, color="#555", gid="point-label")


def _draw_panel(ax, records: list[dict], metric: str) -> None:
    """One small multiple: the points with their min-max time bars, the sweeps, the front."""
    ax.set_title(METRIC_LABELS.get(metric, metric), fontsize=10)
    pts = _timed_points(records, metric)
    if not pts:
        ax.text(0.5, 0.5, "not measured", ha="center", va="center",
                transform=ax.transAxes, color="#777")
        return
    _draw_series(ax, pts)
    front = pareto_front(pts)
    if len(front) > 1:
        ax.step([p[0] for p in front], [p[3] for p in front], where="post", color="#222",
                lw=0.8, alpha=0.55, zorder=2)
    status = front_status(pts)
    for x, lo, hi, y, r in pts:
        colour = _colour(r["resample"])
        ax.errorbar([x], [y], xerr=[[x - lo], [hi - x]], fmt="none", ecolor=colour,
                    elinewidth=0.9, capsize=2.0, alpha=0.9, zorder=2.5)
        pt = ax.scatter([x], [y], s=34, marker=_marker(r["trace"]), color=colour,
                        edgecolor="white", linewidth=0.5, zorder=3)
        hover_title(pt, f"{r['label']}: {METRIC_LABELS.get(metric, metric)} {y:.4g}; "
                        f"{x:.3g} ms per frame ({lo:.3g}–{hi:.3g})")
        if status[id(r)] == ON_FRONT:
            ax.scatter([x], [y], s=110, marker="o", facecolor="none", edgecolor="#222",
                       linewidth=0.9, zorder=4)
        elif status[id(r)] == WITHIN_SPREAD:
            ax.scatter([x], [y], s=110, marker="o", facecolor="none", edgecolor="#999",
                       linewidth=0.8, linestyle=(0, (2, 1.5)), zorder=4)
    xs = [p[1] for p in pts] + [p[2] for p in pts]
    if max(xs) / max(min(xs), 1e-9) > 4:
        ax.set_xscale("log")
        _plain_log_ticks(ax.xaxis)
    ys = [p[3] for p in pts]
    if min(ys) > 0 and max(ys) / min(ys) > 20:
        ax.set_yscale("log")
        _plain_log_ticks(ax.yaxis)
    ax.set_xlabel("time per frame (ms): median, bar min-max", fontsize=8.5)
    ax.tick_params(labelsize=7.5)
    ax.grid(True, lw=0.4, alpha=0.4)
    ax.spines[["top", "right"]].set_visible(False)


def _legend(fig, records: list[dict]) -> None:
    from matplotlib.lines import Line2D
    handles = []
    for name in dict.fromkeys(r["resample"] for r in records):
        handles.append(Line2D([], [], ls="", marker="o", color=_colour(name), label=name))
    for name in dict.fromkeys(r["trace"] for r in records):
        handles.append(Line2D([], [], ls="", marker=_marker(name), color="#666",
                              label=f"tracer: {name}"))
    for series, (ls, text) in SERIES_STYLE.items():
        if sum(series in r["series"] for r in records) > 1:
            handles.append(Line2D([], [], ls=ls, color="#666", label=f"sweep: {text}"))
    handles.append(Line2D([], [], ls="-", marker="o", mfc="none", color="#222",
                          label="Pareto front (beyond the timing spread)"))
    handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="#999",
                          label="within the spread of the front"))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(6, len(handles)),
               fontsize=8, frameon=False)


def build_pareto_figure(records: list[dict], title: str = "", metrics=PARETO_METRICS):
    """The speed / accuracy small multiples of one scene's ``records`` (module docstring) as a
    matplotlib Figure, laid out and with its point labels placed (:func:`place_labels`)."""
    from matplotlib.figure import Figure

    metrics = [m for m in metrics if any(_finite(r["metrics"].get(m)) for r in records)] \
        or list(metrics[:1])
    ncols = 3 if len(metrics) > 4 else min(2, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = Figure(figsize=(4.0 * ncols, 3.1 * nrows + 0.9), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    for ax, metric in zip(axes, metrics):
        _draw_panel(ax, records, metric)
    _legend(fig, records)
    if title:
        fig.suptitle(title, fontsize=11)
    place_labels(fig)
    return fig


def pareto_figure(records: list[dict], path, title: str = "",
                  metrics=PARETO_METRICS) -> str:
    """Write :func:`build_pareto_figure` as SVG; returns the path."""
    return _save_svg(build_pareto_figure(records, title, metrics), Path(path))


#: Offsets (points) tried in turn for a point label, then the same at twice and three times.
LABEL_OFFSETS = ((4, 3), (4, -9), (-4, 3), (-4, -9), (0, 9), (0, -15), (10, -3), (-10, -3))


def label_boxes(fig) -> list:
    """The display-space bounding boxes of the figure's point labels (annotations with
    ``gid="point-label"``), after a layout pass."""
    renderer = _renderer(fig)
    return [t.get_window_extent(renderer) for ax in fig.axes for t in ax.texts
            if t.get_gid() == "point-label" and t.get_visible()]


def _renderer(fig):
    # the layout pass without rasterising (the same positions, and SVGs, as a full draw;
    # Marschner-Lobb's speed / accuracy chart: 1.78 -> 1.57 s)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()


def place_labels(fig, pad: float = 1.0) -> None:
    """Nudge point labels so that no two overlap: each label, in order, takes the first of
    :data:`LABEL_OFFSETS` (at 1x, 2x, 3x) whose box (grown by ``pad`` px) meets no box placed
    before it; the layout is then frozen so that saving does not move the axes again."""
    renderer = _renderer(fig)
    fig.set_layout_engine("none")
    for ax in fig.axes:
        placed = []
        for t in (t for t in ax.texts if t.get_gid() == "point-label"):
            for scale in (1, 2, 3):
                ok = False
                for dx, dy in LABEL_OFFSETS:
                    t.set_position((dx * scale, dy * scale))
                    t.set_horizontalalignment("left" if dx > 0 else "right" if dx < 0
                                              else "center")
                    box = t.get_window_extent(renderer).padded(pad)
                    if not any(box.overlaps(b) for b in placed):
                        ok = True
                        break
                if ok:
                    break
            placed.append(t.get_window_extent(renderer).padded(pad))


def colorbar_figure(scale: dict, path) -> str:
    """Write a horizontal colour bar of ``scale`` as SVG; returns the path."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2, 0.72), layout="constrained")
    ax = fig.add_subplot()
    sm = ScalarMappable(Normalize(float(scale["vmin"]), float(scale["vmax"])),
                        colormaps[scale["cmap"]])
    cb = fig.colorbar(sm, cax=ax, orientation="horizontal")
    cb.set_label(scale.get("label", ""), fontsize=9)
    cb.ax.tick_params(labelsize=8)
    return _save_svg(fig, Path(path))


def resampling_figure(records: list[dict], path, title: str = "") -> str | None:
    """Write the resampling error of one scene's ray-cast ``records`` against the T factor as
    SVG (module docstring); returns the path, or None if no record measured it."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    recs = [r for r in records if r["kind"] == "raycast"]
    groups: dict[tuple, list] = {}
    for r in recs:
        groups.setdefault((r["resample"], r["trace"], r["params"].get("r2"),
                           r["params"].get("gradient")), []).append(r)
    if not any(_finite(r["metrics"].get(f"{RESAMPLING_PANELS[0][0]}_truth")) or
               _finite(r["metrics"].get(f"{RESAMPLING_PANELS[0][0]}_scheme")) for r in recs):
        return None
    fig = Figure(figsize=(12.0, 3.4), layout="constrained")
    axes = fig.subplots(1, len(RESAMPLING_PANELS), squeeze=False).ravel()
    for ax, (prefix, label) in zip(axes, RESAMPLING_PANELS):
        positive = []
        for (rs, tr, _, _), g in groups.items():
            g = sorted(g, key=lambda r: r["params"]["factor"])
            for ref, (ls, _) in RESAMPLING_STYLE.items():
                pts = [(r["params"]["factor"], r["metrics"].get(f"{prefix}_{ref}")) for r in g]
                pts = [(x, y) for x, y in pts if _finite(y)]
                if not pts:
                    continue
                positive += [y for _, y in pts if y > 0]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], ls if len(pts) > 1 else "",
                        marker=_marker(tr), ms=5, lw=1.1, color=_colour(rs), alpha=0.9)
        if positive and max(positive) / min(positive) > 20:
            ax.set_yscale("log")
        ax.set_xticks(sorted({r["params"]["factor"] for r in recs}))
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("T factor (T spacing = S spacing / factor)", fontsize=8.5)
        ax.tick_params(labelsize=7.5)
        ax.grid(True, lw=0.4, alpha=0.4)
        ax.spines[["top", "right"]].set_visible(False)
    handles = [Line2D([], [], ls="", marker="o", color=_colour(n), label=n)
               for n in dict.fromkeys(r["resample"] for r in recs)]
    handles += [Line2D([], [], ls="", marker=_marker(n), color="#666", label=f"tracer: {n}")
                for n in dict.fromkeys(r["trace"] for r in recs)]
    handles += [Line2D([], [], ls=ls, color="#666", label=text)
                for ls, text in RESAMPLING_STYLE.values()]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(7, len(handles)),
               fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save_svg(fig, Path(path))


def _ranks(values: dict) -> dict:
    """Label -> rank (1 = lowest value; equal values share the lowest rank)."""
    order = sorted(values.values())
    return {lab: 1 + order.index(v) for lab, v in values.items()}


def trade_ranks(scenes_records: list[list[dict]]) -> dict[str, list[tuple[int, int]]]:
    """Label -> ``(time rank, accuracy rank)`` in each scene that has it: ranks among the
    scene's methods with a finite time and accuracy (:func:`reports.verdict.accuracy` on
    :data:`reports.verdict.VALUE_METRICS`), 1 = fastest / most accurate."""
    from isobench.reports.verdict import VALUE_METRICS, accuracy
    out: dict[str, list[tuple[int, int]]] = {}
    for records in scenes_records:
        acc = accuracy(records, VALUE_METRICS)
        ok = [r for r in records if acc[r["label"]] is not None and
              _finite(r["timings"].get("total_s"))]
        t_rank = _ranks({r["label"]: r["timings"]["total_s"] for r in ok})
        a_rank = _ranks({r["label"]: -acc[r["label"]] for r in ok})
        for r in ok:
            out.setdefault(r["label"], []).append((t_rank[r["label"]], a_rank[r["label"]]))
    return out


def trade_figure(scenes_records: list[list[dict]], path) -> str | None:
    """Write the trade across scenes as SVG: per method, its mean accuracy rank against its
    mean time rank over the scenes (:func:`trade_ranks`), bars from the best to the worst
    rank; labels placed without overlaps (:func:`place_labels`). None without records."""
    from matplotlib.figure import Figure

    ranks = trade_ranks(scenes_records)
    if not ranks:
        return None
    fig = Figure(figsize=(8.0, 5.6), layout="constrained")
    ax = fig.add_subplot()
    for label, rs in ranks.items():
        ts, accs = [t for t, _ in rs], [a for _, a in rs]
        x, y = sum(ts) / len(ts), sum(accs) / len(accs)
        resample = label.split("/")[0]
        bars = ax.errorbar([x], [y], xerr=[[x - min(ts)], [max(ts) - x]],
                           yerr=[[y - min(accs)], [max(accs) - y]], fmt="o", ms=5,
                           color=_colour(resample), elinewidth=0.7, alpha=0.9)
        hover_title(bars.lines[0], f"{label}: time rank {x:.3g}, accuracy rank {y:.3g} "
                                   f"over {len(rs)} scene(s)")
        ax.annotate(label, (x, y), xytext=LABEL_OFFSETS[0], textcoords="offset points",
                    fontsize=6.5, color="#333", gid="point-label")
    n = max(max(max(t, a) for t, a in rs) for rs in ranks.values())
    ax.set_xlim(0.5, n + 0.5)
    ax.set_ylim(n + 0.5, 0.5)
    ax.set_xlabel("time rank (1 = fastest), mean over scenes; bar: best to worst", fontsize=9)
    ax.set_ylabel("accuracy rank (1 = most accurate), mean over scenes", fontsize=9)
    ax.set_title(f"The trade across {len(scenes_records)} scene(s): top left is fast and "
                 "accurate", fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.4)
    ax.spines[["top", "right"]].set_visible(False)
    place_labels(fig)
    return _save_svg(fig, Path(path))
