"""Sparse resampling (methods.casting.sparse): the same images as dense, from far fewer T
vertices."""

import numpy as np
import pytest

from isobench.bench.study.spread import bit_identical
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.casting import sparse as sparse_module
from isobench.methods.registry import PluginWarning
from isobench.methods.render import render, resample
from isobench.methods.view import View

CASES = [("skull", View(30, -70, 0, 112, 112), 2.0),
         ("marschner-lobb", View(23, 41, 7, 96, 96), 2.0),
         ("torus", View(10, 20, 30, 80, 80), 1.0),
         ("sphere", View(0, 0, 0, 64, 64), 3.0),          # axis-aligned: S's faces in T's planes
         ("sphere", View(90, 0, 0, 64, 64), 1.5)]
COMBOS = [("catmull-rom", "tricubic"), ("trilinear", "trilinear"),
          ("catmull-rom", "trilinear"), ("trilinear", "tricubic")]


@pytest.mark.parametrize("name,view,factor", CASES)
@pytest.mark.parametrize("resampler,tracer", COMBOS)
def test_sparse_images_identical_to_dense(name, view, factor, resampler, tracer):
    ph = get_phantom(name)
    vol = ph.volume()
    dense = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=False)
    sparse = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=True)
    assert sparse.hits.stats["sparse"] == "on" and dense.hits.stats["sparse"] == "off"
    assert np.array_equal(dense.hits.mask, sparse.hits.mask)
    assert np.array_equal(dense.hits.depth[dense.hits.mask], sparse.hits.depth[sparse.hits.mask])
    assert np.array_equal(dense.hits.normal, sparse.hits.normal)
    assert np.array_equal(dense.rgb, sparse.rgb)


def test_sparse_models_a_fraction_of_t_on_the_skull():
    ph = get_phantom("skull")
    vol = ph.volume()
    res = resample(vol, View(30, -70, 0), "catmull-rom", 2.0,
                   sparse_for=(ph.default_iso, "tricubic"))
    assert res.plan is not None
    assert res.plan.vertices < 0.5 * res.values.size
    assert res.plan.cells < res.plan.vertices


def test_a_resampler_without_a_bound_stays_dense(monkeypatch):
    import dataclasses

    from isobench.methods import registry
    monkeypatch.setattr(sparse_module, "_WARNED", set())    # earlier tests may have said it
    spec = dataclasses.replace(registry.get_resampler("hardy"), name="hardy-no-bound",
                               s_bound=None)
    ph = get_phantom("sphere")
    with pytest.warns(PluginWarning, match="no S-side bound") as record:
        res = resample(ph.volume(), View(10, 0, 0), spec, 1.0, sparse_for=(0.0, "tricubic"))
        resample(ph.volume(), View(20, 0, 0), spec, 1.0, sparse_for=(0.0, "tricubic"))
    assert res.plan is None and "hardy-no-bound" in res.sparse_note
    assert len(record) == 1                          # said once, not per view


@pytest.mark.parametrize("r2", [None, 0.25, 2.5])
def test_hardy_sparse_is_dense_bit_for_bit(r2):
    # Hardy's S-side bound (methods.resamplers.hardy_bound) depends on the spacing and R^2
    ph = get_phantom("skull")
    vol, view = ph.volume(), View(30, 20, 0, 64, 64)
    kw = {} if r2 is None else {"r2": r2}
    dense = render(vol, ph.default_iso, view, "hardy", "tricubic", sparse=False, **kw)
    sparse = render(vol, ph.default_iso, view, "hardy", "tricubic", lazy_t=False, **kw)
    assert sparse.resampled.plan is not None and sparse.hits.stats["sparse"] == "on"
    assert sparse.resampled.plan.vertices < 0.5 * np.prod(sparse.grid.shape)
    assert bit_identical(dense.hits, dense.rgb, sparse.hits, sparse.rgb)


def _first_last_by_numpy(active, pad, a, shape):
    # per row (j, i) of T cells the first and last k whose centre's padded S cell is active
    # (the plan's definition, methods.casting.sparse._first_active), by brute force
    nk, nj, ni = shape
    k, j, i = np.meshgrid(np.arange(nk - 1) + 0.5, np.arange(nj - 1) + 0.5,
                          np.arange(ni - 1) + 0.5, indexing="ij")
    c = [np.floor(a[ax, 0] * k + a[ax, 1] * j + a[ax, 2] * i + a[ax, 3]).astype(np.int64) + pad
         for ax in range(3)]
    inside = np.all([(c[ax] >= 0) & (c[ax] < active.shape[ax]) for ax in range(3)], axis=0)
    hit = np.zeros(inside.shape, bool)
    hit[inside] = active[c[0][inside], c[1][inside], c[2][inside]]
    any_ = hit.any(axis=0)
    first = np.where(any_, hit.argmax(axis=0), 0)
    last = np.where(any_, nk - 2 - hit[::-1].argmax(axis=0) + 1, 0)
    return first, last


