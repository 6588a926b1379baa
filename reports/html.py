"""The HTML report: one self-contained page (``index.html``) per run, from plain data.

``render_report(results, assets, out_dir)`` takes the results document (:mod:`reports.schema`,
validated here) and the pictures the runner wrote, and writes ``out_dir/index.html`` and its
charts (``out_dir/figures/*.svg``, :mod:`reports.figures`). The page opens from disk: no server,
no network, CSS and JavaScript inline, every picture a relative path. jinja2 templates live in
``reports/templates/``.

``assets`` is plain data (paths relative to ``out_dir``)::

    {"scenes": {SCENE: {
        "reference": {"reference": png, "reference_sobel": png, "reference_anim": gif},
        "methods": {LABEL: {"image": png, "sobel": png, "sobel_diff": png, "delta_e": png,
                            "anim": gif, "error": gif}},
        "scales": {"sobel" | "sobel_diff" | "delta_e" | "l_error":
                   {"cmap", "vmin", "vmax", "label"}}}}}

The page opens with the *verdict* (:mod:`reports.verdict`): per scene the most accurate method
per metric family (ties within 1 % named as such), the best value (accuracy per ms with its
timing spread), the fastest and the methods that failed, each name a link to its row of the
scene's metric table, and the trade chart across scenes (:func:`reports.figures.trade_figure`).
Every picture opens at its natural size on click (a lightbox, inline JavaScript); each card
flips to the reference's picture of the same view (A/B) and copies the command that reproduces
it (``scene["commands"]``); beside the grid, the window ``scene["crop"]`` of every method's
and the reference's pictures, magnified nearest-neighbour.

A scene or method missing from ``assets`` is shown without pictures. Per scene the page has: its
parameters, the speed / accuracy chart (times with min-max bars), a sortable metric table (with
``undominated``: on how many metrics the method is on the front as the measurements decide it,
and on how many more within the spread of the front, :func:`front_tiers`) and a stage-time table
(every time ``median (min–max)`` over frames and repeats), the matrix of pictures (resamplers x
tracers, beside the reference; the sweeps and the mesh competitor below) with a switch between
image, Sobel map, Sobel difference, CIEDE2000 heat map and the looping animations of the method
and of its L* error (with colour bars). Then the methods (descriptions and citations from
``results["catalog"]``), the metric definitions and the environment with the machine's load
during the run (``run.load``).

When the run has records of the direct path (resampler ``direct``), the page has a section
"rotation step: resampled against direct" (:mod:`reports.rotation`): per scene and interpolant,
the rotated path's accuracy and time at each T factor against the direct path's.

Where the run has records of the ``adaptive`` tracer, a section "adaptive degree" follows the
scenes (:mod:`reports.adaptive`: the TOL sweep and the degree shares).

When the output folder holds ``perf.json`` (``python -m isobench.bench.perf -o OUT/perf.json``, run
before or after ``isobench run -o OUT``; after it, run again to refresh the page) the page
also has a performance section (:mod:`reports.perf`): the benchmark's charts
(``figures/perf-*.svg``) and tables, its machine and which of the performance floors hold. A
``perf.json`` that cannot be used gives a visible note in its place, not an error.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from isobench.reports.adaptive import adaptive_section
from isobench.reports.figure_pool import FigurePool
from isobench.reports.figures import (
    METRIC_LABELS,
    ON_FRONT,
    WITHIN_SPREAD,
    _atomic_write,
    colorbar_figure,
    front_status,
    pareto_figure,
    prime_styles,
    resampling_figure,
    trade_figure,
)
from isobench.reports.perf import perf_section
from isobench.reports.rotation import rotation_section
from isobench.reports.schema import (
    METRIC_FIELDS,
    METRIC_KEYS,
    TIMING_FIELDS,
    records_by_scene,
    validate,
)
from isobench.reports.verdict import DEFINITIONS, scene_verdict

VIEWS = (("image", "Image", None, "reference"),
         ("sobel", "Sobel of L*", "sobel", "reference_sobel"),
         ("sobel_diff", "Sobel difference", "sobel_diff", "reference_sobel"),
         ("delta_e", "ΔE2000 map", "delta_e", "reference"),
         ("anim", "Animation", None, "reference_anim"),
         ("error", "Error animation", "l_error", "reference_anim"))
METRIC_SHORT = {"sobel_energy": "Sobel", "flicker": "flicker", "flicker_free": "flicker RF",
                "depth_err_mean": "depth", "depth_err_p95": "depth p95",
                "normal_err_deg_mean": "normal °", "delta_e_mean": "ΔE",
                "delta_e_p95": "ΔE p95", "flip_mean": "FLIP", "coverage_fp": "FP",
                "coverage_fn": "FN", "pinholes": "pinholes"}
METRIC_SHORT.update({f"resample_{key}_vs_{ref}": f"{'T−S' if ref == 'scheme' else 'T−truth'} {text}"
                     for ref in ("scheme", "truth")
                     for key, text in (("rms", "rms"), ("max", "max"), ("rms_rel", "rms rel"),
                                       ("max_rel", "max rel"), ("hit_rms_rel", "hits rel"),
                                       ("depth_shift_mean", "Δdepth"))})
STAGES = (("resample_s", "resample"), ("bounds_s", "bounds"), ("trace_s", "trace"),
          ("shade_s", "shade"), ("total_s", "total"))


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", str(text)).strip("_")


def fmt(v, digits: int = 4) -> str:
    """A number for a table cell: ``digits`` significant digits; '–' for null."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        if v == 0:
            return "0"
        return f"{v:.{digits}g}"
    return str(v)


