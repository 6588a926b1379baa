"""The Python API: resample a volume for a view, cast rays, shade; or all three in one call.

LaMar, Hamann & Joy (1999), Section 6 ("Implementation"): resample S into T, compute the cell
and column intervals, cast a ray per pixel, shade the nearest hit.
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from isobench.methods import registry, tgrid, workspace
from isobench.methods.casting import caps, lazy, sparse
from isobench.methods.casting.bounds import (
    PREFIX_CAPACITY,
    active_ranges,
    full_ranges,
    prefix_bounds,
)
from isobench.methods.casting.caster import PROFILE_SNAP, kernel_for, run_kernel
from isobench.methods.casting.lazy import seen_columns
from isobench.methods.casting.sparse import SparsePlan
from isobench.methods.errors import InputError
from isobench.methods.gradients import central_gradient, check_gradient, sparse_holds_central
from isobench.methods.hits import HitBuffer
from isobench.methods.hits import counters as image_counters
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import ray_major
from isobench.methods.shading import Material, shade
from isobench.methods.tgrid import DEFAULT_FACTOR, TGrid, make_tgrid
from isobench.methods.view import View
from isobench.methods.volume import Volume

PRECISIONS = {"float32": np.float32, "float64": np.float64}


def _dtype(precision: str):
    try:
        return PRECISIONS[precision]
    except KeyError:
        raise InputError(f"precision: expected one of {', '.join(PRECISIONS)}, "
                         f"got {precision!r}") from None


@dataclass
class Resampled:
    """T's values for one view, its geometry, and how they were made."""

    values: np.ndarray
    grid: TGrid
    method: str
    seconds: float
    background: float
    plan: SparsePlan | None = None
    source_shape: tuple[int, int, int] | None = None
    #: why sparse T was asked for but not used (methods.casting.sparse.why_dense), else None
    sparse_note: str | None = None
    #: S's data range (min, max): the unit of relative tracer parameters (adaptive TOL)
    value_range: tuple[float, float] | None = None

    @property
    def t_to_s(self) -> np.ndarray:
        """4x4 affine from T index (k, j, i, 1) to S index (z, y, x, 1)."""
        return self.grid.t_to_s


def resample(volume: Volume, view: View, method="catmull-rom",
             factor: float = DEFAULT_FACTOR, precision: str = "float32",
             background: float | None = None, sparse_for: tuple | None = None,
             **params) -> Resampled:
    """Resample S into the ray-aligned grid T of ``view`` with a registered resampler.

    Section 4 of the paper. ``method`` is a name or a :class:`~methods.registry.ResamplerSpec`;
    ``background`` (default: S's minimum) is the value of T vertices outside S; ``params`` are
    the resampler's declared parameters (:attr:`~methods.registry.ResamplerSpec.params`; an
    undeclared name is an error). With ``sparse_for=(iso, tracer)`` only the T vertices that
    cells able to hold that isosurface read are computed (:mod:`methods.casting.sparse`; dense,
    with ``sparse_note`` saying why, where the pair declares no bound); the other entries of
    ``values`` are then undefined and ``plan`` records which are set.
    """
    t0 = time.perf_counter()
    job = _ResampleJob.of(volume, view, method, factor, precision, background, sparse_for, params)
    plan = job.plan
    values = job.run(None if plan is None else (plan.vert_start, plan.vert_stop))
    return Resampled(values, job.grid, job.spec.name, time.perf_counter() - t0, job.background,
                     plan, volume.shape, job.note, job.value_range)


