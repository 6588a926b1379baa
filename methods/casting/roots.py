"""Cubic root solvers for the ray--isosurface intersection (LaMar, Hamann & Joy 1999, Section 5).

Along an axis-aligned ray a tricubic Catmull--Rom cell restricted to the ray is a cubic in the
ray parameter t, and a hit is a real root of

    p(t) = c0 + c1 t + c2 t**2 + c3 t**3            (the paper's eq. 5 before normalisation)

in the cell's parameter interval.  Two kernel-level solvers share one contract:

    n = solver(c0, c1, c2, c3, lo, hi, out)

writes the distinct real roots lying in the *closed* interval [lo, hi] into ``out[:n]``
(``out`` is a float64 array of length >= 3), sorted ascending, and returns n.  A polynomial
that is identically zero has no isolated crossing and returns 0.  Both are
``numba.njit(cache=True)`` functions without ``fastmath``, allocate nothing, and are meant to be
called per ray per cell from other njit code:

* :func:`cardano_in` -- the paper's method: Cardan's formula (Section 5, eqs. 5-6), with the
  corrections listed in DESIGN.md "Errata" and a quadratic/linear fallback when the leading
  coefficient vanishes.  It is the baseline.
* :func:`robust_in` -- a safeguarded solver, correct for any finite float64 coefficients (critical
  point isolation, certain-sign compensated Horner evaluation, safeguarded Halley/Newton after
  Yuksel 2022; see its docstring).

``ROOT_SOLVERS`` is the registry of these kernels by canonical name, and :func:`solve_cubic` is
the Python-level dispatcher, which validates its input and returns a numpy array.
``ROOT_SOLVERS32`` (:mod:`methods.casting.roots32`) holds two reduced-precision variants for
measuring precision's effect on the roots (:func:`~methods.casting.roots32.cardano32_in`: float32
arithmetic; :func:`~methods.casting.roots32.robust32_in`: float32 coefficients).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from isobench.methods.errors import InputError

__all__ = ["cardano_in", "robust_in", "ROOT_SOLVERS", "solve_cubic", "MAX_ABS_T"]

# Machine epsilon of float64 (2**-52).
_EPS = 2.220446049250313e-16
# Relative threshold below which cardano_in treats a leading coefficient as zero.
_CARDANO_DEGEN = 1e-12
# robust_in works on |t| <= MAX_ABS_T (2**300): the interval is clipped to it, so that with
# coefficients scaled to max |c_i| < 1 no evaluation overflows (|p| < 4 * 2**900) and the
# Veltkamp splitting in the error-free product stays below its 2**996 limit.
MAX_ABS_T = 2.0**300
# A breakpoint value |p(x)| <= _SNAP * eps * sum_i |c_i| |x|**i counts as a zero of p.  That is the
# size of the change in p(x) caused by perturbing every coefficient by _SNAP ulps, so a reported
# zero is an exact zero of a polynomial within _SNAP ulps of the given one (backward error).
_SNAP = 4.0
# Iteration cap of the Halley/Newton/bisection polish of one bracketed root (the worst case,
# alternating accepted steps and splits of a 2**64-float bracket, needs under 150).
_MAX_POLISH = 160
# Veltkamp splitting constant 2**27 + 1 for Dekker's error-free product.
_SPLITTER = 134217729.0
_SIGN_BIT = np.int64(-9223372036854775808)
_MAGNITUDE_BITS = np.int64(9223372036854775807)


# ---------------------------------------------------------------------------------------------
# The paper's method: Cardan's formula
# ---------------------------------------------------------------------------------------------


#: the margin of :func:`bernstein_excludes_root`, relative to sum |c_i|
SEGMENT_MARGIN = 16.0 * _EPS


@numba.njit(cache=True, inline="always")
def bernstein_excludes_root(c0, c1, c2, c3):
    """Whether c0 + c1 t + c2 t^2 + c3 t^3 surely has no root in [0, 1], nor one that
    :func:`robust_in` would report there: its Bernstein coefficients on [0, 1]
    (c0, c0 + c1/3, c0 + (2 c1 + c2)/3, c0 + c1 + c2 + c3; the cubic lies in their hull) all
    exceed m = ``SEGMENT_MARGIN`` sum |c_i|, or all lie below -m. Their rounding is below
    3 eps sum |c_i|, so the exact ones exceed 13 eps sum |c_i|, and so does |p| on [0, 1],
    beyond robust_in's rounding of p (3 eps sum |c_i|) and its zero (|p| <= 4 eps sum |c_i|
    is a root). The caster's segment test (:mod:`methods.casting.caster`)."""
    b1 = c0 + c1 / 3.0
    b2 = c0 + (2.0 * c1 + c2) / 3.0
    b3 = c0 + c1 + c2 + c3
    m = SEGMENT_MARGIN * (abs(c0) + abs(c1) + abs(c2) + abs(c3))
    return ((c0 > m and b1 > m and b2 > m and b3 > m)
            or (c0 < -m and b1 < -m and b2 < -m and b3 < -m))


