"""The report's verdict: per scene, who is most accurate, who gives the best value, who is
fastest and who failed, from plain records (:mod:`reports.schema`).

Definitions (also in the report's glossary, :data:`DEFINITIONS`):

* *Accuracy on a set of metrics* of a method: the geometric mean over those metrics of
  ``(best + eps) / (value + eps)``, ``best`` the scene's lowest value of the metric and ``eps``
  ``1e-9`` times the largest; 1 for a method that is best on every one, smaller otherwise.
  Metrics a method has no value for are left out of its mean.
* *Most accurate* per metric family (:data:`FAMILIES`): the method of the highest accuracy on
  the family's metrics (coverage counts as ``coverage_fp + coverage_fn``). Every method within
  :data:`TIE` (1 %) of the highest is named with it and the cell says "tie".
* *Best value*: accuracy on :data:`VALUE_METRICS` per millisecond of the median time per frame;
  the spread is the same ratio at the slowest and at the fastest time sample. Methods whose
  spread overlaps the winner's are named with it as a tie.
* *Fastest*: the lowest median time per frame; methods whose min-max time range overlaps the
  fastest's are named with it as a tie.
* *Failed*: interior pinholes in more than :data:`PINHOLE_FAIL` of the reference's hit pixels
  (``pinholes / details.pixels_reference``; any pinhole where the record has no pixel count),
  or ``coverage_fp`` or ``coverage_fn`` above :data:`COVERAGE_FAIL`. (A bare "pinholes > 0"
  fails every method of an aliased phantom, which says nothing.)

A method judged by its own interpolant (``judged_by_own_interpolant``) keeps that tag in every cell
that names it.
"""

from __future__ import annotations

import math

TIE = 0.01
COVERAGE_FAIL = 0.01
PINHOLE_FAIL = 0.001
FAMILIES = (("geometry", ("depth_err_mean", "normal_err_deg_mean", "coverage")),
            ("shading / colour", ("sobel_energy", "delta_e_mean", "flip_mean")),
            ("temporal", ("flicker", "flicker_free")))
VALUE_METRICS = ("sobel_energy", "flicker", "depth_err_mean", "normal_err_deg_mean",
                 "delta_e_mean", "flip_mean")
DEFINITIONS = {
    "accuracy": "geometric mean over the metrics of (best + eps) / (value + eps), best the "
                "scene's lowest value, eps = 1e-9 × the largest: 1 when best on all",
    "most accurate": "highest accuracy on the family's metrics (coverage = FP + FN); methods "
                     f"within {TIE:.0%} of it are a tie",
    "best value": "accuracy on Sobel, flicker, depth, normal, ΔE and FLIP per millisecond of "
                  "the median time per frame; the range is the same ratio at the slowest and "
                  "the fastest time sample; overlapping ranges are a tie",
    "fastest": "lowest median time per frame; overlapping min–max ranges are a tie",
    "failed": f"pinholes in more than {PINHOLE_FAIL:.1%} of the reference's hit pixels, or "
              f"coverage FP or FN above {COVERAGE_FAIL:g} ({COVERAGE_FAIL:.0%} of the pixels)",
}


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def metric_value(rec: dict, key: str):
    """A record's value of ``key``; ``coverage`` is ``coverage_fp + coverage_fn``."""
    m = rec["metrics"]
    if key == "coverage":
        fp, fn = m.get("coverage_fp"), m.get("coverage_fn")
        return fp + fn if _finite(fp) and _finite(fn) else None
    v = m.get(key)
    return v if _finite(v) else None


def accuracy(records: list[dict], keys) -> dict[str, float | None]:
    """Label -> accuracy on ``keys`` (module docstring); None where it has none of them."""
    scores: dict[str, list[float]] = {r["label"]: [] for r in records}
    for k in keys:
        vals = {r["label"]: metric_value(r, k) for r in records}
        have = [v for v in vals.values() if v is not None]
        if not have:
            continue
        best, eps = min(have), 1e-9 * max(abs(v) for v in have) or 1e-300
        for label, v in vals.items():
            if v is not None:
                scores[label].append(math.log((best + eps) / (v + eps)))
    return {lab: math.exp(sum(s) / len(s)) if s else None for lab, s in scores.items()}


def _who(rec: dict) -> dict:
    return {"label": rec["label"], "own": bool(rec["judged_by_own_interpolant"])}


