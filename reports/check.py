"""The regression check: a run's metrics against a committed baseline, idiff-style.

In the manner of OpenImageIO's ``idiff`` (a warn and a fail threshold; exit code 0 pass, 1
warn, 2 fail) applied to metrics instead of pixels. For every (scene, method, metric) of the
baseline, with ``b`` the baseline's value, ``c`` the current one and ``d = c - b``: a level
(warn, fail) is *exceeded* when ``|d| > abs_tol`` **and** ``|d| > rel_tol * |b|``, with the
tolerances of :data:`TOLERANCES` (per metric; they live in the code, not in the baseline, so a
baseline cannot loosen them). All metrics are lower-is-better, so

* ``fail``: worse than the baseline beyond the fail level, a metric that became null (or stopped
  being null), or a baseline record the run does not have;
* ``warn``: worse beyond the warn level; *better* beyond the fail level (``improved``: update
  the baseline to lock the gain in); a record the baseline does not have (``new``);
* ``pass`` otherwise.

A baseline that claims results far better than the code gives therefore fails.

On top, the paper's orderings (:data:`ORDERINGS`; LaMar, Hamann & Joy 1999, Figs. 6-12:
tricubic resampling with tricubic tracing nearly removes trilinear resampling's stripes and
their rippling): in every scene that has both methods, the better one must have strictly lower
values of the listed metrics than the worse one, else the check fails. Timings are not compared
(they depend on the machine).

The baseline file (``reports/baselines/*.json``)::

    {"schema": "isobench.baseline", "baseline_version": 1, "generated": ..., "code_version",
     "isobench_version", "environment": {...}, "scenes": [scene definitions, plain dicts that
     the runner re-runs], "records": [{"scene", "label", "metrics": {...}}]}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from isobench.reports.schema import METRIC_KEYS, SchemaError, validate

BASELINE_SCHEMA = "isobench.baseline"
BASELINE_VERSION = 1
LEVELS = {"pass": 0, "warn": 1, "fail": 2}

#: metric -> {"warn": (abs, rel), "fail": (abs, rel)}; exceeded when both are exceeded.
TOLERANCES: dict[str, dict[str, tuple[float, float]]] = {
    "sobel_energy": {"warn": (0.01, 0.02), "fail": (0.05, 0.10)},
    "flicker": {"warn": (0.01, 0.02), "fail": (0.05, 0.10)},
    "flicker_free": {"warn": (0.01, 0.02), "fail": (0.05, 0.10)},      # degrees
    "depth_err_mean": {"warn": (0.001, 0.02), "fail": (0.005, 0.10)},
    "depth_err_p95": {"warn": (0.001, 0.02), "fail": (0.005, 0.10)},
    "normal_err_deg_mean": {"warn": (0.02, 0.02), "fail": (0.1, 0.10)},
    "delta_e_mean": {"warn": (0.01, 0.02), "fail": (0.05, 0.10)},
    "delta_e_p95": {"warn": (0.01, 0.02), "fail": (0.05, 0.10)},
    "flip_mean": {"warn": (0.001, 0.02), "fail": (0.005, 0.10)},
    "coverage_fp": {"warn": (0.0005, 0.05), "fail": (0.002, 0.25)},
    "coverage_fn": {"warn": (0.0005, 0.05), "fail": (0.002, 0.25)},
    "pinholes": {"warn": (1.0, 0.05), "fail": (5.0, 0.25)},
}
#: the resampling error (fixed samples, deterministic): relative changes; the absolute floor
#: keeps float32 rounding noise (~1e-8 of the data range, vs the scheme) from counting.
TOLERANCES.update({k: {"warn": (1e-6, 0.02), "fail": (1e-5, 0.10)}
                   for k in METRIC_KEYS if k.startswith("resample_")})

#: (better method, worse method, metrics): the paper's findings the code must reproduce.
ORDERINGS = (("catmull-rom/tricubic", "trilinear/trilinear", ("sobel_energy", "flicker")),)


@dataclass
class Row:
    scene: str
    label: str
    metric: str
    baseline: float | None
    current: float | None
    status: str
    note: str = ""

    @property
    def diff(self):
        if self.baseline is None or self.current is None:
            return None
        return self.current - self.baseline

    @property
    def rel(self):
        d = self.diff
        if d is None or self.baseline == 0:
            return None
        return d / abs(self.baseline)


@dataclass
class CheckResult:
    rows: list[Row] = field(default_factory=list)
    orderings: list[Row] = field(default_factory=list)

    @property
    def status(self) -> str:
        worst = max((LEVELS[r.status if r.status in LEVELS else "warn"]
                     for r in self.rows + self.orderings), default=0)
        return next(k for k, v in LEVELS.items() if v == worst)

    @property
    def exit_code(self) -> int:
        return LEVELS[self.status]

    def counts(self) -> dict:
        out = {}
        for r in self.rows + self.orderings:
            out[r.status] = out.get(r.status, 0) + 1
        return out


def _exceeds(d: float, b: float, tol: tuple[float, float]) -> bool:
    return abs(d) > tol[0] and abs(d) > tol[1] * abs(b)


def compare_metric(b, c, tol: dict) -> tuple[str, str]:
    """The status and a note for one metric (module docstring)."""
    if b is None and c is None:
        return "pass", ""
    if b is None or c is None:
        return "fail", "null in " + ("the baseline" if b is None else "this run")
    d = c - b
    if _exceeds(d, b, tol["fail"]):
        return ("fail", "worse") if d > 0 else ("warn", "improved")
    if _exceeds(d, b, tol["warn"]):
        return ("warn", "worse") if d > 0 else ("pass", "better")
    return "pass", ""


def validate_baseline(baseline) -> dict:
    """Check a baseline document's shape; raise :class:`reports.schema.SchemaError`."""
    if not isinstance(baseline, dict) or baseline.get("schema") != BASELINE_SCHEMA:
        raise SchemaError(f"baseline: expected a JSON object with schema "
                          f"{BASELINE_SCHEMA!r}")
    if baseline.get("baseline_version") != BASELINE_VERSION:
        raise SchemaError(f"baseline: expected baseline_version {BASELINE_VERSION}, got "
                          f"{baseline.get('baseline_version')!r}")
    if not isinstance(baseline.get("scenes"), list) or not baseline["scenes"]:
        raise SchemaError("baseline.scenes: expected a non-empty list of scene definitions")
    recs = baseline.get("records")
    if not isinstance(recs, list) or not recs:
        raise SchemaError("baseline.records: expected a non-empty list")
    for i, r in enumerate(recs):
        where = f"baseline.records[{i}]"
        if not isinstance(r, dict) or not isinstance(r.get("scene"), str) or \
                not isinstance(r.get("label"), str) or not isinstance(r.get("metrics"), dict):
            raise SchemaError(f"{where}: expected {{'scene', 'label', 'metrics'}}")
        for k, v in r["metrics"].items():
            if k not in METRIC_KEYS:
                raise SchemaError(f"{where}.metrics: unknown metric {k!r}")
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not math.isfinite(v)):
                raise SchemaError(f"{where}.metrics.{k}: expected a finite number or null, "
                                  f"got {v!r}")
    return baseline


