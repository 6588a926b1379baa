"""The trilinear tracer: T's trilinear interpolant along axis-aligned rays.

LaMar, Hamann & Joy (1999), Sections 1 and 5: along a ray parallel to T's k axis through the
fixed in-plane position (j, i), the trilinear interpolant of a cell is linear in t, so each cell
is the segment ``g_k + t (g_{k+1} - g_k)`` of the bilinear profile ``g_k`` of plane k. Its
interval bound is the min and max of the cell's 8 vertex values (the trilinear interpolant is a
convex combination of them). The normal is the gradient of the trilinear interpolant.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.casting.bounds import run_bounds, widen

N_TAPS = 2
LO = 0


@nb.njit(cache=True)
def weights(t, out):
    """Linear Lagrange weights L_0 = 1 - t, L_1 = t (Section 4)."""
    out[0] = 1.0 - t
    out[1] = t


@nb.njit(cache=True)
def dweights(t, out):
    """Derivatives of the linear weights."""
    out[0] = -1.0
    out[1] = 1.0


@nb.njit(cache=True)
def segment(g):
    """Power-basis coefficients of the linear segment from g[0] to g[1]."""
    return g[0], g[1] - g[0], 0.0, 0.0


@nb.njit(cache=True, nogil=True)
def _bounds_kernel(a0, a1, t, start, stop, base, lo, hi):
    # per row (a, b) of cells: the extremes of the row's four vertex rows at each vertex of
    # its range, then of two neighbouring vertices per cell (loops over whole rows into other
    # arrays than they read, which LLVM vectorises)
    na, nb_, nc = t.shape
    mn = np.empty(nc, t.dtype)
    mx = np.empty(nc, t.dtype)
    for a in range(a0, a1):
        for b in range(nb_ - 1):
            c0 = start[a, b]
            c1 = stop[a, b]
            if c1 <= c0:
                continue
            n = c1 - c0 + 1
            r00 = t[a, b, c0:c1 + 1]
            r01 = t[a, b + 1, c0:c1 + 1]
            r10 = t[a + 1, b, c0:c1 + 1]
            r11 = t[a + 1, b + 1, c0:c1 + 1]
            for x in range(n):
                u = min(r00[x], r01[x])
                v = min(r10[x], r11[x])
                mn[x] = min(u, v)
                u = max(r00[x], r01[x])
                v = max(r10[x], r11[x])
                mx[x] = max(u, v)
            o = c0 - base[a, b]
            row_lo = lo[a, b, o:o + n - 1]
            row_hi = hi[a, b, o:o + n - 1]
            for x in range(n - 1):
                row_lo[x], row_hi[x] = widen(min(mn[x], mn[x + 1]), max(mx[x], mx[x + 1]))


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: float32 [lo, hi] of its 8 vertex values, widened; ``t`` in any axis order.

    Only cells in ``[start, stop)`` along the last axis of each row are computed (default all);
    the others keep the values already in ``lo`` and ``hi``. Cell c of row (a, b) is stored at
    ``[a, b, c - base[a, b]]`` (:func:`methods.casting.bounds.run_bounds`).
    """
    return run_bounds(_bounds_kernel, t, start, stop, lo, hi, base)
