"""The method-matrix runner: every scene x method, rendered, scored, cached and reported.

``run_matrix(scenes, out_dir)`` is what ``isobench run`` does. The work is split into the
independent tasks of :mod:`bench.study.tasks` (reference, frames, finish), run stage by stage
through an :class:`bench.study.executors.Executor` (in this process by default), so another
executor (a process pool, Dask) can run them without touching this module. Entries are cached
by content (:mod:`bench.study.cache`).
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import os
import re
import shutil
import time
from pathlib import Path

from isobench.bench.imageio import atomic_path
from isobench.bench.study.cache import (
    Cache,
    code_version,
    read_json_entry,
    read_npz_entry,
    record_key,
    write_json_entry,
)
from isobench.bench.study.executors import Executor, InProcessExecutor
from isobench.bench.study.lock import folder_lock
from isobench.bench.study.report_assets import scene_scaled_maps, scene_views_info
from isobench.bench.study.scenes import MESH_LABEL, Scene
from isobench.bench.study.tasks import (
    DIFFERENCE_MAPS,
    RECORD_ARRAYS,
    RECORD_ASSETS,
    REFERENCE_ASSETS,
    check_scene,
    reference_cached,
    scene_volume,
    task_finish,
    task_frames,
    task_reference,
)
from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.reports.files import check_writable, output_errors

PAPER = {"citation": "E. LaMar, B. Hamann, K. I. Joy. High-quality rendering of smooth "
                     "isosurfaces. The Journal of Visualization and Computer Animation 10(2), "
                     "79-90, 1999.",
         "title": "High-quality rendering of smooth isosurfaces"}
COMPETITORS = {
    MESH_LABEL: {
        "description": "the plain pipeline a user writes: marching cubes (scikit-image, "
                       "Lewiner et al. 2003) of S itself (factor 1) or of S upsampled by the "
                       "factor with the Catmull-Rom interpolant, with its own vertex normals, "
                       "traced with Embree: the mesh a user would otherwise build once and "
                       "render from any view. No caps where the surface meets S's faces (a "
                       "ray into such a cut sees through the opening), no borrowed gradient, "
                       "no depth polish",
        "citation": "Lorensen & Cline 1987; Lewiner et al. 2003 (skimage.measure."
                    "marching_cubes); Wald et al. 2014 (Embree)"}}


# -- the runner ----------------------------------------------------------------------------

def slug(text: str) -> str:
    """A file-name-safe form of a label."""
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")


def environment() -> dict:
    """:func:`bench.perf.timing.environment` plus platform, CPU affinity and package versions."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    from isobench.bench.perf.timing import environment as base
    env = base()
    env["platform"] = platform.platform()
    env["cpus_available"] = len(_affinity())
    env["cpu_affinity"] = _affinity()
    pkgs = {}
    for name in ("isobench", "numpy", "numba", "scipy", "scikit-image", "colour-science",
                 "OpenImageIO", "embreex", "flip-evaluator", "matplotlib", "jinja2", "pillow",
                 "tqdm", "vtk"):
        try:
            pkgs[name] = version(name)
        except PackageNotFoundError:
            pkgs[name] = None
    env["packages"] = pkgs
    env["memory_measure"] = ("tracemalloc peak of one untimed render of each batch's first "
                             "frame (Python allocators)")
    return env


def _affinity() -> list[int]:
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))


def _loadavg():
    try:
        return [float(x) for x in os.getloadavg()]
    except OSError:            # not available on this platform
        return None


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its children that were waited for."""
    import resource
    own, kids = resource.getrusage(resource.RUSAGE_SELF), \
        resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


class LoadMeter:
    """The machine's load over a run (:data:`reports.schema.LOAD_FIELDS`): the load average at
    the start and at the end, the CPUs, and this process's CPU time against the wall time."""

    def __init__(self):
        self.loadavg_start = _loadavg()
        self.t0 = time.perf_counter()
        self.cpu0 = _cpu_seconds()

    def result(self) -> dict:
        wall = time.perf_counter() - self.t0
        cpu = _cpu_seconds() - self.cpu0
        return {"loadavg_start": self.loadavg_start, "loadavg_end": _loadavg(),
                "cpus": os.cpu_count(), "cpu_affinity": _affinity(), "wall_s": wall,
                "cpu_s": cpu, "cpu_per_wall": cpu / wall if wall > 0 else None}


