"""The study's tasks: independent units of work with picklable inputs and outputs.

:mod:`bench.study.matrix` runs them stage by stage through an executor
(:mod:`bench.study.executors`):

1. :func:`task_reference` (per scene): the reference mesh, traced over the scene's camera path;
   writes the reference frames and pictures to the cache, returns their path.
2. :func:`task_frames` (per scene x method x batch of frames x pass): the method's renders of
   those frames (hit buffers, linear RGB, per-stage timings, peak memory) and, in pass 0, what
   each frame's resampling error needs of T (:func:`metrics.resampling_error.t_samples`, taken
   after the timed render, while T holds its values).
3. :func:`task_finish` (per scene x method): the resampling error's field side
   (:func:`metrics.resampling_error.samples_moments`), the metrics over all frames
   (:func:`bench.study.scoring.score_frames`) and the pictures (:mod:`bench.study.pictures`);
   returns the record (:data:`reports.schema.RECORD_FIELDS`). The scoring tasks measure no
   method's time, so the in-process executor runs them side by side
   (:meth:`bench.study.executors.Executor.map_untimed`).

The mesh competitor (``marching-cubes/embree@factor=F``) is the plain pipeline a user writes
(:func:`bench.study.mesh_peers.skimage_mesh`): ``skimage.measure.marching_cubes`` of S itself
(F = 1) or of S upsampled F times with the Catmull-Rom interpolant
(:func:`metrics.reference.catmull_rom_fine_sampler`), with marching cubes' own vertex normals,
traced with Embree (:class:`bench.study.mesh_peers.PlainMesh`) on the same views and scored
with the same metrics. It has none of the reference's machinery (no padding with the
background, so no caps where the surface meets S's faces; no borrowed gradient; no Newton
polish). Its build (upsampling, meshing, Embree commit) is ``build_s``, amortised over the
scene's frames as each frame's ``resample_s``.

*Timings* are :func:`methods.render.render`'s stages, measured after a warm-up render (an
8 x 8 image with the same kernels; once per process and method: a later pass or frame batch
in the same process finds the kernels loaded, :func:`_needs_warmup`; once they are, it takes
5-20 ms) so no numba JIT load is counted, over
``scene.repeats``
passes: every frame is rendered that many times, each pass its own task, and the runner
interleaves the passes (pass 0 of every method, then pass 1 of every method, ...), so that a
slow spell of the shared machine falls on every method alike and each method's spread spans
the run. Pass 0's images are kept (the others must be bit-identical: their digests are
compared, ``details.repeat_mismatches`` counts those that are not), and each stage is reported
as the median of its samples with min and max (:mod:`bench.study.spread`).
*Peak memory*: :mod:`tracemalloc` (Python's allocators: numpy arrays and Python objects, not
numba's internal temporaries), the peak above the level at the start of one more render of
the batch's first frame in pass 0 (for the mesh, its build and that frame's trace), which is
not timed: tracemalloc hooks every allocation, and with it on a ray-cast frame took 18-20 ms
longer and an Embree scene build 20 times as long, so no timed render runs under it. Nor is
the mesh's Embree commit traced: tracemalloc sees none of Embree's memory, and embreex's
``TriangleMesh`` indexes the index array row by row from Python, a NumPy view per triangle,
which made the commit 10-30 times as long under tracemalloc (skull at factor 2: 2.6-5.6 s
against 0.2 s); what the mesh held before it counts as held throughout. The largest over the
batches.
"""

from __future__ import annotations

import functools
import json
import time
import tracemalloc
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from isobench.bench.study import pictures as _assets
from isobench.bench.study.animation import camera_path
from isobench.bench.study.cache import (
    Cache,
    _save_npz,
    read_json_entry,
    read_npz_entry,
    write_json_entry,
)
from isobench.bench.study.scenes import MethodSpec, Scene
from isobench.bench.study.spread import (
    FRAME_STAGES,
    loadavg_1min,
    render_digest,
    timing_record,
)
from isobench.methods.hits import HitBuffer
from isobench.methods.render import check_iso, render
from isobench.methods.shading import Material, shade
from isobench.methods.view import View

SCALES = {k: v for k, v in _assets.SCALES.items() if k != "sobel_fixed"}
WARMUP_SIZE = 8


# -- volumes and fields --------------------------------------------------------------------