@numba.njit(cache=True, error_model="numpy")
def _emit_sorted_unique(r0, r1, r2, m, lo, hi, out):
    """Write those of the m candidate roots r0..r2 (m <= 3) in [lo, hi] to out, sorted, unique."""
    # sort the m candidates (a 3-element sorting network)
    if m >= 2 and r1 < r0:
        r0, r1 = r1, r0
    if m == 3:
        if r2 < r1:
            r1, r2 = r2, r1
        if r1 < r0:
            r0, r1 = r1, r0
    n = 0
    for i in range(m):
        r = r0 if i == 0 else (r1 if i == 1 else r2)
        # NaN fails both comparisons and is dropped
        if r >= lo and r <= hi:
            if n == 0 or r != out[n - 1]:
                out[n] = r
                n += 1
    return n


@numba.njit(cache=True, error_model="numpy")
def _quadratic_in(c0, c1, c2, lo, hi, out):
    """Real roots of c0 + c1 t + c2 t^2 in [lo, hi] (cardano_in's fallback for c3 ~ 0).

    Quadratic formula in the cancellation-free form q = -(c1 + sign(c1) sqrt(disc)) / 2,
    t = q / c2, t = c0 / q (Numerical Recipes, 3rd ed., Section 5.6); linear formula when c2 is
    negligible too (|c2| <= 1e-12 max(|c0|, |c1|, |c2|)).
    """
    m2 = max(abs(c0), abs(c1), abs(c2))
    if abs(c2) <= _CARDANO_DEGEN * m2:
        if c1 == 0.0:
            return 0  # constant (or identically zero): no isolated crossing
        return _emit_sorted_unique(-c0 / c1, 0.0, 0.0, 1, lo, hi, out)
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return 0
    if disc == 0.0:
        return _emit_sorted_unique(-c1 / (2.0 * c2), 0.0, 0.0, 1, lo, hi, out)
    sq = math.sqrt(disc)
    q = -0.5 * (c1 + sq) if c1 >= 0.0 else -0.5 * (c1 - sq)
    return _emit_sorted_unique(q / c2, c0 / q, 0.0, 2, lo, hi, out)


