"""The numerical-stability section of the report, from the plain data of ``isobench stress``.

``render_stability(doc)`` turns the stability document (``stability.json``: schema
``"isobench.stability"``, written by ``bench.stress.run_stress``; plain JSON data, a section
that was not run is null) into one self-contained HTML page: CSS inline, no script, no
network, no picture. ``render_stability(doc, standalone=False)`` gives the same content as one
``<section>`` element for embedding in another page. The template is
``reports/templates/stability.html`` (jinja2, autoescaped).

The page shows, in this order: the summary (one line per solver, per method and for Hardy,
with a pass / fail mark), the root solvers (the definitions of root error and of a wrong case,
a table per solver and precision, the wrong cases by family, the worst cases), the corner-case
scenes (a scenes x methods matrix of pass / fail, then every number per scene), precision
(float32 against float64 T, float32 against float64 solvers) and Hardy's conditioning over R^2.
Definitions are quoted from the document itself, so the page says what was measured.
"""

from __future__ import annotations

import math

from isobench.reports.schema import json_safe

SCHEMA_NAME = "isobench.stability"

SCENE_COLUMNS = (("hits", "hits", "d"), ("ref_hits", "ref", "d"), ("nan", "NaN", "d"),
                 ("pinholes", "pinholes", "d"), ("false_hits", "false hits", "d"),
                 ("fp", "FP", "d"), ("fn", "FN", "d"), ("depth_err_max", "depth max", "g"),
                 ("depth_err_p95", "depth p95", "g"), ("cracks", "cracks", "d"),
                 ("double_hits", "double hits", "d"),
                 ("solver_disagreements", "≠ robust", "d"))
PRECISION_COLUMNS = (("mask_diff", "hit flags differ", "d"), ("common", "common hits", "d"),
                     ("depth_diff_max", "depth max", "g"), ("depth_diff_p95", "depth p95", "g"),
                     ("normal_diff_deg_max", "normal max °", "g"),
                     ("lightness_diff_max", "L* max", "g"))


def fmt(v, kind: str = "g") -> str:
    """A table cell: '–' for null, integers as is, other numbers with 3 significant digits."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        if kind == "d" and v.is_integer():
            return str(int(v))
        return f"{v:.3g}"
    return str(v)


def _env():
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("isobench.reports", "templates"),
                             autoescape=jinja2.select_autoescape(["html"]),
                             trim_blocks=True, lstrip_blocks=True,
                             undefined=jinja2.StrictUndefined)
    env.filters["fmt"] = fmt
    return env


def check_document(doc) -> dict:
    """``doc`` as JSON-safe data, after checking that it is a stability document."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA_NAME:
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"stability document: expected schema {SCHEMA_NAME!r}, got {got!r}")
    return json_safe(doc)


def render_stability(doc: dict, standalone: bool = True) -> str:
    """The stability page (or, with ``standalone=False``, its ``<section>``) as HTML text."""
    doc = check_document(doc)
    scenes = doc.get("scenes") or {}
    labels = []
    for sc in scenes.get("scenes", []):
        for label in sc["methods"]:
            if label not in labels:
                labels.append(label)
    return _env().get_template("stability.html").render(
        doc=doc, standalone=standalone, labels=labels, scene_columns=SCENE_COLUMNS,
        precision_columns=PRECISION_COLUMNS)
