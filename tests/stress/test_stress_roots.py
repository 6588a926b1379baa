"""The root-solver section of the stability suite (bench/stress.py, section 1): the mpmath
reference, the scoring rules, and what each solver and precision gets wrong.

Measured (308 cases, tolerance 1e-6, bench.stress.cubic_cases): robust (float64) 0 wrong counts;
its only inaccurate cases are near-triple clusters (three roots within ~1e-5, reported as one,
as robust_in documents), error <= 1.7e-5. cardano (the paper's) loses near-double pairs
(21 wrong counts). The float32 variants: robust32 87, cardano32 118 of 266 wrong, max error
4.6e-4 / 7.3e-4 on the cases they count right; 42 cases lie outside float32's range.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.stress.cubics import cubic_cases
from isobench.bench.stress.roots import (
    COUNT_RADIUS,
    ROOT_TOL,
    SOLVERS,
    cubic_suite,
    mp_roots,
    root_error,
    score_roots,
)
from isobench.methods.casting.roots import solve_cubic


@pytest.fixture(scope="module")
def suite():
    return cubic_suite(cubic_cases())


def _coeffs(roots, scale=1.0):
    c = np.real(np.poly(roots))[::-1] * scale
    return tuple(float(x) for x in c) + (0.0,) * (4 - len(c))


# --- the reference ---------------------------------------------------------------------------

@pytest.mark.parametrize("c,real,n_pairs", [
    (_coeffs([0.25, 0.5, 0.75]), [0.25, 0.5, 0.75], 0),
    (_coeffs([0.5, 0.5, 0.5]), [0.5], 0),                       # exact triple, exact formula
    (_coeffs([0.25, 0.25, 0.75]), [0.25, 0.75], 0),             # exact double + simple
    ((0.25, -1.0, 1.0, 0.0), [0.5], 0),                         # quadratic double root
    ((0.5, -1.0, 1.0, 0.0), [], 1),                             # complex pair 0.5 +- 0.5i
    ((-0.25, 1.0, 0.0, 0.0), [0.25], 0),
    ((0.0, 0.0, 0.0, 0.0), [], 0),
    ((2.5, 0.0, 0.0, 0.0), [], 0),
])
def test_mp_roots_known_answers(c, real, n_pairs):
    got, pairs = mp_roots(c)
    np.testing.assert_allclose(got, real, rtol=1e-15, atol=1e-300)
    assert len(pairs) == n_pairs


def test_mp_roots_agree_with_numpy_on_separated_roots():
    rng = np.random.default_rng(5)
    for _ in range(30):
        r = np.sort(rng.uniform(-2, 2, 3))
        if np.min(np.diff(r)) < 0.1:
            continue
        c = _coeffs(r, float(rng.uniform(0.5, 3.0)))
        got, pairs = mp_roots(c)
        want = np.sort(np.roots(c[::-1]).real)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
        assert pairs == []


def test_mp_roots_of_a_near_tangency_is_a_narrow_complex_pair():
    # (t - 0.3)^2 + 1e-12: no real root in [0, 1], a pair 1e-6 from the real axis
    c = tuple(float(x) for x in np.polymul([1.0, -0.6, 0.09 + 1e-12], [1.0, -2.5])[::-1])
    real, pairs = mp_roots(c)
    assert real == [pytest.approx(2.5)]
    (x, y), = pairs
    assert x == pytest.approx(0.3, abs=1e-12) and y == pytest.approx(1e-6, rel=1e-3)


# --- the scoring rules -----------------------------------------------------------------------

def test_root_error_is_relative_with_a_floor():
    assert root_error(0.5 + 1e-9, 0.5) == pytest.approx(2e-9)
    assert root_error(1e-9, 0.0) == pytest.approx(1e-9 * 2**10)


def test_score_detects_missed_spurious_and_duplicated():
    ok = score_roots([0.3, 0.7], [0.3, 0.7], [])
    assert ok["count_ok"] and not ok["wrong"] and ok["error"] == 0.0
    missed = score_roots([0.3], [0.3, 0.7], [])
    assert missed["missed"] == 1 and missed["wrong"]
    spurious = score_roots([0.3, 0.5], [0.3], [])
    assert spurious["spurious"] == 1 and spurious["wrong"]
    dup = score_roots([0.3, 0.3 + 1e-7], [0.3], [])
    assert dup["duplicated"] == 1 and dup["wrong"]
    inaccurate = score_roots([0.3 + 1e-5], [0.3], [])
    assert inaccurate["count_ok"] and inaccurate["wrong"]


def test_score_optional_roots_may_be_reported_or_not():
    pair = [(0.3, 1e-8)]                      # a near-tangency within ROOT_TOL
    assert not score_roots([], [], pair)["wrong"]
    assert not score_roots([0.3], [], pair)["wrong"]
    outside = [1.0 + 1e-9]                    # a real root just outside [0, 1]
    assert not score_roots([], outside, [])["wrong"]
    assert not score_roots([1.0], outside, [])["wrong"]
    far_pair = [(0.3, 1e-3)]                  # a clear miss: must not be reported
    assert score_roots([0.3], [], far_pair)["wrong"]


def test_a_close_pair_reported_once_is_wrong_only_beyond_the_tolerance():
    assert not score_roots([0.3], [0.3, 0.3 + 1e-7], [])["wrong"]     # error 5e-8
    assert score_roots([0.3], [0.3, 0.3 + 1e-4], [])["wrong"]         # error 1e-4 > tol


# --- the solvers -----------------------------------------------------------------------------

def test_every_solver_and_family_is_measured(suite):
    assert set(suite["solvers"]) == set(SOLVERS)
    fams = {c.family for c in cubic_cases()}
    assert fams == set(suite["families"]) and len(fams) == 11
    assert suite["n_cases"] > 250


def test_robust_never_gets_the_count_wrong(suite):
    s = suite["solvers"]["robust"]
    assert s["cases"] == suite["n_cases"] and s["skipped"] == 0
    assert s["wrong_count"] == 0
    # its only inaccurate cases are clusters of three roots within ~cbrt(eps) (robust_in doc)
    for fam, d in suite["families"].items():
        if fam != "near-triple":
            assert d["robust"]["wrong"] == 0, fam
    assert s["max_error"] < 3e-5


def test_robust_is_exact_to_a_few_ulps_where_the_roots_are_well_conditioned(suite):
    for fam in ("simple", "zero-leading", "tiny-leading", "cr-quadratic", "random-cr",
                "degenerate"):
        assert suite["families"][fam]["robust"]["max_error"] < 1e-14, fam


def test_cardano_is_the_baseline_that_loses_near_double_roots(suite):
    s = suite["solvers"]["cardano"]
    assert s["wrong_count"] > 0
    assert suite["families"]["near-double"]["cardano"]["wrong"] > 0
    assert suite["families"]["simple"]["cardano"]["wrong"] == 0


@pytest.mark.parametrize("name", ["robust32", "cardano32"])
def test_float32_variants(suite, name):
    s = suite["solvers"][name]
    n_out = sum(1 for c in cubic_cases() if not 2.0**-126 <= max(map(abs, c.coeffs))
                <= 3.4e38 and max(map(abs, c.coeffs)) != 0.0)
    assert s["skipped"] == n_out > 0
    assert s["max_error"] < COUNT_RADIUS            # never worse than 1e-3 when counted right
    assert s["wrong"] > suite["solvers"][name[:-2]]["wrong"]   # float32 costs accuracy
    assert suite["families"]["simple"][name]["max_error"] < 1e-5


def test_cases_rows_are_plain_data(suite):
    row = suite["cases"][0]
    assert set(row) == {"solver", "family", "case", "roots", "error", "count_ok", "wrong"}
    assert all(isinstance(x, float) for x in row["roots"])


# --- the float32 variants keep the solver contract ------------------------------------------

_finite = st.floats(-1e30, 1e30, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(_finite, _finite, _finite, _finite)
def test_float32_variants_keep_the_contract(c0, c1, c2, c3):
    for method in ("robust32", "cardano32"):
        got = solve_cubic(c0, c1, c2, c3, 0.0, 1.0, method=method)
        assert got.dtype == np.float64 and got.size <= 3
        assert np.all(np.isfinite(got)) and np.all((got >= 0.0) & (got <= 1.0))
        assert np.all(np.diff(got) > 0)
        assert np.all(got.astype(np.float32).astype(np.float64) == got)   # float32 values


def test_float32_variants_give_no_root_beyond_the_float32_range():
    for method in ("robust32", "cardano32"):
        assert solve_cubic(-1e39, 2e39, 0.0, 0.0, method=method).size == 0


def test_float32_variants_find_easy_roots():
    for method in ("robust32", "cardano32"):
        got = solve_cubic(*_coeffs([0.2, 0.5, 0.8]), method=method)
        np.testing.assert_allclose(got, [0.2, 0.5, 0.8], atol=1e-5)
        assert math.isclose(ROOT_TOL, 1e-6)