@numba.njit(cache=True, error_model="numpy")
def cardano_in(c0, c1, c2, c3, lo, hi, out):
    """Real roots in [lo, hi] of c0 + c1 t + c2 t^2 + c3 t^3 by Cardan's formula (the paper's).

    Definition (LaMar, Hamann & Joy 1999, Section 5, eqs. 5-6, with DESIGN.md "Errata"):
    normalise to t^3 + a t^2 + b t + c (a = c2/c3, b = c1/c3, c = c0/c3); substitute t = s - a/3
    to get the depressed cubic s^3 + p s + q with

        p = b - a^2/3,      q = 2 a^3/27 - a b/3 + c,      D = 4 p^3 + 27 q^2;

    * D > 0: one real root s = A + B, A = cbrt(-q/2 + sqrt(D/108)), B = cbrt(-q/2 - sqrt(D/108))
      (the printed A and B are garbled; D/108 = q^2/4 + p^3/27);
    * D < 0: three real roots s_i = k cos((alpha + 2 pi i)/3), i = 0, 1, 2, with
      k = sqrt(-4p/3) and cos(alpha) = -4q/k^3 (clamped to [-1, 1] against rounding);
    * D = 0: s1 = cbrt(q/2) (double) and s2 = -2 cbrt(q/2) (a triple root 0 when q = 0).

    The paper divides by c3 unconditionally; here, when |c3| <= 1e-12 max_i |c_i|, the cubic is
    solved as the quadratic c0 + c1 t + c2 t^2 (and, if c2 is negligible too, as the linear
    polynomial) with the cancellation-free quadratic formula.  An identically zero (or nonzero
    constant) polynomial gives 0 roots.

    The three-way test on D is made in floating point exactly as printed, so this is the
    baseline: near-double roots (grazing rays) are lost or split when rounding moves D across 0,
    and there is no safeguard against cancellation.  It never raises; a non-finite intermediate
    yields no root rather than a NaN root.

    Parameters are float64 scalars; ``out`` is a float64 array of length >= 3 receiving the roots
    in [lo, hi] (closed), sorted ascending, without duplicates.  Returns their count.
    """
    m = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if abs(c3) <= _CARDANO_DEGEN * m:
        return _quadratic_in(c0, c1, c2, lo, hi, out)
    a = c2 / c3
    b = c1 / c3
    c = c0 / c3
    shift = -a / 3.0
    p = b - a * a / 3.0
    q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    d = 4.0 * p * p * p + 27.0 * q * q
    if d > 0.0:
        sq = math.sqrt(d / 108.0)
        big_a = np.cbrt(-0.5 * q + sq)
        big_b = np.cbrt(-0.5 * q - sq)
        return _emit_sorted_unique(big_a + big_b + shift, 0.0, 0.0, 1, lo, hi, out)
    if d < 0.0:
        k = math.sqrt(-4.0 * p / 3.0)
        cos_alpha = -4.0 * q / (k * k * k)
        cos_alpha = min(1.0, max(-1.0, cos_alpha))
        alpha = math.acos(cos_alpha)
        s1 = k * math.cos(alpha / 3.0)
        s2 = k * math.cos((2.0 * math.pi + alpha) / 3.0)
        s3 = k * math.cos((4.0 * math.pi + alpha) / 3.0)
        return _emit_sorted_unique(s1 + shift, s2 + shift, s3 + shift, 3, lo, hi, out)
    r = np.cbrt(0.5 * q)
    return _emit_sorted_unique(r + shift, -2.0 * r + shift, 0.0, 2, lo, hi, out)


# ---------------------------------------------------------------------------------------------
# The robust solver
# ---------------------------------------------------------------------------------------------


@numba.njit(cache=True, error_model="numpy")
def _two_sum(a, b):
    """Error-free sum: s + e == a + b exactly, s = fl(a + b) (Knuth's TwoSum)."""
    s = a + b
    bb = s - a
    e = (a - (s - bb)) + (b - bb)
    return s, e


@numba.njit(cache=True, error_model="numpy")
def _two_prod(a, b):
    """Error-free product: p + e == a * b exactly, p = fl(a b) (Dekker's TwoProduct, no FMA)."""
    p = a * b
    t = _SPLITTER * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLITTER * b
    bh = t - (t - b)
    bl = b - bh
    e = al * bl - (((p - ah * bh) - al * bh) - ah * bl)
    return p, e


@numba.njit(cache=True, error_model="numpy")
def _horner_comp(c0, c1, c2, c3, x):
    """p(x) by the compensated Horner scheme (Graillat, Langlois & Louvet 2005).

    The result is as accurate as if computed in twice the working precision and then rounded:
    |error| <= eps |p(x)| + O(eps^2) sum_i |c_i| |x|^i, so its sign is right wherever
    |p(x)| is above ~1e-31 of the polynomial's scale.
    """
    p, pi = _two_prod(c3, x)
    s, sg = _two_sum(p, c2)
    err = pi + sg
    p, pi = _two_prod(s, x)
    s, sg = _two_sum(p, c1)
    err = err * x + (pi + sg)
    p, pi = _two_prod(s, x)
    s, sg = _two_sum(p, c0)
    err = err * x + (pi + sg)
    return s + err