def catalog() -> dict:
    registry.load_entry_points()
    return {"resamplers": {n: {"description": s.description, "citation": s.citation,
                               "params": {p.name: p.default_for() for p in s.params}}
                           for n, s in registry.RESAMPLERS.items()},
            "tracers": {n: {"description": s.description, "citation": s.citation}
                        for n, s in registry.TRACERS.items()},
            "competitors": COMPETITORS}


def scene_info(scene: Scene, ref_stats: dict | None) -> dict:
    vol = scene_volume(scene)
    sweeps = {k: v for k, v in scene.sweeps.items()}
    return {"name": scene.name, "description": scene.description, "volume": scene.volume,
            "volume_name": vol.name, "shape": list(vol.shape),
            "spacing": [float(s) for s in vol.spacing], "iso": float(scene.iso),
            "camera": scene.camera(), "size": list(scene.size), "factor": scene.factor,
            "reference": _reference_info(scene, vol), "ref_factor": scene.ref_factor,
            "reference_stats": {"triangles": (ref_stats or {}).get("triangles"),
                                "build_s": (ref_stats or {}).get("build_s")},
            "methods": [m.label for m in scene.methods], "metrics": list(scene.metrics),
            "sweeps": sweeps, **({"invert": True} if scene.invert else {})}


def _reference_info(scene: Scene, vol) -> dict:
    from isobench.bench.study.truth import reference_info
    return reference_info(scene, vol.shape, vol.meta.get("full_shape"),
                          vol.meta.get("source_shape"))


def _batches(n: int, size: int | None) -> list[tuple[int, ...]]:
    size = n if not size or size >= n else int(size)
    return [tuple(range(a, min(n, a + size))) for a in range(0, n, size)]


def task_infos(need_ref: dict, frame_tasks: list, todo: list) -> list:
    """The :class:`bench.study.progress.TaskInfo` of every task of a run, in the order they
    are submitted: the references, the renders (passes interleaved), the scoring."""
    from isobench.bench.study.progress import (
        FIRST_PASS,
        MESH_FIRST_PASS,
        TaskInfo,
        prior_seconds,
    )

    def where(sc):
        w, h = sc.size
        vol = scene_volume(sc)
        return f"{sc.name}@{w}x{h}", int(vol.values.size), w * h

    out = []
    for sc in need_ref.values():
        key, vox, px = where(sc)
        out.append(TaskInfo("reference", key, "", False, 1,
                            prior_seconds("reference", vox, px, sc.frames,
                                          ref_factor=sc.ref_factor),
                            f"building the reference of {sc.name}"))
    first_pass = {"raycast": FIRST_PASS, "mesh": MESH_FIRST_PASS}
    for sc, m, batch, rep in frame_tasks:
        key, vox, px = where(sc)
        part = "" if len(batch) == sc.frames else f", frames {batch[0]}-{batch[-1]}"
        out.append(TaskInfo("frames", key, m.label, rep > 0, len(batch),
                            prior_seconds("frames", vox, px, len(batch), resample=m.resample,
                                          factor=m.factor, mesh=m.kind == "mesh",
                                          later_pass=rep > 0),
                            f"rendering {m.label} on {sc.name} (pass {rep + 1}/{sc.repeats}"
                            f"{part})", first_pass.get(m.kind, 1.0)))
    for sc, m, _, _ in todo:
        key, vox, px = where(sc)
        out.append(TaskInfo("finish", key, m.label, False, sc.frames,
                            prior_seconds("finish", vox, px, sc.frames),
                            f"scoring {m.label} on {sc.name} and drawing its pictures"))
    return out


