"""Lazy T of Hardy's resampler: with its proven S-side bound (methods.resamplers.hardy_bound),
and over S's box (methods.casting.sparse.box_plan) for a resampler that computes bands but
declares no bound (here Hardy's function registered without one): T is computed front to back
as far as the rays reach, and the image is dense T's bit for bit. Hardy's kept coefficients
(methods.resamplers.hardy.kept_alpha) are a fresh computation's."""

import dataclasses
import warnings

import numpy as np
import pytest

from isobench.bench.stress.scenes import stress_scenes
from isobench.bench.study.spread import bit_identical
from isobench.bench.volumes.phantoms import PHANTOMS, get_phantom
from isobench.methods import registry, tgrid
from isobench.methods.casting import sparse
from isobench.methods.per_volume import PerVolume
from isobench.methods.registry import PluginWarning, get_resampler, get_tracer
from isobench.methods.render import render, resample_and_cast
from isobench.methods.resamplers import hardy
from isobench.methods.shading import shade
from isobench.methods.tgrid import make_tgrid
from isobench.methods.view import View

UNBOUNDED = "hardy-unbounded"


@pytest.fixture(scope="module", autouse=True)
def _unbounded_hardy():
    registry.register_resampler(dataclasses.replace(get_resampler("hardy"), name=UNBOUNDED,
                                                    s_bound=None))
    yield
    registry.RESAMPLERS.pop(UNBOUNDED)


VIEWS = [View(23, 41, 7, 72, 72), View(0, 0, 0, 64, 48), View(-120, 75, 200, 56, 64)]


def _dense_and_lazy(vol, iso, view, tracer, resampler="hardy", **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        dense = render(vol, iso, view, resampler, tracer, sparse=False, **kw)
        lazy = render(vol, iso, view, resampler, tracer, **kw)
    return dense, lazy


@pytest.mark.parametrize("view", VIEWS, ids=["oblique", "axis", "wide"])
@pytest.mark.parametrize("tracer", ["tricubic", "trilinear"])
@pytest.mark.parametrize("resampler", ["hardy", UNBOUNDED])
@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_hardy_lazy_is_dense_bit_for_bit(name, resampler, tracer, view):
    ph = get_phantom(name)
    dense, lazy = _dense_and_lazy(ph.volume(), ph.default_iso, view, tracer, resampler)
    assert dense.hits.mask.any() and dense.hits.stats["sparse"] == "off"
    assert lazy.hits.stats["lazy_passes"] >= 1
    if resampler == UNBOUNDED:
        assert "S's box" in lazy.hits.stats["sparse"]
    else:
        assert lazy.hits.stats["sparse"] == "on"
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


@pytest.mark.parametrize("resampler", ["hardy", UNBOUNDED])
@pytest.mark.parametrize("scene", stress_scenes(), ids=lambda s: s.name)
def test_hardy_lazy_is_dense_on_the_stress_scenes(scene, resampler):
    vol, _ = scene.build()
    dense, lazy = _dense_and_lazy(vol, scene.iso, View(*scene.rotate, 40, 40), "tricubic",
                                  resampler)
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


def test_the_bound_resamples_less_than_the_box_and_the_box_less_than_t():
    # the skull seen obliquely: the rays end on the bone, so T behind it is never computed
    # (the box plan), and the bound also leaves out the empty space in front of it
    ph = get_phantom("skull")
    view = View(30, 20, 0, 96, 96)
    dense, box = _dense_and_lazy(ph.volume(), ph.default_iso, view, "tricubic", UNBOUNDED)
    _, bounded = _dense_and_lazy(ph.volume(), ph.default_iso, view, "tricubic")
    assert bit_identical(dense.hits, dense.rgb, box.hits, box.rgb)
    assert bit_identical(dense.hits, dense.rgb, bounded.hits, bounded.rgb)
    # measured: the box about a third of T, the bound about a third of the box
    assert box.hits.stats["vertices_resampled"] < 0.6 * np.prod(dense.grid.shape)
    assert box.resampled.plan.vertices <= np.prod(dense.grid.shape)
    assert bounded.hits.stats["vertices_resampled"] < 0.7 * box.hits.stats["vertices_resampled"]


def test_the_box_plan_holds_every_cell_that_meets_s_box():
    # a cell meets S's box where some point of it maps inside [0, n-1]^3; test its corners
    # and centre (the cells are small against S's cells at factor 2)
    ph = get_phantom("torus")
    vol = ph.volume()
    grid = make_tgrid(vol, View(23, 41, 7, 48, 48), 2.0)
    plan = sparse.box_plan(vol, grid, get_tracer("tricubic"))
    assert not plan.bounded
    nk, nj, ni = grid.shape
    k, j, i = np.meshgrid(np.arange(nk - 1), np.arange(nj - 1), np.arange(ni - 1),
                          indexing="ij")
    a = grid.t_to_s
    meets = np.zeros(k.shape, bool)
    for dk, dj, di in [(0.5, 0.5, 0.5)] + [(x, y, z) for x in (0, 1) for y in (0, 1)
                                            for z in (0, 1)]:
        s = np.einsum("ab,b...->a...", a[:3, :3], np.stack([k + dk, j + dj, i + di])) \
            + a[:3, 3].reshape(3, 1, 1, 1)
        inside = np.ones(k.shape, bool)
        for ax in range(3):
            inside &= (s[ax] >= 0) & (s[ax] <= vol.shape[ax] - 1)
        meets |= inside
    in_plan = (k >= plan.cell_start[j, i]) & (k < plan.cell_stop[j, i])
    assert meets.sum() > 1000
    assert not (meets & ~in_plan).any()


def test_pairs_that_take_the_box_plan():
    unbounded = get_resampler(UNBOUNDED)
    assert sparse.box_applies(unbounded, get_tracer("tricubic"))
    assert not sparse.box_applies(unbounded, get_tracer("bspline3"))      # prefilters T
    no_bands = dataclasses.replace(unbounded, bands=False)
    assert not sparse.box_applies(no_bands, get_tracer("tricubic"))


@pytest.mark.parametrize("budget", [2**16, 2**19])
def test_hardy_in_bands_is_dense_bit_for_bit(monkeypatch, budget):
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(23, 41, 7, 72, 60)
    dense, _ = _dense_and_lazy(vol, ph.default_iso, view, "tricubic")
    monkeypatch.setattr(tgrid, "BAND_BYTES", budget)
    monkeypatch.setattr(tgrid, "MIN_BAND_ROWS", 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        for resampler in ("hardy", UNBOUNDED):
            res, hits = resample_and_cast(vol, view, ph.default_iso, resampler, "tricubic")
            assert hits.stats["bands"] >= 3 and res.values is None
            assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))


