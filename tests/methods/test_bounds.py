"""Cell bounds of both tracers contain their interpolants (paper Sections 3 and 5)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from isobench.methods.catmull_rom import BB_FROM_VALUES, M_C
from isobench.methods.tracers.tricubic import cell_bounds as cubic_bounds
from isobench.methods.tracers.trilinear import cell_bounds as linear_bounds


def _tricubic_patch_samples(t, k, j, i, n=6):
    """Dense samples of the clamped tricubic Catmull-Rom patch of cell (k, j, i), via numpy."""
    nk, nj, ni = t.shape
    idx = [np.clip(np.arange(c - 1, c + 3), 0, m - 1) for c, m in zip((k, j, i), t.shape)]
    v = t[np.ix_(*idx)].astype(float)
    s = np.linspace(0, 1, n)
    basis = np.stack([np.ones_like(s), s, s ** 2, s ** 3], 1) @ M_C   # (n, 4)
    return np.einsum("ap,bq,cr,pqr->abc", basis, basis, basis, v)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float32, st.tuples(st.integers(2, 6), st.integers(2, 6), st.integers(2, 6)),
              elements=st.floats(-100, 100, width=32)))
def test_tricubic_bounds_contain_patch(t):
    lo, hi = cubic_bounds(t)
    for k in range(t.shape[0] - 1):
        for j in range(t.shape[1] - 1):
            for i in range(t.shape[2] - 1):
                s = _tricubic_patch_samples(t, k, j, i)
                assert s.min() >= lo[k, j, i] and s.max() <= hi[k, j, i]


def test_tricubic_bounds_equal_bernstein_extremes():
    rng = np.random.default_rng(3)
    t = rng.standard_normal((6, 5, 7)).astype(np.float32)
    lo, hi = cubic_bounds(t)
    for k, j, i in np.ndindex(*(n - 1 for n in t.shape)):
        idx = [np.clip(np.arange(c - 1, c + 3), 0, m - 1) for c, m in zip((k, j, i), t.shape)]
        b = np.einsum("ap,bq,cr,pqr->abc", BB_FROM_VALUES, BB_FROM_VALUES, BB_FROM_VALUES,
                      t[np.ix_(*idx)].astype(float))
        tol = 2e-6 * np.abs(b).max()
        assert b.min() - tol <= lo[k, j, i] <= b.min()
        assert b.max() <= hi[k, j, i] <= b.max() + tol


def test_trilinear_bounds_are_corner_extremes():
    rng = np.random.default_rng(4)
    t = rng.standard_normal((4, 5, 6)).astype(np.float32)
    lo, hi = linear_bounds(t)
    corners = np.stack([t[a:a + 3, b:b + 4, c:c + 5] for a in (0, 1) for b in (0, 1)
                        for c in (0, 1)])
    tol = 2e-6 * np.abs(t).max()      # the outward widening of methods.casting.bounds
    np.testing.assert_allclose(lo, corners.min(0), atol=tol)
    np.testing.assert_allclose(hi, corners.max(0), atol=tol)
    assert (lo <= corners.min(0)).all() and (hi >= corners.max(0)).all()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), capacity=st.integers(1, 40), chunk=st.integers(1, 9),
       tail=st.integers(1, 9), tracer=st.sampled_from(["cubic", "linear"]))
def test_prefix_bounds_finds_the_first_candidate_in_a_sliding_window(seed, capacity, chunk,
                                                                     tail, tracer):
    from isobench.methods.casting.bounds import prefix_bounds
    bounds = cubic_bounds if tracer == "cubic" else linear_bounds
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 1, (5, 6, 48)).astype(np.float32) ** 6    # iso 0.5: sparse crossings
    iso = 0.5
    full_lo, full_hi = bounds(t)
    cstart = rng.integers(0, 20, (4, 5))
    cstop = np.minimum(cstart + rng.integers(0, 40, (4, 5)), 47)
    lo = np.full((4, 5, capacity), np.nan, np.float32)
    hi = np.full((4, 5, capacity), np.nan, np.float32)
    first, done, base = prefix_bounds(bounds, t, cstart, cstop, lo, hi, iso, chunk, tail)
    for j in range(4):
        for i in range(5):
            s, e = cstart[j, i], cstop[j, i]
            cand = [k for k in range(s, e) if full_lo[j, i, k] <= iso <= full_hi[j, i, k]]
            assert first[j, i] == (cand[0] if cand else -1)
            if e <= s:
                continue
            b, d = base[j, i], done[j, i]
            assert s <= b <= d <= e and d - b <= capacity
            if cand:
                assert b <= cand[0] < d           # the candidate's interval is kept
            # every kept interval is the full computation's, at k - base
            np.testing.assert_array_equal(lo[j, i, :d - b], full_lo[j, i, b:d])
            np.testing.assert_array_equal(hi[j, i, :d - b], full_hi[j, i, b:d])


def _bernstein_extremes(t):
    """Per cell of t, the min and max of its clamped patch's 64 Bernstein coefficients
    (float64 numpy, from BB_FROM_VALUES)."""
    shape = tuple(n - 1 for n in t.shape)
    idx = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    taps = [np.clip(c[..., None] + np.arange(-1, 3), 0, m - 1) for c, m in zip(idx, t.shape)]
    v = t.astype(float)[taps[0][..., :, None, None], taps[1][..., None, :, None],
                        taps[2][..., None, None, :]]
    b = np.einsum("ap,bq,cr,...pqr->...abc", BB_FROM_VALUES, BB_FROM_VALUES, BB_FROM_VALUES, v)
    return b.min(axis=(-3, -2, -1)), b.max(axis=(-3, -2, -1))


@settings(max_examples=30, deadline=None)
@given(shape=st.tuples(st.integers(2, 6), st.integers(2, 6), st.integers(2, 40)),
       offset=st.sampled_from([0.0, 1000.0, -3.0e4]), scale=st.sampled_from([1.0, 1e-3, 50.0]),
       seed=st.integers(0, 2**31 - 1))
def test_catmull_rom_s_bound_in_float32_holds_the_bernstein_hull_within_its_margin(
        shape, offset, scale, seed):
    # float32 rounding stays inside the widening (ROUNDING u max|S|), which is all the slack
    from isobench.methods.resamplers.catmull_rom_bound import ROUNDING, cell_bounds
    rng = np.random.default_rng(seed)
    t = (offset + scale * rng.standard_normal(shape)).astype(np.float32)
    lo, hi = cell_bounds(t)
    b_lo, b_hi = _bernstein_extremes(t)
    # the widening, and the float32 rounding of the widened values
    slack = (ROUNDING * 2.0**-24 * np.abs(t).max()
             + 2 * np.spacing(np.float32(max(np.abs(b_lo).max(), np.abs(b_hi).max()))))
    assert (lo <= b_lo).all() and (hi >= b_hi).all()
    assert (lo >= b_lo - slack).all() and (hi <= b_hi + slack).all()


def test_catmull_rom_s_bound_of_a_constant_is_the_constant():
    from isobench.methods.resamplers.catmull_rom_bound import cell_bounds
    lo, hi = cell_bounds(np.zeros((3, 4, 5), np.float32))
    assert (lo == 0).all() and (hi == 0).all()


@pytest.mark.parametrize("bounds", [cubic_bounds, linear_bounds], ids=["tricubic", "trilinear"])
@settings(max_examples=40, deadline=None)
@given(shape=st.tuples(st.integers(2, 5), st.integers(2, 5), st.integers(2, 40)),
       seed=st.integers(0, 2**31 - 1))
def test_bounds_of_windows_stored_from_a_base_are_the_whole_rows_bounds(bounds, shape, seed):
    # each row's cells [start, stop) alone (windows of one cell to the whole row, at T's ends
    # and inside), stored at their own index or from a base at or before start, get the
    # bounds those cells get when every cell is computed; nothing else is written
    rng = np.random.default_rng(seed)
    t = rng.standard_normal(shape).astype(np.float32)
    whole_lo, whole_hi = bounds(t)
    cells = shape[2] - 1
    start = rng.integers(0, cells, (shape[0] - 1, shape[1] - 1))
    stop = np.minimum(start + rng.integers(1, cells + 1, start.shape), cells)
    for base in (None, start - np.minimum(rng.integers(0, 3, start.shape), start)):
        lo = np.full(whole_lo.shape, np.nan, np.float32)
        hi = lo.copy()
        bounds(t, start, stop, lo, hi, base)
        at0 = np.zeros(start.shape, np.int64) if base is None else base
        written = np.zeros(lo.shape, bool)
        for a, b in np.ndindex(*start.shape):
            cells_ab = slice(start[a, b], stop[a, b])
            at = slice(start[a, b] - at0[a, b], stop[a, b] - at0[a, b])
            np.testing.assert_array_equal(lo[a, b, at], whole_lo[a, b, cells_ab])
            np.testing.assert_array_equal(hi[a, b, at], whole_hi[a, b, cells_ab])
            written[a, b, at] = True
        assert np.isnan(lo[~written]).all() and np.isnan(hi[~written]).all()
