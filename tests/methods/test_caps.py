"""Sure caps (methods.casting.caps): caps proven from S's intervals change no image and spare
the T of their columns."""

import importlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.study.spread import bit_identical
from isobench.bench.volumes.phantoms import PHANTOMS, get_phantom
from isobench.methods.casting import caps
from isobench.methods.casting.box import box_interval
from isobench.methods.registry import get_tracer
from isobench.methods.render import render, resample_and_cast
from isobench.methods.shading import shade
from isobench.methods.tgrid import make_tgrid
from isobench.methods.view import View
from isobench.methods.volume import make_volume

COMBOS = [("catmull-rom", "tricubic"), ("trilinear", "trilinear"), ("trilinear", "tricubic"),
          ("catmull-rom", "trilinear")]


@pytest.mark.parametrize("shape,depth", [((7, 9, 11), 3), ((3, 12, 5), 4), ((20, 2, 6), 4)])
def test_face_shells_are_the_running_extremes_from_each_face(shape, depth):
    rng = np.random.default_rng(7)
    lo = rng.random(shape, dtype=np.float32)
    hi = lo + rng.random(shape, dtype=np.float32)
    shells = caps.face_shells(lo, hi, depth)
    assert shells.depth == min(depth, *shape)
    for d in range(3):
        for side in range(2):
            a, b = np.moveaxis(lo, d, 0), np.moveaxis(hi, d, 0)
            if side:
                a, b = a[::-1], b[::-1]
            want_lo = np.minimum.accumulate(a[:shells.depth], axis=0)
            want_hi = np.maximum.accumulate(b[:shells.depth], axis=0)
            f = 2 * d + side
            np.testing.assert_array_equal(shells.lo[f, :, :a.shape[1], :a.shape[2]], want_lo)
            np.testing.assert_array_equal(shells.hi[f, :, :b.shape[1], :b.shape[2]], want_hi)


@settings(max_examples=40, deadline=None)
@given(st.floats(-180, 180), st.floats(-90, 90), st.floats(-180, 180), st.integers(0, 10**6))
def test_the_entry_range_holds_every_ray_of_its_column(yaw, pitch, roll, seed):
    # the caster's entry max(k_in, 0) (box_interval) of rays at random points and corners of
    # a column's cell lies within the column's entry range
    vol = make_volume(np.zeros((6, 9, 7), np.float32), spacing=(1.0, 1.0, 1.0))
    grid = make_tgrid(vol, View(yaw, pitch, roll, 16, 16), 1.5)
    nk, nj, ni = grid.shape
    a = np.ascontiguousarray(grid.t_to_s, np.float64)
    shape = np.asarray(vol.shape, np.float64)
    faces = caps.entry_faces(a, shape)
    rng = np.random.default_rng(seed)
    entered = 0
    for j in range(nj - 1):
        for i in range(ni - 1):
            lo, hi = caps._entry_range(a, faces, j, i)
            points = [(dj, di) for dj in (0.0, 1.0) for di in (0.0, 1.0)]
            for dj, di in points + [tuple(p) for p in rng.random((4, 2))]:
                k_in, k_out, _ = box_interval(a, shape, j + dj, i + di)
                if k_out >= k_in:
                    entered += 1
                    assert lo <= max(k_in, 0.0) <= hi
    assert entered > 0


@pytest.mark.parametrize("view", [View(30, 20, 0, 72, 72), View(0, 0, 0, 64, 48),
                                  View(-120, 75, 200, 56, 64)], ids=["oblique", "axis", "wide"])
@pytest.mark.parametrize("resampler,tracer", COMBOS)
@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_sure_caps_change_no_image(name, resampler, tracer, view):
    ph = get_phantom(name)
    vol, iso = ph.volume(), ph.default_iso
    dense = render(vol, iso, view, resampler, tracer, 2.0, sparse=False)
    out = {}
    for on in (True, False):
        res, hits = resample_and_cast(vol, view, iso, resampler, tracer, 2.0, sure_caps=on)
        assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))
        out[on] = (res, hits)
    on, off = out[True][1], out[False][1]
    np.testing.assert_array_equal(on.cells_tested, off.cells_tested)
    np.testing.assert_array_equal(on.cells_skipped, off.cells_skipped)
    assert on.stats["vertices_resampled"] <= off.stats["vertices_resampled"]