def _cell(winners: list[dict], text: str, title: str) -> dict:
    return {"winners": [_who(r) for r in winners], "tie": len(winners) > 1, "text": text,
            "title": title}


def most_accurate(records: list[dict], keys) -> dict | None:
    """The family cell: the most accurate method(s) on ``keys`` (ties within :data:`TIE`)."""
    acc = {k: v for k, v in accuracy(records, keys).items() if v is not None}
    if not acc:
        return None
    top = max(acc.values())
    winners = [r for r in records if r["label"] in acc and acc[r["label"]] >= top * (1 - TIE)]
    winners.sort(key=lambda r: -acc[r["label"]])
    return _cell(winners, f"accuracy {top:.3g}",
                 "; ".join(f"{r['label']}: {acc[r['label']]:.4g}" for r in winners))


def _times(rec: dict):
    t = rec["timings"]
    sp = (t.get("spread") or {}).get("total_s") or {}
    med, lo, hi = t.get("total_s"), sp.get("min"), sp.get("max")
    if not all(_finite(v) and v > 0 for v in (med, lo, hi)):
        return None
    return 1000.0 * med, 1000.0 * lo, 1000.0 * hi


def best_value(records: list[dict]) -> dict | None:
    """The best-value cell: the highest accuracy per ms, with its range over the timing
    spread; methods whose range overlaps the winner's are a tie."""
    acc = accuracy(records, VALUE_METRICS)
    vals = {}
    for r in records:
        t = _times(r)
        if t is not None and acc[r["label"]] is not None:
            a = acc[r["label"]]
            vals[r["label"]] = (a / t[0], a / t[2], a / t[1])     # median, low, high
    if not vals:
        return None
    top = max(vals, key=lambda lab: vals[lab][0])
    lo = vals[top][1]
    winners = [r for r in records if r["label"] in vals and vals[r["label"]][2] >= lo]
    winners.sort(key=lambda r: -vals[r["label"]][0])
    v = vals[top]
    return _cell(winners, f"{v[0]:.3g} /ms ({v[1]:.3g}–{v[2]:.3g})",
                 "; ".join(f"{r['label']}: {vals[r['label']][0]:.4g} /ms "
                           f"({vals[r['label']][1]:.3g}–{vals[r['label']][2]:.3g})"
                           for r in winners))


def fastest(records: list[dict]) -> dict | None:
    """The fastest cell: the lowest median time; overlapping min-max ranges are a tie."""
    times = {r["label"]: _times(r) for r in records if _times(r) is not None}
    if not times:
        return None
    top = min(times, key=lambda lab: times[lab][0])
    hi = times[top][2]
    winners = [r for r in records if r["label"] in times and times[r["label"]][1] <= hi]
    winners.sort(key=lambda r: times[r["label"]][0])
    t = times[top]
    return _cell(winners, f"{t[0]:.3g} ms ({t[1]:.3g}–{t[2]:.3g})",
                 "; ".join(f"{r['label']}: {times[r['label']][0]:.4g} ms" for r in winners))


def failures(records: list[dict]) -> list[dict]:
    """The methods that failed (module docstring), each with its reasons."""
    out = []
    for r in records:
        why = []
        pin = metric_value(r, "pinholes")
        ref_px = (r.get("details") or {}).get("pixels_reference")
        limit = PINHOLE_FAIL * ref_px if ref_px else 0.0
        if pin is not None and pin > limit:
            why.append(f"{pin:g} pinholes" + (f" ({pin / ref_px:.2%} of the reference's "
                                              f"pixels)" if ref_px else ""))
        for k, name in (("coverage_fp", "coverage FP"), ("coverage_fn", "coverage FN")):
            v = metric_value(r, k)
            if v is not None and v > COVERAGE_FAIL:
                why.append(f"{name} {v:.3g}")
        if why:
            out.append({**_who(r), "why": ", ".join(why)})
    return out


def scene_verdict(records: list[dict], metric_keys) -> dict:
    """The verdict of one scene's ``records`` on the metrics it reports (``metric_keys``):
    ``{"families": [(family, cell or None)], "value", "fastest", "failed"}``."""
    present = set(metric_keys)
    fams = []
    for name, keys in FAMILIES:
        keys = [k for k in keys if (k in present) or (k == "coverage" and
                                                     {"coverage_fp", "coverage_fn"} <= present)]
        fams.append((name, most_accurate(records, keys) if keys else None))
    return {"families": fams, "value": best_value(records), "fastest": fastest(records),
            "failed": failures(records)}
