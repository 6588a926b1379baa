"""The results schema: what ``isobench run`` writes to ``results.json`` and what ``reports/`` reads.

This module is the one thing :mod:`reports` shares with the rest of isobench (DESIGN.md, "The
house"): the runner (:mod:`bench.study.matrix`) produces a document of this shape, the HTML report
(:mod:`reports.html`) and the regression check (:mod:`reports.check`) consume it. Everything in
it is plain JSON: numbers, strings, booleans, lists, objects and ``null``. A number that could
not be measured (NaN, e.g. a metric over an empty pixel set) is written as ``null``, never as
``NaN`` (which is not JSON).

Version :data:`SCHEMA_VERSION` (an integer, bumped on any incompatible change). The top level:

===================  =============================================================================
field                meaning
===================  =============================================================================
``schema``           the constant ``"isobench.results"``
``schema_version``   :data:`SCHEMA_VERSION`
``generated``        when the document was written, ISO 8601 UTC (``2024-05-01T12:00:00Z``)
``isobench_version`` the package version
``code_version``     a hash of the source files that determine the results (the cache key's
                     code part; two runs with the same code_version ran the same code)
``paper``            the paper the benchmark implements: ``{"citation", "title"}``
``environment``      :data:`ENVIRONMENT_FIELDS`: machine, CPU, threads and package versions
``run``              how the run went (not part of any result): ``{"wall_s"`` (seconds from
                     the start to the results, before the report), ``"tasks"`` (tasks
                     executed), ``"cached_records"``, ``"computed_records"``, ``"executor"``,
                     ``"command"``, ``"cache"`` (the cache folder or null), ``"load"``
                     (:data:`LOAD_FIELDS`)``}``
``scenes``           list of scene objects (:data:`SCENE_FIELDS`), in run order
``catalog``          the methods' descriptions and citations: ``{"resamplers": {name: entry},
                     "tracers": {name: entry}, "competitors": {name: entry}}`` with
                     ``entry = {"description", "citation"}`` (and optional ``"params"``)
``records``          list of record objects (:data:`RECORD_FIELDS`), one per (scene, method)
===================  =============================================================================

A *method* is a resampler and a tracer with their parameters, named by its ``label``:
``"RESAMPLE/TRACE"`` plus ``@key=value,...`` for parameters that differ from the scene's defaults
(e.g. ``"catmull-rom/tricubic@factor=3"``, ``"hardy/tricubic@r2=2"``). The competitor *mesh*
method, the plain pipeline a user writes (scikit-image's marching cubes of S, or of S upsampled
F times with Catmull-Rom, with its own normals and no caps at S's faces, traced with Embree), is
``"marching-cubes/embree@factor=F"``. A
label is unique within its scene, so (scene, label) identifies a record; (scene, resample,
trace) does too for the main matrix (``"matrix" in series``).

All metrics are "lower is better". Timings are in seconds unless stated: every timed stage is
measured over repeats (every frame rendered ``timings.repeats`` times) and reported as the
median of its samples, with the min, max and the samples themselves in ``timings.spread``
(:data:`SPREAD_FIELDS`). The run records the machine's load (``run.load``,
:data:`LOAD_FIELDS`), since a timing is only as good as the machine was quiet.
"""

from __future__ import annotations

import math
import re
import statistics

SCHEMA_NAME = "isobench.results"
SCHEMA_VERSION = 2