@dataclass
class _ResampleJob:
    """One view's resampling, checked and planned: run it on all of T or on vertex ranges."""

    volume: Volume
    spec: registry.ResamplerSpec
    params: dict
    dtype: type
    grid: TGrid
    background: float
    plan: SparsePlan | None
    note: str | None
    #: S's (min, max), read once (a pass over S)
    value_range: tuple[float, float]
    #: lazy T's planned columns, those some pixel's ray runs through (None: not planned lazily)
    seen: np.ndarray | None = None

    @classmethod
    def of(cls, volume, view, method, factor, precision, background, sparse_for, params,
           lazy: bool = False, banded: bool = False):
        """``lazy``: for lazy T, which takes the box plan where the pair declares no bound
        (:func:`methods.casting.sparse.box_plan`) and plans only the columns of T some
        pixel's ray runs through (:func:`methods.casting.lazy.seen_columns`: lazy T casts no
        others); ``banded``: T will then be computed in
        bands where the resampler computes bands
        (:attr:`~methods.registry.ResamplerSpec.bands`), which the memory check counts
        (:func:`methods.tgrid.make_tgrid`)."""
        spec = registry.get_resampler(method)
        if spec.direct:
            raise InputError(f"resampler {spec.name!r}: renders directly from S and makes no T")
        params = spec.check_params(params)
        dtype = _dtype(precision)
        note = tracer = None
        if sparse_for is not None:
            tracer = registry.get_tracer(sparse_for[1])
            note = sparse.why_dense(spec, tracer, lazy)
        box = note is not None and lazy and sparse.box_applies(spec, tracer)
        planned = sparse_for is not None and (note is None or box)
        grid = make_tgrid(volume, view, factor, itemsize=np.dtype(dtype).itemsize,
                          banded=banded and lazy and spec.bands and planned)
        value_range = tuple(map(float, volume.value_range))
        background = value_range[0] if background is None else float(background)
        sparse_plan = None
        seen = seen_columns(grid) if lazy and planned else None
        if box:
            sparse_plan = sparse.box_plan(volume, grid, tracer, seen)
        elif planned:
            sparse_plan = sparse.plan(volume, grid, spec, tracer, float(sparse_for[0]),
                                      background, params, seen, defer_stops=lazy)
        return cls(volume, spec, params, dtype, grid, background, sparse_plan, note,
                   value_range, seen)

    def run(self, ranges=None, into: np.ndarray | None = None,
            rows: tuple[int, int] | None = None) -> np.ndarray:
        """T's values (k, j, i) at the vertex ``ranges`` (per ray-major vertex row ``(start,
        stop)``; default all); with ``into`` (T from an earlier call), into that array, whose
        other entries are kept. With ``rows`` ``(v0, v1)``, of T's rows ``v0 .. v1-1`` along j
        only (a band; the resampler must declare ``bands``): ``ranges`` and the result are the
        band's."""
        params = dict(self.params)
        if ranges is not None:
            params["ranges"] = ranges
        if rows is not None:
            params["row0"], params["rows"] = int(rows[0]), int(rows[1] - rows[0])
        function = registry.resolve(self.spec.function)
        args = (self.volume.values, self.grid.t_to_s, self.grid.shape, self.background,
                self.dtype, self.volume.world_scale)
        if into is None:
            return function(*args, **params)
        target = ray_major(into)
        with workspace.reuse("T", target):
            values = function(*args, **params)
        if not np.may_share_memory(values, into):      # a resampler not using the workspace
            lazy.copy_ranges(ray_major(values), target, *ranges)
        return into


@dataclass
class CastResult:
    hits: HitBuffer
    bounds_s: float
    trace_s: float


