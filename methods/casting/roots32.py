"""Reduced-precision variants of the cubic root solvers (for measuring what float32 does to the
roots of LaMar, Hamann & Joy 1999, Section 5): :func:`cardano32_in` (every operation rounded to
float32) and :func:`robust32_in` (float32 coefficients, then
:func:`methods.casting.roots.robust_in`). Same contract as :mod:`methods.casting.roots`;
registered by name in ``ROOT_SOLVERS32``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from isobench.methods.casting.roots import _emit_sorted_unique, robust_in

_F32 = np.float32
# float32 machine epsilon (2**-23) and largest finite float32
_EPS32 = 1.1920928955078125e-07
_FLT_MAX = 3.4028234663852886e38
# cardano_in's degeneracy threshold 1e-12 is about 2**12 float64 ulps; the float32 variant uses
# the same number of float32 ulps
_CARDANO_DEGEN32 = 4096.0 * _EPS32


@numba.njit(cache=True, error_model="numpy")
def _quadratic32_in(c0, c1, c2, lo, hi, out):
    """_quadratic_in with every operation rounded to float32 (c0, c1, c2 are float32)."""
    m2 = max(abs(c0), abs(c1), abs(c2))
    if abs(c2) <= _F32(_CARDANO_DEGEN32) * m2:
        if c1 == _F32(0.0):
            return 0
        return _emit_sorted_unique(float(_F32(-c0 / c1)), 0.0, 0.0, 1, lo, hi, out)
    disc = _F32(_F32(c1 * c1) - _F32(_F32(_F32(4.0) * c2) * c0))
    if disc < _F32(0.0):
        return 0
    if disc == _F32(0.0):
        return _emit_sorted_unique(float(_F32(-c1 / _F32(_F32(2.0) * c2))), 0.0, 0.0, 1, lo, hi,
                                   out)
    sq = _F32(math.sqrt(disc))
    q = _F32(_F32(-0.5) * _F32(c1 + sq)) if c1 >= _F32(0.0) else _F32(_F32(-0.5) * _F32(c1 - sq))
    return _emit_sorted_unique(float(_F32(q / c2)), float(_F32(c0 / q)), 0.0, 2, lo, hi, out)


@numba.njit(cache=True, error_model="numpy")
def cardano32_in(c0, c1, c2, c3, lo, hi, out):
    """:func:`cardano_in` (the paper's Cardan formula, Section 5, eqs. 5-6) in float32 arithmetic.

    Definition: the coefficients are rounded to float32 and every elementary operation of
    :func:`cardano_in` (+, -, *, /, sqrt, cbrt, acos, cos) is rounded to float32: each is computed
    in float64 and rounded, which for +, -, *, / and sqrt gives exactly the IEEE float32 result,
    float64 having more than 2 * 24 + 2 significand bits (Figueroa, "When is double rounding
    innocuous?", SIGNUM 1995), and for the transcendental functions a result at least as accurate
    as a float32 libm's.  The degeneracy threshold of the leading coefficient is the same number
    of ulps as cardano_in's 1e-12 (about 2**12): 4096 * 2**-23 ~ 4.9e-4 (relative).  A
    coefficient beyond the float32 range gives no root.  Roots are returned as float64 values of
    the float32 results; same contract as :func:`cardano_in`.
    """
    m64 = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if not (m64 <= _FLT_MAX):
        return 0  # outside the float32 range (or NaN): nothing to solve in float32
    c0 = _F32(c0)
    c1 = _F32(c1)
    c2 = _F32(c2)
    c3 = _F32(c3)
    m = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if abs(c3) <= _F32(_CARDANO_DEGEN32) * m:
        return _quadratic32_in(c0, c1, c2, lo, hi, out)
    a = _F32(c2 / c3)
    b = _F32(c1 / c3)
    c = _F32(c0 / c3)
    shift = _F32(-a / _F32(3.0))
    aa = _F32(a * a)
    p = _F32(b - _F32(aa / _F32(3.0)))
    q = _F32(_F32(_F32(_F32(2.0) * _F32(aa * a)) / _F32(27.0)) - _F32(_F32(a * b) / _F32(3.0)))
    q = _F32(q + c)
    d = _F32(_F32(_F32(4.0) * _F32(_F32(p * p) * p)) + _F32(_F32(27.0) * _F32(q * q)))
    if not (abs(d) <= _FLT_MAX):
        return 0  # float32 overflow of the discriminant: the float32 formula has no answer
    if d > _F32(0.0):
        sq = _F32(math.sqrt(float(d) / 108.0))
        hq = _F32(_F32(-0.5) * q)
        big_a = _F32(np.cbrt(float(_F32(hq + sq))))
        big_b = _F32(np.cbrt(float(_F32(hq - sq))))
        return _emit_sorted_unique(float(_F32(_F32(big_a + big_b) + shift)), 0.0, 0.0, 1, lo,
                                   hi, out)
    if d < _F32(0.0):
        k = _F32(math.sqrt(float(_F32(_F32(_F32(-4.0) * p) / _F32(3.0)))))
        cos_alpha = _F32(_F32(_F32(-4.0) * q) / _F32(_F32(k * k) * k))
        cos_alpha = min(_F32(1.0), max(_F32(-1.0), cos_alpha))
        alpha = _F32(math.acos(float(cos_alpha)))
        s1 = _F32(k * _F32(math.cos(float(_F32(alpha / _F32(3.0))))))
        s2 = _F32(k * _F32(math.cos(float(_F32(_F32(_F32(2.0 * math.pi) + alpha) / _F32(3.0))))))
        s3 = _F32(k * _F32(math.cos(float(_F32(_F32(_F32(4.0 * math.pi) + alpha) / _F32(3.0))))))
        return _emit_sorted_unique(float(_F32(s1 + shift)), float(_F32(s2 + shift)),
                                   float(_F32(s3 + shift)), 3, lo, hi, out)
    r = _F32(np.cbrt(float(_F32(_F32(0.5) * q))))
    return _emit_sorted_unique(float(_F32(r + shift)), float(_F32(_F32(_F32(-2.0) * r) + shift)),
                               0.0, 2, lo, hi, out)


@numba.njit(cache=True, error_model="numpy")
def robust32_in(c0, c1, c2, c3, lo, hi, out):
    """:func:`robust_in` on float32-rounded coefficients, its roots rounded to float32.

    Definition: the four coefficients are rounded to float32 (a coefficient beyond the float32
    range gives no root; one below it becomes 0 or subnormal), the polynomial with those
    coefficients is solved by :func:`robust_in` (whose error-free transformations and
    compensated evaluation are defined for binary64, so its arithmetic stays float64), and each
    root is rounded to float32 (duplicates merged).  So this variant measures what float32
    *storage* of the segment and of the root costs, not float32 arithmetic; :func:`cardano32_in`
    measures float32 arithmetic.  Same contract as :func:`robust_in`.
    """
    m64 = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if not (m64 <= _FLT_MAX):
        return 0
    n = robust_in(float(_F32(c0)), float(_F32(c1)), float(_F32(c2)), float(_F32(c3)), lo, hi,
                  out)
    k = 0
    for i in range(n):
        r = float(_F32(out[i]))
        if r < lo:
            r = lo
        elif r > hi:
            r = hi
        if k == 0 or r > out[k - 1]:
            out[k] = r
            k += 1
    return k


ROOT_SOLVERS32 = {"cardano32": cardano32_in, "robust32": robust32_in}
"""The reduced-precision variants by name (not in :data:`ROOT_SOLVERS`, whose members meet the
float64 contract): :func:`cardano32_in` (float32 arithmetic) and :func:`robust32_in` (float32
coefficients and roots).  :func:`solve_cubic` and the ray caster accept these names too."""
