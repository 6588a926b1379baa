"""The degree-9 root isolation of the direct path (methods.direct.bernstein) against known
roots and numpy's np.roots: random polynomials, near-double roots and tangencies (no sign change
is missed)."""

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from isobench.methods.direct.bernstein import (
    ZERO_TOL,
    evaluate,
    first_root,
    power_to_bernstein,
    root_workspace,
)

N = 9
GRID = np.linspace(0.0, 1.0, 4001)


def _first(b):
    work, a_s, d_s = root_workspace()
    return first_root(np.asarray(b, np.float64), len(b) - 1, work, a_s, d_s)


def _from_roots(roots, lead=1.0, n=N):
    """Bernstein coefficients of lead * prod (t - r) * (1 + t^2)^k, padded to degree n."""
    p = np.poly1d([lead])
    for r in roots:
        p = p * np.poly1d([1.0, -r])
    while p.order < n:
        p = p * np.poly1d([1.0, 0.0, 1.0]) if n - p.order >= 2 else p * np.poly1d([1.0, 2.0])
    return power_to_bernstein(p.coeffs[::-1]), p


def _bernstein_to_power(b):
    """Power coefficients a_i = sum_{j <= i} (-1)^(i-j) C(n, i) C(i, j) b_j (Farin, Sec. 5.6)."""
    n = len(b) - 1
    return np.array([sum((-1) ** (i - j) * math.comb(n, i) * math.comb(i, j) * b[j]
                         for j in range(i + 1)) for i in range(n + 1)])


def test_evaluate_matches_power_basis():
    rng = np.random.default_rng(1)
    a = rng.normal(size=N + 1)
    b = power_to_bernstein(a)
    for t in (0.0, 0.3, 0.77, 1.0):
        f, df = evaluate(b, N, t)
        assert math.isclose(f, np.polyval(a[::-1], t), abs_tol=1e-13)
        assert math.isclose(df, np.polyval(np.polyder(a[::-1]), t), abs_tol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.5, 1.5), min_size=1, max_size=9),
       st.floats(0.1, 100.0), st.booleans())
def test_first_root_against_known_roots(roots, lead, neg):
    # the polynomial is built from its roots: the first in [0, 1] is known
    assume(all(abs(r) > 1e-6 and abs(r - 1.0) > 1e-6 for r in roots))
    b, p = _from_roots(roots, -lead if neg else lead, n=len(roots))
    inside = [r for r in roots if 0.0 <= r <= 1.0]
    got = _first(b)
    tol = ZERO_TOL * np.abs(b).max()        # the root finder's zero band (backward error)
    if not inside:
        # none, or one within rounding (a root cluster just outside [0, 1])
        assert got == -1.0 or abs(p(got)) <= 2 * tol
        return
    # clustered roots are ill-conditioned: where got is not within 1e-5 of the known root, it
    # must be a root of a polynomial within rounding of p (backward error)
    assert got >= 0.0
    assert abs(got - min(inside)) < 1e-5 or abs(p(got)) <= 2 * tol, (got, min(inside))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=N + 1, max_size=N + 1))
def test_no_missed_sign_change(coeffs):
    # any Bernstein polynomial: the root found is at or before the first sign change on a fine
    # grid, and none is reported where p keeps one sign with a margin
    b = np.asarray(coeffs)
    vals = np.array([evaluate(b, N, t)[0] for t in GRID])
    got = _first(b)
    change = np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]
    if len(change):
        assert 0.0 <= got <= GRID[change[0] + 1] + 1e-12
    if got >= 0.0:
        assert abs(evaluate(b, N, got)[0]) < 1e-9 * max(1.0, np.abs(b).max())
    elif np.abs(vals).min() > 1e-9:
        assert not len(change)
    # numpy's companion-matrix roots: no simple real root in (0, 1) before the one found
    a = _bernstein_to_power(b)
    if np.abs(a[-1]) > 1e-8:
        z = np.roots(a[::-1])
        da = np.polyder(a[::-1])
        simple = [r.real for r in z if abs(r.imag) < 1e-10 and 1e-6 < r.real < 1 - 1e-6
                  and abs(np.polyval(da, r.real)) > 1e-3]
        if simple:
            assert 0.0 <= got <= min(simple) + 1e-9


@settings(max_examples=100, deadline=None)
@given(st.floats(0.05, 0.95), st.floats(1e-9, 1e-4), st.floats(0.1, 10.0))
def test_near_double_root_is_found(r, delta, lead):
    # roots r and r + delta (a ray grazing the surface): the first must be found near r, within
    # the pair's conditioning: where |p| <= ZERO_TOL max|b| (~1e-13 here) near a double root,
    # |t - r| <= sqrt(1e-13 / |p''/2|) < 1e-6
    b, p = _from_roots([r, r + delta, 2.0], lead)
    got = _first(b)
    assert abs(got - r) <= delta + 1e-6


@settings(max_examples=100, deadline=None)
@given(st.floats(0.05, 0.95), st.floats(0.1, 10.0), st.booleans())
def test_tangency_is_a_root(r, lead, neg):
    # (t - r)^2 q(t) with q of one sign on [0, 1]: the hull touches zero at r only; a tangency
    # is a hit, as the cubic solver counts a double root (methods.casting.roots)
    b, p = _from_roots([r, r, 3.0, -2.0], -lead if neg else lead)
    got = _first(b)
    assert abs(got - r) < 1e-6


def test_identically_zero_and_constant():
    assert _first(np.zeros(N + 1)) == -1.0
    assert _first(np.full(N + 1, 0.5)) == -1.0
    b = np.zeros(N + 1)
    b[-1] = 1.0                              # t^9: root at 0 exactly
    assert _first(b) == 0.0
    assert _first(b[::-1]) == 1.0            # (1 - t)^9: root at 1
