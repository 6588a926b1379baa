"""The regression check: a run's metrics against a committed baseline, idiff-style.

In the manner of OpenImageIO's ``idiff`` (a warn and a fail threshold; exit code 0 pass, 1
warn, 2 fail) applied to metrics instead of pixels. For every (scene, method, metric) of the
baseline, with ``b`` the baseline's value, ``c`` the current one and ``d = c - b``: a level
(warn, fail) is *exceeded* when ``|d| > abs_tol`` **and** ``|d| > rel_tol * |b|``, with the
tolerances of :data:`TOLERANCES` (per metric; they live in the code, not in the baseline, so a
baseline cannot loosen them). All metrics are lower-is-better, so

* ``fail``: worse than the baseline beyond the fail level, a metric that became null (or stopped
  being null), a baseline record or metric the run does not have, a record or metric of the
  run the baseline does not have, or fewer values compared than the baseline holds (the gate
  cannot be emptied: every value of the baseline is compared, or the check fails);
* ``warn``: worse beyond the warn level; *better* beyond the fail level (``improved``: update
  the baseline to lock the gain in);
* ``pass`` otherwise.

A baseline that claims results far better than the code gives therefore fails.

On top, the paper's orderings (:data:`ORDERINGS`; LaMar, Hamann & Joy 1999, Figs. 6-12:
tricubic resampling with tricubic tracing nearly removes trilinear resampling's stripes and
their rippling): in every scene whose truth is independent of the methods
(:func:`independent_truth`: the analytic field of a phantom, or finer data), the better method
must have strictly lower values of the listed metrics than the worse one, else the check fails.
Such a scene that lacks one of the two methods, or measures one of the metrics as null, fails
("cannot be tested"), and so does a baseline with no such scene. A scene whose reference is
built from one of the methods being ordered (``catmull-rom``: S's Catmull-Rom interpolant) is
never used for an ordering. Timings are not compared (they depend on the machine).

Every field of a baseline is honoured or rejected: ``scenes`` are re-run, ``records`` compared,
``schema`` / ``baseline_version`` checked, ``generated`` / ``code_version`` /
``isobench_version`` / ``environment`` printed as the check's provenance line; any other field
(``tolerances`` among them: they live in the code) is rejected with one line.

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

#: Scene ``reference`` kinds whose truth is independent of every method being ordered: the
#: phantom's analytic field, or finer data decimated to make S. Anything else (``catmull-rom``:
#: S's own interpolant; ``neutral``) is not, and no ordering is asserted on it.
INDEPENDENT_TRUTH = frozenset({"analytic", "decimated"})

#: The baseline's fields and what the check does with each (module docstring).
BASELINE_FIELDS = {"schema": "checked", "baseline_version": "checked", "scenes": "re-run",
                   "records": "compared", "generated": "printed", "code_version": "printed",
                   "isobench_version": "printed", "environment": "printed"}
RECORD_FIELDS = ("scene", "label", "metrics")


def independent_truth(reference) -> bool:
    """Whether a scene's ``reference`` (its kind, or the results' reference object with a
    ``kind``) is truth independent of the methods (:data:`INDEPENDENT_TRUTH`): only such scenes
    test the paper's orderings."""
    kind = reference.get("kind") if isinstance(reference, dict) else reference
    return kind in INDEPENDENT_TRUTH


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
    expected: int = 0            # values the baseline holds
    compared: int = 0            # values this check compared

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
    """Check a baseline document's shape; raise :class:`reports.schema.SchemaError`.

    Every field must be one of :data:`BASELINE_FIELDS`; every record holds exactly the
    fields :data:`RECORD_FIELDS` and every metric of :data:`reports.schema.METRIC_KEYS` (null
    where not measured), names a scene of ``scenes`` and a method of that scene, once; every
    (scene, method) of ``scenes`` has its record."""
    if not isinstance(baseline, dict) or baseline.get("schema") != BASELINE_SCHEMA:
        raise SchemaError(f"baseline: expected a JSON object with schema "
                          f"{BASELINE_SCHEMA!r}")
    for k in baseline:
        if k not in BASELINE_FIELDS:
            why = (" (tolerances live in the code, reports.check.TOLERANCES, so a baseline "
                   "cannot loosen them)" if k == "tolerances" else "")
            raise SchemaError(f"baseline.{k}: not a baseline field; expected only "
                              f"{', '.join(BASELINE_FIELDS)}{why}")
    if baseline.get("baseline_version") != BASELINE_VERSION:
        raise SchemaError(f"baseline: expected baseline_version {BASELINE_VERSION}, got "
                          f"{baseline.get('baseline_version')!r}")
    for k in ("generated", "code_version", "isobench_version"):
        if k in baseline and not isinstance(baseline[k], str):
            raise SchemaError(f"baseline.{k}: expected a string")
    if "environment" in baseline and not isinstance(baseline["environment"], dict):
        raise SchemaError("baseline.environment: expected an object")
    scenes = baseline.get("scenes")
    if not isinstance(scenes, list) or not scenes or \
            not all(isinstance(sc, dict) for sc in scenes):
        raise SchemaError("baseline.scenes: expected a non-empty list of scene definitions")
    recs = baseline.get("records")
    if not isinstance(recs, list) or not recs:
        raise SchemaError("baseline.records: expected a non-empty list")
    seen = set()
    for i, r in enumerate(recs):
        seen.add(_validate_record(r, f"baseline.records[{i}]", seen))
    _check_records_cover_scenes(scenes, seen)
    return baseline


