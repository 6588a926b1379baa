"""The interpolating cubic B-spline resampler (methods.resamplers.bspline) against scipy."""

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import render, resample
from isobench.methods.resamplers import bspline
from isobench.methods.resamplers.shared import clamp_reach
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def _volume(shape=(11, 12, 13), seed=0):
    return make_volume(np.random.default_rng(seed).uniform(0, 100, shape), (1.0, 1.0, 1.0))


def _t_samples(res, vol, n=400, seed=1):
    rng = np.random.default_rng(seed)
    idx = np.stack([rng.integers(0, s, n) for s in res.values.shape], 1)
    s = (res.t_to_s @ np.c_[idx, np.ones(n)].T).T[:, :3]
    excess = np.maximum(-s, s - (np.array(vol.shape) - 1))
    return idx, s, np.all(excess <= clamp_reach(res.t_to_s), axis=1)


def test_weights_are_the_uniform_cubic_bspline():
    # B(x) = 2/3 - x^2 + |x|^3/2 for |x| <= 1, (2 - |x|)^3 / 6 for 1 <= |x| <= 2
    def b(x):
        x = abs(x)
        return 2 / 3 - x * x + x**3 / 2 if x <= 1 else ((2 - x) ** 3 / 6 if x <= 2 else 0.0)
    w = np.empty(4)
    for t in np.linspace(0, 1, 11):
        bspline.bspline_weights(t, w)
        np.testing.assert_allclose(w, [b(t - o) for o in (-1, 0, 1, 2)], atol=1e-15)
        assert np.all(w >= 0) and np.isclose(w.sum(), 1.0, rtol=1e-15)


def test_matches_scipy_map_coordinates():
    vol = _volume((12, 13, 14))
    res = resample(vol, View(31, 12, -40), "bspline3", 1.7, "float64")
    idx, s, near = _t_samples(res, vol)
    clamped = np.clip(s[near], 0, np.array(vol.shape) - 1)
    expect = map_coordinates(vol.values.astype(float), clamped.T, order=3, mode="mirror")
    got = res.values[tuple(idx.T)]
    np.testing.assert_allclose(got[near], expect, rtol=1e-10, atol=1e-9)
    assert np.all(got[~near] == vol.values.min())
    assert near.sum() > 50 and (~near).sum() > 10


def test_field_matches_scipy_and_its_gradient_the_difference_quotient():
    vol = _volume((10, 10, 10), seed=3)
    field = bspline.bspline_field(vol)
    p = np.random.default_rng(2).uniform(0.5, 8.5, (50, 3))
    expect = map_coordinates(vol.values.astype(float), p.T, order=3, mode="mirror")
    np.testing.assert_allclose(field.value(p), expect, rtol=1e-10, atol=1e-9)
    h = 1e-6
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        fd = (field.value(p + e) - field.value(p - e)) / (2 * h)
        np.testing.assert_allclose(field.gradient(p)[:, axis], fd, rtol=1e-5, atol=1e-4)


def test_exact_at_grid_points():
    vol = _volume()
    res = resample(vol, View(0, 0, 0), "bspline3", factor=1.0, precision="float64")
    np.testing.assert_allclose(res.values, vol.values, rtol=1e-12, atol=1e-11)


def test_reproduces_cubic_polynomials_in_the_interior():
    # the spline space holds the cubics; the mirror boundary perturbs the coefficients by a
    # term decaying as (2 - sqrt 3)^d ~ 0.268^d from the border (Unser et al. 1991), so at
    # d >= 12 the error is below 1e-7 of the data
    n = 40
    z, y, x = np.meshgrid(*(np.arange(n, dtype=float),) * 3, indexing="ij")

    def f(z, y, x):
        return 1 + 0.3 * x - 0.2 * y * z + 0.01 * x**3 - 0.004 * x * y * z + 0.002 * z**2 * y

    vol = make_volume(f(z, y, x), (1.0, 1.0, 1.0))
    p = np.random.default_rng(4).uniform(12, n - 13, (300, 3))
    field = bspline.bspline_field(vol)
    scale = np.abs(vol.values).max()
    np.testing.assert_allclose(field.value(p), f(*p.T), rtol=0, atol=1e-7 * scale)
    res = resample(vol, View(17, 29, 3), "bspline3", 1.5, "float64")
    idx, s, _ = _t_samples(res, vol, 20000)
    deep = np.all((s >= 12) & (s <= n - 13), axis=1)
    assert deep.sum() > 200
    np.testing.assert_allclose(res.values[tuple(idx[deep].T)], f(*s[deep].T), rtol=0,
                               atol=1e-7 * scale)


def test_cell_bounds_hold_the_spline_not_only_the_data():
    vol = _volume((7, 8, 9), seed=4)
    lo, hi = bspline.cell_bounds(vol.values)
    assert lo.shape == (6, 7, 8) and lo.dtype == np.float32
    p = np.random.default_rng(5).uniform(0, 1, (20000, 3)) * (np.array(vol.shape) - 1)
    v = bspline.bspline_field(vol).value(p)
    c = np.minimum(np.floor(p).astype(int), np.array(lo.shape) - 1)
    assert np.all(v >= lo[tuple(c.T)]) and np.all(v <= hi[tuple(c.T)])
    # the spline overshoots S: the coefficients' hull is wider than the data's range
    assert lo.min() < vol.values.min() and hi.max() > vol.values.max()


@pytest.mark.parametrize("tracer", ["tricubic", "trilinear"])
def test_renders_the_sphere_where_it_is_and_sparse_equals_dense(tracer):
    # the truth: Catmull-Rom/tricubic reproduces the quadratic sphere exactly (phantoms.Sphere);
    # the B-spline reproduces it up to the border term (~0.268^6 at the surface, 6 voxels in)
    ph = get_phantom("sphere")
    vol = ph.volume()
    view = View(20, 30, 0, 64, 64)
    truth = render(vol, ph.default_iso, view, "catmull-rom", tracer, 2.0)
    dense = render(vol, ph.default_iso, view, "bspline3", tracer, 2.0, sparse=False)
    sparse = render(vol, ph.default_iso, view, "bspline3", tracer, 2.0)
    assert sparse.hits.stats["sparse"] == "on"
    for name in ("mask", "normal"):
        assert np.array_equal(getattr(dense.hits, name), getattr(sparse.hits, name))
    assert np.array_equal(dense.hits.depth[dense.hits.mask], sparse.hits.depth[sparse.hits.mask])
    m, t = dense.hits.mask, truth.hits.mask
    assert (m ^ t).sum() <= 0.01 * t.sum()
    # measured: tricubic max 4.3e-4, trilinear (the same T up to 1e-3) 1e-3 voxel
    assert np.abs(dense.hits.depth - truth.hits.depth)[m & t].max() < 2e-3