def fmt_ms(v) -> str:
    """Milliseconds for a table cell: no exponent, about 3 significant digits."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def _cell(v, digits=4, best=False):
    return {"text": fmt(v, digits), "v": "" if v is None else v, "best": best}


def _ms(seconds):
    v = None if seconds is None else 1000.0 * seconds
    return {"text": fmt_ms(v), "v": "" if v is None else v, "best": False}


def _ms_spread(timings: dict, key: str) -> dict:
    """A timing cell ``median (min–max)`` in ms, sorted by the median."""
    cell = _ms(timings[key])
    sp = timings["spread"][key]
    cell["text"] += f" ({fmt_ms(1000.0 * sp['min'])}–{fmt_ms(1000.0 * sp['max'])})"
    cell["title"] = (f"median of {len(sp['samples'])} samples (frames × repeats); min–max "
                     "in brackets")
    return cell


def _s_spread(timings: dict, key: str) -> dict:
    """A one-off time in seconds, ``median (min–max)``."""
    sp = timings["spread"][key]
    cell = _cell(timings[key], 3)
    if sp["max"] > 0:
        cell["text"] += f" ({fmt(sp['min'], 3)}–{fmt(sp['max'], 3)})"
    cell["title"] = f"median of {len(sp['samples'])} builds; min–max in brackets"
    return cell


def front_tiers(records: list[dict], metric_keys) -> dict[str, dict[str, list[str]]]:
    """Label -> ``{"on": metrics, "within": metrics}``: the metrics (of ``metric_keys``) on
    which the method is on the front with its spread, and those on which it is within the
    spread of the front (:func:`reports.figures.front_status`)."""
    out = {r["label"]: {ON_FRONT: [], WITHIN_SPREAD: []} for r in records}
    for k in metric_keys:
        pts = [(r["timings"]["total_s"], r["timings"]["spread"]["total_s"]["min"],
                r["timings"]["spread"]["total_s"]["max"], r["metrics"][k], r)
               for r in records]
        status = front_status(pts)
        for r in records:
            tier = status.get(id(r)) if r["metrics"][k] is not None else None
            if tier in (ON_FRONT, WITHIN_SPREAD):
                out[r["label"]][tier].append(k)
    return out


def undominated(records: list[dict], metric_keys) -> dict[str, list[str]]:
    """Label -> the metrics (of ``metric_keys``) on which the method is on the front as the
    measurements decide it (:func:`reports.figures.front_status`: more accurate than, or
    faster beyond the timing spread than, every other method)."""
    return {label: t[ON_FRONT] for label, t in front_tiers(records, metric_keys).items()}


LOAD_LABELS = (("loadavg_start", "load average at the start (1, 5, 15 min)"),
               ("loadavg_end", "load average at the end (1, 5, 15 min)"),
               ("cpus", "CPUs of the machine"), ("cpu_affinity", "CPUs the run may use"),
               ("cpu_per_wall", "CPU time / wall time of the run (busy cores)"))


def _load_rows(run: dict) -> list[tuple[str, str]]:
    """The environment block's rows of the run's load (:data:`reports.schema.LOAD_FIELDS`)."""
    load = run.get("load") or {}
    rows = []
    for k, label in LOAD_LABELS:
        v = load.get(k)
        if isinstance(v, list):
            v = ", ".join(fmt(x, 3) for x in v)
        rows.append((label, fmt(v, 3)))
    return rows


def _env_rows(env: dict) -> list[tuple[str, str]]:
    rows = []
    for k, v in env.items():
        if k == "packages":
            continue
        if isinstance(v, list):
            v = ", ".join(map(str, v))
        rows.append((k, fmt(v)))
    return rows


def _matrix(records: list[dict]):
    """Resamplers x tracers of the main matrix (analytic normals), and the other records (a
    row shaded with another gradient estimator, ``params.gradient``, is one of them)."""
    main = [r for r in records if "matrix" in r["series"] and r["kind"] == "raycast"
            and r["params"].get("gradient", "analytic") == "analytic"]
    resamplers = list(dict.fromkeys(r["resample"] for r in main))
    tracers = list(dict.fromkeys(r["trace"] for r in main))
    cell = {(r["resample"], r["trace"]): r for r in main}
    rows = [(rs, [cell.get((rs, tr)) for tr in tracers]) for rs in resamplers]
    extras = [r for r in records if r not in main]
    return tracers, rows, extras


def _short_list(keys) -> str:
    return ", ".join(METRIC_SHORT.get(k, k) for k in keys) or "none"


def _pareto_job(pool: FigurePool, scene: dict, records: list[dict], out_dir: Path):
    """The scene's speed / accuracy chart, submitted to ``pool`` (None without records)."""
    if not records:
        return None
    path = out_dir / "figures" / f"pareto-{slug(scene['name'])}.svg"
    return pool.submit(pareto_figure, records, path,
                       title=f"{scene['name']}: time per frame against error")


