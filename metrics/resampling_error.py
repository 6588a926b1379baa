"""The resampling error: how far the field the tracer sees is from the field before resampling.

LaMar, Hamann & Joy (1999), Section 8 (future work): "error metrics to characterize and
quantify the error introduced during the rotation-resampling phase". DESIGN.md, "Metric
definitions", *resampling error*.

Definitions. For a render with resampler R at T factor F and tracer P:

* the *tracer's field* ``g`` is T's interpolant of the tracer, the ``points`` its spec declares:
  trilinear over T (tracer ``trilinear``) or tensor Catmull-Rom over T (``tricubic``; clamped
  borders), evaluated at fractional T index (k, j, i). At a T vertex it is T's stored value.
* a *reference field* ``f`` is one of

  - ``scheme``: S's own interpolant of R's scheme, the ``field`` R's spec declares: trilinear
    (:class:`methods.field.TrilinearField`), Catmull-Rom (:class:`methods.field.CatmullRomField`)
    or Hardy's multiquadric over the same 64-point stencils with the same R^2
    (:class:`methods.field.HardyField`). A resampler that declares none gets None (n/a).
  - ``truth``: the scene's reference field (the phantom's analytic field, or for data whatever
    field the scene's reference is built from), any :class:`methods.field.Field`.

* sample points, all at least ``inset`` S index steps inside S's box on every axis (so the caps
  where S's box cuts the solid, and the boundary cells where every interpolant is clamped, are left
  out):

  - ``hits``: the render's hit points ``x = o + depth d`` (pixel ray origin ``o`` on the image
    plane, unit view direction ``d``, :meth:`methods.view.ImagePlane.rays_world`), all of them
    or a fixed-seed subset of ``hit_samples``.
  - ``vertices``: the distinct vertices of the T cells holding those hits (the T values that
    decide the drawn surface), up to ``vertex_samples`` of them (uniform without replacement,
    fixed ``seed``). Why these and not all of T: a sparse T (:mod:`methods.casting.sparse`, the
    default) holds only vertices near the isosurface, and which ones depends on the
    resampler's bounds; the cells of the hits are held by every T and are
    the same kind of set for every method, so the numbers compare.

* errors ``e = g(x) - f(x)``: RMS and max of ``|e|`` per sample set and reference; the
  relative variants divide by S's data range ``max S - min S``.
* depth shift at a hit: the signed distance ``s`` along ``d`` from the tracer's root ``x`` to
  the reference field's root near it, ``f(x + s d) = iso``, by ``newton_steps`` Newton steps
  from ``s = 0`` (as :mod:`metrics.reference` polishes depth). A hit counts only when it is not
  grazing (``|grad f . d| >= GRAZING |grad f|`` at x), ``|s| <= MAX_SHIFT`` S voxels and the
  final residual is at most 1 % of the starting one (or below 1e-9 of the data range); the
  others are counted as dropped. Reported: mean and max of ``|s|`` over counted hits.

Per frame :func:`measure` returns *moments* (counts, sums of squares, maxima; picklable), which
:func:`pooled` pools over frames into the metric values. At hits, ``g(x)`` equals the isovalue
up to the root solver's tolerance: ``hit_residual_max = max |g(x) - iso|`` is kept as a check.
"""

from __future__ import annotations

import numpy as np

from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.field import (  # noqa: F401 - the point interpolants, re-exported
    CatmullRomField,
    HardyField,
    TrilinearField,
    catmull_rom_points,
    trilinear_points,
)

VERTEX_SAMPLES = 20000
HIT_SAMPLES = 65536
SEED = 0
INSET = 1.0
NEWTON_STEPS = 3
GRAZING = 0.1
MAX_SHIFT = 2.0
REFERENCES = ("scheme", "truth")
#: The metric keys this module fills (reports.schema.METRIC_FIELDS defines them).
METRIC_KEYS = tuple(f"resample_{m}_vs_{ref}" for ref in REFERENCES
                    for m in ("rms", "max", "rms_rel", "max_rel", "hit_rms_rel",
                              "depth_shift_mean"))
#: The further statistics (a record's ``details``).
DETAIL_KEYS = tuple(f"resample_{m}_vs_{ref}" for ref in REFERENCES
                    for m in ("vertices_n", "hit_rms", "hit_max", "hit_max_rel", "hits_n",
                              "depth_shift_max", "depth_shift_dropped")) + \
    ("resample_hit_residual_max",)


# -- the two fields -----------------------------------------------------------------------