#: The metric keys of every record, with their definitions: the one definition of the key list
#: (``bench/study/scoring.py`` imports it).
METRIC_FIELDS: dict[str, str] = {
    "sobel_energy": "mean over the common hits eroded by 2 px of (Sobel(L*_method) - "
                    "Sobel(L*_ref))^2, pooled over frames; (L* per pixel)^2; paper Fig. 6c/d",
    "flicker": "mean |e_{t+1} - e_t|, e_t = L*_method - L*_ref of frame t, over pixels hit by "
               "both in both frames; L* units; null for a single frame",
    "flicker_free": "reference-free, motion- and lighting-compensated flicker: each surface "
                    "point of frame t reprojected into frame t+1 (depth buffer, known camera; "
                    "only points visible in both), mean angle between its object-space normals "
                    "in the two frames; degrees; null for a single frame",
    "depth_err_mean": "mean |d - d_ref| over common hits, S voxel units",
    "depth_err_p95": "95th percentile of |d - d_ref| over common hits, S voxel units",
    "normal_err_deg_mean": "mean angle between the method's and the reference's normals over "
                           "common hits, degrees",
    "delta_e_mean": "mean CIEDE2000 over pixels hit by either",
    "delta_e_p95": "95th percentile of CIEDE2000 over pixels hit by either",
    "flip_mean": "mean LDR-FLIP (Andersson et al. 2020) over pixels hit by either, 0..1",
    "coverage_fp": "false-positive hit rate |M & ~R| / |~R|",
    "coverage_fn": "false-negative hit rate |~M & R| / |R|",
    "pinholes": "interior pinholes (reference hits the pixel and its 8 neighbours, the method "
                "misses it), summed over frames",
}


def _resampling_fields() -> dict[str, str]:
    """The resampling error's keys (paper Sec. 8; metrics/resampling_error.py): the tracer's
    field (T's interpolant) against S's own interpolant of the resampler's scheme (_vs_scheme)
    and against the reference's field (_vs_truth); null for the mesh competitor (no T)."""
    against = {"scheme": "S's own interpolant of the resampler's scheme",
               "truth": "the reference's field (the analytic field, or the scene's reference)"}
    out = {}
    for ref, what in against.items():
        out.update({
            f"resample_rms_vs_{ref}": f"RMS of T - {what} at the vertices of the T cells "
                                      "holding the hits (up to 20000 per frame, fixed seed) "
                                      "at least 1 S voxel inside S's box, pooled over frames; "
                                      "data units",
            f"resample_max_vs_{ref}": f"max |T - {what}| at the same T vertices; data units",
            f"resample_rms_rel_vs_{ref}": f"resample_rms_vs_{ref} / (max S - min S)",
            f"resample_max_rel_vs_{ref}": f"resample_max_vs_{ref} / (max S - min S)",
            f"resample_hit_rms_rel_vs_{ref}": f"RMS of the tracer's field - {what} at the "
                                              "render's hit points at least 1 S voxel inside "
                                              "S's box, / (max S - min S)",
            f"resample_depth_shift_mean_vs_{ref}": "mean distance along the ray from the hit "
                                                   f"to the isosurface of {what} (3 Newton "
                                                   "steps from the hit; grazing or unconverged "
                                                   "hits and shifts over 2 voxels are left out "
                                                   "and counted in details); S voxel units",
        })
    return out


METRIC_FIELDS.update(_resampling_fields())
METRIC_KEYS = tuple(METRIC_FIELDS)

#: The timing keys of every record: numbers (the medians of the spread's samples).
TIMING_FIELDS: dict[str, str] = {
    "resample_s": "resampling S into T, per frame (mesh: the one-off mesh build divided by the "
                  "number of frames, i.e. amortised over the animation)",
    "bounds_s": "cell and column intervals (Bernstein bounds), per frame (mesh: 0)",
    "trace_s": "ray casting, per frame (mesh: Embree tracing and the normals' interpolation)",
    "shade_s": "shading, per frame",
    "total_s": "resample_s + bounds_s + trace_s + shade_s as measured around the whole frame: "
               "the time per frame of the Pareto charts",
    "build_s": "one-off preparation that does not depend on the view (mesh: upsampling, marching "
               "cubes and the Embree BVH); 0 for ray-cast methods, which resample per view",
    "peak_mem_mb": "the peak of memory allocated through Python's allocators (tracemalloc: "
                   "numpy arrays and Python objects, not numba's internal temporaries) while the "
                   "method renders one frame, above the level at its start, in one more render "
                   "of each frame batch's first frame that is not timed (tracemalloc slows every "
                   "allocation; for the mesh its build and that frame's trace), the largest over "
                   "the batches; MiB (a maximum: no spread)",
    "repeats": "how many times every frame was rendered (and the mesh built): an integer >= 1",
    "loadavg": "the median over the method's render tasks (one per pass and frame batch) of "
               "the machine's 1-minute load average at the task's start (null where "
               "unknown): the load these timings were measured under",
}
TIMING_KEYS = tuple(TIMING_FIELDS)