@pytest.mark.parametrize("resampler,tracer", COMBOS[:2])
def test_the_rays_of_sure_columns_end_at_their_caps_in_the_dense_image(resampler, tracer):
    # Marschner-Lobb meets S's faces inside its solid: most of its columns there are sure,
    # and every pixel of a sure column is a cap of the dense render (depth at its entry, no
    # cell tested); the sure columns spare most of the T a cap's window took
    ph = get_phantom("marschner-lobb")
    vol, iso, view = ph.volume((64, 64, 64)), ph.default_iso, View(30, 20, 0, 96, 96)
    dense = render(vol, iso, view, resampler, tracer, sparse=False)
    res, hits = resample_and_cast(vol, view, iso, resampler, tracer)
    _, without = resample_and_cast(vol, view, iso, resampler, tracer, sure_caps=False)
    grid = res.grid
    spec = get_tracer(tracer)
    module = importlib.import_module(spec.module)
    sure = caps.sure_columns(res.plan, grid, vol.shape, iso, spec.overshoot, module.LO,
                             module.N_TAPS)
    jrow, icol = grid.pixel_t_coords()
    nk, nj, ni = grid.shape
    a = np.ascontiguousarray(grid.t_to_s, np.float64)
    shape = np.asarray(vol.shape, np.float64)
    n_sure = 0
    for r, jf in enumerate(jrow):
        for c, fi in enumerate(icol):
            if not (0 <= jf <= nj - 1 and 0 <= fi <= ni - 1):
                continue
            j0, i0 = min(int(np.floor(jf)), nj - 2), min(int(np.floor(fi)), ni - 2)
            k_in, k_out, _ = box_interval(a, shape, jf, fi)
            if not sure[j0, i0] or k_out < max(k_in, 0.0):
                continue
            n_sure += 1
            assert dense.hits.mask[r, c] and dense.hits.cells_tested[r, c] == 0
            assert dense.hits.depth[r, c] == grid.depth_of_k(max(k_in, 0.0))
    assert n_sure > 0.3 * dense.hits.mask.sum()
    assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))
    # measured at 64^3, 96^2: 0.45 (catmull-rom) and 0.25 (trilinear) of the vertices
    assert hits.stats["vertices_resampled"] < 0.7 * without.stats["vertices_resampled"]


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.floats(0.0, 0.3), st.floats(0.02, 0.98), st.floats(-180, 180),
       st.floats(-90, 90), st.sampled_from(COMBOS[:2]))
def test_sure_caps_hold_on_random_volumes(seed, noise, quantile, yaw, pitch, combo):
    # a ramp along a random direction with noise on it (Catmull-Rom overshoots the noise):
    # caps where the ramp is high, sure ones among them, some near the bound; the image is
    # the dense one bit for bit, and the counters those without sure caps
    rng = np.random.default_rng(seed)
    z, y, x = np.meshgrid(*(np.linspace(-1, 1, n) for n in (7, 8, 9)), indexing="ij")
    w = rng.normal(size=3)
    values = (w[0] * z + w[1] * y + w[2] * x + noise * rng.random(z.shape)).astype(np.float32)
    vol = make_volume(values, spacing=(1.0, 1.0, 1.0))
    iso = float(np.quantile(values, quantile))
    view = View(yaw, pitch, 0, 24, 24)
    resampler, tracer = combo
    dense = render(vol, iso, view, resampler, tracer, 1.5, sparse=False)
    _, hits = resample_and_cast(vol, view, iso, resampler, tracer, 1.5)
    _, without = resample_and_cast(vol, view, iso, resampler, tracer, 1.5, sure_caps=False)
    assert bit_identical(dense.hits, dense.rgb, hits, shade(hits))
    np.testing.assert_array_equal(hits.cells_tested, without.cells_tested)
    np.testing.assert_array_equal(hits.cells_skipped, without.cells_skipped)
