"""Catmull-Rom basics (paper Section 3) against closed forms and numpy."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.methods.catmull_rom import BB_FROM_VALUES, M_B, M_C, dweights, evaluate_1d, weights

finite = st.floats(-1e3, 1e3, allow_nan=False)


def test_interpolates_grid_values():
    f = np.array([3.0, -1.0, 4.0, 1.0, -5.0, 9.0, 2.0])
    x = np.arange(len(f), dtype=float)
    np.testing.assert_allclose(evaluate_1d(f, x), f, atol=1e-12)


def test_knot_derivative_is_central_difference():
    rng = np.random.default_rng(1)
    f = rng.standard_normal(4)
    d = np.empty(4)
    dweights(0.0, d)              # derivative at the start knot of segment [f1, f2]
    assert np.isclose(d @ f, 0.5 * (f[2] - f[0]))
    dweights(1.0, d)              # ... and at its end knot
    assert np.isclose(d @ f, 0.5 * (f[3] - f[1]))


def test_weights_match_matrix_and_partition_unity():
    for t in np.linspace(0, 1, 11):
        w = np.empty(4)
        weights(t, w)
        np.testing.assert_allclose(w, np.array([1, t, t * t, t ** 3]) @ M_C, atol=1e-14)
        assert np.isclose(w.sum(), 1.0)


def test_reproduces_quadratics():
    x = np.arange(8.0)
    f = 2.0 - 0.5 * x + 0.25 * x ** 2
    xs = np.linspace(1, 6, 101)      # away from the clamped ends
    np.testing.assert_allclose(evaluate_1d(f, xs), 2.0 - 0.5 * xs + 0.25 * xs ** 2, atol=1e-12)


def test_bernstein_matrix_erratum():
    # The power-to-Bernstein matrix's third row is [3, -6, 3, 0] (DESIGN.md erratum):
    # [1 t t^2 t^3] M_B must be the cubic Bernstein polynomials.
    t = 0.37
    b = np.array([1, t, t * t, t ** 3]) @ M_B
    expect = [(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t * t * (1 - t), t ** 3]
    np.testing.assert_allclose(b, expect, atol=1e-14)
    np.testing.assert_allclose(BB_FROM_VALUES, [[0, 1, 0, 0], [-1 / 6, 1, 1 / 6, 0],
                                                [0, 1 / 6, 1, -1 / 6], [0, 0, 1, 0]], atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4))
def test_bernstein_bounds_contain_segment(f):
    f = np.array(f)
    b = BB_FROM_VALUES @ f
    ts = np.linspace(0, 1, 257)
    vals = np.stack([np.ones_like(ts), ts, ts ** 2, ts ** 3], 1) @ M_C @ f
    tol = 1e-9 * (1 + np.abs(f).max())
    assert vals.min() >= b.min() - tol and vals.max() <= b.max() + tol