#: The timed stages that carry a spread: ``timings.spread[stage]``.
SPREAD_STAGES = ("resample_s", "bounds_s", "trace_s", "shade_s", "total_s", "build_s")
#: The fields of ``timings.spread[stage]``.
SPREAD_FIELDS: dict[str, str] = {
    "median": "the median of the samples (statistics.median); equals timings[stage]",
    "min": "the smallest sample",
    "max": "the largest sample",
    "samples": "every measurement, seconds: for the per-frame stages one per frame and repeat, "
               "frame-major (samples[f * repeats + r] is frame f of pass r; frames x repeats "
               "values); for build_s one per repeat (ray-cast methods: zeros)",
}
SPREAD_KEYS = tuple(SPREAD_FIELDS)

#: The fields of a record (one per scene and method).
RECORD_FIELDS: dict[str, str] = {
    "scene": "the scene's name",
    "label": "the method's label (module docstring), unique within the scene",
    "resample": "resampler name (registry), or 'marching-cubes' for the mesh competitor",
    "trace": "tracer name (registry), or 'embree' for the mesh competitor",
    "kind": "'raycast' (LaMar et al.'s pipeline), 'mesh' (marching cubes + Embree) or "
            "'external' (a program judged like the methods: bench.study.external)",
    "series": "the series the record belongs to: any of 'matrix' (every resampler x tracer), "
              "'factor' (T factor sweep), 'r2' (Hardy R^2 sweep), 'mesh' (the competitor)",
    "params": "the method's parameters: factor, r2 (Hardy, resolved; null otherwise), solver, "
              "precision, skip; for the mesh also 'upsample' (the interpolant used for factor "
              "> 1) and 'normals'",
    "frames": "number of frames rendered",
    "metrics": "object with exactly the keys of METRIC_FIELDS: number or null",
    "timings": "object with exactly the keys of TIMING_FIELDS (numbers or null; 'repeats' "
               "an integer) and 'spread': {stage: SPREAD_FIELDS} for every stage of "
               "SPREAD_STAGES",
    "details": "further statistics (object of numbers or null): maxima, pixel counts, mesh size",
    "key": "the content hash the record is cached under",
    "judged_by_own_interpolant": "true when the scene's reference interpolant is the method's "
                                 "own (its resampler's, its tracer's, or the mesh's "
                                 "upsampling): its verdict is not independent",
}

#: The fields of a scene object.
SCENE_FIELDS: dict[str, str] = {
    "name": "the scene's name",
    "description": "one sentence",
    "volume": "the volume source: a phantom name, a known volume name or a file path",
    "volume_name": "the volume's label",
    "shape": "S's shape [nz, ny, nx]",
    "spacing": "S's spacing [dz, dy, dx]",
    "iso": "the isovalue",
    "camera": "{'rotate': [yaw, pitch, roll] degrees, 'frames', 'step' degrees, 'axis', "
              "'zoom'}: frame t is the base view turned t * step degrees about axis",
    "size": "image size [width, height] in pixels",
    "factor": "the default T factor (T spacing = S spacing / factor)",
    "reference": "what the reference is built from (REFERENCE_FIELDS): {'kind', 'built_from', "
                 "'interpolant', 'shares_interpolant_with'}",
    "ref_factor": "the reference mesh's refinement over S",
    "reference_stats": "{'triangles', 'build_s'} of the reference mesh",
    "methods": "the labels of the scene's methods, in run order",
    "metrics": "the metric keys the scene reports (others are null)",
    "sweeps": "{'factor': [...], 'factor_method', 'r2': [...], 'r2_method', 'mesh': [...]}",
}
SCENE_KEYS = tuple(SCENE_FIELDS)
#: Optional fields of a scene object (the run writes them; older documents lack them).
SCENE_OPTIONAL: dict[str, str] = {
    "crop": "the report's zoom window [row, col, side] in image pixels: the scene's 'crop', "
            "else the window where the methods' L* disagree most",
    "commands": "{label: the shell command that reproduces the method on the scene}",
    "invert": "true where the solid is {f < iso} of the volume's values: S and the isovalue "
              "are negated (the scene's iso is the negated one)",
}