def cast(resampled: Resampled, iso: float, tracer="tricubic", solver="robust",
         skip: bool = True, gradient: str = "analytic", ranges=None,
         rays=None, band: tuple[int, int] | None = None, rows: slice | None = None,
         counters: bool = True, sure: np.ndarray | None = None, **params) -> HitBuffer:
    """Cast one axis-aligned ray per pixel through T and return the hit buffer.

    Sections 5-6 of the paper; see :mod:`methods.casting.caster`. ``skip`` turns interval skipping
    of columns and cells on or off (the image is the same either way). ``hits.stats`` holds the
    counters and the seconds spent on bounds and tracing; ``tracer`` and ``solver`` are names or
    specs (:mod:`methods.registry`). ``gradient``: the normals' estimator, :mod:`methods.gradients`
    (``analytic``: the tracer's interpolant; ``central``: central differences of T at the hit; caps
    keep their face's normal either way). ``ranges``: per column of cells the k range
    ``(start, stop)`` to walk, within the sparse plan's (lazy T, :mod:`methods.casting.lazy`);
    default the plan's, or with no plan every cell that can differ from the background.
    ``rays``: (rows, columns), int indices of the image rows (within ``rows``) and columns
    to cast (default all): the hit buffer then holds those pixels alone, ``(len(rows),
    len(columns))``. ``band``: ``(v0, v1)``, ``resampled.values``
    holds only T's vertex rows ``v0 .. v1-1`` along j (a band of lazy T,
    :mod:`methods.casting.lazy`); then ``ranges`` are given for the band's cell rows
    ``v0 .. v1-2``. ``rows`` (a slice of the image rows, default all): the pixels cast, whose
    hit buffer is returned. ``counters`` False leaves the image's counts (cells tested and
    skipped, pixels hit) out of ``hits.stats`` (lazy T counts its merged hit buffer).
    ``sure`` (bool per column of cells, as the ranges): the columns whose rays' caps are sure
    (:func:`methods.casting.caps.sure_columns`), recorded as caps without reading T. A
    tracer that declares a ``prefilter`` (:class:`~methods.registry.TracerSpec`) traces the
    prefiltered T; that time counts as bounds.
    ``params``: the tracer's declared parameters; a tracer module with ``kernel_args`` passes
    extra arguments to its kernel (the adaptive one), computed over the cells walked.
    """
    gradient = check_gradient(gradient)
    spec = registry.get_tracer(tracer)
    params = spec.resolve_params(params)
    solver = registry.get_solver(solver)
    if not (isinstance(iso, (int, float, np.floating)) and math.isfinite(iso)):
        raise InputError(f"iso: expected a finite number, got {iso!r}")
    module = importlib.import_module(spec.module)
    kernel = kernel_for(spec.module, solver)
    grid = resampled.grid
    values = ray_major(resampled.values)
    t0 = time.perf_counter()
    # what the tracer's interpolant is built on: T's values, or its prefilter of them (the
    # central differences read the values either way)
    t = values if spec.prefilter is None else registry.resolve(spec.prefilter)(values)
    plan = resampled.plan
    bg = t.dtype.type(resampled.background)
    if plan is not None and spec.module != plan.tracer_module:
        raise InputError(f"tracer {spec.name!r}: T was resampled sparsely for another tracer")
    if plan is not None and gradient == "central" and not sparse_holds_central(module):
        raise InputError(f"gradient 'central': T was resampled sparsely for tracer "
                         f"{spec.name!r}, whose stencil misses the central differences")
    v0, v1 = (0, t.shape[0]) if band is None else band
    if band is not None and (ranges is None or v1 - v0 != t.shape[0]):
        raise InputError(f"band: expected T's rows {v0}..{v1 - 1} and their cell ranges")
    nj_all = grid.shape[1]
    if ranges is not None:
        cstart, cstop = ranges
    elif plan is not None:
        cstart, cstop = plan.cell_start, plan.cell_stop
    elif skip:
        # cells whose whole stencil is background cannot hold a crossing (methods.casting.bounds)
        cstart, cstop = active_ranges(t, bg, module.LO, module.N_TAPS)
    else:
        cstart, cstop = full_ranges(tuple(n - 1 for n in t.shape))
    extra, extra_stats = (module.kernel_args(t, resampled, cstart, cstop, **params)
                          if hasattr(module, "kernel_args") else ((), {}))
    t_ranges = time.perf_counter()
    jrow, icol = grid.pixel_t_coords()
    if rows is not None:
        jrow = jrow[rows]
    if rays is not None:
        jrow, icol = jrow[rays[0]], icol[rays[1]]
    h, w = len(jrow), len(icol)
    mask = np.zeros((h, w), bool)
    kpos = np.empty((h, w))                  # read only where mask (depth_of_hits)
    grad = np.zeros((h, w, 3))
    tested = np.zeros((h, w), np.int32)
    skipped = np.zeros((h, w), np.int32)
    need = np.zeros(cstart.shape, np.uint8)
    walkers = np.zeros((h, w), np.uint8)
    sure = np.zeros((0, 0), np.bool_) if sure is None else np.ascontiguousarray(sure, np.bool_)
    if sure.size and sure.shape != cstart.shape:
        raise InputError(f"sure: expected a flag per column of cells {cstart.shape}, "
                         f"got {sure.shape}")
    geometry = (np.ascontiguousarray(grid.t_to_s),
                np.ascontiguousarray(grid.plane.camera_to_world),
                np.asarray(resampled.source_shape, np.float64))

    def trace(cell_lo, cell_hi, first, done, base, caps_only):
        run_kernel(kernel, h, t, cell_lo, cell_hi, first, done, base, cstart, cstop, jrow, icol,
                   float(iso), PROFILE_SNAP, bool(skip), *geometry, mask, kpos, grad, tested,
                   skipped, need, walkers, caps_only, v0, nj_all, sure, *extra)

    # first pass: the caps, and which columns other rays walk (methods.casting.caster, "Two passes")
    none = np.full(cstart.shape, -1, np.int64)
    dummy = np.empty((1, 1, 1), np.float32)
    trace(dummy, dummy, none, cstop, cstart, True)
    caps = mask.copy()
    t_caps = time.perf_counter()
    if skip:
        nj, ni, nk = t.shape
        shape = (v1 - v0 - 1, ni - 1, min(nk - 1, PREFIX_CAPACITY))
        cell_lo = workspace.empty("cell_lo", shape, np.float32)
        cell_hi = workspace.empty("cell_hi", shape, np.float32)
        # a band's cell intervals: its own rows' stencils lie inside it, so clamping at the
        # band's ends changes none of them
        first, done, base = prefix_bounds(module.cell_bounds, t, cstart, cstop, cell_lo,
                                          cell_hi, iso, walked=need.view(np.bool_))
    else:
        cell_lo = cell_hi = dummy
        first, done, base = none, cstop, cstart
    t1 = time.perf_counter()
    trace(cell_lo, cell_hi, first, done, base, False)
    if gradient == "central":
        central_gradient(values, jrow, icol, kpos, mask & ~caps, grad, v0, nj_all)
    t2 = time.perf_counter()
    hits = HitBuffer(mask, grid.depth_of_hits(kpos, mask), normals_from_t_gradient(grad, mask),
                     tested, skipped)
    hits.stats = {"sparse": ("on" if plan is not None and plan.bounded
                             else resampled.sparse_note or "off"),
                  "bounds_s": (t_ranges - t0) + (t1 - t_caps),
                  "trace_s": (t_caps - t_ranges) + (t2 - t1), **extra_stats}
    if counters:
        hits.stats.update(image_counters(mask, tested, skipped))
    return hits


