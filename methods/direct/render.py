"""The direct path's renderer: S's cell bounds, a macro-cell grid, the rays, the hit buffer.

The entry the registry's ``direct`` spec names (:mod:`methods.registry`); :func:`methods.render.
render` dispatches to it for ``--resample direct``. What it shares with the rotated path: the
view's rays (:class:`methods.view.ImagePlane`), the tracers' interpolants and proven cell bounds
(``cell_bounds`` of :mod:`methods.tracers.trilinear` and :mod:`methods.tracers.tricubic`, applied
to S: the 8 vertex values, or the hull of the 64 Bernstein coefficients), the caps, the hit
buffer (depth in S voxel units from the image plane), the eye normals
(:func:`methods.render.normals_from_t_gradient`) and the shading.
"""

from __future__ import annotations

import importlib
import time

import numpy as np

from isobench.methods import registry
from isobench.methods.direct.kernel import SKIP_CELL, SKIP_MACRO, TEST, trace_rows
from isobench.methods.errors import InputError
from isobench.methods.hits import HitBuffer, counters
from isobench.methods.parallel import run_rows
from isobench.methods.shading import Material, shade
from isobench.methods.tgrid import DEFAULT_FACTOR, make_tgrid
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume

#: the direct path's tracers: their interpolant's module (cell bounds) and whether it is cubic
TRACERS = {"trilinear": ("isobench.methods.tracers.trilinear", False),
           "tricubic": ("isobench.methods.tracers.tricubic", True)}
#: cells per macro-cell edge
MACRO = 8
ROW_CHUNK = 2


def macro_bounds(lo: np.ndarray, hi: np.ndarray, macro: int = MACRO):
    """Per macro cell (``macro``^3 cells; the last ones along an axis may be partial): the min
    of its cells' ``lo`` and the max of their ``hi``."""
    shape = [-(-n // macro) for n in lo.shape]
    pad = [(0, s * macro - n) for s, n in zip(shape, lo.shape)]
    lo_p = np.pad(lo, pad, constant_values=np.inf)
    hi_p = np.pad(hi, pad, constant_values=-np.inf)
    blocks = (shape[0], macro, shape[1], macro, shape[2], macro)
    return (np.ascontiguousarray(lo_p.reshape(blocks).min(axis=(1, 3, 5))),
            np.ascontiguousarray(hi_p.reshape(blocks).max(axis=(1, 3, 5))))


def skip_codes(lo, hi, iso: float, macro: int = MACRO) -> np.ndarray:
    """Per S cell the walk's code (:data:`methods.direct.kernel.TEST`, ``SKIP_CELL``,
    ``SKIP_MACRO``) for ``iso`` from the cells' intervals and their macro cells'."""
    mlo, mhi = macro_bounds(lo, hi, macro)
    out_macro = (iso < mlo) | (iso > mhi)
    z, y, x = (np.arange(n) // macro for n in lo.shape)
    code = np.where((iso < lo) | (iso > hi), SKIP_CELL, TEST).astype(np.uint8)
    code[out_macro[np.ix_(z, y, x)]] = SKIP_MACRO
    return code


def cell_intervals(volume: Volume, tracer: str):
    """S's per-cell intervals for ``tracer`` (the tracer's own proven ``cell_bounds``, on S)."""
    module = importlib.import_module(TRACERS[tracer][0])
    return module.cell_bounds(volume.values)


def check_tracer(trace) -> str:
    """The tracer's name if the direct path traces it, else InputError."""
    name = registry.get_tracer(trace).name
    if name not in TRACERS:
        raise InputError(f"tracer {name!r}: the direct path traces "
                         f"{', '.join(TRACERS)} only")
    return name


def render_direct(volume: Volume, iso: float, view: View, trace="tricubic",
                  factor: float = DEFAULT_FACTOR, solver: str = "robust", skip: bool = True,
                  material: Material = Material(), gradient: str = "analytic",
                  macro: int = MACRO):
    """Render S's isosurface of ``iso`` (already checked) for ``view`` by tracing rays through
    S (package doc): a :class:`methods.render.Render` whose ``resampled`` is None (no T).

    ``skip`` turns the cell and macro-cell skipping on or off (the image is the same);
    ``factor`` only sizes ``Render.grid``, the view's geometry (no T is made); the normals are
    the interpolant's gradient (``gradient`` must be ``analytic``), the trilinear cubic is
    solved with the ``robust`` solver. ``timings``: ``resample_s`` 0, ``bounds_s`` (S's cell
    intervals and the macro grid, per render), ``trace_s``, ``shade_s``, ``total_s``.
    """
    from isobench.methods.render import Render, normals_from_t_gradient
    name = check_tracer(trace)
    if registry.get_solver(solver).name != "robust":
        raise InputError(f"solver {solver!r}: the direct path solves with 'robust' only")
    if gradient != "analytic":
        raise InputError(f"gradient {gradient!r}: the direct path has no T to difference; "
                         f"expected 'analytic'")
    t0 = time.perf_counter()
    grid = make_tgrid(volume, view, factor)
    plane = ImagePlane.of(volume, view)
    if skip:
        code = skip_codes(*cell_intervals(volume, name), iso, macro)
    else:
        code = np.full(tuple(n - 1 for n in volume.shape), TEST, np.uint8)
    t1 = time.perf_counter()
    down, right = plane.pixel_camera()
    h, w = view.height, view.width
    mask = np.zeros((h, w), bool)
    depth = np.full((h, w), np.nan)
    grad = np.zeros((h, w, 3))
    tested = np.zeros((h, w), np.int32)
    skipped = np.zeros((h, w), np.int32)
    run_rows(trace_rows, h, volume.values, code, int(macro), down, right,
             np.asarray(plane.center, np.float64), float(plane.radius),
             np.ascontiguousarray(plane.camera_to_world), np.asarray(volume.world_scale),
             float(iso), TRACERS[name][1], mask, depth, grad, tested, skipped, chunk=ROW_CHUNK)
    t2 = time.perf_counter()
    hits = HitBuffer(mask, depth, normals_from_t_gradient(grad, mask), tested, skipped)
    hits.stats = {**counters(mask, tested, skipped), "sparse": "off (no T)",
                  "bounds_s": t1 - t0, "trace_s": t2 - t1}
    rgb = shade(hits, material)
    t3 = time.perf_counter()
    timings = {"resample_s": 0.0, "bounds_s": t1 - t0, "trace_s": t2 - t1,
               "shade_s": t3 - t2, "total_s": t3 - t0}
    return Render(hits, rgb, grid, timings, None)
