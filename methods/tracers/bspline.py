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

*Cell bound.* The weights are non-negative and sum to one, so the cell's patch is a convex
combination of its 64 coefficients ``c[k-1..k+2, j-1..j+2, i-1..i+2]`` (clamped) and lies within
their min and max (:func:`cell_bounds`; overshoot factor 1 *on the coefficients*; the spline
itself overshoots T's values, so no bound over T's values is declared).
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


@nb.njit(cache=True, nogil=True)
def _bounds_kernel(a0, a1, t, start, stop, base, lo, hi):
    # per row (a, b) of cells: the min / max over the 4 x 4 stencil rows at every vertex along
    # c, then over the 4 vertices c-1 .. c+2 of each cell (indices clamped, module docstring)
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
                row_a = clampi(a + LO + p, na)
                for q in range(N_TAPS):
                    row = t[row_a, clampi(b + LO + q, nb_)]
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
                lo[a, b, c - base[a, b]], hi[a, b, c - base[a, b]] = widen(s, e)


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: float32 [lo, hi] of its 64 B-spline coefficients (``t`` holds coefficients,
    any axis order), widened; the tracer protocol's ``cell_bounds``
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
