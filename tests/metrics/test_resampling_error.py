"""Known answers for the resampling error (metrics.resampling_error).

Bound used throughout: T is stored in float32, so a T value differs from the float64 value the
resampler computed by at most half an ulp, ``2^-24 |v|`` (round to nearest); the float64
interpolation itself adds ~1e-15 |v|. So ``|T - f| <= F32 max|f| + 1e-12`` wherever the
resampler reproduces f exactly, with ``F32 = 2^-24 (1 + 1e-6)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from isobench.bench.volumes.phantoms import PHANTOMS
from isobench.methods.render import render, resample
from isobench.methods.view import View
from isobench.methods.volume import make_volume
from isobench.metrics.resampling_error import (
    METRIC_KEYS,
    HardyField,
    TrilinearField,
    depth_shift,
    measure,
    pooled,
    scheme_field,
)

F32 = 2.0 ** -24 * (1 + 1e-6)
VIEW = View(31.0, 17.0, 9.0, width=48, height=48)


class Poly:
    """f(p) = c . p + b + q (p_x)^2 in world (z, y, x), with its gradient."""

    def __init__(self, c=(0.0, 0.0, 0.0), b=0.0, q=0.0):
        self.c, self.b, self.q = np.asarray(c, float), float(b), float(q)

    def value(self, p):
        p = np.asarray(p, float)
        return p @ self.c + self.b + self.q * p[..., 2] ** 2

    def gradient(self, p):
        p = np.asarray(p, float)
        g = np.broadcast_to(self.c, p.shape).copy()
        g[..., 2] += 2 * self.q * p[..., 2]
        return g


def _volume(fld, shape=(12, 13, 14), spacing=(1.0, 1.0, 1.5)):
    ws = np.asarray(spacing) / min(spacing)
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    return make_volume(fld.value(idx * ws), spacing, "poly", dtype=np.float64)


def _bound(vol):
    return F32 * float(np.abs(vol.values).max()) + 1e-12


@pytest.mark.parametrize("method", ["trilinear", "catmull-rom"])
@pytest.mark.parametrize("factor", [1.0, 2.0, 3.0])
def test_linear_field_has_zero_error_at_t_vertices(method, factor):
    fld = Poly(c=(0.7, -0.4, 0.25), b=3.0)
    vol = _volume(fld)
    res = resample(vol, VIEW, method, factor)
    m = measure(res, render(vol, 5.0, VIEW, method, "tricubic", factor).hits, vol, 5.0,
                "tricubic", {"scheme": scheme_field(vol, method), "truth": fld})
    for ref in ("scheme", "truth"):
        assert m["vertices"][ref]["n"] > 200
        assert m["vertices"][ref]["max"] <= _bound(vol)


def test_quadratic_trilinear_matches_the_closed_form():
    """f = x^2 (world x, S spacing h = 1.5 along x): S's trilinear interpolant at fraction u of
    a cell is x^2 + h^2 u (1 - u); at T's vertices T holds exactly that (up to float32)."""
    h = 1.5
    fld = Poly(q=1.0)
    vol = _volume(fld)
    res = resample(vol, VIEW, "trilinear", 2.0)
    hits = render(vol, 40.0, VIEW, "trilinear", "trilinear", 2.0).hits
    m = measure(res, hits, vol, 40.0, "trilinear", {"truth": fld})
    # the same points, recomputed here: the sample indices come from the same fixed seed
    from isobench.metrics.resampling_error import _t_to_s, _world_to_t, hit_samples, vertex_samples
    h_world = hit_samples(res, hits, vol.world_scale)[0]
    s_idx = _t_to_s(res, vertex_samples(res, _world_to_t(res, h_world, vol.world_scale)))
    u = s_idx[:, 2] - np.floor(s_idx[:, 2])
    exact = h * h * u * (1 - u)
    got = m["vertices"]["truth"]
    assert got["n"] == len(exact) > 200
    assert exact.max() > 0.5            # the points reach the middle of cells (h^2/4 = 0.5625)
    tol = _bound(vol)
    assert got["max"] == pytest.approx(exact.max(), abs=tol)
    assert np.sqrt(got["sumsq"] / got["n"]) == pytest.approx(np.sqrt((exact ** 2).mean()),
                                                             abs=tol)
    mm, _ = pooled([m], vol.value_range[1] - vol.value_range[0])
    assert mm["resample_max_vs_truth"] == pytest.approx(exact.max(), abs=tol)
    assert mm["resample_rms_rel_vs_truth"] == pytest.approx(
        np.sqrt((exact ** 2).mean()) / float(np.ptp(vol.values)), rel=1e-6)
    assert mm["resample_rms_vs_scheme"] is None        # no scheme field given


