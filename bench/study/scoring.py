"""Score one method (a resampler and a tracer) against the reference, over one view or a path.

For every frame of the camera path (:func:`bench.study.animation.camera_path`) the method is
rendered
with :func:`methods.render.render` and the reference is traced on a
:class:`metrics.reference.ReferenceMesh` built *once* for the scene (the analytic field for a
phantom, the Catmull-Rom interpolant of S otherwise), both shaded with the same material. The
metrics of :mod:`metrics.image` and :mod:`metrics.temporal` are then taken over all frames
together (pooled over the pixels of all frames):

=======================  =========================================================================
key                      definition
=======================  =========================================================================
``sobel_energy``         :func:`metrics.image.sobel_energy` ((L*/pixel)^2, paper Fig. 6c/d)
``flicker``              :func:`metrics.temporal.flicker` (L*); None for 1 frame
``flicker_free``         :func:`metrics.temporal.flicker_free` (L*); None for < 3 frames
``depth_err_mean``       mean ``|d - d_ref|`` on common hits (S voxels)
``depth_err_p95``        95th percentile of the same
``normal_err_deg_mean``  mean normal angle on common hits (degrees)
``delta_e_mean``         mean CIEDE2000 over pixels hit by either
``delta_e_p95``          95th percentile of the same
``flip_mean``            mean FLIP over pixels hit by either (:func:`metrics.image.flip_error`)
``coverage_fp``          ``|M & ~R| / |~R|`` (:func:`metrics.image.coverage`)
``coverage_fn``          ``|~M & R| / |R|``
``pinholes``             interior pinholes, summed over frames
=======================  =========================================================================

NaN (no pixel to measure) stays NaN here; the CLI's JSON writes it as null.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from isobench.bench.study.animation import camera_path
from isobench.bench.study.spread import FRAME_STAGES, bit_identical, path_timings
from isobench.methods.errors import InputError
from isobench.methods.render import check_iso, render
from isobench.methods.shading import Material, shade
from isobench.methods.tgrid import DEFAULT_FACTOR, MAX_BYTES, available_memory
from isobench.methods.view import View
from isobench.methods.volume import Volume
from isobench.metrics.image import (
    coverage,
    delta_e_2000,
    depth_error,
    flip_error,
    lightness,
    normal_error,
    sobel,
    sobel_energy,
)
from isobench.metrics.reference import DEFAULT_REF_FACTOR, ReferenceMesh, reference_for
from isobench.metrics.temporal import flicker, flicker_free

DEFAULT_VIEW = View()

METRIC_KEYS = ("sobel_energy", "flicker", "flicker_free", "depth_err_mean", "depth_err_p95",
               "normal_err_deg_mean", "delta_e_mean", "delta_e_p95", "flip_mean", "coverage_fp",
               "coverage_fn", "pinholes")


@dataclass
class Frame:
    """One frame of a scored animation: the method's and the reference's images."""

    view: View
    hits: object            # methods.hits.HitBuffer of the method
    rgb: np.ndarray         # linear RGB of the method
    ref_hits: object        # HitBuffer of the reference
    ref_rgb: np.ndarray
    L: np.ndarray           # CIE L* of rgb
    ref_L: np.ndarray
    sobel: np.ndarray       # skimage Sobel magnitude of L
    ref_sobel: np.ndarray


@dataclass
class Score:
    """The metrics (exactly :data:`METRIC_KEYS`), further statistics, timings and frames."""

    metrics: dict
    details: dict
    timings: dict
    params: dict
    frames: list[Frame] = field(default_factory=list)


def build_reference(volume: Volume, fld, iso: float,
                    ref_factor: int = DEFAULT_REF_FACTOR) -> ReferenceMesh:
    """The scene's reference mesh: ``fld`` (an analytic field) or, if None, S's Catmull-Rom
    interpolant (:func:`metrics.reference.reference_for`)."""
    return reference_for(volume, iso, fld, ref_factor)


#: Bytes one kept frame holds per pixel: the method's and the reference's hit buffers and
#: images, L* and Sobel maps (an upper estimate; see :class:`Frame`).
FRAME_BYTES_PER_PIXEL = 200


def check_frames_memory(width: int, height: int, frames: int) -> None:
    """Reject, before anything is rendered, an animation whose kept frames would not fit in
    memory (the smaller of ``ISOBENCH_MAX_BYTES`` and the free memory)."""
    need = int(width) * int(height) * int(frames) * FRAME_BYTES_PER_PIXEL
    avail = available_memory()
    budget = MAX_BYTES if avail is None else min(MAX_BYTES, avail)
    if need > budget:
        raise InputError(f"--frames, --size: {frames} frames of {width}x{height} pixels need "
                         f"about {need / 2**30:.1f} GiB, over the {budget / 2**30:.1f} GiB "
                         f"available; use fewer --frames or a smaller --size")


def score(volume: Volume, fld, iso: float, resample: str = "catmull-rom",
          trace: str = "tricubic", view: View = DEFAULT_VIEW, frames: int = 1, step: float = 1.0,
          size: tuple[int, int] | None = None, axis: str = "yaw",
          factor: float = DEFAULT_FACTOR, solver: str = "robust", precision: str = "float32",
          skip: bool = True, ref_factor: int = DEFAULT_REF_FACTOR,
          reference: ReferenceMesh | None = None, material: Material = Material(),
          keep_frames: bool = True, repeats: int = 1, **params) -> Score:
    """Render ``resample``/``trace`` and the reference over the camera path of ``view``
    (``frames`` views, ``step`` degrees of ``axis`` apart) and score them (module docstring).

    ``fld`` is the analytic field (phantoms) or None (S's Catmull-Rom interpolant); ``size``
    (W, H) overrides the view's image size; ``reference`` reuses a mesh already built for this
    volume and isovalue (else one is built with ``ref_factor``); ``params`` go to the resampler.
    ``repeats`` renders every view that many times (:func:`render_path`); the timings are then
    the median over passes with their spread (:func:`bench.study.spread.path_timings`).
    """
    iso = check_iso(volume, iso)
    if size is not None:
        view = View(view.yaw, view.pitch, view.roll, int(size[0]), int(size[1]), view.zoom)
    views = camera_path(view, frames, step, axis)
    check_frames_memory(view.width, view.height, len(views))
    t0 = time.perf_counter()
    ref = reference if reference is not None else build_reference(volume, fld, iso, ref_factor)
    renders = render_path(volume, iso, views, resample, trace, factor, solver, skip,
                          precision, material, repeats=repeats, **params)
    result = compare(renders, trace_path(ref, views, material), views)
    result.timings.update(path_timings(renders, repeats))
    result.details["repeat_mismatches"] = sum(r.timings["repeat_mismatches"] for r in renders)
    result.timings["reference_build_s"] = ref.build_s if reference is None else 0.0
    result.timings["total_s"] = time.perf_counter() - t0
    p = {"volume": volume.name, "shape": list(volume.shape), "spacing": list(volume.spacing),
         "iso": iso, "resample": resample, "trace": trace, "solver": solver,
         "precision": precision, "factor": factor, "skip": skip,
         "rotate": [view.yaw, view.pitch, view.roll], "size": [view.width, view.height],
         "zoom": view.zoom, "frames": len(views), "step": float(step), "axis": axis,
         "ref_factor": ref.ref_factor,
         "reference": "analytic field" if fld is not None else "Catmull-Rom interpolant of S",
         "reference_triangles": int(len(ref.triangles))}
    p.update(params)
    result.params = p
    if not keep_frames:
        result.frames = []
    return result


def render_path(volume: Volume, iso: float, views: list[View], resample: str = "catmull-rom",
                trace: str = "tricubic", factor: float = DEFAULT_FACTOR, solver: str = "robust",
                skip: bool = True, precision: str = "float32", material: Material = Material(),
                repeats: int = 1, **params) -> list:
    """The method's :class:`methods.render.Render` of every view of a camera path, rendered in
    ``repeats`` passes over the path (:mod:`bench.study.spread`): the first pass's renders,
    each with ``timings["samples"]`` (stage -> seconds of every pass) and
    ``timings["repeat_mismatches"]`` (later passes not bit-identical to the first)."""
    renders = []
    for rep in range(int(repeats)):
        for i, v in enumerate(views):
            r = render(volume, iso, v, resample, trace, factor, solver, skip, precision,
                       material, **params)
            if rep == 0:
                r.timings["samples"] = {k: [r.timings[k]] for k in FRAME_STAGES}
                r.timings["repeat_mismatches"] = 0
                renders.append(r)
                continue
            first = renders[i]
            for k in FRAME_STAGES:
                first.timings["samples"][k].append(r.timings[k])
            first.timings["repeat_mismatches"] += not bit_identical(first.hits, first.rgb,
                                                                    r.hits, r.rgb)
    return renders


def trace_path(ref: ReferenceMesh, views: list[View], material: Material = Material()) -> list:
    """The reference's ``(HitBuffer, linear RGB)`` of every view of a camera path."""
    out = []
    for v in views:
        hits = ref.trace(v)
        out.append((hits, shade(hits, material)))
    return out


def compare(renders: list, ref_frames: list, views: list[View]) -> Score:
    """Score the method's renders against the reference's frames (same views, in order):
    the :class:`Score` with metrics, details, timings and the :class:`Frame` list (``params``
    empty)."""
    timings = {k: float(sum(r.timings[k] for r in renders))
               for k in ("resample_s", "bounds_s", "trace_s", "shade_s")}
    timings["reference_trace_s"] = float(sum(h.stats.get("trace_s", 0.0) for h, _ in ref_frames))
    t1 = time.perf_counter()
    frames = []
    for v, r, (rh, ref_rgb) in zip(views, renders, ref_frames, strict=True):
        L, ref_L = lightness(r.rgb), lightness(ref_rgb)
        frames.append(Frame(v, r.hits, r.rgb, rh, ref_rgb, L, ref_L, sobel(L), sobel(ref_L)))
    metrics, details = score_frames(frames)
    timings["metrics_s"] = time.perf_counter() - t1
    return Score(metrics, details, timings, {}, frames)


def score_frames(frames: list[Frame]) -> tuple[dict, dict]:
    """The metric dict (keys :data:`METRIC_KEYS`) and the further statistics of rendered
    frames, pooled over all frames (module docstring)."""
    M = np.stack([f.hits.mask for f in frames])
    R = np.stack([f.ref_hits.mask for f in frames])
    d = np.stack([f.hits.depth for f in frames])
    dr = np.stack([f.ref_hits.depth for f in frames])
    n = np.stack([f.hits.normal for f in frames])
    nr = np.stack([f.ref_hits.normal for f in frames])
    rgb = np.stack([f.rgb for f in frames])
    rgb_r = np.stack([f.ref_rgb for f in frames])
    L = np.stack([f.L for f in frames])
    Lr = np.stack([f.ref_L for f in frames])
    common = M & R
    either = M | R
    cov = coverage(M, R)
    de = depth_error(d, dr, common)
    ne = normal_error(n, nr, common)
    dE = delta_e_2000(rgb, rgb_r, either)
    fl = flip_error(rgb, rgb_r, either)
    metrics = {
        "sobel_energy": sobel_energy(L, Lr, common),
        "flicker": flicker(L, Lr, M, R),
        "flicker_free": flicker_free(L, M),
        "depth_err_mean": de["mean"],
        "depth_err_p95": de["p95"],
        "normal_err_deg_mean": ne["mean"],
        "delta_e_mean": dE["mean"],
        "delta_e_p95": dE["p95"],
        "flip_mean": fl["mean"],
        "coverage_fp": cov["fp"],
        "coverage_fn": cov["fn"],
        "pinholes": cov["pinholes"],
    }
    details = {
        "depth_err_max": de["max"], "normal_err_deg_p95": ne["p95"],
        "normal_err_deg_max": ne["max"], "delta_e_max": dE["max"],
        "flip_mean_image": fl["mean_image"],
        "flicker_free_reference": flicker_free(Lr, R),
        "fp_pixels": cov["fp_pixels"], "fn_pixels": cov["fn_pixels"],
        "pixels_method": int(M.sum()), "pixels_reference": int(R.sum()),
        "pixels_common": int(common.sum()),
    }
    return metrics, details
