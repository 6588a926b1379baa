"""Known-answer and property tests of the cubic root solvers (methods/roots.py).

References: numpy.roots on cubics built from chosen roots; mpmath.polyroots at 50 digits on the
exact float64 coefficients for the hard cases; exact rational arithmetic (fractions) for residuals.
"""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath
import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isobench.methods.casting.roots import ROOT_SOLVERS, cardano_in, robust_in, solve_cubic
from isobench.methods.errors import InputError

EPS = np.finfo(np.float64).eps


def coeffs_from_roots(roots, scale=1.0):
    """(c0, c1, c2, c3) of scale * prod(t - r) for real or complex-conjugate roots."""
    c = np.real(np.poly(roots))[::-1] * scale
    return tuple(float(x) for x in c) + (0.0,) * (4 - len(c))


def numpy_real_roots(c, lo, hi, imag_tol=1e-7, slack=1e-9):
    """numpy.roots' real roots of c0 + ... + c3 t^3 within [lo - slack, hi + slack]."""
    r = np.roots(np.trim_zeros(np.array(c[::-1]), "f"))
    r = r[np.abs(r.imag) <= imag_tol].real
    return np.sort(r[(r >= lo - slack) & (r <= hi + slack)])


def mp_real_roots(c, lo, hi, imag_tol=1e-30, slack=1e-12):
    """Real roots of the exact float64 polynomial, by mpmath.polyroots at 50 digits (plus the
    decimal spread of the coefficients, which polyroots needs for widely scaled ones)."""
    nonzero = [abs(x) for x in c if x != 0.0]
    spread = math.ceil(math.log10(max(nonzero)) - math.log10(min(nonzero))) if nonzero else 0
    with mpmath.workdps(50 + spread):
        coeffs = [mpmath.mpf(x) for x in c]
        while coeffs and coeffs[-1] == 0:
            coeffs.pop()
        if len(coeffs) < 2:
            return np.array([])
        roots = mpmath.polyroots(coeffs, maxsteps=1000, extraprec=4 * (50 + spread), asc=True)
        real = []
        for r in roots:
            r = mpmath.mpc(r)
            if abs(r.imag) <= imag_tol * abs(r):
                x = float(r.real)
                if lo - slack <= x <= hi + slack:
                    real.append(x)
    return np.sort(np.array(real))


def exact_residual(c, t):
    """(|p(t)|, sum |c_i| |t|^i) in exact rational arithmetic."""
    ft = Fraction(t)
    val = Fraction(0)
    scale = Fraction(0)
    for i, ci in enumerate(c):
        term = Fraction(ci) * ft**i
        val += term
        scale += abs(term)
    return abs(val), scale


def assert_close_sets(got, ref, atol, rtol=0.0):
    """Each root of got is near one of ref and vice versa (clusters allowed)."""
    got = np.asarray(got)
    ref = np.asarray(ref)
    for r in ref:
        assert got.size and np.min(np.abs(got - r) - rtol * abs(r)) <= atol, (got, ref)
    for g in got:
        assert ref.size and np.min(np.abs(ref - g) - rtol * abs(g)) <= atol, (got, ref)


def check_contract(got, lo, hi):
    assert isinstance(got, np.ndarray) and got.dtype == np.float64
    assert got.size <= 3
    assert np.all(np.isfinite(got))
    assert np.all((got >= lo) & (got <= hi))
    assert np.all(np.diff(got) > 0)


# ---------------------------------------------------------------------------------------------
# random cubics with known roots
# ---------------------------------------------------------------------------------------------


