"""The ``keys6`` tracer: Keys' 6-point cubic convolution kernel, tensor product in k, j, i.

Keys (1981), "Cubic convolution interpolation for digital image processing", IEEE TASSP 29(6),
eq. (27): the 6-point piecewise-cubic kernel (fourth-order accurate)

    W(x) =  4/3 |x|^3 -  7/3 |x|^2             + 1,       0 <= |x| < 1
         = -7/12|x|^3 +  3   |x|^2 - 59/12 |x| + 15/6,    1 <= |x| < 2
         =  1/12|x|^3 -  2/3 |x|^2 + 21/12 |x| - 3/2,     2 <= |x| < 3,   0 beyond.

In a cell with local parameter t in [0, 1] the taps are at offsets LO .. LO + 5 = -2 .. 3 and the
weights w_p(t) = W(t + 2 - p) are cubics in t (:data:`POWER`, exact fractions); so a ray along
T's k axis sees in each cell the cubic sum_p w_p(t) g_{k-2+p} of the profile g, solved by the
caster's cubic solvers like the tricubic tracer's segment.

*Bound (proof).* (1) The weights sum to 1 for every t (the columns of :data:`POWER` sum to
(1, 0, 0, 0)). (2) On [0, 1] each w_p is a cubic with Bernstein coefficients beta_{p,m}
(m = 0..3, :data:`BERNSTEIN`), and sum_p beta_{p,m} = 1 by (1); the largest row sum of
|beta_{p,m}| over p is W1 = 3/2 (m = 1, 2: 1/36 + 2/9 + 1 + 2/9 + 1/36). (3) The cell's
patch is the tensor product: its 64 Bernstein coefficients are
b_{lmn} = sum_{p,q,r} beta_{p,l} beta_{q,m} beta_{r,n} T_{pqr}, and by the convex hull property
the patch lies within [min b, max b]. (4) Let the 216 stencil values lie in [c - h, c + h].
By (2), b_{lmn} - c = sum beta beta beta (T_{pqr} - c), so |b_{lmn} - c| <= W1^3 h. Hence the
patch lies in [c - W h, c + W h] with W = W1^3 = 27/8: :func:`cell_bounds` stores that interval
(from the stencil's min and max, widened like every cell interval), and the spec declares W as
its overshoot factor for sparse T (methods.casting.sparse applies it to intervals of S).
Border indices are clamped, as for every tracer.
"""

from __future__ import annotations

from fractions import Fraction

import numba as nb
import numpy as np

from isobench.methods.casting.bounds import run_bounds, widen
from isobench.methods.resamplers.shared import clampi

N_TAPS = 6
LO = -2
_INNER = (Fraction(1), Fraction(0), Fraction(-7, 3), Fraction(4, 3))
_MIDDLE = (Fraction(15, 6), Fraction(-59, 12), Fraction(3), Fraction(-7, 12))
_OUTER = (Fraction(-3, 2), Fraction(21, 12), Fraction(-2, 3), Fraction(1, 12))


def _shifted(poly, a, sign):
    """Power coefficients in t of poly(a + sign t)."""
    from math import comb
    out = [Fraction(0)] * 4
    for n, c in enumerate(poly):
        for k in range(n + 1):
            out[k] += c * comb(n, k) * Fraction(a) ** (n - k) * Fraction(sign) ** k
    return out


#: w_p(t) for |x| = 2 + t, 1 + t, t, 1 - t, 2 - t, 3 - t (taps p = 0..5), as fractions
POWER_EXACT = (_shifted(_OUTER, 2, 1), _shifted(_MIDDLE, 1, 1), _shifted(_INNER, 0, 1),
               _shifted(_INNER, 1, -1), _shifted(_MIDDLE, 2, -1), _shifted(_OUTER, 3, -1))
BERNSTEIN_EXACT = tuple((c[0], c[0] + c[1] / 3, c[0] + 2 * c[1] / 3 + c[2] / 3, sum(c))
                        for c in POWER_EXACT)
#: POWER[p, m]: coefficient of t^m in w_p(t); BERNSTEIN[p, m]: its m-th Bernstein coefficient
POWER = np.array([[float(x) for x in row] for row in POWER_EXACT])
BERNSTEIN = np.array([[float(x) for x in row] for row in BERNSTEIN_EXACT])
#: the overshoot factor W1^3 of the module docstring's proof (27/8)
OVERSHOOT = float(max(sum(abs(BERNSTEIN_EXACT[p][m]) for p in range(6)) for m in range(4)) ** 3)


@nb.njit(cache=True)
def weights(t, out):
    for p in range(N_TAPS):
        out[p] = POWER[p, 0] + t * (POWER[p, 1] + t * (POWER[p, 2] + t * POWER[p, 3]))


@nb.njit(cache=True)
def dweights(t, out):
    for p in range(N_TAPS):
        out[p] = POWER[p, 1] + t * (2.0 * POWER[p, 2] + t * 3.0 * POWER[p, 3])


@nb.njit(cache=True)
def segment(g):
    """Power-basis coefficients of sum_p w_p(t) g[p]."""
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    c3 = 0.0
    for p in range(N_TAPS):
        c0 += POWER[p, 0] * g[p]
        c1 += POWER[p, 1] * g[p]
        c2 += POWER[p, 2] * g[p]
        c3 += POWER[p, 3] * g[p]
    return c0, c1, c2, c3


@nb.njit(cache=True, nogil=True)
def _bounds_kernel(a0, a1, t, start, stop, base, lo, hi, w):
    # per row (a, b) of cells: the min / max over the 6x6 stencil rows at every vertex along c,
    # then over the 6 vertices of each cell's stencil; the interval of the module docstring
    na, nb_, nc = t.shape
    mn = np.empty(nc)
    mx = np.empty(nc)
    for a in range(a0, a1):
        for b in range(nb_ - 1):
            c0 = start[a, b]
            c1 = stop[a, b]
            if c1 <= c0:
                continue
            v0 = max(c0 + LO, 0)
            v1 = min(c1 - 1 + LO + N_TAPS, nc)
            for x in range(v0, v1):
                mn[x] = np.inf
                mx[x] = -np.inf
            for p in range(N_TAPS):
                ap = clampi(a + LO + p, na)
                for q in range(N_TAPS):
                    row = t[ap, clampi(b + LO + q, nb_)]
                    for x in range(v0, v1):
                        v = row[x]
                        mn[x] = min(mn[x], v)
                        mx[x] = max(mx[x], v)
            for c in range(c0, c1):
                s = np.inf
                e = -np.inf
                for r in range(N_TAPS):
                    x = clampi(c + LO + r, nc)
                    s = min(s, mn[x])
                    e = max(e, mx[x])
                mid = 0.5 * (np.float64(s) + e)
                half = 0.5 * (np.float64(e) - s) * w
                lo[a, b, c - base[a, b]], hi[a, b, c - base[a, b]] = widen(mid - half, mid + half)


def _kernel(a0, a1, t, start, stop, base, lo, hi):
    _bounds_kernel(a0, a1, t, start, stop, base, lo, hi, OVERSHOOT)


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: the float32 interval ``[c - W h, c + W h]`` of the module docstring (the
    stencil's 216 values in [c - h, c + h], W = 27/8), widened; the tracer protocol's
    ``cell_bounds`` (methods.casting.caster)."""
    return run_bounds(_kernel, t, start, stop, lo, hi, base)
