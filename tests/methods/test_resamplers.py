"""Resamplers (paper Section 4) against S itself and against independent computations."""

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from isobench.methods.catmull_rom import M_C
from isobench.methods.render import resample
from isobench.methods.resamplers.hardy import default_r2, hardy_matrix, stencil_sites
from isobench.methods.resamplers.shared import edge_padded
from isobench.methods.tgrid import make_tgrid
from isobench.methods.view import View
from isobench.methods.volume import make_volume

RESAMPLERS = ["trilinear", "catmull-rom", "hardy"]


def _volume(shape=(9, 10, 11), spacing=(1.0, 1.0, 1.0), seed=0):
    rng = np.random.default_rng(seed)
    return make_volume(rng.uniform(0, 100, shape), spacing)


@pytest.mark.parametrize("method", RESAMPLERS)
def test_identity_view_factor_one_returns_s(method):
    vol = _volume()
    res = resample(vol, View(0, 0, 0), method, factor=1.0, precision="float64")
    assert res.values.shape == vol.shape
    np.testing.assert_allclose(res.t_to_s, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(res.values, vol.values, rtol=1e-9, atol=1e-9)


def test_tgrid_shape_follows_rotation():
    vol = _volume((10, 20, 30))
    g = make_tgrid(vol, View(90, 0, 0), factor=1.0)
    assert g.shape == (30, 20, 10)
    g2 = make_tgrid(vol, View(0, 0, 0), factor=2.0)
    assert g2.shape == (19, 39, 59)
    np.testing.assert_allclose(g2.t_to_s[:3, :3], 0.5 * np.eye(3))


def _s_positions(res, n=40, seed=1):
    rng = np.random.default_rng(seed)
    idx = np.stack([rng.integers(0, s, n) for s in res.values.shape], 1)
    s = (res.t_to_s @ np.c_[idx, np.ones(n)].T).T[:, :3]
    return idx, s


def _inside(vol, s):
    return np.all((s >= 0) & (s <= np.array(vol.shape) - 1), axis=1)


def _within_reach(vol, s, t_to_s):
    # outside S but within the clamp reach: T holds the clamped extension
    # (methods.resamplers.shared)
    from isobench.methods.resamplers.shared import clamp_reach
    hi = np.array(vol.shape) - 1
    excess = np.maximum(-s, s - hi)
    return np.all(excess <= clamp_reach(t_to_s), axis=1)


def test_catmull_rom_matches_numpy_tensor_product():
    vol = _volume((12, 12, 12))
    res = resample(vol, View(23, -17, 8), "catmull-rom", 1.7, "float64")
    idx, s = _s_positions(res, 400)
    checked = 0
    for (k, j, i), p in zip(idx, s):
        if not _within_reach(vol, p[None], res.t_to_s)[0]:
            assert res.values[k, j, i] == vol.values.min()
            continue
        p = np.clip(p, 0, np.array(vol.shape) - 1)
        c = np.minimum(np.floor(p).astype(int), np.array(vol.shape) - 2)
        t = p - c
        ids = [np.clip(np.arange(c[a] - 1, c[a] + 3), 0, vol.shape[a] - 1) for a in range(3)]
        w = [np.array([1, x, x * x, x ** 3]) @ M_C for x in t]
        expect = np.einsum("p,q,r,pqr->", w[0], w[1], w[2], vol.values[np.ix_(*ids)])
        assert np.isclose(res.values[k, j, i], expect, rtol=1e-9, atol=1e-9)
        checked += 1
    assert checked > 50


def test_trilinear_matches_scipy_map_coordinates():
    from scipy.ndimage import map_coordinates
    vol = _volume((12, 13, 14))
    res = resample(vol, View(31, 12, -40), "trilinear", 2.0, "float64")
    idx, s = _s_positions(res, 300)
    ok = _within_reach(vol, s, res.t_to_s)
    # inside S and its clamped extension: map_coordinates at the nearest point of the box
    near = np.clip(s[ok], 0, np.array(vol.shape) - 1)
    expect = map_coordinates(vol.values.astype(float), near.T, order=1)
    got = res.values[tuple(idx[ok].T)]
    np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-9)
    assert np.all(res.values[tuple(idx[~ok].T)] == vol.values.min())
    assert ok.sum() > 50 and (~ok).sum() > 10


@pytest.mark.parametrize("spacing", [(1.0, 1.0, 1.0), (2.0, 1.0, 1.5)])
def test_hardy_matches_scipy_rbf_multiquadric(spacing):
    vol = _volume((10, 10, 10), spacing)
    ws = vol.world_scale
    r2 = default_r2(ws)
    res = resample(vol, View(17, 29, 3), "hardy", 1.5, "float64")
    idx, s = _s_positions(res, 60)
    sites = stencil_sites(ws)
    checked = 0
    for (k, j, i), p in zip(idx, s):
        if not _inside(vol, p[None])[0]:
            continue
        c = np.minimum(np.floor(p).astype(int), np.array(vol.shape) - 2)
        ids = [np.clip(np.arange(c[a] - 1, c[a] + 3), 0, vol.shape[a] - 1) for a in range(3)]
        f = vol.values[np.ix_(*ids)].astype(float).ravel()
        # scipy's multiquadric is -sqrt(1 + (eps r)^2) = -eps sqrt(r^2 + R^2) with eps = 1/R:
        # the same interpolant (no polynomial term: degree=-1).
        rbf = RBFInterpolator(sites, f, kernel="multiquadric", epsilon=1 / np.sqrt(r2),
                              degree=-1)
        expect = rbf(((p - c) * ws)[None])[0]
        assert np.isclose(res.values[k, j, i], expect, rtol=1e-7, atol=1e-6)
        checked += 1
    assert checked > 10


def test_hardy_reproduces_stencil_values():
    a = hardy_matrix()
    f = np.random.default_rng(2).standard_normal(64)
    alpha = np.linalg.solve(a, f)
    np.testing.assert_allclose(a @ alpha, f, atol=1e-8)
    vol = _volume((6, 7, 8))
    res = resample(vol, View(0, 0, 0), "hardy", 1.0, "float64")
    np.testing.assert_allclose(res.values, vol.values, rtol=1e-8, atol=1e-7)


def test_hardy_warns_when_ill_conditioned():
    from isobench.methods.resamplers.hardy import HardyConditionWarning
    vol = _volume((5, 5, 5))
    with pytest.warns(HardyConditionWarning):
        res = resample(vol, View(10, 0, 0), "hardy", 1.0, "float64", r2=1e4)
    assert np.isfinite(res.values).all()


def test_background_is_outside_value():
    # T's corners lie farther outside the rotated S than the clamp reach (methods.resamplers.shared)
    vol = _volume((30, 30, 30))
    res = resample(vol, View(45, 35, 0), "catmull-rom", 1.0, background=-7.0)
    assert res.values[0, 0, 0] == np.float32(-7.0)
    assert (res.values == np.float32(-7.0)).mean() > 0.05


@pytest.mark.parametrize("shape", [(2, 3, 4), (5, 1, 7), (9, 8, 2)])
@pytest.mark.parametrize("pad", [1, 2, 3])
@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int16])
def test_edge_padded_is_numpys_edge_pad(shape, pad, dtype):
    values = (np.random.default_rng(3).random(shape) * 100).astype(dtype)
    got = edge_padded(values, pad)
    assert got.dtype == values.dtype
    np.testing.assert_array_equal(got, np.pad(values, pad, mode="edge"))