@functools.lru_cache(maxsize=8)
def _load(volume: str, shape, spacing, stamp=None, invert: bool = False):
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import load_volume, negated
    vol = PHANTOMS[volume].volume(shape) if volume in PHANTOMS else \
        load_volume(volume, spacing=spacing)
    return negated(vol) if invert else vol


@functools.lru_cache(maxsize=4)
def _decimated(volume: str, shape, spacing, stamp, decimate: int, prefilter: str,
               invert: bool = False):
    from isobench.bench.volumes.sources import decimate_volume
    return decimate_volume(_load(volume, shape, spacing, stamp, invert), decimate, prefilter)


def _stamp(scene: Scene):
    path = Path(scene.volume)
    if path.is_file():
        st = path.stat()
        return (st.st_mtime_ns, st.st_size)
    return None


def scene_volume(scene: Scene):
    """S of the scene: the volume, or every ``decimate``-th sample of it (after the scene's
    prefilter; :func:`bench.volumes.sources.decimate_volume`). Memoised per process; a
    file's memo expires when it changes."""
    if scene.decimate > 1:
        return _decimated(scene.volume, scene.shape, scene.spacing, _stamp(scene),
                          scene.decimate, scene.prefilter, scene.invert)[0]
    return _load(scene.volume, scene.shape, scene.spacing, _stamp(scene), scene.invert)


def scene_full_volume(scene: Scene):
    """The full-resolution volume a decimated scene's S was taken from (trimmed so its box is
    S's box), or None for a scene without decimation."""
    if scene.decimate <= 1:
        return None
    return _decimated(scene.volume, scene.shape, scene.spacing, _stamp(scene),
                      scene.decimate, scene.prefilter, scene.invert)[1]


def scene_field(scene: Scene):
    """The reference's field in S's world frame (:func:`metrics.reference.reference_field`):
    the phantom's analytic field, the quintic B-spline of the full-resolution data
    (``decimated``) or of S (``neutral``), or S's Catmull-Rom interpolant (``catmull-rom``,
    opt-in only). Memoised per process like :func:`scene_volume` (the spline's prefilter of a
    full CT takes about a second, and every method's first pass needs the field)."""
    return _scene_field(scene, _stamp(scene))


@functools.lru_cache(maxsize=4)
def _scene_field(scene: Scene, stamp):
    from isobench.metrics.reference import reference_field
    volume = scene_volume(scene)
    fld = None
    if scene.reference == "analytic":
        from isobench.bench.volumes.phantoms import PHANTOMS
        fld = PHANTOMS[scene.volume].field(volume.shape)
        if scene.invert:
            from isobench.bench.volumes.phantoms import NegatedField
            fld = NegatedField(fld)
    full = scene_full_volume(scene)
    return reference_field(scene.reference, volume, fld,
                           None if full is None else full.values, scene.decimate)


def scene_views(scene: Scene) -> list[View]:
    w, h = scene.size
    base = View(*scene.rotate, width=w, height=h, zoom=scene.zoom)
    return camera_path(base, scene.frames, scene.step, scene.axis)


def check_scene(scene: Scene) -> None:
    """Load the scene's volume and check its isovalue and that its frames fit in memory (bad
    input fails before any work)."""
    from isobench.bench.study.scoring import check_frames_memory
    vol = scene_volume(scene)
    check_iso(vol, scene.iso, f"scene {scene.name!r}: iso")
    check_frames_memory(scene.size[0], scene.size[1], len(scene_views(scene)))


# -- the reference -------------------------------------------------------------------------


def _reference_mesh(scene: Scene, cache: Cache):
    """The scene's ReferenceMesh, from the cache or built (and cached)."""
    full = scene_full_volume(scene)
    return reference_mesh(cache.mesh_path(scene), scene_volume(scene), scene.iso,
                          scene.reference, scene.ref_factor, lambda: scene_field(scene),
                          None if full is None else full.values, scene.decimate)


