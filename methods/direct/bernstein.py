"""Polynomials in Bernstein form on [0, 1]: products, subdivision, evaluation, the first root.

A polynomial of degree n on [0, 1] is ``p(t) = sum_i b_i B_i^n(t)``, ``B_i^n(t) = C(n, i) t^i
(1 - t)^(n - i)``. Facts used (Farin, *Curves and Surfaces for CAGD*, 5th ed., Chs. 4-5; Lane &
Riesenfeld 1981 for subdivision root isolation):

* *convex hull*: p lies within [min b, max b] on [0, 1]; ``p(0) = b_0``, ``p(1) = b_n``;
* *variation diminishing* (Descartes' rule for the Bernstein basis): the number of roots of p in
  (0, 1) is at most the number V of sign changes of (b_0, ..., b_n), and has V's parity. So all
  b_i of one sign (some b_i != 0) means no root in (0, 1), and V = 1 exactly one;
* *de Casteljau*: the coefficients of p on [0, 1/2] and [1/2, 1] come from repeated averaging
  (:func:`split_half`), a stable, positive-weight operation; so does evaluation (:func:`evaluate`);
* *products*: for p of degree m and q of degree k, ``(p q)_l = sum_{i + j = l} C(m, i) C(k, j)
  / C(m + k, l) p_i q_j``: with the *scaled* coefficients ``C(n, i) b_i`` a product is a plain
  convolution (:mod:`methods.direct.segments` forms the ray's polynomial so).

:func:`first_root` isolates the leftmost root by depth-first subdivision, left half first: a
piece whose coefficients have one sign is dropped, a piece with one sign change holds exactly
one root, which is polished on the whole polynomial (safeguarded Newton with bisection); a piece
that still has sign changes at width 2**-MAX_DEPTH is a root (a tangency, or roots closer than
rounding can separate), so no root the hull admits is missed. Coefficients within
:data:`ZERO_TOL` of zero count as zero, so a tangency that rounding lifts off zero is a root.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: highest degree handled (the tricubic interpolant along a ray: 3 + 3 + 3)
MAX_DEGREE = 9
#: a piece still ambiguous at width 2**-MAX_DEPTH counts as a root (module doc)
MAX_DEPTH = 44
#: pieces examined per call at most; then the leftmost ambiguous piece counts as a root
MAX_PIECES = 4096
POLISH_STEPS = 80
#: a coefficient within ZERO_TOL max|b| of zero counts as zero (the rounding of subdivision):
#: a reported root is a root of a polynomial within that of the given one (backward error),
#: and a tangency that rounding lifts off zero is still found
ZERO_TOL = 64.0 * 2.0**-52


@nb.njit(cache=True)
def evaluate(b, n, t):
    """p(t) and p'(t) of the degree-n Bernstein coefficients ``b[:n+1]`` by de Casteljau."""
    w = np.empty(n + 1)
    for i in range(n + 1):
        w[i] = b[i]
    s = 1.0 - t
    for r in range(n, 1, -1):
        for i in range(r):
            w[i] = s * w[i] + t * w[i + 1]
    if n == 0:
        return w[0], 0.0
    return s * w[0] + t * w[1], n * (w[1] - w[0])


@nb.njit(cache=True)
def split_half(b, n, left, right, w):
    """Bernstein coefficients of p on [0, 1/2] (``left``) and [1/2, 1] (``right``); ``w``:
    scratch of length n + 1."""
    for i in range(n + 1):
        w[i] = b[i]
    for r in range(n + 1):
        left[r] = w[0]
        right[n - r] = w[n - r]
        for i in range(n - r):
            w[i] = 0.5 * (w[i] + w[i + 1])


@nb.njit(cache=True)
def _sign_changes(b, n, tol):
    """Sign changes of b[0..n], values within ``tol`` of zero ignored; whether all are, and
    whether any is (the hull touches the zero band)."""
    v = 0
    last = 0.0
    touch = False
    for i in range(n + 1):
        if abs(b[i]) > tol:
            if last != 0.0 and (b[i] > 0.0) != (last > 0.0):
                v += 1
            last = b[i]
        else:
            touch = True
    return v, last == 0.0, touch


