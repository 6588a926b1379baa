"""Score one method (a resampler and a tracer) against the reference, over one view or a path.

For every frame of the camera path (:func:`bench.study.animation.camera_path`) the method is
rendered with :func:`methods.render.render` and the reference is traced on a
:class:`metrics.reference.ReferenceMesh` built *once* for the scene (the analytic field for a
phantom, the Catmull-Rom interpolant of S otherwise), both shaded with the same material. The
metrics of :mod:`metrics.image` and :mod:`metrics.temporal` are then taken over all frames together
(pooled over the pixels of all frames):

=======================  =========================================================================
key                      definition
=======================  =========================================================================
``sobel_energy``         :func:`metrics.image.sobel_energy` ((L*/pixel)^2, paper Fig. 6c/d)
``flicker``              :func:`metrics.temporal.flicker` (L*); None for 1 frame
``flicker_free``         :func:`metrics.temporal.flicker_free` (degrees: object-space normal
                         change at reprojected surface points); None for 1 frame
``depth_err_mean``       mean ``|d - d_ref|`` on common hits (S voxels)
``depth_err_p95``        95th percentile of the same
``normal_err_deg_mean``  mean normal angle on common hits (degrees)
``delta_e_mean``         mean CIEDE2000 over pixels hit by either
``delta_e_p95``          95th percentile of the same
``flip_mean``            mean FLIP over pixels hit by either (:func:`metrics.image.flip_error`)
``coverage_fp``          ``|M & ~R| / |~R|`` (:func:`metrics.image.coverage`)
``coverage_fn``          ``|~M & R| / |R|``
``pinholes``             interior pinholes, summed over frames
``resample_*``           the resampling error (:mod:`metrics.resampling_error`; paper Sec. 8),
                         pooled over frames, vs S's own interpolant (``_vs_scheme``) and vs the
                         reference's field (``_vs_truth``); None for the mesh competitor
=======================  =========================================================================

The key list and the definitions are :data:`reports.schema.METRIC_FIELDS` (one definition).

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
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume
from isobench.metrics import metric
from isobench.metrics.image import lightness, sobel
from isobench.metrics.reference import DEFAULT_REF_FACTOR, ReferenceMesh, reference_for
from isobench.metrics.resampling_error import measure_render, pooled
from isobench.reports.schema import METRIC_KEYS  # noqa: F401  (re-exported: one definition)

DEFAULT_VIEW = View()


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
    plane: ImagePlane | None = None     # the frame's camera (for flicker_free)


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
    """The scene's reference mesh: ``fld`` (an analytic field) or, if None, the neutral
    quintic B-spline of S (:func:`metrics.reference.reference_for`)."""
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
          keep_frames: bool = True, repeats: int = 1, gradient: str = "analytic",
          **params) -> Score:
    """Render ``resample``/``trace`` and the reference over the camera path of ``view``
    (``frames`` views, ``step`` degrees of ``axis`` apart) and score them (module docstring).

    ``fld`` is the analytic field (phantoms) or None (S's Catmull-Rom interpolant); ``size``
    (W, H) overrides the view's image size; ``reference`` reuses a mesh already built for this
    volume and isovalue (else one is built with ``ref_factor``); ``params`` go to the resampler.
    ``repeats`` renders every view that many times (:func:`render_path`); the timings are then
    the median over passes with their spread (:func:`bench.study.spread.path_timings`).
    ``gradient``: the shading normals' estimator (:mod:`methods.gradients`).
    """
    iso = check_iso(volume, iso)
    if size is not None:
        view = View(view.yaw, view.pitch, view.roll, int(size[0]), int(size[1]), view.zoom)
    views = camera_path(view, frames, step, axis)
    check_frames_memory(view.width, view.height, len(views))
    t0 = time.perf_counter()
    ref = reference if reference is not None else build_reference(volume, fld, iso, ref_factor)
    errors = []

    def measure(r):                     # before the next render: T's buffer is reused
        errors.append(measure_render(r, volume, iso, resample, trace, ref.field, params))

    renders = render_path(volume, iso, views, resample, trace, factor, solver, skip,
                          precision, material, repeats=repeats, on_first=measure,
                          gradient=gradient, **params)
    result = compare(renders, trace_path(ref, views, material), views,
                     (errors, float(np.ptp(volume.value_range))))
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
         "reference": ("analytic field" if fld is not None else
                       f"{ref.stats.get('kind', 'neutral')} reference"),
         "reference_triangles": int(len(ref.triangles))}
    if gradient != "analytic":
        p["gradient"] = gradient
    p.update(params)
    result.params = p
    if not keep_frames:
        result.frames = []
    return result


def render_path(volume: Volume, iso: float, views: list[View], resample: str = "catmull-rom",
                trace: str = "tricubic", factor: float = DEFAULT_FACTOR, solver: str = "robust",
                skip: bool = True, precision: str = "float32", material: Material = Material(),
                repeats: int = 1, on_first=None, gradient: str = "analytic", **params) -> list:
    """The method's :class:`methods.render.Render` of every view of a camera path, rendered in
    ``repeats`` passes over the path (:mod:`bench.study.spread`): the first pass's renders,
    each with ``timings["samples"]`` (stage -> seconds of every pass) and
    ``timings["repeat_mismatches"]`` (later passes not bit-identical to the first).
    ``on_first(render)`` is called on every render of the first pass before the next render
    (whose T reuses the buffer; its ``resampled`` is then dropped)."""
    renders = []
    for rep in range(int(repeats)):
        for i, v in enumerate(views):
            r = render(volume, iso, v, resample, trace, factor, solver, skip, precision,
                       material, gradient=gradient, keep_t=True, **params)
            if rep == 0:
                if on_first is not None:
                    on_first(r)
                r.resampled = None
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


def compare(renders: list, ref_frames: list, views: list[View],
            resampling: tuple[list, float] | None = None) -> Score:
    """Score the method's renders against the reference's frames (same views, in order):
    the :class:`Score` with metrics, details, timings and the :class:`Frame` list (``params``
    empty). ``resampling``: the per-frame :func:`metrics.resampling_error.measure` moments and
    S's data range (else the resampling error is None)."""
    timings = {k: float(sum(r.timings[k] for r in renders))
               for k in ("resample_s", "bounds_s", "trace_s", "shade_s")}
    timings["reference_trace_s"] = float(sum(h.stats.get("trace_s", 0.0) for h, _ in ref_frames))
    t1 = time.perf_counter()
    frames = []
    for v, r, (rh, ref_rgb) in zip(views, renders, ref_frames, strict=True):
        L, ref_L = lightness(r.rgb), lightness(ref_rgb)
        frames.append(Frame(v, r.hits, r.rgb, rh, ref_rgb, L, ref_L, sobel(L), sobel(ref_L),
                            r.grid.plane))
    metrics, details = score_frames(frames, resampling)
    timings["metrics_s"] = time.perf_counter() - t1
    return Score(metrics, details, timings, {}, frames)


#: What :func:`score_frames` can be given already computed (``known``).
KNOWN_KEYS = ("flicker_free_reference", "delta_e_map")


def score_frames(frames: list[Frame], resampling: tuple[list, float] | None = None,
                 known: dict | None = None) -> tuple[dict, dict]:
    """The metric dict (keys :data:`METRIC_KEYS`) and the further statistics of rendered
    frames, pooled over all frames (module docstring). ``resampling`` as in :func:`compare`;
    ``flicker_free`` needs every frame's ``plane`` (else None). ``known`` (keys among
    :data:`KNOWN_KEYS`) holds what the caller computed already from the same frames: the
    reference's ``flicker_free`` (the same for every method of a scene: the study computes
    it once per scene) and the per-pixel CIEDE2000 map stack
    (:func:`metrics.image.delta_e_map`, which the study draws too); the values are the
    same as those computed here."""
    known = dict(known or {})
    unknown = set(known) - set(KNOWN_KEYS)
    if unknown:
        raise InputError(f"known: expected keys among {', '.join(KNOWN_KEYS)}, got "
                         f"{', '.join(sorted(unknown))}")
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
    planes = [f.plane for f in frames]
    has_planes = all(p is not None for p in planes)
    # every metric through the registry (isobench.metrics.METRICS)
    flicker_free = metric("flicker_free")
    ff = flicker_free(M, d, n, planes) if has_planes else None
    if "flicker_free_reference" in known:
        ff_ref = known["flicker_free_reference"]
    else:
        ff_ref = flicker_free(R, dr, nr, planes) if has_planes else None
    rs_metrics, rs_details = pooled(*resampling) if resampling else pooled(None, 0.0)
    cov = metric("coverage")(M, R)
    de = metric("depth_error")(d, dr, common)
    ne = metric("normal_error")(n, nr, common)
    dE = metric("delta_e_2000")(rgb, rgb_r, either, de_map=known.get("delta_e_map"))
    fl = metric("flip")(rgb, rgb_r, either)
    metrics = {
        "sobel_energy": metric("sobel_energy")(L, Lr, common),
        "flicker": metric("flicker")(L, Lr, M, R),
        "flicker_free": ff,
        "depth_err_mean": de["mean"],
        "depth_err_p95": de["p95"],
        "normal_err_deg_mean": ne["mean"],
        "delta_e_mean": dE["mean"],
        "delta_e_p95": dE["p95"],
        "flip_mean": fl["mean"],
        "coverage_fp": cov["fp"],
        "coverage_fn": cov["fn"],
        "pinholes": cov["pinholes"],
        **rs_metrics,
    }
    details = {
        "depth_err_max": de["max"], "normal_err_deg_p95": ne["p95"],
        "normal_err_deg_max": ne["max"], "delta_e_max": dE["max"],
        "flip_mean_image": fl["mean_image"],
        "flicker_free_reference": ff_ref,
        "fp_pixels": cov["fp_pixels"], "fn_pixels": cov["fn_pixels"],
        "pixels_method": int(M.sum()), "pixels_reference": int(R.sum()),
        "pixels_common": int(common.sum()),
        **rs_details,
    }
    return metrics, details