def reference_mesh(path, vol, iso: float, kind: str, ref_factor: int, field, full=None,
                   decimate: int = 1):
    """``(mesh, cached)``: the reference mesh of S ``vol`` at ``iso`` from the verified cache
    entry ``path`` (:func:`bench.study.cache.read_npz_entry`), else built with
    :func:`metrics.reference.reference_for` (``kind``, ``ref_factor``, the full-resolution
    values ``full`` of a decimated S) and written there (``path`` None: built, not cached).
    ``field()`` returns the reference's field (:func:`metrics.reference.reference_field`)."""
    from isobench.metrics.reference import DEFAULT_NEWTON_STEPS, ReferenceMesh, reference_for
    z = read_npz_entry(path) if path is not None else None   # a bad entry is None: rebuilt
    if z is not None:
        stats = json.loads(str(z["stats"]))
        mesh = ReferenceMesh.from_arrays(z["vertices"], z["triangles"], z["normals"], vol,
                                         iso, ref_factor, field(), DEFAULT_NEWTON_STEPS,
                                         z["cap"], float(stats["build_s"]), stats)
        return mesh, True
    mesh = reference_for(vol, iso, field() if kind == "analytic" else None, ref_factor,
                         kind=kind, full=full, decimate=decimate)
    stats = {k: (list(v) if isinstance(v, tuple) else v) for k, v in mesh.stats.items()}
    if path is not None:
        _save_npz(path, vertices=mesh.vertices, triangles=mesh.triangles,
                  normals=mesh.normals, cap=mesh.cap, stats=json.dumps(stats))
    return mesh, False


def _lab(rgb):
    from isobench.metrics.image import rgb_to_lab
    return rgb_to_lab(rgb)


def task_reference(scene: Scene, cache_root: str) -> dict:
    """Stage 1 (module docstring): the reference mesh, its frames and pictures; returns
    ``{"path": folder, "stats": {...}}``. Idempotent (reuses the cache)."""
    from isobench.metrics.image import eroded, sobel

    cache = Cache(cache_root)
    folder = cache.refframes_dir(scene)
    meta_path = folder / "meta.json"
    meta = reference_cached(folder)
    if meta is not None:
        return {"path": str(folder), "stats": meta}
    mesh, mesh_cached = _reference_mesh(scene, cache)
    views = scene_views(scene)
    hits = [mesh.trace(v) for v in views]
    trace_s = [h.stats["trace_s"] for h in hits]
    rgb = np.stack([shade(h) for h in hits])
    mask = np.stack([h.mask for h in hits])
    depth = np.stack([h.depth for h in hits])
    normal = np.stack([h.normal for h in hits])
    lab = _lab(rgb)
    L = lab[..., 0]
    sob = sobel(L)
    vals = sob[0][eroded(mask[0])]           # the metric's pixels: no silhouettes
    vmax = _assets.nice_ceiling(float(np.percentile(vals, 98)) if vals.size else 1.0)
    scales = dict(SCALES)
    scales["sobel"] = {"cmap": "gray", "vmin": 0.0, "vmax": vmax,
                       "label": "Sobel magnitude of L* (L* per pixel)"}
    scales["sobel_diff"] = {"cmap": "berlin", "vmin": -vmax / 2, "vmax": vmax / 2,
                            "label": "Sobel(method) - Sobel(reference)"}
    folder.mkdir(parents=True, exist_ok=True)
    _save_npz(folder / "frames.npz", mask=mask, depth=depth, normal=normal, rgb=rgb, L=L,
              lab=lab, sobel=sob)
    _assets.write_image(folder / "reference.png", rgb[0])
    _assets.write_map(folder / "reference_sobel.png", sob[0], scales["sobel"], mask[0])
    _assets.write_gif(folder / "reference_anim.gif", [_srgb8(x) for x in rgb])
    stats = {"triangles": int(len(mesh.triangles)), "build_s": float(mesh.build_s),
             "mesh_cached": bool(mesh_cached), "trace_s": float(np.mean(trace_s)),
             "scales": scales,
             "flicker_free": _json_float(_reference_flicker_free(scene, mask, depth, normal))}
    write_json_entry(meta_path, stats)        # last: the folder's entry is complete
    return {"path": str(folder), "stats": stats}


def _reference_flicker_free(scene: Scene, mask, depth, normal):
    """The reference's own :func:`metrics.temporal.flicker_free` over the scene's path (every
    method's record reports it: computed once per scene, from the arrays that
    ``frames.npz`` keeps)."""
    from isobench.methods.view import ImagePlane
    from isobench.metrics import metric
    vol = scene_volume(scene)
    planes = [ImagePlane.of(vol, v) for v in scene_views(scene)]
    return metric("flicker_free")(mask, depth, normal, planes)


def _json_float(x):
    """A float (or None) as JSON keeps it: a non-finite one as its ``repr`` string."""
    return x if x is None or np.isfinite(x) else repr(float(x))