def _relative(job, out_dir: Path) -> str | None:
    """The path a submitted chart wrote (waiting for it), relative to ``out_dir``."""
    path = None if job is None else job.result()
    return Path(path).relative_to(out_dir).as_posix() if path else None


def _scene_context(scene: dict, records: list[dict], assets: dict, out_dir: Path,
                   pareto_job=None) -> dict:
    name = scene["name"]
    s = slug(name)
    a = (assets or {}).get("scenes", {}).get(name, {})
    fig_dir = out_dir / "figures"
    resampling = resampling_figure(records, fig_dir / f"resampling-{s}.svg",
                                   title=f"{name}: the resampling error against the T factor")
    scales = a.get("scales", {})
    bars = {}
    for key, scale in scales.items():
        bars[key] = Path(colorbar_figure(scale, fig_dir / f"colorbar-{s}-{slug(key)}.svg")
                         ).relative_to(out_dir).as_posix()
    metric_cols = [k for k in METRIC_KEYS if k in scene["metrics"]]
    best = {}
    for k in metric_cols:
        vals = [r["metrics"][k] for r in records if r["metrics"][k] is not None]
        best[k] = min(vals) if vals else None
    tiers = front_tiers(records, metric_cols)
    commands = scene.get("commands") or {}
    rows = []
    for r in records:
        rows.append({"label": r["label"], "series": ", ".join(r["series"]),
                     "anchor": row_anchor(s, r["label"]),
                     "command": commands.get(r["label"], ""),
                     "own": bool(r["judged_by_own_interpolant"]),
                     "kind": r["kind"], "front": len(tiers[r["label"]][ON_FRONT]),
                     "front_metrics": _short_list(tiers[r["label"]][ON_FRONT]),
                     "within": len(tiers[r["label"]][WITHIN_SPREAD]),
                     "within_metrics": _short_list(tiers[r["label"]][WITHIN_SPREAD]),
                     "metrics": [_cell(r["metrics"][k], best=(r["metrics"][k] is not None
                                                               and r["metrics"][k] == best[k]))
                                 for k in metric_cols],
                     "ms": _ms_spread(r["timings"], "total_s"),
                     "stages": [_ms_spread(r["timings"], k) for k, _ in STAGES],
                     "build": _s_spread(r["timings"], "build_s"),
                     "mem": _cell(r["timings"]["peak_mem_mb"], 3),
                     "repeats": r["timings"]["repeats"],
                     "load": _cell(r["timings"]["loadavg"], 3)})
    method_assets = a.get("methods", {})

    def card(r):
        if r is None:
            return None
        total = r["timings"]["total_s"]
        return {"label": r["label"], "assets": method_assets.get(r["label"], {}),
                "anchor": f"card-{s}-{slug(r['label'])}", "own": bool(
                    r["judged_by_own_interpolant"]), "command": commands.get(r["label"], ""),
                "sub": (f"Sobel {fmt(r['metrics']['sobel_energy'], 3)} · flicker "
                        f"{fmt(r['metrics']['flicker'], 3)} · "
                        f"{fmt_ms(None if total is None else 1000 * total)} ms")}

    tracers, mrows, extras = _matrix(records)
    cam = scene["camera"]
    ref_stats = scene["reference_stats"]
    ref = scene["reference"]
    params = [("volume", f"{scene['volume_name']} ({scene['volume']})"),
              ("S shape (z, y, x)", " × ".join(map(str, scene["shape"]))),
              ("spacing (dz, dy, dx)", ", ".join(fmt(x) for x in scene["spacing"])),
              ("isovalue", fmt(scene["iso"]) if not scene.get("invert") else
               f"{fmt(-scene['iso'])}, inverted: the solid is {{f < {fmt(-scene['iso'])}}} "
               f"(S and the isovalue negated: {fmt(scene['iso'])})"),
              ("image", f"{scene['size'][0]} × {scene['size'][1]} px"),
              ("camera", f"rotate {', '.join(fmt(x) for x in cam['rotate'])}°, "
                         f"{cam['frames']} frames of {fmt(cam['step'])}° about {cam['axis']}, "
                         f"zoom {fmt(cam['zoom'])}"),
              ("T factor", fmt(scene["factor"])),
              ("reference", f"{ref['built_from']}; {ref['interpolant']}; marching cubes at "
                            f"{scene['ref_factor']}× S ({fmt(ref_stats['triangles'])} "
                            f"triangles, built in {fmt(ref_stats['build_s'], 3)} s), "
                            "traced with Embree")]
    if ref["shares_interpolant_with"]:
        params.append(("judged by its own interpolant",
                       ", ".join(ref["shares_interpolant_with"])))
    return {"name": name, "slug": s, "description": scene["description"], "params": params,
            "reference_words": f"Reference: {ref['built_from']}.",
            "pareto": _relative(pareto_job, out_dir),
            "resampling": Path(resampling).relative_to(out_dir).as_posix() if resampling
            else None,
            "metric_cols": [(k, METRIC_SHORT.get(k, k), METRIC_FIELDS[k]) for k in metric_cols],
            "rows": rows, "stages": STAGES, "tracers": tracers,
            "matrix": [(rs, [card(r) for r in cells]) for rs, cells in mrows],
            "extras": [card(r) for r in extras], "reference": a.get("reference", {}),
            "bars": bars, "n_records": len(records),
            "verdict": verdict_rows(s, scene_verdict(records, metric_cols)),
            "crops": _crops(scene, a, records)}