def random_cases(n, seed):
    """Cubics built from chosen roots: 1-3 well-separated roots in [0.001, 0.999], the rest
    real outside [0, 1] or a complex pair; times a random-sign log-uniform scale."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        k = int(rng.integers(0, 4))
        inside = np.sort(rng.uniform(0.001, 0.999, k))
        if k > 1 and np.min(np.diff(inside)) < 0.01:
            continue
        rest = []
        if k == 1 and rng.random() < 0.5:
            z = complex(rng.uniform(-1, 2), rng.uniform(0.05, 1))
            rest = [z, z.conjugate()]
        elif k == 0 and rng.random() < 0.5:
            z = complex(rng.uniform(-1, 2), rng.uniform(0.05, 1))
            rest = [z, z.conjugate(), rng.choice([-1, 1]) * rng.uniform(1.1, 3)]
        else:
            for _ in range(3 - k - len(rest)):
                rest.append(rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 3.0) + (rng.random() > 0.5))
            rest = [r if not (0 <= r <= 1) else r + 1.5 for r in rest]
        scale = rng.choice([-1, 1]) * 10.0 ** rng.uniform(-3, 3)
        c = coeffs_from_roots(list(inside) + list(rest), scale)
        cases.append((c, inside))
    return cases


RANDOM_CASES = random_cases(400, seed=1999)


@pytest.mark.parametrize("method", ["robust", "cardano"])
def test_random_cubics_match_numpy_and_known_roots(method):
    for c, inside in RANDOM_CASES:
        got = solve_cubic(*c, 0.0, 1.0, method=method)
        check_contract(got, 0.0, 1.0)
        ref = numpy_real_roots(c, 0.0, 1.0)
        assert got.size == inside.size == ref.size, (c, got, inside, ref)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-7)
        np.testing.assert_allclose(got, inside, rtol=0, atol=1e-7)


def test_robust_random_cubics_full_precision():
    for c, inside in RANDOM_CASES:
        got = solve_cubic(*c, 0.0, 1.0)
        np.testing.assert_allclose(got, inside, rtol=0, atol=1e-11)


def test_robust_is_correctly_rounded_on_random_cubics():
    # against the exact roots of the float64 polynomial (mpmath), including close pairs
    rng = np.random.default_rng(7)
    worst = 0.0
    for k in range(150):
        r = rng.uniform(0, 1, 3)
        if k % 3 == 1:
            r[1] = r[0] + 10.0 ** rng.uniform(-5, -2)
        c = coeffs_from_roots(r, rng.uniform(-5, 5))
        want = mp_real_roots(c, 0.0, 1.0, slack=0.0)
        got = solve_cubic(*c)
        assert got.size == want.size, (c, got, want)
        worst = max(worst, np.max(np.abs(got - want) / np.spacing(want), initial=0.0))
    assert worst <= 2.0


def test_other_intervals():
    c = coeffs_from_roots([-2.5, 0.75, 40.0], 3.0)
    for lo, hi, want in [(-3.0, 1.0, [-2.5, 0.75]), (0.0, 100.0, [0.75, 40.0]),
                         (-10.0, 50.0, [-2.5, 0.75, 40.0]), (1.0, 39.0, []),
                         (0.75, 0.75, [0.75]), (40.0, 41.0, [40.0])]:
        for method in ROOT_SOLVERS:
            got = solve_cubic(*c, lo, hi, method=method)
            check_contract(got, lo, hi)
            if lo == hi and method == "cardano":
                continue  # the baseline's root is off by an ulp, so a point interval misses it
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_identically_zero_and_constant_give_no_roots():
    for method in ROOT_SOLVERS:
        assert solve_cubic(0.0, 0.0, 0.0, 0.0, method=method).size == 0
        assert solve_cubic(-0.0, 0.0, -0.0, 0.0, method=method).size == 0
        assert solve_cubic(2.5, 0.0, 0.0, 0.0, method=method).size == 0
        assert solve_cubic(-1e-300, 0.0, 0.0, 0.0, method=method).size == 0


def test_degenerate_leading_coefficient_easy_cases_both_solvers():
    # exact quadratic, exact linear: handled by the cardano fallback too
    for method in ROOT_SOLVERS:
        np.testing.assert_allclose(solve_cubic(0.12, -0.8, 1.0, 0.0, method=method),
                                   [0.2, 0.6], atol=1e-14)
        np.testing.assert_allclose(solve_cubic(-0.25, 1.0, 0.0, 0.0, method=method),
                                   [0.25], atol=1e-15)
        np.testing.assert_allclose(solve_cubic(-0.12, 0.8, -1.0, 1e-14, method=method),
                                   [0.2, 0.6], atol=1e-12)


def test_catmull_rom_segment_with_quadratic_data():
    # Catmull-Rom segment of locally quadratic data g_k = k^2: leading coefficient exactly 0
    g = np.array([0.0, 1.0, 4.0, 9.0])  # g_{k-1..k+2} for k = 1
    c3 = 0.5 * (-g[0] + 3 * g[1] - 3 * g[2] + g[3])
    c2 = 0.5 * (2 * g[0] - 5 * g[1] + 4 * g[2] - g[3])
    c1 = 0.5 * (-g[0] + g[2])
    c0 = g[1]
    assert c3 == 0.0
    iso = 2.25  # (1 + t)^2 = 2.25 at t = 0.5
    for method in ROOT_SOLVERS:
        np.testing.assert_allclose(solve_cubic(c0 - iso, c1, c2, c3, method=method), [0.5],
                                   atol=1e-14)


# ---------------------------------------------------------------------------------------------
# hard cases against an mpmath reference
# ---------------------------------------------------------------------------------------------

# (name, coefficients, expected count in [0, 1] (or a set of allowed counts), atol, rtol,
#  imag_tol for the mpmath reference, or None to compare with the constructed roots).
HARD_CASES = [
    ("double_0.3", coeffs_from_roots([0.3, 0.3, 0.7]), 2, 1e-7, 0, None),
    ("double_0.25_far", coeffs_from_roots([0.25, 0.25, 2.0], -7.0), 1, 1e-7, 0, None),
    ("double_inside_simple_out", coeffs_from_roots([0.6, 0.6, -0.4], 0.3), 1, 1e-7, 0, None),
    ("triple_0.5", coeffs_from_roots([0.5, 0.5, 0.5]), 1, 1e-5, 0, None),
    ("triple_0.3", coeffs_from_roots([0.3, 0.3, 0.3], 2.0), 1, 1e-5, 0, None),
    ("triple_1/3", coeffs_from_roots([1 / 3] * 3, -5.0), 1, 1e-5, 0, None),
    ("near_double_1e-8", coeffs_from_roots([0.3, 0.3 + 1e-8, 0.7]), {2, 3}, 1e-7, 0, 1e-6),
    ("near_double_1e-6", coeffs_from_roots([0.4, 0.4 + 1e-6, 0.9]), 3, 1e-7, 0, 1e-30),
    ("near_double_complex", (0.09 + 1e-12, -0.6, 1.0, 0.0), 0, 1e-7, 0, 1e-30),
    ("tiny_leading_1e-20", (0.12, -0.8, 1.0, 1e-20), 2, 1e-7, 1e-12, 1e-30),
    ("tiny_leading_-1e-20", (0.12, -0.8, 1.0, -1e-20), 2, 1e-7, 1e-12, 1e-30),
    ("tiny_leading_1e-15_3roots", (-0.048, 0.56, -1.2, 1e-15), 2, 1e-7, 1e-12, 1e-30),
    ("tiny_leading_quadratic_double", (0.25, -1.0, 1.0, 1e-20), 1, 1e-7, 0, None),
    ("zero_leading_quadratic", (0.12, -0.8, 1.0, 0.0), 2, 1e-7, 1e-13, 1e-30),
    ("zero_leading_quadratic_double", (0.25, -1.0, 1.0, 0.0), 1, 1e-7, 0, None),
    ("zero_leading_quadratic_none", (0.5, -1.0, 1.0, 0.0), 0, 1e-7, 0, 1e-30),
    ("zero_leading_linear", (-0.25, 1.0, 0.0, 0.0), 1, 1e-15, 0, 1e-30),
    ("linear_tiny_slope", (-1e-300, 1e-290, 0.0, 0.0), 1, 0, 1e-13, 1e-30),
    ("roots_0_half_1", coeffs_from_roots([0.0, 0.5, 1.0]), 3, 1e-12, 0, None),
    ("root_at_1", coeffs_from_roots([1.0, 0.3, 0.7], 3.3), 3, 1e-12, 0, None),
    ("root_at_0", coeffs_from_roots([0.0, 0.4, 2.0], -0.7), 2, 1e-12, 0, None),
    ("double_at_0", coeffs_from_roots([0.0, 0.0, 0.6]), 2, 1e-7, 0, None),
    ("double_at_1", coeffs_from_roots([1.0, 1.0, 0.2]), 2, 1e-7, 0, None),
    ("triple_at_0", (0.0, 0.0, 0.0, 1.0), 1, 0, 0, None),
    ("triple_at_1", coeffs_from_roots([1.0, 1.0, 1.0]), 1, 1e-5, 0, None),
    ("tiny_root_1e-12", coeffs_from_roots([1e-12, 0.5, 3e4]), 2, 0, 1e-9, 1e-30),
    ("tiny_root_1e-200", coeffs_from_roots([1e-200, 0.5, -2.0]), 2, 0, 1e-9, 1e-30),
    ("mixed_1e-30_1e30", (-1e29, 1e30, 0.0, 1e-30), 1, 0, 1e-12, 1e-30),
    ("mixed_1e-300_leading", (0.12e10, -0.8e10, 1e10, 1e-300), 2, 1e-7, 1e-12, 1e-30),
    ("mixed_huge_leading", (-1.0, 0.0, 0.0, 1e300), 1, 0, 1e-12, 1e-30),
]
for _scale in (1e-30, 1e30, 1e150, -1e-150, 1e-300, 1e300):
    HARD_CASES += [
        (f"separated_x{_scale:g}", coeffs_from_roots([0.1, 0.55, 0.9], _scale), 3, 1e-9, 0,
         1e-30),
        (f"double_x{_scale:g}", coeffs_from_roots([0.3, 0.3, 0.7], _scale), 2, 1e-7, 0, None),
        (f"triple_x{_scale:g}", coeffs_from_roots([0.5, 0.5, 0.5], _scale), 1, 1e-5, 0, None),
        (f"ends_x{_scale:g}", coeffs_from_roots([0.0, 0.5, 1.0], _scale), 3, 1e-12, 0, None),
    ]

CONSTRUCTED = {
    "double_0.3": [0.3, 0.7], "double_0.25_far": [0.25], "double_inside_simple_out": [0.6],
    "triple_0.5": [0.5], "triple_0.3": [0.3], "triple_1/3": [1 / 3],
    "tiny_leading_quadratic_double": [0.5], "zero_leading_quadratic_double": [0.5],
    "roots_0_half_1": [0.0, 0.5, 1.0], "root_at_1": [0.3, 0.7, 1.0], "root_at_0": [0.0, 0.4],
    "double_at_0": [0.0, 0.6], "double_at_1": [0.2, 1.0], "triple_at_0": [0.0],
    "triple_at_1": [1.0],
}


def _expected(name, c, imag_tol):
    if imag_tol is None:
        base = name.split("_x")[0] if "_x" in name else name
        base = {"separated": None, "double": "double_0.3", "triple": "triple_0.5",
                "ends": "roots_0_half_1"}.get(base, base)
        return np.array(CONSTRUCTED[base])
    return mp_real_roots(c, 0.0, 1.0, imag_tol=imag_tol)


@pytest.mark.parametrize("name,c,count,atol,rtol,imag_tol", HARD_CASES,
                         ids=[h[0] for h in HARD_CASES])
def test_robust_hard_cases(name, c, count, atol, rtol, imag_tol):
    got = solve_cubic(*c, 0.0, 1.0, method="robust")
    check_contract(got, 0.0, 1.0)
    want = _expected(name, c, imag_tol)
    if isinstance(count, set):
        assert got.size in count, (got, want)
    else:
        assert got.size == count, (got, want)
    assert_close_sets(got, want, atol=atol, rtol=rtol)
    # interval ends are hit exactly when the polynomial vanishes there
    if name.startswith(("roots_0_half_1", "ends_x")):
        assert got[0] == 0.0 and got[-1] == 1.0


@pytest.mark.parametrize("name,c,count,atol,rtol,imag_tol", HARD_CASES,
                         ids=[h[0] for h in HARD_CASES])
def test_cardano_hard_cases_never_raise(name, c, count, atol, rtol, imag_tol):
    # the baseline: no accuracy claim on hard cases, only that it runs and keeps the contract
    got = solve_cubic(*c, 0.0, 1.0, method="cardano")
    assert isinstance(got, np.ndarray) and got.size <= 3
    assert np.all((got >= 0.0) & (got <= 1.0))
    assert np.all(np.diff(got) > 0)


def test_cardano_gets_the_easy_hard_cases():
    for c, want in [(coeffs_from_roots([0.0, 0.5, 1.0]), [0.0, 0.5, 1.0]),
                    (coeffs_from_roots([0.1, 0.55, 0.9], 1e30), [0.1, 0.55, 0.9]),
                    (coeffs_from_roots([0.1, 0.55, 0.9], 1e-30), [0.1, 0.55, 0.9]),
                    ((0.0, 0.0, 0.0, 1.0), [0.0])]:
        np.testing.assert_allclose(solve_cubic(*c, method="cardano"), want, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# hypothesis properties
# ---------------------------------------------------------------------------------------------


@st.composite
def wide_float(draw):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return 0.0
    if kind == 1:
        return float(draw(st.integers(-4, 4)))
    if kind == 2:
        return draw(st.floats(allow_nan=False, allow_infinity=False))
    mant = draw(st.floats(0.5, 1.0, exclude_max=True))
    exp = draw(st.integers(-1074, 1023) if kind == 3 else st.integers(-60, 60))
    sign = draw(st.sampled_from([-1.0, 1.0]))
    return sign * math.ldexp(mant, exp)


@st.composite
def cubic_with_roots(draw):
    """Coefficients built from 1-3 roots in [0, 1] (repeats allowed) times a wide scale."""
    pool = draw(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=3))
    roots = [draw(st.sampled_from(pool)) for _ in range(draw(st.integers(1, 3)))]
    roots += [draw(st.floats(-3.0, 3.0)) for _ in range(3 - len(roots))]
    scale = math.ldexp(draw(st.floats(0.5, 1.0)), draw(st.integers(-900, 900)))
    return coeffs_from_roots(roots, draw(st.sampled_from([-1.0, 1.0])) * scale)


coefficients = st.one_of(st.tuples(wide_float(), wide_float(), wide_float(), wide_float()),
                         cubic_with_roots())

PROP_SETTINGS = settings(max_examples=300, deadline=None,
                         suppress_health_check=[HealthCheck.too_slow])


def _grid_sign_changes(c, npts=1001):
    """Pairs (x_a, x_b) of grid points in [0, 1] between which p surely changes sign."""
    m = max(abs(x) for x in c)
    e = math.frexp(m)[1]
    cs = [math.ldexp(x, -e) for x in c]
    x = np.linspace(0.0, 1.0, npts)
    v = ((cs[3] * x + cs[2]) * x + cs[1]) * x + cs[0]
    s = ((abs(cs[3]) * x + abs(cs[2])) * x + abs(cs[1])) * x + abs(cs[0])
    sure = np.abs(v) > 16 * EPS * s
    xs, vs = x[sure], v[sure]
    change = np.nonzero(np.sign(vs[1:]) != np.sign(vs[:-1]))[0]
    return [(xs[i], xs[i + 1]) for i in change], 1.0 / (npts - 1)


@PROP_SETTINGS
@given(coefficients)
def test_robust_properties(c):
    if max(abs(x) for x in c) == 0.0:
        assert solve_cubic(*c).size == 0
        return
    got = solve_cubic(*c, 0.0, 1.0)
    check_contract(got, 0.0, 1.0)
    mx = max(abs(Fraction(x)) for x in c)
    for r in got:
        val, scale = exact_residual(c, float(r))
        assert val <= 64 * Fraction(EPS) * scale + mx * Fraction(2) ** -1000, (c, got, r)
    changes, h = _grid_sign_changes(c)
    for xa, xb in changes:
        assert np.any((got >= xa - h) & (got <= xb + h)), (c, got, xa, xb)


def test_a_root_cluster_on_a_subnormal_interval_stays_inside_it():
    """-t^3 on [5e-324, 5e-324] (found by hypothesis): both ends evaluate to zero, a cluster
    reported at its midpoint, and 0.5 * 5e-324 + 0.5 * 5e-324 rounds to 0, below the interval."""
    got = solve_cubic(-0.0, -0.0, -0.0, -1.0, 5e-324, 5e-324)
    check_contract(got, 5e-324, 5e-324)
    assert got.tolist() == [5e-324]


@PROP_SETTINGS
@given(coefficients, st.floats(-10.0, 10.0), st.floats(0.0, 10.0))
def test_robust_properties_any_interval(c, lo, width):
    hi = lo + width
    got = solve_cubic(*c, lo, hi)
    check_contract(got, lo, hi)
    full = solve_cubic(*c, -20.0, 20.0)
    # a subinterval's roots are the wider interval's roots inside it (up to clustering, and
    # to roots within tol of an end, which may fall on either side)
    tol = 1e-5 * max(1.0, abs(lo), abs(hi))
    for r in full[(full > lo + tol) & (full < hi - tol)]:
        assert np.any(np.abs(got - r) <= tol), (c, lo, hi, got, full)
    for g in got:
        assert np.any(np.abs(full - g) <= tol), (c, lo, hi, got, full)


@PROP_SETTINGS
@given(coefficients)
def test_cardano_never_raises(c):
    got = solve_cubic(*c, 0.0, 1.0, method="cardano")
    assert got.size <= 3 and np.all((got >= 0.0) & (got <= 1.0))


# ---------------------------------------------------------------------------------------------
# kernel calling convention and the dispatcher's errors
# ---------------------------------------------------------------------------------------------


@numba.njit
def _count_in_njit(cs, solver_id):
    buf = np.empty(3)
    total = 0
    for i in range(cs.shape[0]):
        if solver_id == 0:
            n = robust_in(cs[i, 0], cs[i, 1], cs[i, 2], cs[i, 3], 0.0, 1.0, buf)
        else:
            n = cardano_in(cs[i, 0], cs[i, 1], cs[i, 2], cs[i, 3], 0.0, 1.0, buf)
        total += n
    return total


def _make_kernel(solver):
    @numba.njit
    def kernel(c, out):
        return solver(c[0], c[1], c[2], c[3], 0.0, 1.0, out)
    return kernel


def test_callable_from_njit():
    cs = np.array([c for c, _ in RANDOM_CASES[:50]])
    want = sum(inside.size for _, inside in RANDOM_CASES[:50])
    assert _count_in_njit(cs, 0) == want
    assert _count_in_njit(cs, 1) == want
    for name, solver in ROOT_SOLVERS.items():
        out = np.full(5, -1.0)
        n = _make_kernel(solver)(np.array(coeffs_from_roots([0.2, 0.5, 0.8])), out)
        assert n == 3, name
        np.testing.assert_allclose(out[:3], [0.2, 0.5, 0.8], atol=1e-12)
        assert np.all(out[3:] == -1.0)


def test_solve_cubic_unknown_method():
    with pytest.raises(InputError, match="newton") as info:
        solve_cubic(1.0, 2.0, 3.0, 4.0, method="newton")
    assert "cardano" in str(info.value) and "robust" in str(info.value)
    assert isinstance(info.value, ValueError)
    with pytest.raises(InputError):
        solve_cubic(1.0, 2.0, 3.0, 4.0, method=None)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_solve_cubic_rejects_non_finite(bad):
    for i in range(4):
        c = [1.0, -2.0, 0.5, 1.0]
        c[i] = bad
        with pytest.raises(InputError, match=f"c{i}"):
            solve_cubic(*c)
    with pytest.raises(InputError, match="hi"):
        solve_cubic(1.0, 2.0, 3.0, 4.0, 0.0, bad)


def test_solve_cubic_rejects_bad_interval():
    with pytest.raises(InputError, match="lo <= hi"):
        solve_cubic(1.0, 2.0, 3.0, 4.0, 1.0, 0.0)
    with pytest.raises(InputError, match="2\\*\\*300"):
        solve_cubic(1.0, 2.0, 3.0, 4.0, 0.0, 1e100)


@settings(max_examples=400, deadline=None)
@given(r=st.lists(st.floats(-0.5, 1.5), min_size=1, max_size=3),
       scale=st.floats(1e-6, 1e6), shift=st.floats(-1e-12, 1e-12),
       bump=st.sampled_from([0.0, 1e-18, 1e-15, 1e-12, 1e-6]))
def test_where_the_bernstein_test_excludes_a_root_the_robust_solver_finds_none(r, scale, shift,
                                                                                bump):
    # cubics with roots in and near [0, 1], grazing ones among them (double roots lifted by a
    # tiny bump): the test may only exclude what robust_in does not report
    from isobench.methods.casting.roots import bernstein_excludes_root
    c = np.polynomial.polynomial.polyfromroots(r) * scale
    c = np.concatenate([c, np.zeros(4 - len(c))])
    c[0] += shift + bump * scale
    out = np.empty(3)
    if bernstein_excludes_root(*c):
        assert robust_in(*c, 0.0, 1.0, out) == 0


def test_the_bernstein_test_excludes_cubics_clear_of_zero_and_keeps_crossings():
    from isobench.methods.casting.roots import bernstein_excludes_root
    assert bernstein_excludes_root(1.0, 0.0, 1.0, 0.0)            # 1 + t^2
    assert bernstein_excludes_root(-2.0, 1.0, 0.0, -0.5)          # below 0 on [0, 1]
    assert not bernstein_excludes_root(-0.5, 1.0, 0.0, 0.0)       # crosses at 0.5
    assert not bernstein_excludes_root(0.0, 1.0, 0.0, 0.0)        # a root at 0
    assert not bernstein_excludes_root(0.0, 0.0, 0.0, 0.0)
    # positive on [0, 1] with a Bernstein coefficient below 0: not excluded (the hull is loose)
    assert not bernstein_excludes_root(0.1, -1.0, 2.6, 0.0)      # min 0.004 at t = 0.19