def scheme_field(volume, resampler, params: dict | None = None):
    """S's own interpolant of ``resampler``'s scheme as a Field: the ``field`` its spec
    declares (:class:`methods.registry.ResamplerSpec`), made with the resampler's parameters;
    None where the spec declares none (n/a). Parameters it does not declare (a tracer's, e.g.
    the adaptive TOL) are not its and are left out."""
    spec = registry.get_resampler(resampler)
    if spec.field is None:
        return None
    names = {p.name for p in spec.params}
    own = {k: v for k, v in (params or {}).items() if k in names}
    return registry.resolve(spec.field)(volume, **spec.resolve_params(own, volume.world_scale))


def tracer_points(tracer):
    """The tracer's interpolant over T at fractional T indices (its spec's ``points``), or
    None where the spec declares none."""
    spec = registry.get_tracer(tracer)
    return None if spec.points is None else registry.resolve(spec.points)


# -- sample points -------------------------------------------------------------------------

def _inside(s_idx: np.ndarray, shape, inset: float) -> np.ndarray:
    n = np.asarray(shape, np.float64)
    return np.all((s_idx >= inset) & (s_idx <= n - 1.0 - inset), axis=-1)


def vertex_samples(resampled, hit_t: np.ndarray, n: int = VERTEX_SAMPLES, seed: int = SEED,
                   inset: float = INSET) -> np.ndarray:
    """Integer T indices (N, 3) (k, j, i): the distinct vertices of the T cells that hold the
    hit points ``hit_t`` (fractional T indices), kept if at least ``inset`` S steps inside S's
    box, then up to ``n`` of them drawn uniformly without replacement with ``seed``."""
    nk, nj, ni = resampled.grid.shape
    if len(hit_t) == 0:
        return np.zeros((0, 3), np.int64)
    top = np.array([nk - 2, nj - 2, ni - 2])
    base = np.clip(np.floor(hit_t).astype(np.int64), 0, top)
    corners = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    # the distinct vertices in (k, j, i) order, as np.unique(axis=0) gives them: the sorted
    # linear indices without repeats (numpy 2.4's np.unique took 2.3 s where a sort takes 0.03)
    lin = np.sort(np.ravel_multi_index(
        (base[:, None, :] + corners[None]).reshape(-1, 3).T, (nk, nj, ni)))
    lin = lin[np.concatenate(([True], lin[1:] != lin[:-1]))]
    t_idx = np.stack(np.unravel_index(lin, (nk, nj, ni)), axis=1).astype(np.int64)
    t_idx = t_idx[_inside(_t_to_s(resampled, t_idx), resampled.source_shape, inset)]
    if len(t_idx) > n:
        pick = np.random.default_rng(seed).choice(len(t_idx), n, replace=False)
        t_idx = t_idx[np.sort(pick)]
    return t_idx


def _t_to_s(resampled, t_idx):
    a = resampled.t_to_s
    return np.asarray(t_idx, np.float64) @ a[:3, :3].T + a[:3, 3]


def _world_to_t(resampled, world, scale):
    a = resampled.t_to_s
    return np.linalg.solve(a[:3, :3], (world / scale - a[:3, 3]).T).T