def test_a_band_of_hardy_t_and_its_vertex_ranges_hold_t_s_values():
    vol = get_phantom("skull").volume()
    grid = make_tgrid(vol, View(23, 41, 7, 32, 32), 1.5)
    args = (vol.values, grid.t_to_s, grid.shape, float(vol.value_range[0]), np.float32,
            vol.world_scale)
    whole = np.array(hardy.resample_hardy(*args))
    v0, v1 = 7, grid.shape[1] - 5
    band = np.array(hardy.resample_hardy(*args, row0=v0, rows=v1 - v0))
    np.testing.assert_array_equal(band, whole[:, v0:v1])
    nk, nj, ni = grid.shape
    rng = np.random.default_rng(5)
    lo = rng.integers(0, nk, (nj, ni))
    hi = np.minimum(lo + rng.integers(0, 9, (nj, ni)), nk)
    some = np.array(hardy.resample_hardy(*args, ranges=(lo, hi)))
    kk = np.arange(nk)[:, None, None]
    inside = (kk >= lo[None]) & (kk < hi[None])
    assert inside.sum() > 1000
    np.testing.assert_array_equal(some[inside], whole[inside])


def test_kept_coefficients_are_a_fresh_computation_and_follow_s(monkeypatch):
    vol = get_phantom("torus").volume()
    grid = make_tgrid(vol, View(10, 20, 30, 32, 32), 2.0)
    ws = tuple(float(x) for x in vol.world_scale)
    r2 = hardy.default_r2(ws)
    ainv = hardy.hardy_inverse(ws, r2)[0]
    monkeypatch.setattr(hardy, "_ALPHA", PerVolume(4, 2**30))
    src = np.ascontiguousarray(vol.values)
    (_, _, kept), = hardy.alpha_slabs(src, ws, r2, ainv)
    # by definition: alpha = A^-1 f of each cell's 64 clamped stencil values
    for z, y, x in [(5, 11, 3), (0, 0, 0), tuple(n - 2 for n in src.shape)]:
        zs, ys, xs = (np.clip(c + np.arange(-1, 3), 0, n - 1)
                      for c, n in zip((z, y, x), src.shape))
        f = src[np.ix_(zs, ys, xs)].reshape(-1)
        np.testing.assert_allclose(kept[z, y, x], ainv @ f, rtol=1e-12, atol=1e-12)
    # slab by slab (S larger than ALPHA_BYTES): the same T
    args = (vol.values, grid.t_to_s, grid.shape, float(vol.value_range[0]), np.float64,
            vol.world_scale)
    one = np.array(hardy.resample_hardy(*args))
    whole = hardy.ALPHA_BYTES
    monkeypatch.setattr(hardy, "ALPHA_BYTES", 40 * 64 * 8 * 7)
    assert len(list(hardy.alpha_slabs(src, ws, r2, ainv))) > 3
    np.testing.assert_allclose(np.array(hardy.resample_hardy(*args)), one, rtol=1e-12,
                               atol=1e-12)
    monkeypatch.setattr(hardy, "ALPHA_BYTES", whole)
    # S changed in place: the kept coefficients are not reused
    assert src is vol.values and len(hardy._ALPHA) == 1
    src[:, :, : vol.shape[2] // 2] = vol.value_range[0]
    fresh = hardy._alpha_slab(src, ainv, 0, vol.shape[0] - 1)
    (_, _, again), = hardy.alpha_slabs(src, ws, r2, ainv)
    assert not np.array_equal(again, kept)
    np.testing.assert_array_equal(again, fresh)


def test_hardy_field_is_t_at_t_s_vertices_bit_for_bit():
    # HardyField evaluates the resampler's kept coefficients in the resampler's order
    from isobench.methods.field import HardyField
    vol = get_phantom("sphere").volume()
    assert tuple(vol.world_scale) == (1.0, 1.0, 1.0)
    grid = make_tgrid(vol, View(23, 41, 7, 32, 32), 2.0)
    t = np.array(hardy.resample_hardy(vol.values, grid.t_to_s, grid.shape,
                                      float(vol.value_range[0]), np.float64, vol.world_scale))
    rng = np.random.default_rng(2)
    kji = np.stack([rng.integers(0, n, 4000) for n in grid.shape], axis=1)
    a = grid.t_to_s
    k, j, i = kji.T.astype(np.float64)
    # in the resampler's order of operations (methods.resamplers.hardy._hardy_kernel)
    s = np.stack([a[r, 0] * k + a[r, 1] * j + a[r, 2] * i + a[r, 3] for r in range(3)], axis=1)
    inside = np.all((s >= 0) & (s <= np.array(vol.shape) - 1), axis=1)
    assert inside.sum() > 1000
    got = HardyField(vol).value(s[inside])
    np.testing.assert_array_equal(got, t[tuple(kji[inside].T)])
