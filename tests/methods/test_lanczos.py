"""The Lanczos-3 resampler (methods.resamplers.lanczos) against closed forms and numpy."""

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import render, resample
from isobench.methods.resamplers import lanczos
from isobench.methods.resamplers.shared import clamp_reach
from isobench.methods.view import View
from isobench.methods.volume import make_volume


def _volume(shape=(11, 12, 13), seed=0):
    return make_volume(np.random.default_rng(seed).uniform(0, 100, shape), (1.0, 1.0, 1.0))


def _lanczos_at(values, p):
    """The separable sum written out with np.sinc and clamped indices (independent of the
    module's kernel)."""
    n = np.array(values.shape)
    p = np.clip(p, 0, n - 1)
    c = np.minimum(np.floor(p).astype(int), n - 2)
    ws, ids = [], []
    for a in range(3):
        o = np.arange(-2, 4)
        x = p[a] - c[a] - o
        raw = np.sinc(x) * np.sinc(x / 3)
        ws.append(raw / raw.sum())
        ids.append(np.clip(c[a] + o, 0, n[a] - 1))
    return np.einsum("p,q,r,pqr->", *ws, values[np.ix_(*ids)])


def test_kernel_closed_form_values():
    # L(1/2) = sinc(1/2) sinc(1/6) = (2/pi) (6/pi) sin(pi/6) = 6/pi^2; zeros at the integers
    assert np.isclose(lanczos.kernel(0.5), 6 / np.pi**2, rtol=1e-14)
    assert lanczos.kernel(0.0) == 1.0
    assert np.all(lanczos.kernel(np.array([-3.0, -2.0, -1.0, 1.0, 2.0, 3.0, 3.5])) == 0.0)
    w = np.empty(6)
    for t in (0.0, 1.0):
        lanczos.lanczos_weights(t, w)
        assert np.array_equal(w, np.eye(6)[2 + int(t)])


def test_exact_at_grid_points():
    vol = _volume()
    res = resample(vol, View(0, 0, 0), "lanczos3", factor=1.0, precision="float64")
    assert np.array_equal(res.values, vol.values)


def test_reproduces_constants():
    vol = make_volume(np.full((9, 10, 11), 37.25), (1.0, 1.0, 1.0))
    res = resample(vol, View(23, -17, 8), "lanczos3", 1.7, "float64", background=37.25)
    np.testing.assert_allclose(res.values, 37.25, rtol=1e-13)


def test_matches_numpy_separable_sum():
    vol = _volume((12, 12, 12))
    res = resample(vol, View(23, -17, 8), "lanczos3", 1.7, "float64")
    rng = np.random.default_rng(1)
    idx = np.stack([rng.integers(0, s, 400) for s in res.values.shape], 1)
    s = (res.t_to_s @ np.c_[idx, np.ones(len(idx))].T).T[:, :3]
    excess = np.maximum(-s, s - (np.array(vol.shape) - 1))
    near = np.all(excess <= clamp_reach(res.t_to_s), axis=1)
    got = res.values[tuple(idx.T)]
    expect = np.array([_lanczos_at(vol.values, p) for p in s[near]])
    np.testing.assert_allclose(got[near], expect, rtol=1e-10, atol=1e-10)
    assert np.all(got[~near] == vol.values.min())
    assert near.sum() > 50 and (~near).sum() > 10


def test_field_matches_numpy_and_its_gradient_the_difference_quotient():
    vol = _volume((10, 10, 10), seed=3)
    field = lanczos.lanczos_field(vol)
    p = np.random.default_rng(2).uniform(0.5, 8.5, (50, 3))
    np.testing.assert_allclose(field.value(p), [_lanczos_at(vol.values, q) for q in p],
                               rtol=1e-11, atol=1e-10)
    h = 1e-6
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        fd = (field.value(p + e) - field.value(p - e)) / (2 * h)
        np.testing.assert_allclose(field.gradient(p)[:, axis], fd, rtol=1e-5, atol=1e-4)


def test_overshoot_bound_covers_the_weight_sums():
    t = np.linspace(0, 1, 100_001)
    s1 = np.abs(lanczos.weights_and_derivatives(t)[0]).sum(1)
    assert s1.max() <= lanczos.overshoot_1d() < s1.max() + 0.02
    assert np.isclose(s1[50_000], s1.max())              # the maximum is at t = 1/2
    assert 3.6 < lanczos.overshoot() < 3.8


def test_cell_bounds_contain_dense_samples():
    vol = _volume((7, 8, 9), seed=4)
    lo, hi = lanczos.cell_bounds(vol.values)
    assert lo.shape == (6, 7, 8) and lo.dtype == np.float32
    rng = np.random.default_rng(5)
    p = rng.uniform(0, 1, (20000, 3)) * (np.array(vol.shape) - 1)
    v = lanczos.lanczos_field(vol).value(p)
    c = np.minimum(np.floor(p).astype(int), np.array(lo.shape) - 1)
    assert np.all(v >= lo[tuple(c.T)]) and np.all(v <= hi[tuple(c.T)])


@pytest.mark.parametrize("tracer", ["tricubic", "trilinear"])
def test_renders_the_sphere_where_it_is_and_sparse_equals_dense(tracer):
    # the truth: Catmull-Rom/tricubic reproduces the quadratic sphere exactly (phantoms.Sphere)
    ph = get_phantom("sphere")
    vol = ph.volume()
    view = View(20, 30, 0, 64, 64)
    truth = render(vol, ph.default_iso, view, "catmull-rom", "tricubic", 2.0)
    dense = render(vol, ph.default_iso, view, "lanczos3", tracer, 2.0, sparse=False)
    sparse = render(vol, ph.default_iso, view, "lanczos3", tracer, 2.0)
    assert sparse.hits.stats["sparse"] == "on"
    for name in ("mask", "normal"):
        assert np.array_equal(getattr(dense.hits, name), getattr(sparse.hits, name))
    assert np.array_equal(dense.hits.depth[dense.hits.mask], sparse.hits.depth[sparse.hits.mask])
    m, t = dense.hits.mask, truth.hits.mask
    assert (m ^ t).sum() <= 0.02 * t.sum()
    # Lanczos-3 reproduces constants only: the quadratic is off by ~1% of a voxel, more at the
    # grazing silhouette (measured: median 0.012, p95 0.038, max 0.26 voxel; normals < 6.6 deg)
    err = np.abs(dense.hits.depth - truth.hits.depth)[m & t]
    assert np.median(err) < 0.02 and np.percentile(err, 95) < 0.05 and err.max() < 0.3


def test_listed_with_its_bound_and_field():
    import subprocess
    import sys

    from isobench.methods.registry import get_resampler, resolve
    out = subprocess.run([sys.executable, "-m", "isobench.bench.cli", "methods"],
                         capture_output=True, text=True, timeout=600).stdout
    for name in ("lanczos3", "bspline3"):
        spec = get_resampler(name)
        assert spec.s_bound is not None and spec.field is not None
        line = next(x for x in out.splitlines() if x.strip().startswith(name))
        assert "sparse T" in line
    vol = _volume((6, 6, 6))
    p = np.array([[2.5, 1.25, 3.75]])
    field = resolve(get_resampler("lanczos3").field)(vol)
    assert np.isclose(field.value(p)[0], _lanczos_at(vol.values, p[0]), rtol=1e-12)