@pytest.mark.parametrize("view", [View(23, 41, 7, 8, 8), View(0, 0, 0, 8, 8),
                                  View(90, 0, 0, 8, 8), View(-120, 75, 200, 8, 8)],
                         ids=["oblique", "axis", "yaw90", "wide"])
@pytest.mark.parametrize("density", [0.0002, 0.002, 0.3])
def test_the_block_skipping_scan_finds_the_definitions_first_and_last_cells(view, density):
    # cells active at random in one part of a grid, none in the other half (along x), so
    # whole blocks are crossed in one step there; the scan's ranges are the brute-force first
    # and last active cells
    from isobench.methods.tgrid import make_tgrid
    from isobench.methods.volume import make_volume
    rng = np.random.default_rng(7)
    vol = make_volume(np.zeros((41, 37, 45), np.float32))
    grid = make_tgrid(vol, view, 1.5)
    pad = 3
    active = rng.random(tuple(n - 1 + 2 * pad for n in vol.shape)) < density
    active[:, :, active.shape[2] // 2:] = False
    coarse = sparse_module.coarse_active(active)
    nk, nj, ni = grid.shape
    w0, w1 = sparse_module._k_windows(active.shape, pad, grid.t_to_s, nk, nj, ni)
    start = np.empty((nj - 1, ni - 1), np.int64)
    stop = np.empty_like(start)
    # the rows seen: every other one along j, and one column of i in three (the others empty)
    seen = np.zeros(start.shape, bool)
    seen[::2] = True
    seen[:, ::3] = True
    # near 0: the ranges unextended
    sparse_module._cell_ranges(0, nj - 1, active, coarse, pad, grid.t_to_s, w0, w1, seen, True,
                               0, nk, start, stop)
    first, last = _first_last_by_numpy(active, pad, grid.t_to_s, grid.shape)
    first, last = np.where(seen, first, 0), np.where(seen, last, 0)
    assert 0 < (last > first).sum()
    assert (~coarse).any() and coarse.any()          # blocks to skip, and to walk
    np.testing.assert_array_equal(start, first)
    np.testing.assert_array_equal(stop, last)


@pytest.mark.parametrize("resampler,tracer", [("catmull-rom", "tricubic"),
                                              ("trilinear", "trilinear")])
def test_deferred_stops_settle_to_the_exact_plans(resampler, tracer):
    # lazy T's plan defers its stops: unsettled, each bounds the exact stop from above;
    # settled through band views, column by column, each is the exact plan's, extensions
    # at T's ends included
    from isobench.methods.registry import get_resampler, get_tracer
    from isobench.methods.tgrid import make_tgrid
    ph = get_phantom("marschner-lobb")
    vol = ph.volume()
    grid = make_tgrid(vol, View(-120, 75, 200, 8, 8), 1.5)
    args = (vol, grid, get_resampler(resampler), get_tracer(tracer), ph.default_iso,
            float(vol.values.min()))
    exact = sparse_module.plan(*args)
    deferred = sparse_module.plan(*args, defer_stops=True)
    want = exact.cell_stop
    live = want > exact.cell_start
    nk = grid.shape[0]
    assert live.any() and (exact.cell_start[live] == 0).any() and (want[live] == nk - 1).any()
    np.testing.assert_array_equal(deferred.cell_start, exact.cell_start)
    assert ((deferred.stops > deferred.cell_start) == live).all()
    assert (deferred.stops >= want).all() and (deferred.stops[live] > want[live]).any()
    rng = np.random.default_rng(3)
    rows = deferred.cell_start.shape[0]
    asked = np.zeros(want.shape, bool)
    for v0 in range(0, rows, 7):
        v1 = min(v0 + 7, rows) + 1
        band = deferred.rows(v0, v1)
        mask = rng.random(band.cell_start.shape) < 0.3
        band.settle_stops(mask)
        asked[v0:v1 - 1] |= mask
    np.testing.assert_array_equal(deferred.stops[asked], want[asked])
    assert (deferred.stops >= want).all()
    assert deferred.vertices == exact.vertices       # settles every other stop
    np.testing.assert_array_equal(deferred.stops, want)


@pytest.mark.parametrize("shape", [(70, 45, 97), (5, 70, 33), (1, 1, 1), (40, 3, 100)])
@pytest.mark.parametrize("density", [0.0, 0.0005, 0.2, 1.0])
def test_coarse_blocks_are_the_any_of_their_cells(shape, density):
    # numpy's reduction over blocks of 2**BLOCK_SHIFT cells (the last ones partial)
    rng = np.random.default_rng(11)
    active = rng.random(shape) < density
    size = 1 << sparse_module.BLOCK_SHIFT
    padded = np.pad(active, [(0, -n % size) for n in shape])
    blocks = padded.reshape([x for n in padded.shape for x in (n // size, size)])
    np.testing.assert_array_equal(sparse_module.coarse_active(active),
                                  blocks.any(axis=(1, 3, 5)))


def _vertex_ranges_by_definition(cstart, cstop, lo_off, n_taps, nk):
    # per T vertex (j, i): over the cells with cells in their range whose stencil (offsets
    # lo_off .. lo_off + n_taps - 1) holds it, the least start + lo_off and the greatest
    # stop - 1 + lo_off + n_taps, within [0, nk]; (0, 0) where no such cell
    ncj, nci = cstart.shape
    vstart = np.zeros((ncj + 1, nci + 1), np.int64)
    vstop = np.zeros_like(vstart)
    for j in range(ncj + 1):
        for i in range(nci + 1):
            cells = [(cj, ci) for cj in range(ncj) for ci in range(nci)
                     if cj + lo_off <= j <= cj + lo_off + n_taps - 1
                     and ci + lo_off <= i <= ci + lo_off + n_taps - 1
                     and cstop[cj, ci] > cstart[cj, ci]]
            if cells:
                s = min(cstart[c] + lo_off for c in cells)
                e = max(cstop[c] - 1 + lo_off + n_taps for c in cells)
                if e > s:
                    vstart[j, i], vstop[j, i] = max(s, 0), min(e, nk)
    return vstart, vstop


@pytest.mark.parametrize("lo_off,n_taps", [(-1, 4), (0, 2), (-2, 6)])
@pytest.mark.parametrize("seed", range(3))
def test_vertex_ranges_by_rows_then_columns_are_their_definition(lo_off, n_taps, seed):
    rng = np.random.default_rng(seed)
    nk, shape = 30, (9, 11)
    cstart = rng.integers(0, nk - 1, shape)
    cstop = np.where(rng.random(shape) < 0.3, cstart, rng.integers(0, nk, shape))   # empties
    vstart = np.empty((shape[0] + 1, shape[1] + 1), np.int64)
    vstop = np.empty_like(vstart)
    sparse_module._vertex_ranges(0, vstart.shape[0], cstart, cstop, lo_off, n_taps, nk,
                                 vstart, vstop)
    want = _vertex_ranges_by_definition(cstart, cstop, lo_off, n_taps, nk)
    np.testing.assert_array_equal(vstart, want[0])
    np.testing.assert_array_equal(vstop, want[1])


@pytest.mark.parametrize("seed", range(4))
def test_lazy_windows_hand_out_each_stencil_vertex_once_as_they_grow(seed):
    # pass after pass, the new vertices of each vertex row are its stencils' range less what
    # earlier passes handed out (the rows next to no grown window get none)
    from isobench.methods.casting.lazy import Windows
    rng = np.random.default_rng(seed)
    nk, shape, lo_off, n_taps = 60, (12, 10), -1, 4
    cstart = rng.integers(0, 20, shape)
    cstop = np.minimum(cstart + rng.integers(1, 40, shape), nk - 1)
    plan = sparse_module.SparsePlan(cstart, cstop, 0, 1, "isobench.methods.tracers.tricubic",
                                    nk=nk)
    windows = Windows(plan, lo_off, n_taps, nk, np.ones(shape, bool), initial=4, growth=2)
    handed = np.zeros((shape[0] + 1, shape[1] + 1, nk), np.int64)
    for _ in range(5):
        vfrom, vto = windows.new_vertices()
        windows.passes += 1
        for (j, i), a in np.ndenumerate(vfrom):
            handed[j, i, a:max(vto[j, i], a)] += 1
        want = _vertex_ranges_by_definition(windows.start, windows.end, lo_off, n_taps, nk)
        every = np.zeros_like(handed)
        for (j, i), a in np.ndenumerate(want[0]):
            every[j, i, a:want[1][j, i]] = 1
        np.testing.assert_array_equal(handed, every)        # each once, all of them
        assert windows.vertices == every.sum()
        rows = np.zeros(shape, bool)
        rows[rng.integers(0, shape[0])] = rng.random(shape[1]) < 0.5        # one row grows
        if not windows.grow(rows):
            break
    assert windows.passes > 1                               # some grew