def row_anchor(scene_slug: str, label: str) -> str:
    """The id of a method's row in its scene's metric table (the verdict links to it)."""
    return f"row-{scene_slug}-{slug(label)}"


VERDICT_CLAIMS = (("value", "best value", "best value"), ("fastest", "fastest", "fastest"))


def verdict_rows(scene_slug: str, verdict: dict) -> list[dict]:
    """The verdict table's rows (:mod:`reports.verdict`): ``{"claim", "title", "who": [{"label",
    "own", "href"}], "tie", "text", "detail"}``; ``who`` empty where nobody has the claim."""
    def who(items):
        return [{"label": w["label"], "own": w["own"], "why": w.get("why", ""),
                 "href": "#" + row_anchor(scene_slug, w["label"])} for w in items]

    def row(claim, title, cell):
        if cell is None:
            return {"claim": claim, "title": title, "who": [], "tie": False,
                    "text": "not measured", "detail": ""}
        return {"claim": claim, "title": title, "who": who(cell["winners"]),
                "tie": cell["tie"], "text": cell["text"], "detail": cell["title"]}

    rows = [row(f"most accurate: {fam}", DEFINITIONS["most accurate"], cell)
            for fam, cell in verdict["families"]]
    rows += [row(claim, DEFINITIONS[key], verdict[name]) for name, claim, key in VERDICT_CLAIMS]
    failed = verdict["failed"]
    rows.append({"claim": "failed", "title": DEFINITIONS["failed"], "who": who(failed),
                 "tie": False, "text": "" if failed else "none", "detail": ""})
    return rows


CROP_VIEW_PX = 128


