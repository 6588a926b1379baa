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
    na, nb_, nc = t.shape
    for a in range(a0, a1):
        for b in range(nb_ - 1):
            for c in range(start[a, b], stop[a, b]):
                mn = t[a, b, c]
                mx = mn
                for da in range(2):
                    for db in range(2):
                        for dc in range(2):
                            v = t[a + da, b + db, c + dc]
                            mn = min(mn, v)
                            mx = max(mx, v)
                lo[a, b, c - base[a, b]], hi[a, b, c - base[a, b]] = widen(mn, mx)


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: float32 [lo, hi] of its 8 vertex values, widened; ``t`` in any axis order.

    Only cells in ``[start, stop)`` along the last axis of each row are computed (default all);
    the others keep the values already in ``lo`` and ``hi``. Cell c of row (a, b) is stored at
    ``[a, b, c - base[a, b]]`` (:func:`methods.casting.bounds.run_bounds`).
    """
    return run_bounds(_bounds_kernel, t, start, stop, lo, hi, base)