def resample_and_cast(volume: Volume, view: View, iso: float, method="catmull-rom",
                      tracer="tricubic", factor: float = DEFAULT_FACTOR,
                      precision: str = "float32", solver: str = "robust",
                      gradient: str = "analytic", background: float | None = None,
                      initial_window: int = lazy.INITIAL_WINDOW, keep_t: bool = False,
                      growth: int = lazy.GROWTH, guess_caps: bool = True,
                      sure_caps: bool = True, **params) -> tuple[Resampled, HitBuffer]:
    """Lazy T: resample and cast window by window, front to back, only the cells the rays
    reach up to their first hit (:mod:`methods.casting.lazy`); the hit buffer is
    :func:`cast`'s of :func:`resample` with ``sparse_for=(iso, tracer)``, bit for bit. A
    pair that declares no bound takes the box plan (:func:`methods.casting.sparse.box_plan`):
    the same image as dense T (mask, depth and normals bit for bit; the counters count the
    box's cells), with T computed only up to the rays' first hits. A tracer that prefilters T
    has no plan, and then this is :func:`render` of dense T. T is computed in bands of rows
    (:func:`methods.casting.lazy.bands`, within :data:`methods.tgrid.BAND_BYTES`), one after
    the other in the same buffer; with more than one band ``Resampled.values`` is then None
    (T is never whole). ``keep_t``: one band, all of T, kept in ``Resampled.values`` (for a
    measure of T after the render: the resampling error). ``hits.stats`` adds
    ``lazy_passes`` (summed over the bands), ``cells_windowed``, ``vertices_resampled`` and
    ``bands``; ``Resampled.seconds`` is the plan and every pass's resampling.
    ``initial_window``, ``growth``: a column's first window and how many times longer each
    next one is (:data:`methods.casting.lazy.INITIAL_WINDOW`, :data:`~methods.casting.lazy.
    GROWTH`); ``guess_caps``: the columns whose rays likely end at a cap start with their entry
    cells only (:func:`methods.casting.lazy.first_windows`); ``sure_caps``: the rays whose cap
    S's intervals prove are recorded without T, and the columns of such rays alone get no
    window (:mod:`methods.casting.caps`; a bounded plan only). The image does not depend on
    these four."""
    with workspace.frame():             # what the frame derives from S, read once
        return _resample_and_cast(volume, view, iso, method, tracer, factor, precision, solver,
                                  gradient, background, initial_window, keep_t, growth,
                                  guess_caps, sure_caps, **params)


