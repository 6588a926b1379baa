"""The four charts of the performance section (matplotlib, SVG): resampling throughput, frame
times, scaling with image size and threads, dense against sparse T."""

from __future__ import annotations

from pathlib import Path

from isobench.reports.figures import RESAMPLER_COLOURS, _plain_log_ticks, _save_svg
from isobench.reports.perf.floor_status import FLOOR_CUBIC, MESH_METHOD, RATIO_FLOORS
from isobench.reports.perf.text import ms_text, size_text, voxels

PEER_COLOURS = {"scipy order 1": "#c3cbd3", "scipy order 3": "#8593a0",
                "vtk linear": "#a9b4e0", "vtk cubic": "#44569c"}
MESH_COLOUR = "#5c5c8a"
STAGE_COLOURS = {"resample": "#00798c", "bounds": "#edae49", "trace": "#d1495b",
                 "shade": "#66a182"}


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
    return dict(sorted(groups.items(), key=lambda kv: voxels(kv[0])))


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
        _style(ax, f"S {size_text(s)}" + (f" → T {t.replace('x', '×')}" if t else ""),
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
        ax.set_xticks(range(len(sizes)), [f"S {size_text(s)}" for s in sizes])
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
    keys = sorted(groups, key=lambda k: (voxels(k[0]), k[1]))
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
        _style(ax, f"S {size_text(k[0])}, {k[1]}² pixels", "ms (lower is better)")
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
        for (s, th), g in sorted(lines.items(), key=lambda kv: (voxels(kv[0][0]), kv[0][1])):
            g.sort(key=lambda r: r["size"])
            ax.plot([r["size"] for r in g], [r["total_s"] for r in g],
                    "-" if th == 1 else "--", marker="o" if th == 1 else "s", ms=4,
                    color=palette[s_order.index(s) % len(palette)],
                    label=f"S {size_text(s)}, {th} thread{'s' if th != 1 else ''}")
        ax.set_xscale("log", base=2)
        ax.set_xticks(sizes, [f"{n}²" for n in sizes])
        ax.set_xlim(sizes[0] / 1.4, sizes[-1] * 1.4)
        _style(ax, "total per frame against image size (dashed: 2 threads)",
               "image size (pixels)")
    else:                       # one image size: total against the thread count, per S
        ths = sorted({r["threads"] for r in rows})
        for r in rows:
            lines.setdefault((r["S"],), []).append(r)
        for (s,), g in sorted(lines.items(), key=lambda kv: voxels(kv[0][0])):
            g.sort(key=lambda r: r["threads"])
            ax.plot([r["threads"] for r in g], [r["total_s"] for r in g], "-o", ms=4,
                    color=palette[s_order.index(s) % len(palette)], label=f"S {size_text(s)}")
        ax.set_xticks(ths, [str(t) for t in ths])
        ax.set_xlim(ths[0] - 0.5, ths[-1] + 0.5)
        _style(ax, f"total per frame against threads ({sizes[0]}² only)", "numba threads")
    _log_if_wide(ax, [r["total_s"] for r in rows], axis="y")
    ax.set_ylabel("ms (lower is better)", fontsize=8.5)
    ax.set_ylim(bottom=0 if ax.get_yscale() == "linear" else None)
    ax.grid(True, axis="y", lw=0.4, alpha=0.4)
    ax.legend(fontsize=7, frameon=False)
    order = sorted(rows, key=lambda r: (r["threads"], voxels(r["S"]), r["size"]))[::-1]
    labels = [f"{r['threads']} thr · S {size_text(r['S'])} · {r['size']}²" for r in order]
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
    labels = [f"{size_text(r['volume'])} · {r['mode']}" for r in order]
    left = [0.0] * len(order)
    for stage in ("resample", "bounds", "trace"):
        vals = [r[f"{stage}_ms"] or 0 for r in order]
        ax.barh(labels, vals, left=left, color=STAGE_COLOURS[stage], label=stage, height=0.7)
        left = [a + b for a, b in zip(left, vals)]
    for y, r in enumerate(order):
        ax.annotate(f"{ms_text(r['total_ms'])} ms", (left[y], y), xytext=(3, 0),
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