@numba.njit(cache=True, error_model="numpy")
def _abs_scale(c0, c1, c2, c3, x):
    """sum_i |c_i| |x|^i, the scale of p(x) (the condition denominator of evaluating p at x)."""
    ax = abs(x)
    return ((abs(c3) * ax + abs(c2)) * ax + abs(c1)) * ax + abs(c0)


@numba.njit(cache=True, error_model="numpy")
def _eval_sure(c0, c1, c2, c3, x):
    """(p(x), sum_i |c_i| |x|^i) with p(x) of correct sign and ~eps relative accuracy: plain
    Horner when |p(x)| > 1024 eps sum |c_i||x|^i (its error bound is 3 eps of that sum), else the
    compensated Horner scheme."""
    s = _abs_scale(c0, c1, c2, c3, x)
    v = ((c3 * x + c2) * x + c1) * x + c0
    if abs(v) <= 1024.0 * _EPS * s:
        v = _horner_comp(c0, c1, c2, c3, x)
    return v, s


@numba.njit(cache=True, error_model="numpy")
def _snapped_value(c0, c1, c2, c3, x):
    """p(x) of correct sign, replaced by exactly 0.0 when within _SNAP ulps of the scale."""
    v, s = _eval_sure(c0, c1, c2, c3, x)
    if abs(v) <= _SNAP * _EPS * s:
        return 0.0
    return v


@numba.njit(cache=True, error_model="numpy")
def _order_key(x):
    """The float64 x as an int64 that orders like x (-0.0 and +0.0 both map to 0)."""
    i = np.float64(x).view(np.int64)
    return i if i >= 0 else -(i & _MAGNITUDE_BITS)


@numba.njit(cache=True, error_model="numpy")
def _from_order_key(k):
    """Inverse of _order_key."""
    if k >= 0:
        return np.int64(k).view(np.float64)
    return np.int64((-k) | _SIGN_BIT).view(np.float64)


@numba.njit(cache=True, error_model="numpy")
def _split(a, b):
    """A point strictly inside (a, b) if there is one, else a or b: the arithmetic midpoint when
    a and b have one sign and are within a factor 1024, else the midpoint of their ordered
    binary representations, which halves the number of floats in the bracket (so any bracket is
    exhausted in at most 64 splits, even [0, 1] around a root at 1e-300, or one straddling 0)."""
    if (a > 0.0 and b <= 1024.0 * a) or (b < 0.0 and a >= 1024.0 * b):
        return 0.5 * (a + b)
    ka = _order_key(a)
    kb = _order_key(b)
    return _from_order_key((ka >> 1) + (kb >> 1) + (ka & kb & 1))