def _validate_record(r, where: str, seen: set) -> tuple[str, str]:
    if not isinstance(r, dict) or not isinstance(r.get("scene"), str) or \
            not isinstance(r.get("label"), str) or not isinstance(r.get("metrics"), dict):
        raise SchemaError(f"{where}: expected {{'scene', 'label', 'metrics'}}")
    extra = sorted(set(r) - set(RECORD_FIELDS))
    if extra:
        raise SchemaError(f"{where}.{extra[0]}: not a record field; expected only "
                          f"{', '.join(RECORD_FIELDS)}")
    key = (r["scene"], r["label"])
    if key in seen:
        raise SchemaError(f"{where}: a second record of scene {key[0]!r}, method {key[1]!r}")
    for k, v in r["metrics"].items():
        if k not in METRIC_KEYS:
            raise SchemaError(f"{where}.metrics: unknown metric {k!r}")
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                              or not math.isfinite(v)):
            raise SchemaError(f"{where}.metrics.{k}: expected a finite number or null, "
                              f"got {v!r}")
    missing = [k for k in METRIC_KEYS if k not in r["metrics"]]
    if missing:
        raise SchemaError(f"{where}.metrics: missing {', '.join(missing)} (expected every "
                          f"metric, null where not measured)")
    return key


def _check_records_cover_scenes(scenes: list[dict], keys: set) -> None:
    """Every record names a baseline scene and one of its methods, and vice versa."""
    declared = set()
    names = set()
    for sc in scenes:
        name, methods = sc.get("name"), sc.get("methods")
        if not isinstance(name, str) or not isinstance(methods, list):
            continue            # the scene parser names what is wrong (scene_from_dict)
        names.add(name)
        declared.update((name, str(m)) for m in methods)
        external = sc.get("external") or {}          # [external] NAME = TEMPLATE
        if isinstance(external, dict):
            declared.update((name, f"external:{n}") for n in external)
    if not names:
        return
    for scene, label in sorted(keys - declared):
        what = "scene" if scene not in names else "method of scene"
        raise SchemaError(f"baseline.records: scene {scene!r}, method {label!r}: not a "
                          f"{what} of baseline.scenes")
    for scene, label in sorted(declared - keys):
        raise SchemaError(f"baseline.records: no record of scene {scene!r}, method "
                          f"{label!r} (in baseline.scenes)")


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
    """One row per (scene, ordering, metric) on every scene with independent truth (module
    docstring); a scene that cannot test an ordering, or a run with no such scene, gives a
    failing row."""
    rows = []
    by = {(r["scene"], r["label"]): r for r in results["records"]}
    truth = [sc for sc in results["scenes"] if independent_truth(sc.get("reference"))]
    for better, worse, metrics in orderings:
        label = f"{better} < {worse}"
        if not truth:
            rows.append(Row("*", label, "*", None, None, "fail",
                            "cannot be tested: no scene with independent truth (reference "
                            f"{' or '.join(sorted(INDEPENDENT_TRUTH))})"))
        for sc in truth:
            a, b = by.get((sc["name"], better)), by.get((sc["name"], worse))
            if a is None or b is None:
                lacking = [m for m, r in ((better, a), (worse, b)) if r is None]
                rows.append(Row(sc["name"], label, "*", None, None, "fail",
                                f"cannot be tested: the scene lacks {', '.join(lacking)}"))
                continue
            for m in metrics:
                x, y = a["metrics"].get(m), b["metrics"].get(m)
                if x is None or y is None:
                    rows.append(Row(sc["name"], label, m, y, x, "fail",
                                    "cannot be tested: null metric"))
                    continue
                ok = x < y
                # baseline / current hold the worse / better method's value
                rows.append(Row(sc["name"], label, m, y, x, "pass" if ok else "fail",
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
        out.expected += len(br["metrics"])
        cr = cur.get(key)
        if cr is None:
            out.rows.append(Row(*key, "*", None, None, "fail", "missing from this run"))
            continue
        for m, b in br["metrics"].items():
            if m not in cr["metrics"]:
                out.rows.append(Row(*key, m, b, None, "fail", "metric missing from this run"))
                continue
            status, note = compare_metric(b, cr["metrics"][m], tol[m])
            out.rows.append(Row(*key, m, b, cr["metrics"][m], status, note))
            out.compared += 1
        for m in cr["metrics"]:
            if m not in br["metrics"]:
                out.rows.append(Row(*key, m, None, cr["metrics"][m], "fail",
                                    "metric not in the baseline"))
    for key in cur:
        if key not in base_keys:
            out.rows.append(Row(*key, "*", None, None, "fail", "not in the baseline"))
    if out.compared < out.expected or out.expected == 0:
        out.rows.append(Row("*", "*", "*", out.expected, out.compared, "fail",
                            f"compared {out.compared} of the baseline's {out.expected} "
                            f"values"))
    out.orderings = check_orderings(results, orderings)
    return out


def provenance(baseline: dict, results: dict | None = None) -> str:
    """One line: the baseline's ``generated``, ``code_version``, ``isobench_version`` and
    ``environment`` (python, platform), against this run's where given."""
    env = baseline.get("environment") or {}
    b = {k: baseline.get(k, "?") for k in ("generated", "code_version", "isobench_version")}
    line = (f"baseline: generated {b['generated']}, code {b['code_version']}, isobench "
            f"{b['isobench_version']}, python {env.get('python', '?')} on "
            f"{env.get('platform', '?')}")
    if results is not None:
        same = results.get("code_version") == baseline.get("code_version")
        line += f"; this run: code {results.get('code_version')}" + \
            (" (same)" if same else " (differs)")
    return line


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
                          _f(r.baseline),
                          "" if r.status == "pass" else r.note.replace("paper ordering ", "")))
        lines += [""] if lines else []
        lines += _table(cells)
    counts = check.counts()
    lines.append(f"check: {check.compared} of {check.expected} baseline values compared, "
                 f"{len(check.orderings)} ordering tests; "
                 + ", ".join(f"{counts.get(k, 0)} {k}" for k in LEVELS)
                 + f" -> {check.status.upper()}")
    return "\n".join(lines)
