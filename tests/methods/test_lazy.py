"""Lazy T (methods.casting.lazy): the dense image bit for bit, from fewer T vertices than
sparse T."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.stress.scenes import stress_scenes
from isobench.bench.study.spread import bit_identical
from isobench.bench.volumes.phantoms import PHANTOMS, get_phantom
from isobench.methods.casting.box import box_interval
from isobench.methods.casting.lazy import (
    HIT_FIELDS,
    INITIAL_WINDOW,
    copy_hits,
    final_stats,
    first_windows,
    pixel_columns,
    seen_columns,
)
from isobench.methods.casting.sparse import SparsePlan
from isobench.methods.hits import HitBuffer
from isobench.methods.render import cast, render, resample, resample_and_cast
from isobench.methods.shading import shade
from isobench.methods.tgrid import make_tgrid
from isobench.methods.view import View
from isobench.methods.volume import make_volume

COMBOS = [("catmull-rom", "tricubic"), ("trilinear", "trilinear")]
VIEWS = [View(23, 41, 7, 72, 72), View(0, 0, 0, 64, 48), View(-120, 75, 200, 56, 64)]


def _dense_and_lazy(vol, iso, view, resampler, tracer, factor=2.0, **kw):
    dense = render(vol, iso, view, resampler, tracer, factor, sparse=False, **kw)
    lazy = render(vol, iso, view, resampler, tracer, factor, **kw)
    return dense, lazy


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("view", VIEWS, ids=["oblique", "axis", "wide"])
@pytest.mark.parametrize("resampler,tracer", COMBOS)
@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_lazy_is_dense_bit_for_bit_on_the_phantoms(name, resampler, tracer, view, precision):
    ph = get_phantom(name)
    dense, lazy = _dense_and_lazy(ph.volume(), ph.default_iso, view, resampler, tracer,
                                  precision=precision)
    assert lazy.hits.stats["lazy_passes"] >= 1 and dense.hits.stats["sparse"] == "off"
    assert dense.hits.mask.any()
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("resampler,tracer", COMBOS)
@pytest.mark.parametrize("scene", stress_scenes(), ids=lambda s: s.name)
def test_lazy_is_dense_bit_for_bit_on_the_stress_scenes(scene, resampler, tracer, precision):
    vol, _ = scene.build()
    dense, lazy = _dense_and_lazy(vol, scene.iso, View(*scene.rotate, 40, 40), resampler, tracer,
                                  scene.factor, precision=precision)
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


@pytest.mark.parametrize("initial,growth", [(1, 2), (3, 2), (1, 8), (3, 3)])
def test_many_small_windows_give_the_same_image(initial, growth):
    # windows of 1 and 3 cells, growing 2, 3 or 8 times: every ray's walk spans several
    # passes, each resuming where the last ended
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(23, 41, 7, 64, 64)
    dense = render(vol, ph.default_iso, view, sparse=False)
    for guess in (True, False):
        res, hits = resample_and_cast(vol, view, ph.default_iso, initial_window=initial,
                                      growth=growth, guess_caps=guess)
        assert hits.stats["lazy_passes"] >= 3
        assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))


def test_guessed_caps_change_no_image_and_spare_vertices_where_rays_end_at_caps():
    # Marschner-Lobb's solid meets S's faces, so many rays end at a cap there; the sphere's
    # surface lies inside S, no column is guessed a cap, and the schedule is the same
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(30, 20, 0, 96, 96)
    dense = render(vol, ph.default_iso, view, sparse=False)
    _, guessed = resample_and_cast(vol, view, ph.default_iso)
    _, plain = resample_and_cast(vol, view, ph.default_iso, guess_caps=False)
    assert bit_identical(dense.hits, dense.rgb, guessed, shade(guessed))
    assert bit_identical(dense.hits, dense.rgb, plain, shade(plain))
    assert guessed.stats["lazy_passes"] == plain.stats["lazy_passes"]
    # measured: 0.52 of the vertices
    assert guessed.stats["vertices_resampled"] < 0.8 * plain.stats["vertices_resampled"]
    ph = get_phantom("sphere")
    vol = ph.volume()
    _, guessed = resample_and_cast(vol, view, ph.default_iso)
    _, plain = resample_and_cast(vol, view, ph.default_iso, guess_caps=False)
    assert guessed.stats == {**plain.stats, "bounds_s": guessed.stats["bounds_s"],
                             "trace_s": guessed.stats["trace_s"]}


@settings(max_examples=40, deadline=None)
@given(st.floats(-180, 180), st.floats(-90, 90), st.floats(-180, 180), st.integers(0, 10**6))
def test_a_first_window_holds_the_entry_cell_of_every_ray_of_its_column(yaw, pitch, roll,
                                                                         seed):
    # S all above iso: every column whose centre ray enters S's box is guessed a cap; any ray
    # through the column's cell (random points of it, and its corners) enters S's box inside
    # the first window, which starts at or after the plan's start
    vol = make_volume(np.ones((6, 9, 7), np.float32), spacing=(1.0, 1.0, 1.0))
    grid = make_tgrid(vol, View(yaw, pitch, roll, 16, 16), 1.5)
    nk, nj, ni = grid.shape
    cstart = np.zeros((nj - 1, ni - 1), np.int64)
    plan = SparsePlan(cstart, np.full_like(cstart, nk - 1), 0, 1, "isobench.methods.tracers."
                      "tricubic", nk=nk)
    a = np.ascontiguousarray(grid.t_to_s, np.float64)
    start, end = first_windows(plan, a, vol.values, 0.5)
    plain_start, plain_end = first_windows(plan, a, vol.values, 0.5, caps=False)
    np.testing.assert_array_equal(plain_start, start)
    np.testing.assert_array_equal(plain_end, np.minimum(start + INITIAL_WINDOW, nk - 1))
    shape = np.asarray(vol.shape, np.float64)
    rng = np.random.default_rng(seed)
    guessed = 0
    for j in range(nj - 1):
        for i in range(ni - 1):
            k_in, k_out, _ = box_interval(a, shape, j + 0.5, i + 0.5)
            if k_out < k_in:
                assert (start[j, i], end[j, i]) == (0, min(INITIAL_WINDOW, nk - 1))
                continue
            guessed += 1
            points = [(dj, di) for dj in (0.0, 1.0) for di in (0.0, 1.0)]
            points += [tuple(p) for p in rng.random((4, 2))]
            for dj, di in points:
                k_in, k_out, _ = box_interval(a, shape, j + dj, i + di)
                if k_out >= k_in:
                    # the entry cell (a ray that meets S only on T's last plane, k_in = nk - 1,
                    # at a view along an axis, has no cell there: T's last is the nearest)
                    entry = min(int(np.floor(max(k_in, 0.0))), nk - 2)
                    assert start[j, i] <= entry < end[j, i]
            assert 0 <= start[j, i] < end[j, i] <= min(start[j, i] + INITIAL_WINDOW, nk - 1)
    assert guessed > 0


def test_lazy_plans_only_the_columns_its_pixels_see():
    # 20 x 20 pixels over T's ~160^2 columns: the eager plan's other columns stay out
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(30, 20, 0, 20, 20)
    dense = render(vol, ph.default_iso, view, sparse=False)
    eager = render(vol, ph.default_iso, view, lazy_t=False)
    lazy = render(vol, ph.default_iso, view)
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)
    seen = seen_columns(lazy.grid)
    plan, full = lazy.resampled.plan, eager.resampled.plan
    assert seen.sum() < 0.05 * seen.size
    live = plan.cell_stop > plan.cell_start
    assert live.any() and not (live & ~seen).any()
    np.testing.assert_array_equal(plan.cell_start[live], full.cell_start[live])
    np.testing.assert_array_equal(plan.cell_stop[live], full.cell_stop[live])
    np.testing.assert_array_equal(live, seen & (full.cell_stop > full.cell_start))


def test_central_gradient_and_cardano_solver_the_same():
    ph = get_phantom("torus")
    dense, lazy = _dense_and_lazy(ph.volume(), ph.default_iso, View(10, 20, 30, 64, 64),
                                  "catmull-rom", "tricubic", solver="cardano",
                                  gradient="central")
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


def test_lazy_resamples_fewer_vertices_than_sparse_on_marschner_lobb():
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume((96, 96, 96)), View(30, 20, 0, 128, 128)
    sparse = render(vol, ph.default_iso, view, lazy_t=False)
    lazy = render(vol, ph.default_iso, view)
    assert bit_identical(sparse.hits, sparse.rgb, lazy.hits, lazy.rgb)
    stats = lazy.hits.stats
    # the lazy plan: the columns the pixels see, of the eager plan's
    assert lazy.resampled.plan.vertices <= sparse.resampled.plan.vertices
    # measured: about a third of the plan's vertices (most rays end in their first window)
    assert stats["vertices_resampled"] < 0.6 * sparse.resampled.plan.vertices
    assert stats["cells_windowed"] < 0.6 * sparse.resampled.plan.cells


def _far_back_volume():
    # a ripple just below iso fills the front half: its cells' bounds (tricubic overshoot)
    # admit iso, so they are in the plan, but hold no crossing; the surface is a slab at the back
    z, y, x = np.meshgrid(np.arange(48.0), np.arange(24.0), np.arange(24.0), indexing="ij")
    ripple = 0.45 + 0.04 * np.sin(1.3 * x + 0.7 * y + 1.1 * z)
    back = 1.0 / (1.0 + np.exp(-(z - 40.0)))
    return make_volume(np.where(z < 32, ripple, np.maximum(ripple, back)), name="far-back")


@pytest.mark.parametrize("view", [View(0, 0, 0, 48, 48), View(0, 180, 0, 48, 48),
                                  View(8, 170, 5, 48, 48)], ids=["front", "back", "oblique"])
def test_a_surface_far_back_grows_the_windows(view):
    vol = _far_back_volume()
    dense = render(vol, 0.5, view, sparse=False)
    res, hits = resample_and_cast(vol, view, 0.5)
    assert dense.hits.mask.any()
    assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))


def test_far_back_needs_more_passes_than_near():
    vol = _far_back_volume()
    passes = {}
    for name, view in (("near", View(0, 180, 0, 48, 48)), ("far", View(0, 0, 0, 48, 48))):
        _, hits = resample_and_cast(vol, view, 0.5)
        depth = hits.depth[hits.mask]
        passes[name] = (hits.stats["lazy_passes"], float(np.median(depth)))
    # one of the two looks through the ripple first: its hits are deeper and take more passes
    (near_p, near_d), (far_p, far_d) = sorted(passes.values(), key=lambda p: p[1])
    assert far_d > near_d + 10 and far_p > near_p


def test_an_empty_image_resamples_nothing_beyond_the_plan():
    ph = get_phantom("marschner-lobb")
    vol, view = ph.volume(), View(30, 20, 0, 64, 64)
    iso = vol.value_range[1] + 1.0                      # above the data: no surface
    res, hits = resample_and_cast(vol, view, iso)
    dense = cast(resample(vol, view), iso)
    assert not hits.mask.any() and not dense.mask.any()
    assert hits.stats["vertices_resampled"] == res.plan.vertices == 0
    assert bit_identical(dense, shade(dense), hits, shade(hits))


def test_pixel_columns_follow_the_caster():
    # the caster: j0 = min(floor(jf), nj - 2) for 0 <= jf <= nj - 1, else no ray
    got = pixel_columns(np.array([-0.5, 0.0, 0.99, 3.0, 4.0, 4.0001]), 5)
    assert got.tolist() == [-1, 0, 0, 3, 3, -1]


def test_the_kept_plan_intervals_follow_s_and_the_isovalue():
    # methods.casting.sparse keeps the active S cells of the last (S, iso): a new isovalue, or
    # S changed in place, must not reuse them
    ph = get_phantom("torus")
    vol, view = ph.volume(), View(10, 20, 30, 48, 48)
    for iso in (ph.default_iso, 0.5 * ph.default_iso):
        dense, lazy = _dense_and_lazy(vol, iso, view, "catmull-rom", "tricubic")
        assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)
    assert vol.values.flags.writeable
    vol.values[:, :, : vol.shape[2] // 2] = vol.value_range[0]     # cut the torus in half
    dense, lazy = _dense_and_lazy(vol, 0.5 * ph.default_iso, view, "catmull-rom", "tricubic")
    assert bit_identical(dense.hits, dense.rgb, lazy.hits, lazy.rgb)


def test_reuse_pins_the_array_in_its_own_thread_only():
    import threading

    from isobench.methods import workspace
    a = np.zeros((4, 4, 4), np.float32)
    with workspace.reuse("T", a):
        assert workspace.empty("T", a.shape, a.dtype) is a
        assert workspace.empty("T", (4, 4, 5), a.dtype) is not a        # another shape
        other = []
        t = threading.Thread(target=lambda: other.append(workspace.empty("T", a.shape, a.dtype)))
        t.start()
        t.join()
        assert other[0] is not a
    assert workspace.empty("T", a.shape, a.dtype) is not a


@pytest.mark.parametrize("view", [View(30, 20, 0, 97, 64), View(0, 0, 0, 37, 91),
                                  View(-120, 75, 200, 20, 20)])
@pytest.mark.parametrize("factor", [1.0, 2.8])
def test_seen_columns_are_the_cells_of_every_pixel_row_with_every_pixel_column(view, factor):
    vol = make_volume(np.zeros((20, 24, 28), np.float32))
    grid = make_tgrid(vol, view, factor)
    nk, nj, ni = grid.shape
    jrow, icol = grid.pixel_t_coords()
    pj, pi = pixel_columns(jrow, nj), pixel_columns(icol, ni)
    want = np.zeros((nj - 1, ni - 1), bool)
    for j in pj[pj >= 0]:
        for i in pi[pi >= 0]:
            want[j, i] = True
    assert want.any()
    np.testing.assert_array_equal(seen_columns(grid), want)


def _random_hits(rng, h, w):
    hits = HitBuffer(rng.random((h, w)) < 0.4, rng.standard_normal((h, w)),
                     rng.standard_normal((h, w, 3)).astype(np.float32),
                     rng.integers(0, 3, (h, w)).astype(np.int32),
                     rng.integers(0, 3, (h, w)).astype(np.int32))
    hits.depth[~hits.mask] = np.nan
    return hits


@pytest.mark.parametrize("h,w", [(1, 1), (3, 7), (67, 45)])
def test_an_image_s_counters_are_numpy_s_sums(h, w):
    hits = _random_hits(np.random.default_rng(h * w), h, w)
    got = final_stats({"lazy_passes": 2}, hits, 3)
    tested, skipped = hits.cells_tested, hits.cells_skipped
    assert got == {"lazy_passes": 2, "pixels_hit": int(np.count_nonzero(hits.mask)),
                   "cells_tested": int(tested.sum()), "cells_skipped": int(skipped.sum()),
                   "columns_skipped": int(np.count_nonzero((tested == 0) & (skipped > 0))),
                   "bands": 3}


@pytest.mark.parametrize("at,take", [(slice(5, 17), slice(None)), (slice(0, 12), slice(None)),
                                     (slice(3, 9), slice(2, 8)), ("mask", "mask")])
def test_copying_hits_is_numpy_s_assignment(at, take):
    # a band's whole buffer into rows (in parallel), and the general cases numpy indexes
    rng = np.random.default_rng(7)
    image = _random_hits(rng, 30, 11)
    pixels = rng.random((30, 11)) < 0.5
    at, take = (pixels, pixels) if at == "mask" else (at, take)
    n_new = 30 if isinstance(take, np.ndarray) else 12
    new = _random_hits(rng, n_new, 11)
    want = {name: getattr(image, name).copy() for name in HIT_FIELDS}
    for name in HIT_FIELDS:
        want[name][at] = getattr(new, name)[take]
    copy_hits(image, at, new, take)
    for name in HIT_FIELDS:
        np.testing.assert_array_equal(getattr(image, name), want[name])