@numba.njit(cache=True, error_model="numpy")
def _polish(c0, c1, c2, c3, a, b, fa):
    """The root of p in (a, b), where p is monotone and p(a) (= fa) and p(b) have strict
    opposite signs.

    Halley's method (Newton's when the Halley correction is large), safeguarded by the bracket
    as in rtsafe (Numerical Recipes 3rd ed., Section 9.4): a step is taken only if it stays inside
    the bracket and is at most 0.3 of the previous step (so a linearly converging phase, as for
    a root of multiplicity 2 or 3, or far from a root of t^3 - eps, falls back to splitting),
    otherwise the bracket is split (see
    _split); Cem Yuksel, "High-Performance Polynomial Root Finding for Graphics" (HPG 2022),
    uses the same start (the midpoint) and safeguard.  p is evaluated with guaranteed sign
    (as in _eval_sure), so the bracket always holds the root.  Stops when the step is below an
    ulp, or, once p(x) is small enough to be evaluated compensated, when the exact Taylor
    remainder of the Newton step for a cubic, (|p''/2| dx^2 + |c3| dx^3) / |p'|, is below a
    quarter ulp; at most _MAX_POLISH steps.
    The result lies in [a, b].
    """
    pos_a = fa > 0.0
    x = 0.5 * (a + b)
    if not (x > a and x < b):
        return a
    dx_prev = np.inf
    for _ in range(_MAX_POLISH):
        # p(x) with guaranteed sign: plain Horner unless it is within its error bound's reach
        f = ((c3 * x + c2) * x + c1) * x + c0
        exact = abs(f) <= 1024.0 * _EPS * _abs_scale(c0, c1, c2, c3, x)
        if exact:
            f = _horner_comp(c0, c1, c2, c3, x)
        if f == 0.0:
            return x
        if (f > 0.0) == pos_a:
            a = x
        else:
            b = x
        df = (3.0 * c3 * x + 2.0 * c2) * x + c1
        d2h = 3.0 * c3 * x + c2  # p''(x) / 2
        u = f / df  # +-inf when df == 0: then the bracket test below splits
        h = u * d2h / df
        if abs(h) < 0.5:
            xn = x - u / (1.0 - h)  # Halley
        else:
            xn = x - u  # Newton
        dx = abs(xn - x)
        if dx <= _EPS * abs(x):
            # converged: the correction is below an ulp of x
            return xn if (xn >= a and xn <= b) else x
        if not (xn > a and xn < b and dx <= 0.3 * dx_prev):
            xn = _split(a, b)
            if not (xn > a and xn < b):
                return x  # the bracket is two adjacent floats
            dx = abs(xn - x)
        elif exact and (abs(d2h) * dx + abs(c3) * dx * dx) * dx <= 0.25 * _EPS * abs(xn) * abs(df):
            return xn  # f was compensated and the step's remaining error is below a quarter ulp
        dx_prev = dx
        x = xn
    return x


