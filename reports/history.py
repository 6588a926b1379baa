"""The history section of the report: each metric of each method across the recorded commits.

From plain data (``{(scene, method, quantity): [point, ...]}``, each point a dict with ``label``
(the commit or run), ``value`` and, for timings, ``lo``/``hi`` the min–max of its repeats), as
:func:`bench.study.history.plain` gives it: one small chart per (scene, quantity), one line per
method, with the timing spread as a band, and the steps :func:`reports.trend.detect_step` finds
marked where they happen.
"""

from __future__ import annotations

from pathlib import Path

from isobench.reports.figures import _save_svg
from isobench.reports.trend import detect_step


def _panels(series: dict) -> dict:
    panels: dict[tuple[str, str], dict] = {}
    for (scene, method, quantity), pts in series.items():
        panels.setdefault((scene, quantity), {})[method] = pts
    return panels


def history_figure(series: dict, path) -> str:
    """Draw ``series`` (module docstring) as SVG small multiples; returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = _panels(series)
    n = max(1, len(panels))
    cols = min(3, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    for ax, ((scene, quantity), methods) in zip(axes.flat, sorted(panels.items())):
        labels = []
        for pts in methods.values():
            for p in pts:
                if p["label"] not in labels:
                    labels.append(p["label"])
        x_of = {lab: i for i, lab in enumerate(labels)}
        for method, pts in sorted(methods.items()):
            xs = [x_of[p["label"]] for p in pts if p["value"] is not None]
            ys = [p["value"] for p in pts if p["value"] is not None]
            line, = ax.plot(xs, ys, marker="o", ms=3, lw=1, label=method)
            lo = [p["lo"] for p in pts if p["value"] is not None]
            hi = [p["hi"] for p in pts if p["value"] is not None]
            if all(v is not None for v in lo + hi) and lo:
                ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
            step = detect_step(ys)
            if step is not None and step.flagged:
                ax.axvline(xs[step.index] - 0.5, color=line.get_color(), ls=":", lw=1)
        ax.set_title(f"{scene}: {quantity}", fontsize=9)
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=7)
        ax.tick_params(axis="y", labelsize=7)
        ax.legend(fontsize=6, frameon=False)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.tight_layout()
    out = _save_svg(fig, Path(path))
    plt.close(fig)
    return out


def history_steps(series: dict) -> list[dict]:
    """The flagged steps of every series: scene, method, quantity, where, before, after."""
    rows = []
    for (scene, method, quantity), pts in sorted(series.items()):
        vals = [p for p in pts if p["value"] is not None]
        step = detect_step([p["value"] for p in vals])
        if step is not None and step.flagged:
            rows.append({"scene": scene, "method": method, "quantity": quantity,
                         "at": vals[step.index]["label"], "before": step.before,
                         "after": step.after, "sigmas": step.score})
    return rows