def _from_json_float(x):
    return None if x is None else float(x)


def reference_cached(folder) -> dict | None:
    """The reference frames' ``meta.json`` if it and ``frames.npz`` are verified entries
    (:func:`bench.study.cache.read_entry`; a bad one is removed), else None."""
    folder = Path(folder)
    meta = read_json_entry(folder / "meta.json")
    if meta is None or "flicker_free" not in meta or \
            read_npz_entry(folder / "frames.npz") is None:
        return None
    return meta


def _srgb8(rgb):
    from isobench.bench.imageio import to_srgb8
    return to_srgb8(rgb)


def _reference_frames(path: str) -> dict:
    frames = read_npz_entry(Path(path) / "frames.npz")
    if frames is None:
        raise RuntimeError(f"cache entry {path}/frames.npz vanished or went bad during the run")
    return frames


# -- a method's frames ---------------------------------------------------------------------

class _PeakMemory:
    """tracemalloc's peak above the level at entry, in MiB (module docstring)."""

    def __enter__(self):
        self.started = not tracemalloc.is_tracing()
        if self.started:
            tracemalloc.start()
        tracemalloc.reset_peak()
        self.base = tracemalloc.get_traced_memory()[0]
        self.peak = 0
        return self

    @contextmanager
    def untraced(self):
        """Within the block nothing is traced (where this measure started tracemalloc):
        what was held at its start counts as held throughout, what the block allocates not
        at all (module docstring, "Peak memory": Embree's commit)."""
        if not self.started:
            yield
            return
        current, peak = tracemalloc.get_traced_memory()
        self.peak = max(self.peak, peak - self.base)
        tracemalloc.stop()
        try:
            yield
        finally:
            tracemalloc.start()
            self.base = -(current - self.base)      # the held bytes, no longer traced

    def __exit__(self, *exc):
        self.peak = max(self.peak, tracemalloc.get_traced_memory()[1] - self.base)
        self.peak_mb = max(0.0, self.peak / 2**20)
        if self.started:
            tracemalloc.stop()


def _method_params(scene: Scene, method: MethodSpec) -> dict:
    """The resampler parameters the scene gives (checked when it was read); the others take
    the defaults their spec declares."""
    return dict(method.params)


def _build_mesh(scene: Scene, method: MethodSpec, vol, commit: bool = True):
    """The mesh row's mesh (module docstring): :func:`bench.study.mesh_peers.skimage_mesh`."""
    from isobench.bench.study.mesh_peers import skimage_mesh
    return skimage_mesh(vol, scene.iso, int(method.factor), commit)


def _warm_mesh(vol, factor: int) -> None:
    """Load what the mesh build uses so that no JIT compile or first import is timed: the
    Catmull-Rom upsampler's numba kernel (factor > 1), scikit-image's marching cubes and
    embreex (a 2 x 2 x 2 cube meshed and committed)."""
    from isobench.bench.study.mesh_peers import skimage_mesh
    from isobench.methods.volume import Volume
    from isobench.metrics.reference import catmull_rom_fine_sampler
    if factor > 1:
        catmull_rom_fine_sampler(vol, factor)(np.arange(2))
    cube = np.zeros((2, 2, 2))
    cube[0, 0, 0] = 1.0
    skimage_mesh(Volume(cube), 0.5)


#: The (scene, method) pairs whose kernels this process has loaded (:func:`_needs_warmup`).
_WARMED: set = set()


def _needs_warmup(scene: Scene, method: MethodSpec) -> bool:
    """Whether this process has yet to warm up ``method``'s kernels on ``scene``'s volume
    (True once per pair and process; the next call says False): a render of the same method,
    volume and scene options loads the same numba kernels, so a later pass need not load
    them again."""
    key = (scene.name, scene.volume, tuple(scene.shape or ()), scene.decimate, scene.invert,
           scene.solver, scene.precision, scene.skip, method.label, method.gradient)
    if key in _WARMED:
        return False
    _WARMED.add(key)
    return True