def _crops(scene: dict, a: dict, records: list[dict]) -> dict | None:
    """The zoom strip of a scene: the window ``scene["crop"]`` of the reference's and every
    method's pictures, magnified (nearest neighbour) to :data:`CROP_VIEW_PX`."""
    crop = scene.get("crop")
    if not crop or not a:
        return None
    row, col, side = crop
    k = CROP_VIEW_PX / side
    w, h = scene["size"]
    style = (f"left:{-col * k:g}px;top:{-row * k:g}px;width:{w * k:g}px;"
             f"height:{h * k:g}px")
    ref = a.get("reference", {})
    items = [{"label": "reference", "assets": {key: ref.get(refkey)
                                               for key, _, _, refkey in VIEWS}}]
    items += [{"label": r["label"], "assets": a.get("methods", {}).get(r["label"], {})}
              for r in records if r["label"] in a.get("methods", {})]
    return {"row": row, "col": col, "side": side, "style": style, "cells": items,
            "px": CROP_VIEW_PX}


def _history_job(pool: FigurePool, series: dict | None, out_dir: Path):
    """The history chart, submitted to ``pool`` (None without a history)."""
    if not series:
        return None
    from isobench.reports.history import history_figure
    return pool.submit(history_figure, series, out_dir / "figures" / "history.svg")


def _history_section(series: dict | None, out_dir: Path, job) -> dict | None:
    """The history section's data: its chart (``job``, :func:`_history_job`) and the steps
    beyond the recorded spread."""
    if not series:
        return None
    from isobench.reports.history import history_steps
    runs = {p["run_id"] for pts in series.values() for p in pts}
    return {"figure": _relative(job, out_dir), "runs": len(runs),
            "steps": history_steps(series)}


def render_report(results: dict, assets: dict, out_dir, history: dict | None = None,
                  on_stage=None) -> Path:
    """Write ``out_dir/index.html`` (and ``out_dir/figures/``) for ``results`` and the
    pictures in ``assets`` (module docstring); returns the page's path. ``history``: the
    results history's series (:mod:`reports.history`), shown in a section of their own.
    ``on_stage(text)`` is told each stage in words before it runs (the command line's
    progress: the charts take seconds)."""
    import jinja2

    say = on_stage or (lambda text: None)

    validate(results)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = jinja2.Environment(loader=jinja2.PackageLoader("isobench.reports", "templates"),
                             autoescape=jinja2.select_autoescape(["html"]),
                             trim_blocks=True, lstrip_blocks=True,
                             undefined=jinja2.StrictUndefined)
    by_scene = records_by_scene(results)
    prime_styles(results["records"])
    with FigurePool() as pool:     # the helper draws the fronts and the history chart while
        jobs = [_pareto_job(pool, sc, by_scene.get(sc["name"], []), out_dir)   # this process
                for sc in results["scenes"]]                                    # the rest
        history_job = _history_job(pool, history, out_dir)
        scenes = []
        for k, (sc, job) in enumerate(zip(results["scenes"], jobs)):
            say(f"the charts and tables of {sc['name']} (scene {k + 1}/"
                f"{len(results['scenes'])}: speed-error fronts, figures)")
            scenes.append(_scene_context(sc, by_scene.get(sc["name"], []), assets, out_dir,
                                         job))
        if history:
            say("the history chart")
        say("the trade chart across scenes and the page index.html")
        trade = trade_figure([by_scene.get(sc["name"], []) for sc in results["scenes"]],
                             out_dir / "figures" / "trade.svg")
        hist = _history_section(history, out_dir, history_job)
    cat = results["catalog"]
    env_ = results["environment"]
    run = results["run"]
    perf = perf_section(out_dir, env_)
    rotation = rotation_section([(sc["name"], by_scene.get(sc["name"], []))
                                 for sc in results["scenes"]], out_dir)
    html = env.get_template("report.html").render(
        results=results, scenes=scenes, views=VIEWS, catalog=cat, paper=results["paper"],
        env_rows=_env_rows(env_), load_rows=_load_rows(run),
        packages=sorted((env_.get("packages") or {}).items()),
        metric_defs=[(k, METRIC_LABELS.get(k, k), v) for k, v in METRIC_FIELDS.items()],
        timing_defs=list(TIMING_FIELDS.items()), run=run, fmt=fmt,
        n_records=len(results["records"]), perf=perf, history=hist, rotation=rotation,
        adaptive=adaptive_section(results),
        verdict_defs=list(DEFINITIONS.items()),
        trade=Path(trade).relative_to(out_dir).as_posix() if trade else None)
    path = out_dir / "index.html"
    _atomic_write(path, html.encode("utf-8"))
    return path
