"""Numerical stability at the extremes: root solvers, corner-case scenes, precision and Hardy's
conditioning, each measured against an independent reference (``isobench stress``).

LaMar, Hamann & Joy (1999) intersect each cell's cubic analytically (Section 5, Cardan's formula,
eqs. 5-6); the places where that is numerically delicate are double and triple roots (grazing
rays), a vanishing leading coefficient (locally quadratic data, DESIGN.md "Errata"), roots on
cell boundaries (an isovalue equal to grid values) and extreme value scales. This package measures
each of them. Every section is a function returning plain data (numbers, strings, lists, dicts),
written by :func:`run_stress` as one JSON document (:data:`SCHEMA_NAME`, version
:data:`SCHEMA_VERSION`) and shown by :mod:`reports.stability`.

Each section is a module with one job:

1. **Roots** (:func:`bench.stress.roots.cubic_suite`): the cubics of
   :func:`bench.stress.cubics.cubic_cases` solved by every root solver, against exact roots
   (mpmath and exact rational arithmetic).
2. **Scenes** (:func:`bench.stress.scenes.scene_suite`): the corner-case scenes of
   :func:`bench.stress.scenes.stress_scenes` (volumes: :mod:`bench.stress.fields`) rendered by
   every method and compared with the reference pixel by pixel; every crossing of a ray is
   enumerated where the isovalue equals grid values (:mod:`bench.stress.crossings`).
3. **Precision** (:func:`bench.stress.precision.precision_suite`): float32 against float64 T,
   and the float32 root solvers against the float64 ones, on phantoms.
4. **Hardy** (:func:`bench.stress.hardy.hardy_suite`): the multiquadric system's conditioning
   over decades of R^2.

:func:`summarise` decides what passes: one line per finding, each with its ``ok``.
"""

from __future__ import annotations

import time

from isobench.bench.stress.cubics import cubic_cases
from isobench.bench.stress.hardy import hardy_suite
from isobench.bench.stress.precision import precision_suite
from isobench.bench.stress.roots import cubic_suite
from isobench.bench.stress.scenes import scene_suite, stress_scenes
from isobench.reports.stability import SCHEMA_NAME

SCHEMA_VERSION = 1

SECTIONS = ("roots", "scenes", "precision", "hardy")


def run_stress(quick: bool = False, size: int | None = None, sections=SECTIONS,
               progress=None) -> dict:
    """The chosen sections (module docstring) as one JSON-ready document; a section not run is
    None. ``quick`` runs a reduced set (a quarter of the cubics, 8 scenes at 24 x 24, one
    phantom, 5 values of R^2); ``size`` overrides the image side of the scenes and of the
    precision section. NaN and infinities are left as floats (:func:`reports.schema.json_safe`
    turns them into null)."""
    import datetime

    unknown = [x for x in sections if x not in SECTIONS]
    if unknown:
        from isobench.methods.errors import InputError
        raise InputError(f"sections: unknown {', '.join(map(repr, unknown))}; expected any of "
                         f"{', '.join(SECTIONS)}")
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    timings = {}
    doc = {"roots": None, "scenes": None, "precision": None, "hardy": None}
    if "roots" in sections:
        say("roots: cubic cases against mpmath")
        t1 = time.perf_counter()
        doc["roots"] = cubic_suite(cubic_cases(quick))
        timings["roots_s"] = time.perf_counter() - t1
    if "scenes" in sections:
        say("scenes: corner cases against the reference")
        t1 = time.perf_counter()
        doc["scenes"] = scene_suite(stress_scenes(quick), size or (24 if quick else 48),
                                    ref_factor=2 if quick else 4)
        timings["scenes_s"] = time.perf_counter() - t1
    if "precision" in sections:
        say("precision: float32 against float64")
        t1 = time.perf_counter()
        doc["precision"] = precision_suite(("sphere",) if quick else ("sphere", "marschner-lobb"),
                                           size or (32 if quick else 96))
        timings["precision_s"] = time.perf_counter() - t1
    if "hardy" in sections:
        say("hardy: conditioning over R^2")
        t1 = time.perf_counter()
        doc["hardy"] = hardy_suite([1e-2, 1.0, 1e2, 1e4, 1e20] if quick else None,
                                   24 if quick else 32)
        timings["hardy_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    return {"schema": SCHEMA_NAME, "schema_version": SCHEMA_VERSION,
            "generated": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "quick": bool(quick), "sections": list(sections),
            "summary": summarise(doc["roots"], doc["scenes"], doc["hardy"]), **doc,
            "timings": timings}


def summarise(roots: dict | None, scenes: dict | None, hardy: dict | None) -> dict:
    """One line per finding: each solver's wrong cubics, each method's failed scenes, Hardy."""
    lines = []
    if roots:
        tol = roots["definitions"]["tol"]
        for name, s in roots["solvers"].items():
            text = (f"{s['wrong']} of {s['cases']} cubics wrong ({s['wrong_count']} wrong "
                    f"count, {s['inaccurate']} with root error > {tol:g}); max root error "
                    f"{s['max_error']:.3g}")
            if s["skipped"]:
                text += f"; {s['skipped']} outside float32's range"
            lines.append({"section": "roots", "item": name, "ok": s["wrong"] == 0,
                          "text": text})
    if scenes:
        for label, t in scenes["totals"].items():
            text = (f"{t['ok']} of {t['scenes']} scenes clean; NaN {t['nan']}, pinholes "
                    f"{t['pinholes']}, false hits {t['false_hits']}, cracks {t['cracks']}, "
                    f"double hits {t['double_hits']}")
            if "cardano" in label:
                text += f", disagreements with robust {t['solver_disagreements']}"
            if t["failed"]:
                text += f"; failed: {', '.join(t['failed'])}"
            lines.append({"section": "scenes", "item": label, "ok": t["ok"] == t["scenes"],
                          "text": text})
    if hardy:
        rows = [r for r in hardy["rows"] if r.get("cond") is not None]
        bad_warn = [r["r2"] for r in rows if r["should_warn"] != r["warned"]]
        not_finite = [r["r2"] for r in rows if not r["finite"]]
        singular = [r["r2"] for r in hardy["rows"] if r.get("error")]
        useless = [r["r2"] for r in rows if r["site_error"] > 1e-3]
        text = (f"R^2 from {min(r['r2'] for r in hardy['rows']):g} to "
                f"{max(r['r2'] for r in hardy['rows']):g}: condition number "
                f"{min(r['cond'] for r in rows):.3g} .. {max(r['cond'] for r in rows):.3g}; "
                f"warned where cond > {hardy['cond_warn']:g}: "
                f"{'yes' if not bad_warn else 'no, at ' + ', '.join(map(str, bad_warn))}; "
                f"T finite: {'yes' if not not_finite else 'no, at ' + str(not_finite)}; "
                f"T off S by > 1e-3 at its own vertices for R^2 = "
                f"{', '.join(f'{x:g}' for x in useless) or 'none'}; singular (rejected): "
                f"{', '.join(f'{x:g}' for x in singular) or 'none'}")
        lines.append({"section": "hardy", "item": "hardy", "ok": not bad_warn and not not_finite,
                      "text": text})
    return {"lines": lines, "ok": all(x["ok"] for x in lines)}