def task_frames(scene: Scene, method: MethodSpec, frames: tuple[int, ...],
                ref_path: str, repeat: int = 0) -> dict:
    """Stage 2: pass ``repeat`` (0 .. scene.repeats - 1, :mod:`bench.study.spread`) over
    ``frames`` (indices into the camera path) with ``method`` (the mesh is built anew in every
    pass); returns per frame the stage timings and a digest of the render, the pass's build
    time (mesh) and, for pass 0 only, the stacked hit buffers and RGB (picklable arrays and
    numbers; :func:`merge_passes` joins the passes)."""
    vol = scene_volume(scene)
    views = [scene_views(scene)[i] for i in frames]
    material = Material()
    out = {"frames": list(frames), "repeat": int(repeat), "mask": [], "depth": [],
           "normal": [], "rgb": [], "timings": [], "digests": [], "stats": {},
           "build_s": None, "loadavg": loadavg_1min(), "resampling": None}
    if method.kind == "external":
        _external_frames(out, scene, method, vol, views, material)
    elif method.kind == "mesh":
        _warm_mesh(vol, int(method.factor))
        peak = 0.0
        if repeat == 0:                 # untimed (module docstring, "Peak memory")
            with _PeakMemory() as pm:
                mesh = _build_mesh(scene, method, vol, commit=False)
                with pm.untraced():
                    mesh.commit()
                mesh.trace(views[0])
            peak = pm.peak_mb
        mesh = _build_mesh(scene, method, vol)
        out["build_s"] = float(mesh.build_s)
        out["stats"].update(build_s=float(mesh.build_s), triangles=int(len(mesh.triangles)),
                            vertices=int(len(mesh.vertices)))
        amortised = mesh.build_s / scene.frames
        for v in views:
            t0 = time.perf_counter()
            hits = mesh.trace(v)
            t1 = time.perf_counter()
            rgb = shade(hits, material)
            t2 = time.perf_counter()
            _add_frame(out, {"resample_s": amortised, "bounds_s": 0.0, "trace_s": t1 - t0,
                             "shade_s": t2 - t1, "total_s": amortised + (t2 - t0)},
                       peak, hits, rgb)
    else:
        params = _method_params(scene, method)

        def frame(v):
            return render(vol, scene.iso, v, method.resample, method.trace, method.factor,
                          scene.solver, scene.skip, scene.precision, material,
                          gradient=method.gradient, keep_t=True, **params)

        if _needs_warmup(scene, method):
            frame(View(*scene.rotate, width=WARMUP_SIZE, height=WARMUP_SIZE, zoom=scene.zoom))
        peak = 0.0
        if repeat == 0:                 # untimed (module docstring, "Peak memory")
            with _PeakMemory() as pm:
                frame(views[0])
            peak = pm.peak_mb
        tested = skipped = 0
        out["resampling"] = [] if repeat == 0 else None
        for v in views:
            r = frame(v)
            if repeat == 0:
                out["resampling"].append(_resampling_samples(r, vol, method))
            _add_frame(out, r.timings, peak, r.hits, r.rgb)
            tested += r.hits.stats["cells_tested"]
            skipped += r.hits.stats["cells_skipped"]
            for k in ("cells_trilinear", "cells_tricubic"):      # the adaptive tracer's
                if k in r.hits.stats:
                    out["stats"][k] = out["stats"].get(k, 0) + r.hits.stats[k]
            out["stats"].setdefault("t_shape", list(r.grid.shape))   # of the batch's first
        out["stats"].update(cells_tested=int(tested), cells_skipped=int(skipped))
    for k in ("mask", "depth", "normal", "rgb"):
        out[k] = np.stack(out[k]) if repeat == 0 else None
    return out


def _external_frames(out: dict, scene: Scene, method: MethodSpec, vol, views, material):
    """An external program's frames (:mod:`bench.study.external`): run once per pass over the
    batch's views; per frame its time is the program's own (``timings.json``) or its wall
    time divided by the frames, all of it counted as ``trace_s``."""
    import tempfile

    from isobench.bench.study.external import ExternalProgram, frames_for_scoring, render_external
    prog = ExternalProgram(method.command, method.trace)
    with tempfile.TemporaryDirectory(prefix="isobench-external-") as work:
        run = render_external(prog, vol, scene.iso, views, Path(work))
    per = run.frame_s or [run.wall_s / len(views)] * len(views)
    for (hits, rgb), t in zip(frames_for_scoring(run, material), per):
        _add_frame(out, {"resample_s": 0.0, "bounds_s": 0.0, "trace_s": t, "shade_s": 0.0,
                         "total_s": t}, 0.0, hits, rgb)
    out["stats"].update(external_wall_s=float(run.wall_s), has_normals=run.has_normals,
                        has_rgb=run.has_rgb, channels=run.channels)