@nb.njit(cache=True)
def polish(b, n, lo, hi):
    """The root of p (Bernstein ``b``, degree n) in [lo, hi], where p changes sign once:
    safeguarded Newton (a step leaving the bracket is a bisection)."""
    flo = evaluate(b, n, lo)[0]
    fhi = evaluate(b, n, hi)[0]
    if flo == 0.0:
        return lo
    if fhi == 0.0:
        return hi
    if (flo > 0.0) == (fhi > 0.0):       # rounding hides the change: the nearer end
        return lo if abs(flo) <= abs(fhi) else hi
    up = fhi > 0.0
    x = 0.5 * (lo + hi)
    for _ in range(POLISH_STEPS):
        f, df = evaluate(b, n, x)
        if f == 0.0:
            return x
        if (f > 0.0) == up:
            hi = x
        else:
            lo = x
        step = f / df if df != 0.0 else np.inf
        xn = x - step
        if not (xn > lo and xn < hi):
            xn = 0.5 * (lo + hi)
        if xn == x or hi - lo <= 2.0 * 2.220446049250313e-16 * max(1.0, abs(x)):
            return xn
        x = xn
    return x


#: rows of a :func:`first_root` workspace: the stack of pieces, then left, right and scratch
WORK_ROWS = MAX_DEPTH + 5


@nb.njit(cache=True)
def root_workspace():
    """A workspace for :func:`first_root`: (coefficient rows, piece starts, piece depths)."""
    return (np.empty((WORK_ROWS, MAX_DEGREE + 1)), np.empty(MAX_DEPTH + 2),
            np.empty(MAX_DEPTH + 2, np.int64))


@nb.njit(cache=True)
def first_root(b, n, work, a_s, d_s):
    """The leftmost root in [0, 1] of the degree-n Bernstein polynomial ``b[:n+1]``, or -1.0
    if there is none; an identically zero polynomial has no isolated root (-1.0). Module doc.
    ``work``, ``a_s``, ``d_s``: scratch (:func:`root_workspace`)."""
    top = MAX_DEPTH + 2
    left = work[top]
    right = work[top + 1]
    tmp = work[top + 2]
    scale = 0.0
    for i in range(n + 1):
        work[0, i] = b[i]
        scale = max(scale, abs(b[i]))
    tol = ZERO_TOL * scale
    a_s[0] = 0.0
    d_s[0] = 0
    sp = 1
    pieces = 0
    while sp > 0:
        sp -= 1
        c = work[sp]
        a = a_s[sp]
        depth = d_s[sp]
        w = 0.5 ** depth
        pieces += 1
        v, zero, touch = _sign_changes(c, n, tol)
        if zero:
            if depth == 0:
                return -1.0                  # identically zero: no isolated crossing
            return a                         # a piece within rounding of zero
        if abs(c[0]) <= tol:
            return a
        if v == 0:
            if abs(c[n]) <= tol:
                return a + w
            if not touch:
                continue                     # one sign, clear of zero: no root
        elif v == 1 and not touch:
            return polish(b, n, a, a + w)
        if depth >= MAX_DEPTH or pieces >= MAX_PIECES:
            return a + 0.5 * w
        split_half(c, n, left, right, tmp)
        for i in range(n + 1):
            work[sp, i] = right[i]
            work[sp + 1, i] = left[i]
        a_s[sp] = a + 0.5 * w
        a_s[sp + 1] = a
        d_s[sp] = depth + 1
        d_s[sp + 1] = depth + 1
        sp += 2
    return -1.0


def power_to_bernstein(coeffs) -> np.ndarray:
    """Bernstein coefficients on [0, 1] of ``sum_i coeffs[i] t^i``: ``b_j = sum_{i <= j}
    C(j, i) / C(n, i) a_i`` (Farin, Sec. 5.6)."""
    a = np.asarray(coeffs, np.float64)
    n = len(a) - 1
    return np.array([sum(math.comb(j, i) / math.comb(n, i) * a[i] for i in range(j + 1))
                     for j in range(n + 1)])
