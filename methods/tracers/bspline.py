"""The bspline3 tracer: T's interpolating cubic B-spline along axis-aligned rays.

Unser, Aldroubi & Eden (1991), "Fast B-spline transforms for continuous image representation and
interpolation": the cubic spline interpolating T is ``f(k, j, i) = sum c_{pqr} B(k - p) B(j - q)
B(i - r)`` with the uniform cubic B-spline B and *coefficients* c, obtained from T's values by the
recursive prefilter (:func:`prefilter`: :func:`scipy.ndimage.spline_filter`, ``order=3``,
``mode="reflect"``, T extended by half-sample symmetry ``T[-1-n] = T[n]``). With that boundary the
coefficients share T's symmetry, ``c[-1] = c[0]`` and ``c[n] = c[n-1]``: the caster's clamped
border indices are exactly the extension of the coefficients, so the traced interpolant equals
``scipy.ndimage.map_coordinates(T, ..., order=3, mode="reflect")`` inside T.

The caster sees the coefficients (the spec's ``prefilter``, applied once per cast to the whole of
T: every coefficient depends on every T value along each axis, so this tracer needs T dense).
For a ray parallel to T's k axis through the fixed (j, i), the bicubic B-spline weights in j and i
are fixed, so the ray sees the profile ``g_k = sum_{q,r} b_q(v) b_r(u) c[k, j0+q-1, i0+r-1]`` and
each cell is the uniform cubic B-spline segment of g_{k-1..k+2}, a cubic in t (:func:`segment`):

    f(t) = [1 t t^2 t^3] M_S [g_0 g_1 g_2 g_3]^T,  M_S = 1/6 [[ 1,  4,  1, 0],
                                                             [-3,  0,  3, 0],
                                                             [ 3, -6,  3, 0],
                                                             [-1,  3, -3, 1]]

(the weights of :func:`isobench.methods.resamplers.bspline.bspline_weights`). Normals are the
spline's gradient (the caster differentiates the same weights, :func:`dweights`).

*Cell bound.* The segment's Bernstein-Bezier coefficients on [0, 1] are
``b = [(g0 + 4 g1 + g2)/6, (2 g1 + g2)/3, (g1 + 2 g2)/3, (g1 + 4 g2 + g3)/6]`` (:data:`BERNSTEIN`,
from ``M_S`` as for Catmull-Rom in the paper's Section 3); the tensor product gives the patch's 64
Bernstein coefficients, whose min and max contain the patch (convex hull property):
:func:`cell_bounds`. Each is a convex combination of the 64 B-spline coefficients ``c[k-1..k+2,
j-1..j+2, i-1..i+2]`` (clamped), so the interval lies within their hull too (overshoot factor 1 *on
the coefficients*; the spline overshoots T's *values*, so no bound over them is declared). The
averaging matters: the coefficients of sharp data alternate (up to (sqrt 3)^3 times the data's
swing), and their plain hull would hold the isovalue in many empty cells.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import ndimage

from isobench.methods.casting.bounds import run_bounds, widen
from isobench.methods.resamplers.bspline import (
    bspline_weights as weights,  # noqa: F401 - the tracer protocol's weights
)
from isobench.methods.resamplers.bspline import weights_and_derivatives
from isobench.methods.resamplers.separable import separable_points
from isobench.methods.resamplers.shared import clampi

N_TAPS = 4
LO = -1
MODE = "reflect"
SIXTH = 1.0 / 6.0
THIRD = 1.0 / 3.0
#: BERNSTEIN[r, p]: the weight of coefficient c_{k-1+p} in the r-th Bernstein-Bezier coefficient
#: of the segment on [k, k+1] (rows non-negative, each summing to 1; module docstring)
BERNSTEIN = np.array([[1.0, 4.0, 1.0, 0.0], [0.0, 4.0, 2.0, 0.0], [0.0, 2.0, 4.0, 0.0],
                      [0.0, 1.0, 4.0, 1.0]]) / 6.0


def prefilter(values: np.ndarray) -> np.ndarray:
    """The cubic B-spline coefficients of ``values`` (any axis order; same shape and dtype):
    :func:`scipy.ndimage.spline_filter` with ``order=3, mode="reflect"`` (module docstring).

    The recursive filter runs per line in float64 (scipy); between the three axes the result
    is stored in ``values``' dtype (float32 for the default T precision).
    """
    values = np.asarray(values)
    dtype = values.dtype if values.dtype in (np.float32, np.float64) else np.float64
    return ndimage.spline_filter(values, order=3, mode=MODE, output=dtype)


@nb.njit(cache=True)
def dweights(t, out):
    """Derivatives d b_p / dt of the uniform cubic B-spline weights b_0..b_3."""
    s = 1.0 - t
    out[0] = -0.5 * s * s
    out[1] = 0.5 * (3.0 * t * t - 4.0 * t)
    out[2] = 0.5 * (-3.0 * t * t + 2.0 * t + 1.0)
    out[3] = 0.5 * t * t


@nb.njit(cache=True)
def segment(g):
    """Power-basis coefficients (c0, c1, c2, c3) of the B-spline segment of g[0..3]: ``M_S g``."""
    g0, g1, g2, g3 = g[0], g[1], g[2], g[3]
    return ((g0 + 4.0 * g1 + g2) * SIXTH, 0.5 * (g2 - g0), 0.5 * (g0 - 2.0 * g1 + g2),
            (-g0 + 3.0 * g1 - 3.0 * g2 + g3) * SIXTH)


@nb.njit(cache=True)
def _fold(e0, e1, e2, e3, lo, hi):
    """Fold the Bernstein coefficients of the segment of e0..e3 (:data:`BERNSTEIN`) into
    [lo, hi]."""
    b0 = (e0 + 4.0 * e1 + e2) * SIXTH
    b1 = (2.0 * e1 + e2) * THIRD
    b2 = (e1 + 2.0 * e2) * THIRD
    b3 = (e1 + 4.0 * e2 + e3) * SIXTH
    return min(lo, min(min(b0, b1), min(b2, b3))), max(hi, max(max(b0, b1), max(b2, b3)))


@nb.njit(cache=True, nogil=True)
def _bounds_kernel(a0, a1, t, start, stop, base, lo, hi):
    # Axes are t's own (a, b, c), c fastest. Per row (a, b) of cells, e[4 p + q, x] holds at
    # every vertex of the row's window [v0, v1) along c (local index x = c - v0) the (a, b)
    # Bernstein coefficient (p, q) of the stencil's column; the c direction is converted per
    # cell (as methods.tracers.tricubic does for Catmull-Rom). Indices are clamped; the
    # window's ends are T's ends or hold the needed neighbours, so clamping to the window is
    # clamping to T.
    na, nb_, nc = t.shape
    for a in range(a0, a1):
        g = np.empty((4, 4, nc))
        e = np.empty((16, nc))
        mn = np.empty(nc)
        mx = np.empty(nc)
        for b in range(nb_ - 1):
            c0 = start[a, b]
            c1 = stop[a, b]
            if c1 <= c0:
                continue
            v0 = max(c0 - 1, 0)
            n = min(c1 + 2, nc) - v0
            for p in range(4):
                ap = clampi(a - 1 + p, na)
                r0 = t[ap, clampi(b - 1, nb_), v0:]
                r1 = t[ap, b, v0:]
                r2 = t[ap, b + 1, v0:]
                r3 = t[ap, clampi(b + 2, nb_), v0:]
                for x in range(n):
                    g[p, 0, x] = (r0[x] + 4.0 * r1[x] + r2[x]) * SIXTH
                    g[p, 1, x] = (2.0 * r1[x] + r2[x]) * THIRD
                    g[p, 2, x] = (r1[x] + 2.0 * r2[x]) * THIRD
                    g[p, 3, x] = (r1[x] + 4.0 * r2[x] + r3[x]) * SIXTH
            for q in range(4):
                for x in range(n):
                    e[q, x] = (g[0, q, x] + 4.0 * g[1, q, x] + g[2, q, x]) * SIXTH
                    e[4 + q, x] = (2.0 * g[1, q, x] + g[2, q, x]) * THIRD
                    e[8 + q, x] = (g[1, q, x] + 2.0 * g[2, q, x]) * THIRD
                    e[12 + q, x] = (g[1, q, x] + 4.0 * g[2, q, x] + g[3, q, x]) * SIXTH
            x0 = c0 - v0
            x1 = c1 - v0
            for x in range(x0, x1):
                mn[x] = np.inf
                mx[x] = -np.inf
            # interior cells unclamped (a loop LLVM vectorises), the window's end cells clamped
            y0 = max(x0, 1)
            y1 = min(x1, n - 2)
            for m in range(16):
                em = e[m]
                for x in range(y0, y1):
                    mn[x], mx[x] = _fold(em[x - 1], em[x], em[x + 1], em[x + 2], mn[x], mx[x])
                for x in (x0, x1 - 1):
                    if x < y0 or x >= y1:
                        mn[x], mx[x] = _fold(em[max(x - 1, 0)], em[x], em[x + 1],
                                             em[min(x + 2, n - 1)], mn[x], mx[x])
            o = v0 - base[a, b]
            for x in range(x0, x1):
                lo[a, b, o + x], hi[a, b, o + x] = widen(mn[x], mx[x])


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: float32 [lo, hi] of the 64 Bernstein-Bezier coefficients of its patch (``t``
    holds B-spline coefficients, any axis order), widened; the tracer protocol's ``cell_bounds``
    (:mod:`methods.casting.caster`, :func:`methods.casting.bounds.run_bounds`)."""
    return run_bounds(_bounds_kernel, t, start, stop, lo, hi, base)


def bspline_points(values: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The interpolating cubic B-spline of ``values`` (T, (k, j, i)) at fractional indices
    ``idx`` (N, 3), clamped to the grid: values (N,) and gradient d/d index (N, 3), float64.

    The traced interpolant (module docstring), evaluated in numpy by
    :func:`methods.resamplers.separable.separable_points` on the float64 coefficients padded by
    their half-sample-symmetric extension (one sample per side).
    """
    c = prefilter(np.asarray(values, np.float64))
    return separable_points(np.pad(c, -LO, mode="symmetric"), -LO, idx, weights_and_derivatives)