def _resampling_samples(r, vol, method: MethodSpec) -> dict | None:
    """T's side of the frame's resampling error (:func:`metrics.resampling_error.
    render_samples`; the fields' side is taken while scoring, :func:`task_finish`)."""
    from isobench.metrics.resampling_error import render_samples
    samples = render_samples(r, vol, method.trace)
    r.resampled = None                  # T's buffer is reused by the next frame
    return samples


def _add_frame(out: dict, stages: dict, peak_mb: float, hits: HitBuffer, rgb) -> None:
    out["timings"].append({**{k: float(stages[k]) for k in FRAME_STAGES},
                           "peak_mem_mb": float(peak_mb)})
    out["digests"].append(render_digest(hits, rgb))
    if out["repeat"] == 0:
        _append(out, hits, rgb)


def merge_passes(batches: list[dict]) -> tuple[list[dict], list[dict], list | None, float]:
    """Join the results of :func:`task_frames` over frame batches and passes: returns pass 0's
    batches (sorted by frame, with ``stats.repeat_mismatches``: renders of a later pass whose
    digest differs from pass 0's), per frame of the path ``{stage: [seconds per pass],
    "peak_mem_mb": largest}``, the mesh's build time per pass (None for ray casting) and the
    median of the tasks' 1-minute load averages (None if unknown)."""
    first = sorted((b for b in batches if b["repeat"] == 0), key=lambda b: b["frames"][0])
    per_frame: dict[int, dict] = {}
    digests: dict[int, str] = {}
    mismatches = 0
    builds = {}
    for b in sorted(batches, key=lambda b: (b["repeat"], b["frames"][0])):
        builds.setdefault(b["repeat"], b["build_s"])         # the pass's first batch
        for f, t, d in zip(b["frames"], b["timings"], b["digests"]):
            acc = per_frame.setdefault(f, {"peak_mem_mb": 0.0})
            for k in FRAME_STAGES:
                acc.setdefault(k, []).append(t[k])
            acc["peak_mem_mb"] = max(acc["peak_mem_mb"], t["peak_mem_mb"])
            mismatches += int(digests.setdefault(f, d) != d)
    first[0]["stats"]["repeat_mismatches"] = mismatches
    build_samples = None if builds.get(0) is None else [builds[r] for r in sorted(builds)]
    loads = [b["loadavg"] for b in batches if b["loadavg"] is not None]
    return (first, [per_frame[f] for f in sorted(per_frame)], build_samples,
            float(np.median(loads)) if loads else None)


def _append(out, hits, rgb):
    out["mask"].append(hits.mask)
    out["depth"].append(hits.depth)
    out["normal"].append(hits.normal)
    out["rgb"].append(rgb)


# -- scoring a method ----------------------------------------------------------------------

def _resampling_moments(scene: Scene, method: MethodSpec, vol, samples: list) -> list:
    """The frames' resampling-error moments (:func:`metrics.resampling_error.measure`) from
    the T samples their renders kept, against S's own interpolant of the method's resampler
    and the scene's reference field."""
    if not samples:
        return []
    from isobench.metrics.resampling_error import samples_moments
    return samples_moments(samples, vol, scene.iso, method.resample, scene_field(scene),
                           dict(method.params))


def _resolved_params(scene: Scene, method: MethodSpec, vol) -> dict:
    p = {"factor": float(method.factor), "solver": scene.solver,
         "precision": scene.precision, "skip": scene.skip}
    if method.kind == "external":
        import shlex
        p.update(solver=None, precision=None, skip=None, command=shlex.join(method.command))
    elif method.kind != "mesh":
        # every parameter the resampler and the tracer declare, given or the default
        given, traced = method.split_params()
        p.update(method.resampler.resolve_params(given, vol.world_scale))
        p.update(method.tracer.resolve_params(traced, vol.world_scale))
        p["gradient"] = method.gradient
    else:
        p.update(solver=None, precision="float32", skip=None,
                 upsample="none" if method.factor == 1 else "catmull-rom",
                 normals="marching cubes' own (skimage.measure.marching_cubes)")
    return p