#: The fields of a scene's ``reference`` object.
REFERENCE_FIELDS: dict[str, str] = {
    "kind": "one of REFERENCE_KINDS: 'analytic' (the phantom's field), 'decimated' (the "
            "full-resolution data; the methods see every D-th sample), 'neutral' (the quintic "
            "B-spline of S) or 'catmull-rom' (S's Catmull-Rom interpolant, opt-in only)",
    "built_from": "in words: the data or field the reference surface comes from and what the "
                  "methods see, e.g. 'full-resolution data (99×255×255), methods see every 2nd "
                  "sample (50×128×128)'",
    "interpolant": "in words: the continuous field the reference mesh is built of and polished "
                   "onto",
    "shares_interpolant_with": "labels of the scene's methods whose own interpolant the "
                               "reference is (their records have judged_by_own_interpolant)",
}
REFERENCE_KINDS = ("analytic", "decimated", "neutral", "catmull-rom")

#: The fields of the environment object (more may be present).
ENVIRONMENT_FIELDS: dict[str, str] = {
    "python": "Python version",
    "platform": "platform.platform()",
    "machine": "CPU architecture",
    "processor": "CPU model",
    "cpus": "logical CPUs of the machine",
    "cpus_available": "CPUs this process may run on (sched_getaffinity)",
    "cpu_affinity": "the list of those CPUs",
    "numba_threads": "numba's thread count (NUMBA_NUM_THREADS)",
    "packages": "object: package name -> version (null if not installed)",
}

#: The fields of ``run.load``: how busy the machine was during the run.
LOAD_FIELDS: dict[str, str] = {
    "loadavg_start": "os.getloadavg() (1, 5, 15 minutes) when the run started",
    "loadavg_end": "os.getloadavg() when the results were complete",
    "cpus": "logical CPUs of the machine (os.cpu_count())",
    "cpu_affinity": "the CPUs this process may run on (os.sched_getaffinity)",
    "wall_s": "seconds from the start of the run to the results",
    "cpu_s": "CPU seconds (user + system) of this process and its waited-for children over "
             "the same span (resource.getrusage); work on Dask workers is not counted",
    "cpu_per_wall": "cpu_s / wall_s: the cores the run kept busy on average",
}
LOAD_KEYS = tuple(LOAD_FIELDS)

TOP_LEVEL_KEYS = ("schema", "schema_version", "generated", "isobench_version", "code_version",
                  "paper", "environment", "run", "scenes", "catalog", "records")
KINDS = ("raycast", "mesh", "external")
SERIES = ("matrix", "factor", "r2", "tol", "mesh", "external")
_TIME_RE = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z$")


class SchemaError(ValueError):
    """A results document does not follow the schema; the message says where and why."""