def hit_samples(resampled, hits, scale, n: int = HIT_SAMPLES, seed: int = SEED,
                inset: float = INSET) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) of the render's hits at least ``inset`` S steps inside S's box
    (a fixed-seed subset of ``n`` if there are more), and the unit view direction (3,)."""
    origins, direction = resampled.grid.plane.rays_world()
    world = origins[hits.mask] + hits.depth[hits.mask][:, None] * direction
    world = world[_inside(world / scale, resampled.source_shape, inset)]
    if len(world) > n:
        world = world[np.sort(np.random.default_rng(seed).choice(len(world), n, replace=False))]
    return world, direction


# -- the measurement -----------------------------------------------------------------------

def _moments(err) -> dict:
    a = np.abs(np.asarray(err, np.float64))
    return {"n": int(a.size), "sumsq": float((a ** 2).sum()),
            "max": float(a.max()) if a.size else 0.0}


def _value_and_gradient(fld):
    """``points -> (value, gradient)`` of a field: one evaluation where the field computes
    both at once (``value_and_gradient``, as the point fields of :mod:`methods.field` do),
    else two."""
    joint = getattr(fld, "value_and_gradient", None)
    if joint is not None:
        return joint
    return lambda p: (fld.value(p), fld.gradient(p))


def depth_shift(fld, points, direction, iso: float, steps: int = NEWTON_STEPS,
                value_range: float = 1.0, start=None) -> tuple[np.ndarray, np.ndarray]:
    """Signed Newton depth shift ``s`` (N,) from each point along ``direction`` to the root of
    ``fld - iso`` near it, and the mask (N,) of the shifts that count (module docstring).
    ``start``: ``(value, gradient)`` of ``fld`` at ``points`` where the caller has them."""
    d = np.asarray(direction, np.float64)
    both = _value_and_gradient(fld)
    f0, g = both(points) if start is None else start
    f0 = f0 - iso
    gd = g @ d
    ok = np.abs(gd) >= GRAZING * np.linalg.norm(g, axis=1)
    s = np.zeros(len(points))
    f = f0
    for _ in range(steps):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(ok, s - f / np.where(gd == 0, np.inf, gd), s)
        s = np.clip(s, -4 * MAX_SHIFT, 4 * MAX_SHIFT)
        x = points + s[:, None] * d
        f, g = both(x)
        f = f - iso
        gd = g @ d
    converged = (np.abs(f) <= 0.01 * np.abs(f0)) | (np.abs(f) <= 1e-9 * value_range)
    return s, ok & converged & (np.abs(s) <= MAX_SHIFT)


def measure(resampled, hits, volume, iso: float, tracer: str, references: dict,
            vertex_n: int = VERTEX_SAMPLES, hit_n: int = HIT_SAMPLES, seed: int = SEED,
            inset: float = INSET) -> dict:
    """The resampling error's moments of one render (module docstring).

    ``resampled`` is the render's :class:`methods.render.Resampled` (its values must still be
    the render's: T's buffer is reused by the next resampling), ``hits`` its hit buffer,
    ``references`` maps ``"scheme"`` and ``"truth"`` to a Field or None. Returns
    ``{"vertices": {ref: moments}, "hits": {ref: moments}, "shift": {ref: {...}},
    "hit_residual_max": float | None}``; a reference that is None, or a tracer without a
    registered interpolant (hits only), gives None. The same as
    ``sample_moments(t_samples(resampled, hits, ...), volume, iso, references)``: T's side
    first (while T holds the render's values), the fields' side whenever (the study does it
    while scoring, beside another method's scoring).
    """
    _check_references(references)
    return sample_moments(t_samples(resampled, hits, volume, tracer, vertex_n, hit_n, seed,
                                    inset), volume, iso, references)


def _check_references(references) -> None:
    for name in references:
        if name not in REFERENCES:
            raise InputError(f"references: expected keys among {', '.join(REFERENCES)}, "
                             f"got {name!r}")


def t_samples(resampled, hits, volume, tracer: str, vertex_n: int = VERTEX_SAMPLES,
              hit_n: int = HIT_SAMPLES, seed: int = SEED, inset: float = INSET) -> dict:
    """What :func:`measure` needs of T (module docstring: the sample points): the hit points
    ``h_world`` (N, 3) and the view ``direction``, the tracer's interpolant there ``h_vals``
    (None without a registered one), the vertex points ``v_world`` (M, 3) and T's values
    there ``v_vals``; plain arrays (picklable), taken while T holds the render's values."""
    if resampled.values is None:
        raise InputError("render: T was computed band by band (lazy T of more than "
                         "ISOBENCH_BAND_BYTES) and is not kept; the resampling error needs all "
                         "of T: raise ISOBENCH_BAND_BYTES or render with keep_t=True")
    scale = np.asarray(volume.world_scale, np.float64)
    t = np.asarray(resampled.values)
    h_world, direction = hit_samples(resampled, hits, scale, hit_n, seed, inset)
    h_t = _world_to_t(resampled, h_world, scale)
    t_idx = vertex_samples(resampled, h_t, vertex_n, seed, inset)
    v_world = _t_to_s(resampled, t_idx) * scale
    v_vals = np.asarray(t[t_idx[:, 0], t_idx[:, 1], t_idx[:, 2]], np.float64)
    interp = tracer_points(tracer)
    h_vals = None if interp is None else interp(t, h_t)[0]
    return {"h_world": h_world, "direction": direction, "h_vals": h_vals,
            "v_world": v_world, "v_vals": v_vals}


def sample_moments(samples: dict, volume, iso: float, references: dict) -> dict:
    """:func:`measure`'s moments from T's side :func:`t_samples` and the ``references``."""
    _check_references(references)
    h_world, direction = samples["h_world"], samples["direction"]
    h_vals, v_world, v_vals = samples["h_vals"], samples["v_world"], samples["v_vals"]
    lo, hi = volume.value_range
    out = {"vertices": {}, "hits": {}, "shift": {}, "hit_residual_max": None}
    if h_vals is not None and len(h_vals):
        out["hit_residual_max"] = float(np.abs(h_vals - iso).max())
    for name in REFERENCES:
        fld = references.get(name)
        out["vertices"][name] = None if fld is None else _moments(v_vals - fld.value(v_world))
        if fld is None or h_vals is None:
            out["hits"][name] = out["shift"][name] = None
            continue
        at_hits = _value_and_gradient(fld)(h_world)     # the Newton steps start from it
        out["hits"][name] = _moments(h_vals - at_hits[0])
        s, ok = depth_shift(fld, h_world, direction, iso, value_range=float(hi - lo),
                            start=at_hits)
        out["shift"][name] = {"n": int(ok.sum()), "dropped": int((~ok).sum()),
                              "sum_abs": float(np.abs(s[ok]).sum()),
                              "max_abs": float(np.abs(s[ok]).max()) if ok.any() else 0.0}
    return out


# -- pooling over frames -------------------------------------------------------------------

def _pool(items) -> dict | None:
    items = [m for m in items if m is not None]
    if not items:
        return None
    n = sum(m["n"] for m in items)
    if n == 0:
        return {"n": 0, "rms": float("nan"), "max": float("nan")}
    return {"n": n, "rms": float(np.sqrt(sum(m["sumsq"] for m in items) / n)),
            "max": float(max(m["max"] for m in items))}


def _pool_shift(items) -> dict | None:
    items = [m for m in items if m is not None]
    if not items:
        return None
    n = sum(m["n"] for m in items)
    return {"n": n, "dropped": sum(m["dropped"] for m in items),
            "mean": float(sum(m["sum_abs"] for m in items) / n) if n else float("nan"),
            "max": float(max(m["max_abs"] for m in items)) if n else float("nan")}


def pooled(frames: list[dict] | None, value_range: float) -> tuple[dict, dict]:
    """Pool :func:`measure` moments over frames: the metric values (keys of
    :data:`METRIC_KEYS`; None where n/a) and further statistics (keys of :data:`DETAIL_KEYS`).
    ``frames`` None or all None (a method without T: the mesh competitor, the direct path)
    gives all None."""
    metrics = dict.fromkeys(METRIC_KEYS)
    details = dict.fromkeys(DETAIL_KEYS)
    frames = [f for f in frames or () if f is not None]     # None: a frame without T
    if not frames:
        return metrics, details
    rng = float(value_range) if value_range > 0 else float("nan")
    for ref in REFERENCES:
        v = _pool(f["vertices"][ref] for f in frames)
        h = _pool(f["hits"][ref] for f in frames)
        s = _pool_shift(f["shift"][ref] for f in frames)
        if v is not None:
            metrics[f"resample_rms_vs_{ref}"] = v["rms"]
            metrics[f"resample_max_vs_{ref}"] = v["max"]
            metrics[f"resample_rms_rel_vs_{ref}"] = v["rms"] / rng
            metrics[f"resample_max_rel_vs_{ref}"] = v["max"] / rng
            details[f"resample_vertices_n_vs_{ref}"] = v["n"]
        if h is not None:
            metrics[f"resample_hit_rms_rel_vs_{ref}"] = h["rms"] / rng
            details[f"resample_hit_rms_vs_{ref}"] = h["rms"]
            details[f"resample_hit_max_vs_{ref}"] = h["max"]
            details[f"resample_hit_max_rel_vs_{ref}"] = h["max"] / rng
            details[f"resample_hits_n_vs_{ref}"] = h["n"]
        if s is not None:
            metrics[f"resample_depth_shift_mean_vs_{ref}"] = s["mean"]
            details[f"resample_depth_shift_max_vs_{ref}"] = s["max"]
            details[f"resample_depth_shift_dropped_vs_{ref}"] = s["dropped"]
    res = [f["hit_residual_max"] for f in frames if f["hit_residual_max"] is not None]
    details["resample_hit_residual_max"] = float(max(res)) if res else None
    return metrics, details



def measure_render(render, volume, iso: float, resampler: str, tracer: str, truth=None,
                   params: dict | None = None, **kwargs) -> dict:
    """:func:`measure` of a :class:`methods.render.Render` (call it before the next render:
    T's buffer is reused) against S's own interpolant of ``resampler`` (with its ``params``)
    and ``truth``; None for a render without T (the direct path: no resampling error)."""
    if render.resampled is None:
        return None
    refs = {"scheme": scheme_field(volume, resampler, params), "truth": truth}
    return measure(render.resampled, render.hits, volume, iso, tracer, refs, **kwargs)


def render_samples(render, volume, tracer: str, **kwargs) -> dict | None:
    """:func:`t_samples` of a :class:`methods.render.Render` (before the next render), None
    for a render without T; :func:`samples_moments` finishes what :func:`measure_render`
    does."""
    if render.resampled is None:
        return None
    return t_samples(render.resampled, render.hits, volume, tracer, **kwargs)


def samples_moments(samples: list, volume, iso: float, resampler: str, truth=None,
                    params: dict | None = None) -> list:
    """:func:`measure_render`'s moments of every frame from its :func:`render_samples`
    (None stays None), against S's own interpolant of ``resampler`` (made once) and
    ``truth``."""
    if all(s is None for s in samples):
        return list(samples)
    refs = {"scheme": scheme_field(volume, resampler, params), "truth": truth}
    return [None if s is None else sample_moments(s, volume, iso, refs) for s in samples]