def task_finish(scene: Scene, method: MethodSpec, batches: list[dict], ref_path: str,
                record_dir: str) -> dict:
    """Stage 3: metrics over all frames and the pictures (into ``record_dir``); returns the
    record (without its cache ``key``)."""
    from isobench.bench.study.scoring import METRIC_KEYS, Frame, score_frames
    from isobench.bench.study.truth import judged_by_own_interpolant
    from isobench.methods.view import ImagePlane
    from isobench.metrics.image import delta_e_map, rgb_to_lab, sobel

    vol = scene_volume(scene)
    ref = _reference_frames(ref_path)
    meta = read_json_entry(Path(ref_path) / "meta.json")
    if meta is None:
        raise RuntimeError(f"cache entry {ref_path}/meta.json vanished or went bad during the "
                           f"run")
    scales = meta["scales"]
    batches, timings, build_samples, loadavg = merge_passes(batches)
    cat = {k: np.concatenate([b[k] for b in batches]) for k in ("mask", "depth", "normal",
                                                                   "rgb")}
    views = scene_views(scene)
    lab = rgb_to_lab(cat["rgb"])
    L = lab[..., 0]                                  # metrics.image.lightness
    S = sobel(L)
    de = delta_e_map(cat["rgb"], ref["rgb"], lab, ref["lab"])
    frames = []
    for t, v in enumerate(views):
        hits = HitBuffer(cat["mask"][t], cat["depth"][t], cat["normal"][t])
        rh = HitBuffer(ref["mask"][t], ref["depth"][t], ref["normal"][t])
        frames.append(Frame(v, hits, cat["rgb"][t], rh, ref["rgb"][t], L[t], ref["L"][t],
                            S[t], ref["sobel"][t], ImagePlane.of(vol, v)))
    errors = _resampling_moments(scene, method, vol, [e for b in batches
                                                     for e in (b.get("resampling") or [])])
    known = {"flicker_free_reference": _from_json_float(meta["flicker_free"]),
             "delta_e_map": de}
    metrics, details = score_frames(frames, (errors, float(np.ptp(vol.value_range)))
                                    if errors else None, known)
    metrics = {k: (metrics[k] if k in scene.metrics else None) for k in METRIC_KEYS}
    if method.kind == "external":
        from isobench.bench.study.external import not_measured
        missing = not_measured(batches[0]["stats"]["has_normals"],
                               batches[0]["stats"]["has_rgb"])
        metrics.update(dict.fromkeys(missing))
        details["not_measured"] = sorted(missing)
    mean_t = timing_record(timings, build_samples, scene.repeats, loadavg)
    for b in batches[1:]:
        for k, v in b["stats"].items():
            if k.startswith("cells_"):
                batches[0]["stats"][k] += v
    details.update({k: v for k, v in batches[0]["stats"].items()})
    details["reference_triangles"] = meta["triangles"]
    # pictures
    folder = Path(record_dir)
    folder.mkdir(parents=True, exist_ok=True)
    _assets.write_image(folder / "image.png", cat["rgb"][0])
    _assets.write_map(folder / "sobel.png", S[0], scales["sobel"], cat["mask"][0])
    _assets.write_gif(folder / "anim.gif", [_srgb8(x) for x in cat["rgb"]])
    # the difference maps are drawn from these, on the scene's scales, into the output
    # folder (bench.study.report_assets.scene_scaled_maps)
    _save_npz(folder / "maps.npz", **_assets.map_arrays(
        S[0] - ref["sobel"][0], de[0], np.where(cat["mask"] & ref["mask"], L - ref["L"], 0.0),
        cat["mask"], ref["mask"]))
    return {"scene": scene.name, "label": method.label, "resample": method.resample,
            "trace": method.trace, "kind": method.kind, "series": list(method.series),
            "params": _resolved_params(scene, method, vol), "frames": len(views),
            "metrics": metrics, "timings": mean_t, "details": details, "key": "",
            "judged_by_own_interpolant": judged_by_own_interpolant(scene, method)}


RECORD_ASSETS = ("image.png", "sobel.png", "anim.gif")
#: The pictures drawn from a record's ``maps.npz`` on its scene's scales into the output folder
#: (:func:`bench.study.pictures.draw_difference_maps`), not kept in the cache.
DIFFERENCE_MAPS = ("sobel_diff.png", "delta_e.png", "error.gif")
#: The arrays a record keeps for the report's per-scene difference maps
#: (:func:`bench.study.pictures.draw_difference_maps`).
RECORD_ARRAYS = ("maps.npz",)
REFERENCE_ASSETS = ("reference.png", "reference_sobel.png", "reference_anim.gif")