def json_safe(obj):
    """``obj`` with every non-finite float (NaN, +-inf) replaced by None, recursively, and
    tuples turned into lists: what :func:`json.dumps` must be given (``allow_nan=False``)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item) and getattr(obj, "shape", None) == ():
        return json_safe(obj.item())     # numpy scalars
    return obj


def _fail(where: str, what: str):
    raise SchemaError(f"results{where}: {what}")


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _num_or_null(x, where):
    if x is None:
        return
    if not _is_num(x):
        _fail(where, f"expected a number or null, got {x!r}")
    if not math.isfinite(x):
        _fail(where, f"expected a finite number or null (NaN is written as null), got {x!r}")


def _obj(x, where):
    if not isinstance(x, dict):
        _fail(where, f"expected an object, got {type(x).__name__}")
    return x


def _str(x, where):
    if not isinstance(x, str) or not x:
        _fail(where, f"expected a non-empty string, got {x!r}")


def _exact_keys(d, keys, where):
    missing = [k for k in keys if k not in d]
    extra = [k for k in d if k not in keys]
    if missing:
        _fail(where, f"missing key(s) {', '.join(missing)}")
    if extra:
        _fail(where, f"unknown key(s) {', '.join(map(str, extra))}")


def _numbers(d, where):
    for k, v in d.items():
        if isinstance(v, (list, dict)):
            continue
        if isinstance(v, (str, bool)):
            continue
        _num_or_null(v, f"{where}.{k}")


def validate_timings(t, frames: int, where: str = ".records[?].timings") -> None:
    """Check a record's timings: :data:`TIMING_KEYS` and ``spread`` exactly; per stage of
    :data:`SPREAD_STAGES` the :data:`SPREAD_KEYS`, with ``frames x repeats`` samples (``build_s``:
    ``repeats``), finite and >= 0, min / max / median those of the samples, the median the
    stage's scalar."""
    _obj(t, where)
    _exact_keys(t, TIMING_KEYS + ("spread",), where)
    for k in TIMING_KEYS:
        _num_or_null(t[k], f"{where}.{k}")
    reps = t["repeats"]
    if not isinstance(reps, int) or isinstance(reps, bool) or reps < 1:
        _fail(f"{where}.repeats", f"expected a positive integer, got {reps!r}")
    spreads = _obj(t["spread"], f"{where}.spread")
    _exact_keys(spreads, SPREAD_STAGES, f"{where}.spread")
    for k in SPREAD_STAGES:
        w = f"{where}.spread.{k}"
        sp = _obj(spreads[k], w)
        _exact_keys(sp, SPREAD_KEYS, w)
        samples = sp["samples"]
        n = reps if k == "build_s" else frames * reps
        if not isinstance(samples, list) or len(samples) != n or \
                not all(_is_num(x) and math.isfinite(x) and x >= 0 for x in samples):
            _fail(f"{w}.samples", f"expected {n} finite non-negative numbers, got {samples!r}")
        for stat, value in (("min", min(samples)), ("max", max(samples)),
                            ("median", statistics.median(samples))):
            if not _is_num(sp[stat]) or not math.isclose(sp[stat], value, rel_tol=1e-12,
                                                        abs_tol=1e-15):
                _fail(f"{w}.{stat}", f"expected the {stat} of the samples, {value!r}, got "
                      f"{sp[stat]!r}")
        if t[k] is None or not math.isclose(t[k], sp["median"], rel_tol=1e-12, abs_tol=1e-15):
            _fail(f"{where}.{k}", f"expected the spread's median {sp['median']!r}, got "
                  f"{t[k]!r}")


def validate_record(rec, where: str = ".records[?]") -> None:
    """Check one record (:data:`RECORD_FIELDS`); raise :class:`SchemaError` if it is off."""
    _obj(rec, where)
    _exact_keys(rec, tuple(RECORD_FIELDS), where)
    for k in ("scene", "label", "resample", "trace", "key"):
        _str(rec[k], f"{where}.{k}")
    if rec["kind"] not in KINDS:
        _fail(f"{where}.kind", f"expected one of {', '.join(KINDS)}, got {rec['kind']!r}")
    if not isinstance(rec["series"], list) or not rec["series"] or \
            any(s not in SERIES for s in rec["series"]):
        _fail(f"{where}.series", f"expected a non-empty list of {', '.join(SERIES)}, "
              f"got {rec['series']!r}")
    params = _obj(rec["params"], f"{where}.params")
    if "factor" not in params or not _is_num(params["factor"]) or params["factor"] <= 0:
        _fail(f"{where}.params.factor", f"expected a positive number, got "
              f"{params.get('factor')!r}")
    _numbers(params, f"{where}.params")
    if not isinstance(rec["frames"], int) or isinstance(rec["frames"], bool) or \
            rec["frames"] < 1:
        _fail(f"{where}.frames", f"expected a positive integer, got {rec['frames']!r}")
    m = _obj(rec["metrics"], f"{where}.metrics")
    _exact_keys(m, METRIC_KEYS, f"{where}.metrics")
    for k, v in m.items():
        _num_or_null(v, f"{where}.metrics.{k}")
    validate_timings(rec["timings"], rec["frames"], f"{where}.timings")
    _numbers(_obj(rec["details"], f"{where}.details"), f"{where}.details")
    if not isinstance(rec["judged_by_own_interpolant"], bool):
        _fail(f"{where}.judged_by_own_interpolant", f"expected true or false, got "
              f"{rec['judged_by_own_interpolant']!r}")


