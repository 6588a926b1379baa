"""The report's section "adaptive degree": the TOL sweep and the degree shares, per scene.

Issue 13, item 2 (methods.casting.adaptive in isobench): the ``adaptive`` tracer traces a brick
of T trilinearly where trilinear is proven within TOL (relative to the data range) of tricubic
Catmull-Rom, tricubically elsewhere. From the records alone (plain data, :mod:`reports.schema`)
this section gives, per scene and TOL: the share of the walkable T cells at each degree
(``details.cells_trilinear`` / ``cells_tricubic``, summed over frames), the time per frame and
the time saved against ``catmull-rom/tricubic`` (the image TOL = 0 reproduces bit for bit),
and the error added against the same reference: Sobel artifact energy, flicker and mean depth
error, each minus its TOL = 0 value.

*Measurable.* A metric is *measurably* changed at a TOL when it differs from its TOL = 0 value
by more than :data:`MEASURABLE` (1 %) of that value; the section names the smallest such TOL
for Sobel energy and for flicker ("first measurable"), or says that none of the swept TOLs is.
The section appears only when the run has adaptive records.
"""

from __future__ import annotations

import math

#: the relative change of a metric, against TOL = 0, that counts as measurable
MEASURABLE = 0.01
ADDED = (("sobel_energy", "Sobel"), ("flicker", "flicker"), ("depth_err_mean", "depth"))
TRACER = "adaptive"
BASELINE = ("catmull-rom", "tricubic")


def _num(v):
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
        else None


def _share(details: dict):
    low, high = _num(details.get("cells_trilinear")), _num(details.get("cells_tricubic"))
    if low is None or high is None or low + high == 0:
        return None
    return low / (low + high)


def first_measurable(rows: list[dict], key: str):
    """The smallest TOL of ``rows`` (sorted by TOL, the first at TOL 0) whose ``key`` differs
    from the TOL = 0 value by more than :data:`MEASURABLE` of it; None if none does or the
    TOL = 0 value is missing."""
    if not rows or rows[0]["tol"] != 0:
        return None
    base = rows[0]["metrics"].get(key)
    if _num(base) is None:
        return None
    for r in rows[1:]:
        v = _num(r["metrics"].get(key))
        if v is not None and abs(v - base) > MEASURABLE * abs(base):
            return r["tol"]
    return None


def _scene_rows(records: list[dict]) -> list[dict]:
    records = [r for r in records if r["params"].get("gradient", "analytic") == "analytic"]
    ada = [r for r in records if r["trace"] == TRACER and r["kind"] == "raycast"
           and _num(r["params"].get("tol")) is not None]
    base = next((r for r in records if (r["resample"], r["trace"]) == BASELINE
                 and "matrix" in r["series"]), None)
    ada.sort(key=lambda r: r["params"]["tol"])
    zero = next((r for r in ada if r["params"]["tol"] == 0), None)
    t_base = _num(base["timings"].get("total_s")) if base else None
    rows = []
    for r in ada:
        t = _num(r["timings"].get("total_s"))
        added = {}
        for key, _ in ADDED:
            v, v0 = _num(r["metrics"].get(key)), _num(zero["metrics"].get(key)) if zero else None
            added[key] = None if v is None or v0 is None else v - v0
        rows.append({"label": r["label"], "tol": float(r["params"]["tol"]),
                     "resample": r["resample"], "share_trilinear": _share(r["details"]),
                     "total_ms": None if t is None else 1000.0 * t,
                     "trace_ms": _ms(r["timings"].get("trace_s")),
                     "bounds_ms": _ms(r["timings"].get("bounds_s")),
                     "saved": None if t is None or not t_base else 1.0 - t / t_base,
                     "metrics": {k: _num(r["metrics"].get(k)) for k, _ in ADDED},
                     "added": added, "pinholes": _num(r["metrics"].get("pinholes"))})
    return rows


def _ms(seconds):
    v = _num(seconds)
    return None if v is None else 1000.0 * v


def adaptive_section(results: dict) -> dict | None:
    """The section's template data: per scene with adaptive records ``{"name", "rows",
    "baseline_ms", "first": {metric: TOL or None}}``; None when no scene has any."""
    scenes = []
    for sc in results["scenes"]:
        records = [r for r in results["records"] if r["scene"] == sc["name"]]
        rows = _scene_rows(records)
        if not rows:
            continue
        base = next((r for r in records if (r["resample"], r["trace"]) == BASELINE
                     and "matrix" in r["series"]), None)
        scenes.append({"name": sc["name"], "rows": rows,
                       "baseline_ms": _ms(base["timings"].get("total_s")) if base else None,
                       "first": {k: first_measurable(rows, k) for k, _ in ADDED[:2]}})
    if not scenes:
        return None
    return {"scenes": scenes, "measurable": MEASURABLE, "added": ADDED}
