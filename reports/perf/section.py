"""The performance section's template data: the document, its floors, charts and tables."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from isobench.reports.perf.charts import perf_figures
from isobench.reports.perf.document import PERF_FILE, load_perf
from isobench.reports.perf.floor_status import floors
from isobench.reports.perf.tables import machine, perf_tables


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
            "tables": perf_tables(doc)}