def validate_reference(ref, where: str) -> None:
    """Check a scene's ``reference`` object (:data:`REFERENCE_FIELDS`)."""
    _obj(ref, where)
    _exact_keys(ref, tuple(REFERENCE_FIELDS), where)
    if ref["kind"] not in REFERENCE_KINDS:
        _fail(f"{where}.kind", f"expected one of {', '.join(REFERENCE_KINDS)}, got "
              f"{ref['kind']!r}")
    for k in ("built_from", "interpolant"):
        _str(ref[k], f"{where}.{k}")
    shares = ref["shares_interpolant_with"]
    if not isinstance(shares, list) or not all(isinstance(x, str) for x in shares):
        _fail(f"{where}.shares_interpolant_with", f"expected a list of method labels, got "
              f"{shares!r}")


def validate_scene(scene, where: str = ".scenes[?]") -> None:
    """Check one scene object (:data:`SCENE_FIELDS`)."""
    _obj(scene, where)
    _exact_keys({k: v for k, v in scene.items() if k not in SCENE_OPTIONAL}, SCENE_KEYS,
                where)
    _str(scene["name"], f"{where}.name")
    crop = scene.get("crop")
    if crop is not None and not (isinstance(crop, list) and len(crop) == 3 and all(
            isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in crop)
            and crop[2] > 0):
        _fail(f"{where}.crop", f"expected [row, col, side] (integers >= 0), got {crop!r}")
    if "invert" in scene and not isinstance(scene["invert"], bool):
        _fail(f"{where}.invert", f"expected true or false, got {scene['invert']!r}")
    cmds = scene.get("commands")
    if cmds is not None and not (isinstance(cmds, dict) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in cmds.items())):
        _fail(f"{where}.commands", "expected {label: command string}")
    _num_or_null(scene["iso"], f"{where}.iso")
    if not _is_num(scene["iso"]):
        _fail(f"{where}.iso", f"expected a number, got {scene['iso']!r}")
    for k, n in (("shape", 3), ("spacing", 3), ("size", 2)):
        v = scene[k]
        if not isinstance(v, list) or len(v) != n or not all(_is_num(x) and x > 0 for x in v):
            _fail(f"{where}.{k}", f"expected {n} positive numbers, got {v!r}")
    cam = _obj(scene["camera"], f"{where}.camera")
    _exact_keys(cam, ("rotate", "frames", "step", "axis", "zoom"), f"{where}.camera")
    if not isinstance(scene["methods"], list) or not all(isinstance(x, str)
                                                          for x in scene["methods"]):
        _fail(f"{where}.methods", "expected a list of method labels")
    validate_reference(scene["reference"], f"{where}.reference")
    extra = set(scene["reference"]["shares_interpolant_with"]) - set(scene["methods"])
    if extra:
        _fail(f"{where}.reference.shares_interpolant_with", f"{sorted(extra)[0]!r} is not "
              f"among the scene's methods")
    if not isinstance(scene["metrics"], list) or any(k not in METRIC_KEYS
                                                     for k in scene["metrics"]):
        _fail(f"{where}.metrics", f"expected a list of metric keys ({', '.join(METRIC_KEYS)})")