def _resample_and_cast(volume, view, iso, method, tracer, factor, precision, solver, gradient,
                       background, initial_window, keep_t, growth, guess_caps, sure_caps,
                       **params):
    t0 = time.perf_counter()
    job = _ResampleJob.of(volume, view, method, factor, precision, background, (iso, tracer),
                          params, lazy=True, banded=not keep_t)
    plan, grid = job.plan, job.grid
    if plan is None:
        res = Resampled(job.run(), grid, job.spec.name, time.perf_counter() - t0,
                        job.background, None, volume.shape, job.note, job.value_range)
        return res, cast(res, iso, tracer, solver, True, gradient)
    module = importlib.import_module(plan.tracer_module)
    nk, nj, ni = grid.shape
    jrow, icol = grid.pixel_t_coords()
    pj, pi = lazy.pixel_columns(jrow, nj), lazy.pixel_columns(icol, ni)
    res = Resampled(None, grid, job.spec.name, time.perf_counter() - t0, job.background, plan,
                    volume.shape, job.note, job.value_range)
    # the columns whose rays' caps S's intervals prove (methods.casting.caps): no T for them
    sure = None
    if sure_caps and plan.shells is not None:
        sure = caps.sure_columns(plan, grid, volume.shape, iso,
                                 registry.get_tracer(tracer).overshoot, module.LO, module.N_TAPS)
    row_bytes = ni * nk * np.dtype(job.dtype).itemsize
    bands = (lazy.bands(nj, row_bytes, module.LO, module.N_TAPS)
             if job.spec.bands and not keep_t else [(0, nj - 1, 0, nj)])

    def resample_more(v0, v1):
        def run(vfrom, vto):
            t = time.perf_counter()
            rows = (v0, v1) if len(bands) > 1 else None
            if res.values is None:
                # 4 KiB pages only for a T larger than a band (keep_t), of which few pages
                # are touched (methods.workspace._allocate)
                with workspace.small_pages(row_bytes * (v1 - v0) > tgrid.BAND_BYTES):
                    res.values = job.run((vfrom, vto), rows=rows)
            else:
                res.values = job.run((vfrom, vto), res.values, rows=rows)
            res.seconds += time.perf_counter() - t
        return run

    def cast_window(v0, v1, rows):
        def run(cstart, cstop, rays):
            return cast(res, iso, tracer, solver, True, gradient, ranges=(cstart, cstop),
                        rays=rays, band=(v0, v1), rows=rows, counters=False,
                        sure=None if sure is None else sure[v0:v1 - 1])
        return run

    hits = HitBuffer.empty(len(jrow), len(icol))
    hits.cells_tested = np.zeros(hits.shape, np.int32)
    hits.cells_skipped = np.zeros(hits.shape, np.int32)
    totals: dict = {}
    for c0, c1, v0, v1 in bands:
        rows = lazy.band_rows(pj, c0, c1)
        if rows is None:
            continue
        if len(bands) > 1:
            res.values = None       # the band's rows go into the same buffer
        # the columns of the band's own image rows (its cell rows c0 .. c1-1)
        seen = np.zeros((v1 - v0 - 1, ni - 1), bool)
        seen[c0 - v0:c1 - v0] = job.seen[c0:c1]
        band_plan = plan.rows(v0, v1)
        first = lazy.first_windows(band_plan, grid.t_to_s, volume.values, iso, initial_window,
                                   v0, guess_caps,
                                   None if sure is None else sure[v0:v1 - 1])
        windows = lazy.Windows(band_plan, module.LO, module.N_TAPS, nk, seen, initial_window,
                               growth, first)
        band = lazy.trace_lazily(windows, pj[rows] - v0, pi, resample_more(v0, v1),
                                 cast_window(v0, v1, rows))
        lazy.copy_hits(hits, rows, band)
        lazy.add_stats(totals, band.stats)
    hits.stats = lazy.final_stats(totals, hits, len(bands))
    if len(bands) > 1:
        res.values = None               # T was never whole: only its last band is in memory
    return res, hits