@numba.njit(cache=True, error_model="numpy")
def robust_in(c0, c1, c2, c3, lo, hi, out):
    """Real roots in [lo, hi] of c0 + c1 t + c2 t^2 + c3 t^3 for any finite float64 coefficients.

    The safeguarded replacement for the paper's Cardan solution (LaMar, Hamann & Joy 1999,
    Section 5, eqs. 5-6); same contract as :func:`cardano_in`.  Method:

    1. *Scaling*: divide every c_i by 2**e, where 2**(e-1) <= max_i |c_i| < 2**e (exact, except
       for coefficients that underflow into the subnormals, which are negligible by 2**-1074
       relative to the largest).  An all-zero polynomial returns 0 roots.  The interval is
       clipped to |t| <= MAX_ABS_T = 2**300, so nothing overflows.
    2. *Isolation by critical points*: the real roots of p'(t) = 3 c3 t^2 + 2 c2 t + c1, from the
       cancellation-free quadratic formula q = -(B + sign(B) sqrt(B^2 - 4AC))/2, t = q/A, t = C/q
       (A = 3 c3, B = 2 c2, C = c1; linear when A = 0), and, when p' has no two distinct real
       roots, the inflection point -c2/(3 c3), split [lo, hi] into at most three pieces on each of
       which p is monotone.  An exactly zero or 1e-20-relative leading coefficient is no special
       case: the far critical point simply falls outside the interval.
    3. *Signs at the breakpoints* (lo, the critical points inside, hi): plain Horner where its
       error bound (3 eps sum |c_i||x|^i) leaves the sign certain, else the compensated Horner
       scheme (Graillat, Langlois & Louvet, "Compensated Horner scheme", 2005), as accurate as
       evaluation in doubled precision.  A value with |p(x)| <= 4 eps sum |c_i||x|^i -- the
       change caused by a 4-ulp perturbation of the coefficients -- is taken as an exact zero:
       such a breakpoint is a root.  This is how a double root (a grazing ray, where p touches
       0 at a critical point), a triple root, and roots exactly at lo or hi are reported, once;
       a run of consecutive zero breakpoints is one root cluster, reported at its midpoint.
    4. *Polish*: each monotone piece whose end values have strict opposite signs holds exactly
       one root, found from the piece's midpoint by Halley's method safeguarded by the bracket
       (rtsafe, Numerical Recipes 3rd ed., Section 9.4; bisection in the ordered binary
       representation when the bracket spans binades), with p's sign always certain, to full
       double precision (at most 160 steps, typically 4-5).  This is the scheme of Cem Yuksel,
       "High-Performance Polynomial Root Finding for Graphics", Proc. ACM CGIT 5(3), 2022
       (HPG 2022), plus the certain-sign evaluation and the zero snapping of step 3.

    Accuracy: a simple root to within a few ulps of the exact root of the given float64
    polynomial (the compensated evaluation removes most of the conditioning loss).  Roots
    closer together than the backward-error radius -- where |p| <= 4 eps sum |c_i||t|^i -- are
    reported as one, at a critical point: about sqrt(16 eps scale / |p''|) for a pair (~1e-8
    for unit-size data; larger when a third root is near), about cbrt(eps) ~ 1e-5 for a triple
    cluster.  Every reported root is thus an exact root of a polynomial within 4 ulps of the
    given one (coefficient-wise, relative).  No NaN or Inf from finite input.

    Parameters are float64 scalars (lo <= hi); ``out`` is a float64 array of length >= 3 receiving
    the roots in [lo, hi] (closed), sorted ascending, without duplicates.  Returns their count.
    """
    m = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if not (m > 0.0):
        return 0  # identically zero (or NaN input): no isolated crossing
    if m > 1.7976931348623157e308:
        return 0  # non-finite input is outside the contract; report nothing rather than NaN
    _, e = math.frexp(m)
    if -1000 <= e <= 1000:
        f = math.ldexp(1.0, -e)  # an exact power of two
        c0 *= f
        c1 *= f
        c2 *= f
        c3 *= f
    else:
        c0 = math.ldexp(c0, -e)
        c1 = math.ldexp(c1, -e)
        c2 = math.ldexp(c2, -e)
        c3 = math.ldexp(c3, -e)
    lo = max(lo, -MAX_ABS_T)
    hi = min(hi, MAX_ABS_T)
    if not (lo <= hi):
        return 0

    # interior breakpoints: the critical points inside (lo, hi), or the inflection point
    i1 = lo
    i2 = lo
    ni = 0
    big_a = 3.0 * c3
    big_b = 2.0 * c2
    big_c = c1
    if big_a == 0.0:
        if big_b != 0.0:
            t = -big_c / big_b
            if t > lo and t < hi:
                i1 = t
                ni = 1
    else:
        disc = big_b * big_b - 4.0 * big_a * big_c
        if disc > 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (big_b + sq) if big_b >= 0.0 else -0.5 * (big_b - sq)
            t1 = q / big_a  # may be +-inf for a tiny leading coefficient: then outside
            t2 = big_c / q  # q != 0 because disc > 0
            if t2 < t1:
                t1, t2 = t2, t1
            if t1 > lo and t1 < hi:
                i1 = t1
                ni = 1
            if t2 > lo and t2 < hi and (ni == 0 or t2 > i1):
                if ni == 0:
                    i1 = t2
                else:
                    i2 = t2
                ni += 1
        else:
            t = -big_b / (2.0 * big_a)  # inflection = the double root of p' when disc == 0
            if t > lo and t < hi:
                i1 = t
                ni = 1
    nx = ni + 2  # breakpoints lo, interior..., hi (unused slots repeat hi)
    if ni == 0:
        xs = (lo, hi, hi, hi)
    elif ni == 1:
        xs = (lo, i1, hi, hi)
    else:
        xs = (lo, i1, i2, hi)
    vlo = _snapped_value(c0, c1, c2, c3, lo)
    vhi = _snapped_value(c0, c1, c2, c3, hi)
    v1 = _snapped_value(c0, c1, c2, c3, i1) if ni >= 1 else vhi
    v2 = _snapped_value(c0, c1, c2, c3, i2) if ni >= 2 else vhi
    if ni == 0:
        vs = (vlo, vhi, vhi, vhi)
    elif ni == 1:
        vs = (vlo, v1, vhi, vhi)
    else:
        vs = (vlo, v1, v2, vhi)

    n = 0
    j = 0
    while j < nx:
        if vs[j] == 0.0:
            # a run of zero breakpoints j..k is one root cluster, reported at its midpoint
            k = j
            while k + 1 < nx and vs[k + 1] == 0.0:
                k += 1
            r = xs[j] if k == j else 0.5 * xs[j] + 0.5 * xs[k]
            r = min(max(r, xs[j]), xs[k])      # halving a subnormal end can round below it
            if n < 3 and (n == 0 or r > out[n - 1]):
                out[n] = r
                n += 1
            j = k
        if j + 1 >= nx:
            break
        va = vs[j]
        vb = vs[j + 1]
        if (va > 0.0 and vb < 0.0) or (va < 0.0 and vb > 0.0):
            r = _polish(c0, c1, c2, c3, xs[j], xs[j + 1], va)
            if n < 3 and (n == 0 or r > out[n - 1]):
                out[n] = r
                n += 1
        j += 1
    return n


