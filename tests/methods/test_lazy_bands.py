"""Lazy T in bands (methods.casting.lazy, "Bands"): the dense image bit for bit whatever the
bands, the bands' layout, a band's values T's, and the plan's S cells computed slab by slab."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from isobench.bench.study.spread import bit_identical
from isobench.bench.volumes.phantoms import PHANTOMS, get_phantom
from isobench.methods import tgrid
from isobench.methods.casting import sparse
from isobench.methods.casting.lazy import band_rows, bands
from isobench.methods.render import render, resample_and_cast
from isobench.methods.shading import shade
from isobench.methods.view import View

COMBOS = [("catmull-rom", "tricubic"), ("trilinear", "trilinear")]


@settings(max_examples=200, deadline=None)
@given(nj=st.integers(2, 300), row_bytes=st.integers(1, 5000), budget=st.integers(1, 10**6),
       taps=st.sampled_from([(0, 2), (-1, 4), (-2, 6)]), min_rows=st.integers(1, 40))
def test_bands_cover_every_cell_row_once_with_its_stencil(nj, row_bytes, budget, taps,
                                                           min_rows):
    lo_off, n_taps = taps
    layout = bands(nj, row_bytes, lo_off, n_taps, budget, min_rows)
    own = np.concatenate([np.arange(c0, c1) for c0, c1, _, _ in layout])
    np.testing.assert_array_equal(own, np.arange(nj - 1))        # a partition, in order
    fits = budget >= (min_rows + n_taps - 1) * row_bytes
    for c0, c1, v0, v1 in layout:
        assert 0 <= v0 < v1 <= nj and c0 < c1
        # every own cell's stencil rows, clamped to T, lie in the band
        assert v0 == max(c0 + lo_off, 0) and v1 == min(c1 - 1 + lo_off + n_taps, nj)
        if fits:
            assert (v1 - v0) * row_bytes <= budget
    for c0, c1, _, _ in layout[:-1]:            # all but the last band: min_rows or more
        assert c1 - c0 >= min_rows


def test_band_rows_are_the_image_rows_in_the_cells():
    pj = np.array([-1, -1, 0, 0, 1, 2, 2, 2, 3, 5, 5, -1])
    assert band_rows(pj, 0, 2) == slice(2, 5)
    assert band_rows(pj, 2, 4) == slice(5, 9)
    assert band_rows(pj, 4, 5) is None
    assert band_rows(pj, 5, 9) == slice(9, 11)


def _banded(monkeypatch, vol, iso, view, resampler, tracer, budget, **kw):
    monkeypatch.setattr(tgrid, "BAND_BYTES", budget)
    monkeypatch.setattr(tgrid, "MIN_BAND_ROWS", 1)
    res, hits = resample_and_cast(vol, view, iso, resampler, tracer, **kw)
    return res, hits


@pytest.mark.parametrize("budget", [2**16, 2**19])
@pytest.mark.parametrize("resampler,tracer", COMBOS)
@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_bands_give_the_dense_image_bit_for_bit(monkeypatch, name, resampler, tracer, budget):
    ph = get_phantom(name)
    vol, view = ph.volume(), View(23, 41, 7, 72, 60)
    dense = render(vol, ph.default_iso, view, resampler, tracer, sparse=False)
    res, hits = _banded(monkeypatch, vol, ph.default_iso, view, resampler, tracer, budget)
    assert hits.stats["bands"] >= 3 and res.values is None       # T never whole
    assert dense.hits.mask.any()
    assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))
    assert hits.stats["pixels_hit"] == int(dense.hits.mask.sum())


def test_bands_with_central_gradients_small_windows_and_cardano(monkeypatch):
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(-120, 75, 200, 64, 56)
    for kw, window in (({"gradient": "central"}, 32), ({"solver": "cardano"}, 2)):
        dense = render(vol, ph.default_iso, view, sparse=False, **kw)
        _, hits = _banded(monkeypatch, vol, ph.default_iso, view, "catmull-rom", "tricubic",
                          2**17, initial_window=window, **kw)
        assert hits.stats["bands"] >= 3
        assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))


def test_one_band_keeps_t():
    ph = get_phantom("sphere")
    res, hits = resample_and_cast(ph.volume(), View(10, 20, 0, 32, 32), ph.default_iso)
    assert hits.stats["bands"] == 1 and res.values is not None


def _active_by_scipy(s_lo, s_hi, pad, r, bg, iso, weight):
    # the definition of sparse._active_s_cells with numpy and scipy.ndimage
    lo = np.pad(s_lo, pad, mode="edge").astype(np.float64)
    hi = np.pad(s_hi, pad, mode="edge").astype(np.float64)
    inner = np.zeros(lo.shape, bool)
    inner[tuple(slice(pad, pad + n) for n in s_lo.shape)] = True
    lo = np.where(inner, lo, np.minimum(lo, bg))
    hi = np.where(inner, hi, np.maximum(hi, bg))
    u_lo = ndimage.minimum_filter(lo, size=2 * r + 1, mode="nearest")
    u_hi = ndimage.maximum_filter(hi, size=2 * r + 1, mode="nearest")
    mid, half = 0.5 * (u_lo + u_hi), 0.5 * (u_hi - u_lo) * weight
    margin = 1e-6 * np.maximum(np.abs(u_lo), np.abs(u_hi))
    top = mid + half + margin
    act = (iso >= mid - half - margin) & (iso <= top)
    near = np.ones(lo.shape, bool)
    near[tuple(slice(pad + r, pad + n - r) for n in s_lo.shape)] = False
    return act | (near & (top >= iso))


@pytest.mark.parametrize("tile,r", [((1, 1), 3), ((5, 3), 3), ((4, 64), 3), ((1000, 1000), 3),
                                    ((7, 5), 1), ((7, 5), 2),
                                    ((7, 4), 5), ((3, 2), 8), ((32, 128), 0)])
def test_active_s_cells_by_tiles_match_their_definition(tile, r):
    # windows of 1 to 17 cells; tiles of one cell, of odd shapes, larger than the grid
    rng = np.random.default_rng(3)
    s_lo = rng.uniform(0, 1, (23, 17, 19)).astype(np.float32)
    s_hi = (s_lo + rng.uniform(0, 0.2, s_lo.shape)).astype(np.float32)
    pad = r + 1
    got = sparse._active_s_cells(s_lo, s_hi, pad, r, np.float32(0.05), 0.6, 2.37, tile)
    want = _active_by_scipy(s_lo, s_hi, pad, r, np.float32(0.05), 0.6, 2.37)
    assert 0 < want.sum() < want.size
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("resampler", ["trilinear", "catmull-rom", "lanczos3", "bspline3"])
def test_a_band_of_t_holds_t_s_values_bit_for_bit(resampler):
    from isobench.methods.registry import get_resampler, resolve
    from isobench.methods.tgrid import make_tgrid
    ph = get_phantom("skull")
    vol = ph.volume()
    grid = make_tgrid(vol, View(23, 41, 7, 32, 32), 1.5)
    spec = get_resampler(resampler)
    assert spec.bands
    fn = resolve(spec.function)
    args = (vol.values, grid.t_to_s, grid.shape, float(vol.value_range[0]), np.float32,
            vol.world_scale)
    whole = np.array(fn(*args))
    v0, v1 = 7, grid.shape[1] - 5
    band = np.array(fn(*args, row0=v0, rows=v1 - v0))
    assert band.shape == (grid.shape[0], v1 - v0, grid.shape[2])
    np.testing.assert_array_equal(band, whole[:, v0:v1])


def test_keep_t_gives_one_band_and_the_same_image(monkeypatch):
    from isobench.methods.errors import InputError
    from isobench.metrics.resampling_error import measure_render
    ph = get_phantom("skull")
    vol, view = ph.volume(), View(30, 20, 0, 48, 48)
    monkeypatch.setattr(tgrid, "BAND_BYTES", 2**17)
    monkeypatch.setattr(tgrid, "MIN_BAND_ROWS", 1)
    banded = render(vol, ph.default_iso, view)
    kept = render(vol, ph.default_iso, view, keep_t=True)
    assert banded.hits.stats["bands"] >= 3 and kept.hits.stats["bands"] == 1
    assert kept.resampled.values is not None and banded.resampled.values is None
    assert bit_identical(banded.hits, banded.rgb, kept.hits, kept.rgb)
    assert measure_render(kept, vol, ph.default_iso, "catmull-rom", "tricubic") is not None
    with pytest.raises(InputError, match="keep_t"):
        measure_render(banded, vol, ph.default_iso, "catmull-rom", "tricubic")