def normals_from_t_gradient(grad: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Eye-space unit normals (x right, y up, z toward viewer) from T-index gradients.

    T is isotropic in world units, so the gradient in T index (k, j, i) = camera (depth, down,
    right) has the world gradient's direction: eye = (g_i, -g_j, -g_k), normalised. Normals are
    flipped to face the viewer; a zero gradient gives (0, 0, 1); pixels without a hit get 0.
    """
    out = np.zeros(mask.shape + (3,), np.float32)
    run_rows(_eye_normals, mask.shape[0], np.ascontiguousarray(grad, np.float64),
             np.ascontiguousarray(mask), out)
    return out


@nb.njit(cache=True, nogil=True)
def _eye_normals(r0, r1, grad, mask, out):
    h, w = mask.shape
    for r in range(r0, r1):
        for c in range(w):
            if not mask[r, c]:
                continue
            x = grad[r, c, 2]
            y = -grad[r, c, 1]
            z = -grad[r, c, 0]
            norm = np.sqrt(x * x + y * y + z * z)
            if not norm > 0.0:
                out[r, c, 2] = 1.0
                continue
            # flipped on the sign of the *normalised* z, as a unit vector faces the viewer
            s = -1.0 if z / norm < 0.0 else 1.0
            out[r, c, 0] = s * (x / norm)
            out[r, c, 1] = s * (y / norm)
            out[r, c, 2] = s * (z / norm)


@dataclass
class Render:
    """One rendered image: the hit buffer, the shaded linear RGB and per-stage timings."""

    hits: HitBuffer
    rgb: np.ndarray
    grid: TGrid
    timings: dict = field(default_factory=dict)
    #: T itself; its values are valid only until the next resampling reuses T's buffer
    resampled: Resampled | None = None


def check_iso(volume: Volume, iso, what: str = "iso") -> float:
    """Reject an isovalue that is not finite or lies outside S's value range."""
    try:
        iso = float(iso)
    except (TypeError, ValueError):
        raise InputError(f"{what}: expected a number, got {iso!r}") from None
    lo, hi = volume.value_range
    if not math.isfinite(iso) or not lo <= iso <= hi:
        raise InputError(f"{what}: expected a finite value within the data range "
                         f"[{lo:g}, {hi:g}] of {volume.name}, got {iso!r}")
    return iso


def render(volume: Volume, iso: float, view: View, resample_method="catmull-rom",
           trace="tricubic", factor: float = DEFAULT_FACTOR, solver: str = "robust",
           skip: bool = True, precision: str = "float32", material: Material = Material(),
           sparse: bool = True, gradient: str = "analytic", lazy_t: bool = True,
           keep_t: bool = False, **params) -> Render:
    """Resample, cast and shade in one call (Section 6 of the paper); times every stage.

    ``sparse`` (the default) resamples only the part of T the isosurface can reach
    (:mod:`methods.casting.sparse`; the image is identical to dense resampling); it applies only
    with interval skipping on (``skip=False`` walks every cell of a dense T). ``params`` are the
    resampler's and the tracer's declared parameters (e.g. the adaptive tracer's ``tol``);
    methods and the solver are names or specs. ``gradient`` picks
    the normals' estimator (:func:`cast`); ``central`` keeps T sparse only where the tracer's
    stencil holds its differences (:func:`methods.gradients.sparse_holds_central`). With
    ``sparse`` and ``lazy_t`` (the default) T is computed front to back only as far as the rays
    reach (:func:`resample_and_cast`, :mod:`methods.casting.lazy`; the same image again), in
    bands of T's rows unless ``keep_t`` (then ``Render.resampled`` holds all of T, for the
    resampling error; a large T then needs its full memory).
    A resampler whose spec is ``direct`` (:class:`methods.registry.ResamplerSpec`; the
    ``direct`` path, :mod:`methods.direct`) makes no T: its function renders from S, and
    ``sparse``, ``lazy_t`` and ``precision`` (T's) do not apply.
    """
    with workspace.frame():             # S's CRC and range, read once
        iso = check_iso(volume, iso)
        gradient = check_gradient(gradient)
        spec = registry.get_resampler(resample_method)
        tracer_spec = registry.get_tracer(trace)
        spec.check_tracer(tracer_spec.name)
        tracer_params = {p.name: params.pop(p.name) for p in tracer_spec.params if p.name in params}
        if spec.direct:                 # no T: the spec renders (methods.registry.ResamplerSpec)
            spec.check_params(params)
            return registry.resolve(spec.function)(volume, iso, view, trace, factor, solver, skip,
                                                   material, gradient)
        tracer_module = importlib.import_module(tracer_spec.module)
        sparse = sparse and skip and (gradient == "analytic" or sparse_holds_central(tracer_module))
        # a kernel's extra arguments are computed over the cells one cast walks (the adaptive
        # tracer's brick degrees): lazy T's windows would change them, so such a tracer casts once
        lazy_t = lazy_t and not hasattr(tracer_module, "kernel_args")
        t0 = time.perf_counter()
        if sparse and lazy_t:
            res, hits = resample_and_cast(volume, view, iso, resample_method, trace, factor,
                                          precision, solver, gradient, keep_t=keep_t, **params)
        else:
            res = resample(volume, view, resample_method, factor, precision,
                           sparse_for=(iso, trace) if sparse else None, **params)
            hits = cast(res, iso, trace, solver, skip, gradient, **tracer_params)
        t1 = time.perf_counter()
        rgb = shade(hits, material)
        t2 = time.perf_counter()
        timings = {"resample_s": res.seconds, "bounds_s": hits.stats["bounds_s"],
                   "trace_s": hits.stats["trace_s"], "shade_s": t2 - t1, "total_s": t2 - t0}
        return Render(hits, rgb, res.grid, timings, res)