def validate(results) -> dict:
    """Check a whole results document against the schema (module docstring).

    Raises :class:`SchemaError` naming the first offending field (a JSON-path-like location
    such as ``results.records[3].metrics.flicker``) and what was expected; returns ``results``
    unchanged if it is valid. Checks: the top-level keys, the schema name and version, the
    timestamp format, every scene and record (exact metric and timing keys; numbers finite or
    null), labels unique per scene, and every record's scene and label listed in ``scenes``.
    """
    _obj(results, "")
    _exact_keys(results, TOP_LEVEL_KEYS, "")
    if results["schema"] != SCHEMA_NAME:
        _fail(".schema", f"expected {SCHEMA_NAME!r}, got {results['schema']!r}")
    if results["schema_version"] != SCHEMA_VERSION:
        _fail(".schema_version", f"expected {SCHEMA_VERSION}, got {results['schema_version']!r}"
              " (written by another isobench version)")
    if not isinstance(results["generated"], str) or not _TIME_RE.match(results["generated"]):
        _fail(".generated", f"expected an ISO 8601 UTC time, got {results['generated']!r}")
    for k in ("isobench_version", "code_version"):
        _str(results[k], f".{k}")
    _obj(results["paper"], ".paper")
    env = _obj(results["environment"], ".environment")
    for k in ENVIRONMENT_FIELDS:
        if k not in env:
            _fail(".environment", f"missing key {k}")
    _obj(env["packages"], ".environment.packages")
    run = _obj(results["run"], ".run")
    load = _obj(run.get("load"), ".run.load")
    _exact_keys(load, LOAD_KEYS, ".run.load")
    for k in ("loadavg_start", "loadavg_end"):
        if load[k] is not None and (not isinstance(load[k], list) or len(load[k]) != 3
                                    or not all(_is_num(x) for x in load[k])):
            _fail(f".run.load.{k}", f"expected 3 numbers or null, got {load[k]!r}")
    for k in ("cpus", "wall_s", "cpu_s", "cpu_per_wall"):
        _num_or_null(load[k], f".run.load.{k}")
    cat = _obj(results["catalog"], ".catalog")
    _exact_keys(cat, ("resamplers", "tracers", "competitors"), ".catalog")
    for group, entries in cat.items():
        for name, entry in _obj(entries, f".catalog.{group}").items():
            _obj(entry, f".catalog.{group}.{name}")
            for k in ("description", "citation"):
                _str(entry.get(k), f".catalog.{group}.{name}.{k}")
    if not isinstance(results["scenes"], list):
        _fail(".scenes", "expected a list")
    labels, shared = {}, {}
    for i, sc in enumerate(results["scenes"]):
        validate_scene(sc, f".scenes[{i}]")
        if sc["name"] in labels:
            _fail(f".scenes[{i}].name", f"duplicate scene name {sc['name']!r}")
        labels[sc["name"]] = set(sc["methods"])
        shared[sc["name"]] = set(sc["reference"]["shares_interpolant_with"])
    if not isinstance(results["records"], list):
        _fail(".records", "expected a list")
    seen = set()
    for i, rec in enumerate(results["records"]):
        where = f".records[{i}]"
        validate_record(rec, where)
        key = (rec["scene"], rec["label"])
        if key in seen:
            _fail(where, f"duplicate record for scene {key[0]!r}, method {key[1]!r}")
        seen.add(key)
        if rec["scene"] not in labels:
            _fail(f"{where}.scene", f"{rec['scene']!r} is not in results.scenes")
        if rec["label"] not in labels[rec["scene"]]:
            _fail(f"{where}.label", f"{rec['label']!r} is not among scene "
                  f"{rec['scene']!r}'s methods")
        if rec["judged_by_own_interpolant"] != (rec["label"] in shared[rec["scene"]]):
            _fail(f"{where}.judged_by_own_interpolant", f"disagrees with scene "
                  f"{rec['scene']!r}'s reference.shares_interpolant_with")
    return results


def records_by_scene(results) -> dict[str, list[dict]]:
    """The records grouped by scene name, in the order of ``results['scenes']``."""
    out = {sc["name"]: [] for sc in results["scenes"]}
    for rec in results["records"]:
        out.setdefault(rec["scene"], []).append(rec)
    return out


#: The columns of ``results.csv``: one row per record, the same numbers as results.json
#: (empty cell = null). ``params.*`` flattens the record's params; ``timings.spread.S.min`` /
#: ``.max`` are each timed stage's spread (the samples stay in results.json).
CSV_COLUMNS = (("scene", "label", "resample", "trace", "kind", "series", "frames",
                "params.factor", "params.r2", "params.solver", "params.precision")
               + tuple(f"metrics.{k}" for k in METRIC_KEYS)
               + tuple(f"timings.{k}" for k in TIMING_KEYS)
               + tuple(f"timings.spread.{k}.{stat}" for k in SPREAD_STAGES
                       for stat in ("min", "max")))


def csv_row(rec: dict) -> list:
    """One record as the values of :data:`CSV_COLUMNS` (lists joined by '+', null -> '')."""
    row = []
    for col in CSV_COLUMNS:
        v = rec
        for part in col.split("."):
            v = v.get(part) if isinstance(v, dict) else None
        if isinstance(v, list):
            v = "+".join(map(str, v))
        row.append("" if v is None else v)
    return row