def make_baseline(results: dict, scene_definitions: list[dict]) -> dict:
    """A baseline document from a validated run and the scene definitions it ran."""
    validate(results)
    return {"schema": BASELINE_SCHEMA, "baseline_version": BASELINE_VERSION,
            "generated": results["generated"], "code_version": results["code_version"],
            "isobench_version": results["isobench_version"],
            "environment": {k: results["environment"].get(k)
                            for k in ("python", "platform", "processor", "cpus", "packages")},
            "scenes": scene_definitions,
            "records": [{"scene": r["scene"], "label": r["label"], "metrics": r["metrics"]}
                        for r in results["records"]]}


def check_orderings(results: dict, orderings=ORDERINGS) -> list[Row]:
    """One row per (scene, ordering, metric) the run can test (module docstring)."""
    rows = []
    by = {(r["scene"], r["label"]): r for r in results["records"]}
    for sc in results["scenes"]:
        for better, worse, metrics in orderings:
            a, b = by.get((sc["name"], better)), by.get((sc["name"], worse))
            if a is None or b is None:
                continue
            for m in metrics:
                x, y = a["metrics"].get(m), b["metrics"].get(m)
                ok = x is not None and y is not None and x < y
                # baseline / current hold the worse / better method's value
                rows.append(Row(sc["name"], f"{better} < {worse}", m, y, x,
                                "pass" if ok else "fail",
                                "paper ordering" + ("" if ok else " violated")))
    return rows


def compare(results: dict, baseline: dict, tolerances=None, orderings=ORDERINGS
            ) -> CheckResult:
    """Compare a run (a validated results document) with a baseline (module docstring)."""
    validate(results)
    validate_baseline(baseline)
    tol = dict(TOLERANCES)
    tol.update(tolerances or {})
    out = CheckResult()
    cur = {(r["scene"], r["label"]): r for r in results["records"]}
    base_keys = set()
    for br in baseline["records"]:
        key = (br["scene"], br["label"])
        base_keys.add(key)
        cr = cur.get(key)
        if cr is None:
            out.rows.append(Row(*key, "*", None, None, "fail", "missing from this run"))
            continue
        for m, b in br["metrics"].items():
            status, note = compare_metric(b, cr["metrics"].get(m), tol[m])
            out.rows.append(Row(*key, m, b, cr["metrics"].get(m), status, note))
    for key in cur:
        if key not in base_keys:
            out.rows.append(Row(*key, "*", None, None, "warn", "new: not in the baseline"))
    out.orderings = check_orderings(results, orderings)
    return out


def _f(v) -> str:
    if v is None:
        return "-"
    return f"{v:.6g}"


def _table(cells) -> list[str]:
    widths = [max(len(str(c[i])) for c in cells) for i in range(len(cells[0]))]
    return ["  ".join(str(v).ljust(w) for v, w in zip(c, widths)).rstrip() for c in cells]


def format_table(check: CheckResult, all_rows: bool = False) -> str:
    """The comparisons that moved (every one with ``all_rows``), the paper's orderings, and a
    one-line summary."""
    rows = [r for r in check.rows if all_rows or r.status != "pass" or r.note]
    lines = []
    if rows:
        cells = [("status", "scene", "method", "metric", "baseline", "current", "diff", "rel",
                  "note")]
        for r in rows:
            rel = r.rel
            cells.append((r.status.upper(), r.scene, r.label, r.metric, _f(r.baseline),
                          _f(r.current), _f(r.diff),
                          "-" if rel is None else f"{100 * rel:+.1f}%", r.note))
        lines += _table(cells)
    if check.orderings:
        cells = [("status", "scene", "paper ordering", "metric", "better", "worse", "note")]
        for r in check.orderings:
            cells.append((r.status.upper(), r.scene, r.label, r.metric, _f(r.current),
                          _f(r.baseline), "" if r.status == "pass" else "violated"))
        lines += [""] if lines else []
        lines += _table(cells)
    counts = check.counts()
    lines.append(f"check: {len(check.rows)} metric comparisons, {len(check.orderings)} "
                 f"ordering tests; " + ", ".join(f"{counts.get(k, 0)} {k}" for k in LEVELS)
                 + f" -> {check.status.upper()}")
    return "\n".join(lines)