def run_matrix(scenes: list[Scene], out_dir, executor: Executor | None = None,
               cache_dir=None, use_cache: bool = True, progress: bool = True,
               frame_batch: int | None = None, report: bool = True,
               command: str = "", history=None) -> dict:
    """Run every scene x method (module docstring); write ``out_dir``/results.json,
    results.csv, index.html and the pictures; return the results document
    (:mod:`reports.schema`).

    ``cache_dir`` (default ``out_dir/.cache``) holds the cache; ``use_cache=False`` ignores
    and does not fill it (intermediate files go to a temporary folder). ``frame_batch``
    splits each method's frames into tasks of that many frames (default: one task per
    method). Bad input (a scene's volume or isovalue) raises :class:`InputError` before
    anything is written; an output folder (or cache folder) that cannot be written raises
    :class:`reports.files.OutputError` before any work; the output folder is locked for the
    run (:func:`bench.study.lock.folder_lock`: a second run into it is an
    :class:`InputError` naming the process that holds it). ``history`` (a path, or None):
    the results history (:mod:`bench.study.history`) the run is appended to before the report
    is written, whose trends the report then shows.
    """
    t_start = time.perf_counter()
    load = LoadMeter()
    out_dir = Path(out_dir)
    for sc in scenes:
        check_scene(sc)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"-o {out_dir}: exists and is not a folder")
    if not out_dir.parent.exists():
        raise InputError(f"-o {out_dir}: folder {out_dir.parent} does not exist")
    check_writable(out_dir, "-o")
    if use_cache and cache_dir:
        with output_errors(cache_dir):
            Path(cache_dir).mkdir(parents=True, exist_ok=True)
        check_writable(cache_dir, "--cache-dir")
    with folder_lock(out_dir):
        return _run_locked(scenes, out_dir, executor, cache_dir, use_cache, progress,
                           frame_batch, report, command, t_start, load, history)


def _cached_record(record_dir: Path) -> dict | None:
    """A verified cached record whose pictures are all there and whose difference-map arrays
    are a verified entry (the output's maps are drawn from them), or None (recompute)."""
    rec = read_json_entry(record_dir / "record.json")
    if rec is not None and all((record_dir / n).is_file() for n in RECORD_ASSETS) and \
            all(read_npz_entry(record_dir / n) is not None for n in RECORD_ARRAYS):
        return rec
    return None


def _run_locked(scenes, out_dir: Path, executor, cache_dir, use_cache, progress, frame_batch,
                report, command, t_start, load, history) -> dict:
    import tempfile

    tmp_cache = None
    if not use_cache:
        tmp_cache = tempfile.mkdtemp(prefix=".isobench-", dir=out_dir)
        cache_root = tmp_cache
    else:
        cache_root = str(Path(cache_dir) if cache_dir else out_dir / ".cache")
    cache = Cache(cache_root)
    executor = executor or InProcessExecutor()
    try:
        # which records are cached?
        jobs = []          # (scene, method, record_dir, cached record or None)
        for sc in scenes:
            for m in sc.methods:
                d = cache.record_dir(sc, m)
                jobs.append((sc, m, d, _cached_record(d)))
        todo = [j for j in jobs if j[3] is None]
        need_ref = {}
        for sc in scenes:
            if any(j[0] is sc for j in todo) or \
                    reference_cached(cache.refframes_dir(sc)) is None:
                need_ref[sc.name] = sc
        passes = max((sc.repeats for sc, _, _, _ in todo), default=0)
        frame_tasks = [(sc, m, b, rep) for rep in range(passes)     # interleaved passes
                       for sc, m, _, _ in todo if rep < sc.repeats
                       for b in _batches(sc.frames, frame_batch)]
        n_tasks = len(need_ref) + len(frame_tasks) + len(todo)
        from isobench.bench.study.progress import Progress, costs_path
        prog = Progress(task_infos(need_ref, frame_tasks, todo), progress,
                        remember=costs_path() if use_cache else None)
        try:
            if todo:
                prog.say(f"{len(jobs) - len(todo)} of {len(jobs)} records cached; {n_tasks} "
                         f"tasks to run ({len(need_ref)} references, {len(frame_tasks)} "
                         f"renders in {passes} passes, {len(todo)} scorings)")
            else:
                prog.say(f"all {len(jobs)} records cached ({cache_root}); copying their "
                         f"pictures and writing the report")
            refs = dict(zip(need_ref, executor.map_untimed(
                task_reference, [(sc, cache_root) for sc in need_ref.values()],
                prog.callback(0))))
            for sc in scenes:
                if sc.name not in refs:
                    refs[sc.name] = task_reference(sc, cache_root)     # cached: instant
            batch_results = executor.map(
                task_frames, [(sc, m, b, refs[sc.name]["path"], rep)
                              for sc, m, b, rep in frame_tasks],
                prog.callback(len(need_ref)))
            grouped: dict[tuple, list] = {}
            for (sc, m, _, _), res in zip(frame_tasks, batch_results):
                grouped.setdefault((sc.name, m.label), []).append(res)
            finished = executor.map_untimed(
                task_finish, [(sc, m, grouped[(sc.name, m.label)], refs[sc.name]["path"],
                               str(d)) for sc, m, d, _ in todo],
                prog.callback(len(need_ref) + len(frame_tasks)))
        except BaseException:
            prog.close()
            raise
        prog.end_tasks()
        try:
            return _write_outputs(scenes, jobs, todo, finished, refs, out_dir, prog, report,
                                  history, {"t_start": t_start, "n_tasks": n_tasks,
                                            "executor": executor, "command": command,
                                            "cache": cache_root if use_cache else None,
                                            "load": load})
        finally:
            prog.close()
    finally:
        if tmp_cache is not None:
            shutil.rmtree(tmp_cache, ignore_errors=True)