# ---------------------------------------------------------------------------------------------
# Registry and Python-level dispatcher
# ---------------------------------------------------------------------------------------------

ROOT_SOLVERS = {"cardano": cardano_in, "robust": robust_in}
"""Root-solver kernels by canonical name (DESIGN.md, "Plugins"); the ray caster looks them up
here.  Each is an njit function ``n = solver(c0, c1, c2, c3, lo, hi, out)``."""


def solve_cubic(c0, c1, c2, c3, lo=0.0, hi=1.0, method="robust"):
    """Sorted real roots in the closed interval [lo, hi] of p(t) = c0 + c1 t + c2 t^2 + c3 t^3.

    The Python-level dispatcher over :data:`ROOT_SOLVERS`: ``method="cardano"`` is the paper's
    Cardan solution (LaMar, Hamann & Joy 1999, Section 5, eqs. 5-6; see :func:`cardano_in`),
    ``method="robust"`` the safeguarded solver (:func:`robust_in`: critical-point isolation after
    Yuksel 2022, compensated Horner evaluation after Graillat, Langlois & Louvet 2005,
    safeguarded Halley/Newton polish); ``"cardano32"`` and ``"robust32"`` are their
    reduced-precision variants (:data:`ROOT_SOLVERS32`).

    Returns a float64 numpy array of the distinct roots, ascending (empty when there are none,
    including for the identically zero polynomial).  Raises :class:`~methods.errors.InputError`
    for an unknown method, a non-finite coefficient or bound, lo > hi, or a bound beyond
    +-MAX_ABS_T (2**300) where robust_in clips the interval.
    """
    from isobench.methods.casting.roots32 import ROOT_SOLVERS32
    solvers = {**ROOT_SOLVERS, **ROOT_SOLVERS32}
    solver = solvers.get(method) if isinstance(method, str) else None
    if solver is None:
        raise InputError(
            f"method: unknown root solver {method!r}; expected one of {sorted(solvers)}"
        )
    coeffs = []
    for name, value in (("c0", c0), ("c1", c1), ("c2", c2), ("c3", c3), ("lo", lo), ("hi", hi)):
        try:
            v = float(value)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name}: expected a finite real number, got {value!r}") from exc
        if not math.isfinite(v):
            raise InputError(f"{name}: expected a finite real number, got {v!r}")
        coeffs.append(v)
    c0, c1, c2, c3, lo, hi = coeffs
    if lo > hi:
        raise InputError(f"lo, hi: expected lo <= hi, got lo={lo!r} > hi={hi!r}")
    if max(abs(lo), abs(hi)) > MAX_ABS_T:
        raise InputError(f"lo, hi: expected |lo|, |hi| <= 2**300, got lo={lo!r}, hi={hi!r}")
    out = np.empty(3, dtype=np.float64)
    n = solver(c0, c1, c2, c3, lo, hi, out)
    return out[:n].copy()
