"""The report's section "rotation step: resampled against direct" (issue 13, item 1).

LaMar, Hamann & Joy (1999), Section 8, ask what the rotation step costs. The direct path
(resampler ``direct``: rays traced through S itself, no T) intersects the same interpolant of
S as the rotated path would without resampling: so per scene and interpolant

* the *accuracy cost* of the rotation step is the rotated path's metric minus the direct path's
  (both against the same reference; positive: rotation-resampling made it worse), and
* its *speed gain* is the direct path's time per frame over the rotated path's (above 1: the
  rotated path is faster), at every T factor the run has.

The pairs compared are :data:`PAIRS`: the tricubic Catmull-Rom interpolant (``direct/tricubic``
against ``catmull-rom/tricubic``) and the trilinear one (``direct/trilinear`` against
``trilinear/trilinear``). Records are the results document's (:mod:`reports.schema`); a rotated
record counts at its own T factor (``params.factor``). :func:`rotation_section` returns None when
the run has no direct record, so the section is absent.
"""

from __future__ import annotations

from pathlib import Path

from isobench.reports.figures import METRIC_LABELS, _save_svg

DIRECT = "direct"
#: (tracer, the rotated path's resampler, the interpolant in words)
PAIRS = (("tricubic", "catmull-rom", "tricubic Catmull-Rom"),
         ("trilinear", "trilinear", "trilinear"))
METRICS = ("sobel_energy", "depth_err_mean", "normal_err_deg_mean", "delta_e_mean", "flicker")
SHORT = {"sobel_energy": "Sobel", "depth_err_mean": "depth", "normal_err_deg_mean": "normal °",
         "delta_e_mean": "ΔE", "flicker": "flicker"}
CHART_METRIC = "sobel_energy"


def _plain(records: list[dict], resample: str, trace: str) -> list[dict]:
    """Ray-cast records of ``resample/trace`` with no method parameter but the factor, and
    the normals of the analytic gradient (the direct path's)."""
    return [r for r in records if r["kind"] == "raycast" and r["resample"] == resample
            and r["trace"] == trace
            and set(r.get("params") or {}) <= {"factor", "solver", "precision", "skip",
                                                "gradient"}
            and (r.get("params") or {}).get("gradient", "analytic") == "analytic"]


def _ms(rec: dict) -> float | None:
    t = rec["timings"].get("total_s")
    return None if t is None else 1000.0 * t


def _num(v, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}g}"


def comparisons(records: list[dict]) -> list[dict]:
    """Per interpolant of :data:`PAIRS` that has a direct record in ``records`` (one scene's):
    ``{"trace", "interpolant", "direct": record, "rotated": [(factor, record), ...]}``, the
    rotated records sorted by T factor."""
    out = []
    for trace, resample, words in PAIRS:
        direct = _plain(records, DIRECT, trace)
        if not direct:
            continue
        rotated = sorted(((float(r["params"].get("factor", 0.0)), r)
                          for r in _plain(records, resample, trace)), key=lambda x: x[0])
        out.append({"trace": trace, "interpolant": words, "direct": direct[0],
                    "rotated": rotated})
    return out


def _row(scene: str, cmp: dict, rec: dict, factor, base: dict) -> dict:
    ms, base_ms = _ms(rec), _ms(base)
    cells = []
    for k in METRICS:
        v, b = rec["metrics"].get(k), base["metrics"].get(k)
        cost = None if rec is base or v is None or b is None else v - b
        cells.append({"v": v, "text": _num(v) + ("" if cost is None else f" ({cost:+.2g})")})
    spread = rec["timings"].get("spread", {}).get("total_s", {})
    gain = None if rec is base or not ms or base_ms is None else base_ms / ms
    return {"scene": scene, "interpolant": cmp["interpolant"], "label": rec["label"],
            "path": "direct" if rec is base else "rotated",
            "factor": "–" if rec is base else f"{factor:g}",
            "ms": {"v": ms, "text": _num(ms),
                   "title": (f"min {1000 * spread['min']:.3g} – max {1000 * spread['max']:.3g} ms"
                             if spread.get("min") is not None else "")},
            "gain": {"v": gain, "text": "–" if gain is None else f"{gain:.2f}×"},
            "metrics": cells}


def rotation_figure(scenes: list[tuple[str, list[dict]]], path) -> str | None:
    """Two panels against the T factor, per scene and interpolant: the rotated path's
    :data:`CHART_METRIC` and time per frame (markers, joined), the direct path's (dashed
    horizontal line, same colour)."""
    from matplotlib.figure import Figure
    series = [(name, c) for name, recs in scenes for c in comparisons(recs)]
    if not series:
        return None
    fig = Figure(figsize=(10.0, 3.8), layout="constrained")
    axes = fig.subplots(1, 2)
    colours = ("#00798c", "#d1495b", "#edae49", "#5c5c8a", "#66a182", "#2e4057", "#8d96a3")
    for i, (name, c) in enumerate(series):
        colour = colours[i % len(colours)]
        label = f"{name}: {c['interpolant']}"
        for ax, value in ((axes[0], lambda r: r["metrics"].get(CHART_METRIC)), (axes[1], _ms)):
            pts = [(f, value(r)) for f, r in c["rotated"] if value(r) is not None]
            if pts:
                ax.plot(*zip(*pts), "o-", color=colour, label=f"{label}, rotated")
            d = value(c["direct"])
            if d is not None:
                ax.axhline(d, ls="--", color=colour, lw=1.2, label=f"{label}, direct")
    axes[0].set_ylabel(METRIC_LABELS.get(CHART_METRIC, CHART_METRIC))
    axes[1].set_ylabel("time per frame (ms)")
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("T factor (rotated path)")
        ax.grid(True, lw=0.4, alpha=0.4)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    fig.suptitle("rotation step: resampled (markers) against direct (dashed)", fontsize=10)
    return _save_svg(fig, Path(path))


def rotation_section(scenes: list[tuple[str, list[dict]]], out_dir) -> dict | None:
    """The section's data for the template (``rotation.html``): its table rows, the chart
    (a path relative to ``out_dir``) and the column heads; None without direct records."""
    rows = []
    for name, records in scenes:
        for c in comparisons(records):
            rows.append(_row(name, c, c["direct"], None, c["direct"]))
            rows += [_row(name, c, r, f, c["direct"]) for f, r in c["rotated"]]
    if not rows:
        return None
    out_dir = Path(out_dir)
    fig = rotation_figure(scenes, out_dir / "figures" / "rotation.svg")
    return {"rows": rows, "metrics": [(k, SHORT[k], METRIC_LABELS.get(k, k)) for k in METRICS],
            "figure": Path(fig).relative_to(out_dir).as_posix() if fig else None}