def test_quadratic_catmull_rom_is_exact():
    fld = Poly(c=(0.2, 0.1, 0.0), q=0.3)
    vol = _volume(fld)
    res = resample(vol, VIEW, "catmull-rom", 2.0)
    m = measure(res, render(vol, 12.0, VIEW).hits, vol, 12.0, "tricubic", {"truth": fld})
    assert m["vertices"]["truth"]["max"] <= _bound(vol)


def test_hardy_field_reproduces_the_hardy_resampler_at_t_vertices():
    fld = Poly(c=(0.2, 0.1, 0.0), q=0.3)
    vol = _volume(fld)
    res = resample(vol, VIEW, "hardy", 2.0)
    m = measure(res, render(vol, 12.0, VIEW, "hardy").hits, vol, 12.0, "tricubic",
                {"scheme": HardyField(vol), "truth": fld})
    assert m["vertices"]["scheme"]["n"] > 200
    assert m["vertices"]["scheme"]["max"] <= _bound(vol) + 1e-9 * float(np.abs(vol.values).max())
    assert m["vertices"]["truth"]["max"] > 1e-4      # a multiquadric does not reproduce x^2


def test_point_fields_agree_with_independent_evaluations():
    rng = np.random.default_rng(3)
    vol = make_volume(rng.normal(size=(7, 8, 9)), (1.0, 2.0, 1.0), "noise", dtype=np.float64)
    ws = vol.world_scale
    pts = rng.uniform(0, 1, (500, 3)) * (np.asarray(vol.shape) - 1) * ws
    tri = TrilinearField(vol)
    want = map_coordinates(vol.values, (pts / ws).T, order=1, mode="nearest")
    np.testing.assert_allclose(tri.value(pts), want, atol=1e-12)
    eps = 1e-6
    for fld in (tri, HardyField(vol)):
        for ax in range(3):
            d = np.zeros(3)
            d[ax] = eps
            fd = (fld.value(pts + d) - fld.value(pts - d)) / (2 * eps)
            np.testing.assert_allclose(fld.gradient(pts)[:, ax], fd, atol=1e-5)