def _write_outputs(scenes, jobs, todo, finished, refs, out_dir: Path, prog, report, history,
                   run: dict) -> dict:
    """The records into the cache, the pictures and difference maps into ``out_dir/images``,
    results.json and .csv, the history and the report, each stage said by ``prog``."""
    from isobench.reports.schema import json_safe, validate
    new = f"writing {len(todo)} records into the cache and c" if todo else "c"
    with prog.step(f"{new}opying the pictures of {len(jobs)} methods"):
        computed = {}
        for (sc, m, d, _), rec in zip(todo, finished):
            rec["key"] = record_key(sc, m)
            computed[str(d)] = json_safe(rec)
            write_json_entry(d / "record.json", computed[str(d)])
        records = [rec if rec is not None else computed[str(d)] for _, _, d, rec in jobs]
        entries = {sc.name: _copy_pictures(sc, jobs, refs, out_dir) for sc in scenes}
    assets = {"scenes": {}}
    views = {}
    names = ", ".join(sc.name for sc in scenes)
    with prog.step(f"redrawing the difference maps of {names} on one scale per scene over its "
                   f"methods, choosing the zoom windows"):
        folders = [[(d, out_dir / "images" / slug(sc.name) / slug(m.label))
                    for s2, m, d, _ in jobs if s2 is sc] for sc in scenes]
        scales = run["executor"].map_untimed(scene_scaled_maps, [(f,) for f in folders])
        for sc, sc_scales in zip(scenes, scales):
            entry = entries[sc.name]
            entry["scales"].update(sc_scales)
            views[sc.name] = scene_views_info(sc, entry, out_dir)
            assets["scenes"][sc.name] = entry
    with prog.step("writing results.json and results.csv (with the machine's environment)"):
        results = {
            "schema": "isobench.results", "schema_version": _schema_version(),
            "generated": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "isobench_version": _version(), "code_version": code_version(), "paper": PAPER,
            "environment": environment(),
            "run": {"wall_s": time.perf_counter() - run["t_start"], "tasks": run["n_tasks"],
                    "cached_records": len(jobs) - len(todo), "computed_records": len(todo),
                    "executor": run["executor"].describe(), "command": run["command"],
                    "cache": run["cache"], "load": run["load"].result()},
            "scenes": [{**scene_info(sc, refs[sc.name]["stats"]), **views[sc.name]}
                       for sc in scenes],
            "catalog": catalog(), "records": records}
        results = json_safe(results)
        validate(results)
        write_results(out_dir, results)
    series = None
    if history is not None:
        with prog.step(f"appending the run to the history {history}"):
            from isobench.bench.study.history import record_and_series
            series = record_and_series(results, Path(history))
    if report:
        from isobench.reports.html import render_report
        render_report(results, assets, out_dir, history=series,
                      on_stage=lambda text: prog.say(f"writing the report: {text}",
                                                     stage=True))
    return results