def test_hardy_field_equals_an_independent_numpy_evaluation():
    """The numba kernel against the definition written out in numpy: alpha = A^-1 f of the
    cell's 64 clamped stencil values, f(p) = sum alpha_m sqrt(|w ws - p_m|^2 + R^2), its
    gradient sum alpha_m (w ws - p_m) / sqrt(...), at points inside and beyond S's box."""
    from isobench.methods.resamplers.hardy import default_r2, hardy_inverse, stencil_sites
    rng = np.random.default_rng(5)
    vol = make_volume(rng.normal(size=(6, 7, 8)), (2.0, 1.0, 1.5), "noise", dtype=np.float64)
    ws = np.asarray(vol.world_scale, np.float64)
    pts = rng.uniform(-0.2, 1.2, (400, 3)) * (np.asarray(vol.shape) - 1) * ws
    r2 = default_r2(tuple(ws))
    ainv, sites = hardy_inverse(tuple(ws), r2)[0], stencil_sites(tuple(ws))
    n = np.asarray(vol.shape)
    s = np.clip(pts / ws, 0.0, n - 1.0)
    c = np.minimum(np.floor(s), n - 2).astype(np.int64)
    t = s - c
    off = np.stack(np.meshgrid(*[np.arange(4) - 1] * 3, indexing="ij"), -1).reshape(64, 3)
    ix = np.clip(c[:, None, :] + off[None], 0, n - 1)
    alpha = vol.values[ix[..., 0], ix[..., 1], ix[..., 2]] @ ainv.T
    diff = (t * ws)[:, None, :] - sites[None]
    root = np.sqrt((diff ** 2).sum(-1) + r2)
    fld = HardyField(vol)
    np.testing.assert_allclose(fld.value(pts), (alpha * root).sum(-1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fld.gradient(pts), ((alpha / root)[..., None] * diff).sum(1),
                               rtol=1e-11, atol=1e-11)


def test_hits_of_the_quadratic_sphere_with_catmull_rom_tricubic():
    """The sphere phantom is quadratic: T's Catmull-Rom interpolant reproduces it, so at the
    hit points the error and the depth shift are float32-small; the tracer's field at the hits
    equals the isovalue (a check of the hit -> T mapping)."""
    ph = PHANTOMS["sphere"]
    vol, fld = ph.volume(), ph.field()
    r = render(vol, ph.default_iso, VIEW, "catmull-rom", "tricubic", 2.0)
    m = measure(r.resampled, r.hits, vol, ph.default_iso, "tricubic", {"truth": fld})
    assert m["hits"]["truth"]["n"] > 200
    assert m["hit_residual_max"] < 1e-5
    assert m["hits"]["truth"]["max"] < 1e-5
    assert m["shift"]["truth"]["n"] == m["hits"]["truth"]["n"]
    assert m["shift"]["truth"]["max_abs"] < 1e-4
    tri = render(vol, ph.default_iso, VIEW, "trilinear", "trilinear", 2.0)
    mt = measure(tri.resampled, tri.hits, vol, ph.default_iso, "trilinear", {"truth": fld})
    assert mt["hits"]["truth"]["max"] > 100 * m["hits"]["truth"]["max"]
    assert mt["shift"]["truth"]["sum_abs"] > 0


def test_depth_shift_of_a_plane_is_the_known_distance():
    """f = z: the root of f = iso from a point p along d = (1, 0, 0) is at s = iso - p_z."""
    fld = Poly(c=(1.0, 0.0, 0.0))
    p = np.array([[2.0, 1.0, 1.0], [3.5, 0.0, 0.0], [9.0, 0.0, 0.0]])
    s, ok = depth_shift(fld, p, (1.0, 0.0, 0.0), 3.0)
    np.testing.assert_allclose(s[:2], [1.0, -0.5])
    assert ok.tolist() == [True, True, False]            # 6 voxels away: beyond MAX_SHIFT


def test_registered_and_defined_once_in_the_schema():
    from isobench.metrics import metric
    from isobench.reports import schema
    assert metric("resampling_error") is measure
    assert tuple(k for k in schema.METRIC_KEYS if k.startswith("resample_")) == METRIC_KEYS


def test_pooled_over_frames_and_none_for_a_method_without_t():
    a = {"n": 2, "sumsq": 2.0 ** 2 + 1.0, "max": 2.0}
    b = {"n": 3, "sumsq": 3 * 4.0, "max": 2.0}
    frame = {"vertices": {"scheme": a, "truth": None}, "hits": {"scheme": b, "truth": None},
             "shift": {"scheme": {"n": 1, "dropped": 2, "sum_abs": 0.5, "max_abs": 0.5},
                       "truth": None}, "hit_residual_max": 1e-7}
    m, d = pooled([frame, frame], 10.0)
    assert m["resample_rms_vs_scheme"] == pytest.approx(np.sqrt(10 / 4))
    assert m["resample_max_rel_vs_scheme"] == pytest.approx(0.2)
    assert m["resample_hit_rms_rel_vs_scheme"] == pytest.approx(0.2)
    assert m["resample_depth_shift_mean_vs_scheme"] == pytest.approx(0.5)
    assert d["resample_depth_shift_dropped_vs_scheme"] == 4
    assert m["resample_rms_vs_truth"] is None
    m0, _ = pooled(None, 10.0)
    assert set(m0) == set(METRIC_KEYS) and all(v is None for v in m0.values())


def test_vertex_samples_are_the_distinct_corners_in_row_order():
    """The distinct vertices of the cells holding the hits, as np.unique(axis=0) lists them."""
    from types import SimpleNamespace

    from isobench.metrics.resampling_error import vertex_samples
    rng = np.random.default_rng(1)
    shape = (41, 51, 61)
    hit = rng.uniform(0, np.asarray(shape) - 1, (5000, 3))
    res = SimpleNamespace(grid=SimpleNamespace(shape=shape), t_to_s=np.eye(4),
                          source_shape=shape)
    got = vertex_samples(res, hit, n=10**9, inset=0.0)
    base = np.clip(np.floor(hit).astype(np.int64), 0, np.asarray(shape) - 2)
    corners = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    want = np.unique((base[:, None, :] + corners[None]).reshape(-1, 3), axis=0)
    assert np.array_equal(got, want)


def test_t_side_then_field_side_is_measure():
    """measure() in two steps (T's samples while T holds the render's values, the fields'
    moments later: what the study does) gives exactly measure()'s moments, for a phantom's
    analytic truth and S's own interpolant of each scheme."""
    from isobench.bench.volumes.phantoms import get_phantom
    from isobench.methods.render import render
    from isobench.methods.view import View
    from isobench.metrics.resampling_error import (
        measure_render,
        render_samples,
        samples_moments,
    )
    ph = get_phantom("torus")
    vol = ph.volume((24, 24, 24))
    truth = ph.field(vol.shape)
    for scheme, trace in (("trilinear", "trilinear"), ("catmull-rom", "tricubic")):
        r = render(vol, ph.default_iso, View(20, 30, 0, 40, 40), scheme, trace)
        whole = measure_render(r, vol, ph.default_iso, scheme, trace, truth)
        samples = render_samples(r, vol, trace)
        [split] = samples_moments([samples], vol, ph.default_iso, scheme, truth)
        assert split == whole
        assert whole["hits"]["truth"]["n"] > 100 and whole["vertices"]["scheme"]["n"] > 100
    assert samples_moments([None], vol, ph.default_iso, "trilinear", truth) == [None]