def _copy_pictures(sc: Scene, jobs, refs, out_dir: Path) -> dict:
    """Copy a scene's reference and method pictures from the cache into
    ``out_dir/images/SCENE``; returns the scene's assets entry (paths relative to out_dir)."""
    img_dir = out_dir / "images" / slug(sc.name)
    img_dir.mkdir(parents=True, exist_ok=True)
    ref_dir = Path(refs[sc.name]["path"])
    entry = {"reference": {}, "methods": {}, "scales": dict(refs[sc.name]["stats"]["scales"])}
    for name in REFERENCE_ASSETS:
        entry["reference"][name.split(".")[0]] = _copy(ref_dir / name, img_dir / name, out_dir)
    for s2, m, d, _ in jobs:
        if s2 is not sc:
            continue
        sub = img_dir / slug(m.label)
        sub.mkdir(exist_ok=True)
        entry["methods"][m.label] = {n.split(".")[0]: _copy(d / n, sub / n, out_dir)
                                     for n in RECORD_ASSETS}
        entry["methods"][m.label].update({n.split(".")[0]: (sub / n).relative_to(out_dir)
                                          .as_posix() for n in DIFFERENCE_MAPS})
    return entry


def _copy(src: Path, dst: Path, root: Path) -> str:
    with atomic_path(dst) as tmp:
        shutil.copyfile(src, tmp)
    return dst.relative_to(root).as_posix()


def _schema_version() -> int:
    from isobench.reports.schema import SCHEMA_VERSION
    return SCHEMA_VERSION


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("isobench")
    except PackageNotFoundError:
        return "0+unknown"


def write_results(out_dir, results: dict) -> None:
    """results.json (null for NaN) and results.csv (:data:`reports.schema.CSV_COLUMNS`),
    each written to a temporary name and renamed."""
    from isobench.reports.schema import CSV_COLUMNS, csv_row
    out_dir = Path(out_dir)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for rec in results["records"]:
        w.writerow([repr(v) if isinstance(v, float) else v for v in csv_row(rec)])
    with atomic_path(out_dir / "results.csv") as tmp:
        tmp.write_text(buf.getvalue())
    with atomic_path(out_dir / "results.json") as tmp:
        tmp.write_text(json.dumps(results, indent=1, allow_nan=False))


def summary_rows(results: dict) -> list[dict]:
    """Rows for the end-of-run table: scene, method, a few metrics, ms per frame (the median
    over frames and repeats, and its min-max)."""
    rows = []
    for rec in results["records"]:
        m, t = rec["metrics"], rec["timings"]
        rows.append({"scene": rec["scene"], "method": rec["label"],
                     "sobel": m["sobel_energy"], "flicker": m["flicker"],
                     "depth": m["depth_err_mean"], "normal": m["normal_err_deg_mean"],
                     "dE": m["delta_e_mean"], "flip": m["flip_mean"],
                     "ms": None if t["total_s"] is None else 1000.0 * t["total_s"],
                     "ms_range": _range_ms(t["spread"]["total_s"]), "mem": t["peak_mem_mb"]})
    return rows


SUMMARY_COLUMNS = [("scene", "scene", ""), ("method", "method", ""), ("sobel", "sobel", ".3f"),
                   ("flicker", "flicker", ".3f"), ("depth", "depth", ".4f"),
                   ("normal", "normal deg", ".2f"), ("dE", "dE2000", ".3f"),
                   ("flip", "FLIP", ".4f"), ("ms", "ms/frame", ".1f"),
                   ("ms_range", "min-max ms", ""), ("mem", "MiB", ".1f")]


def _range_ms(spread: dict) -> str:
    return f"{1000.0 * spread['min']:.1f}-{1000.0 * spread['max']:.1f}"



