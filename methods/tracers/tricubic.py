"""The tricubic tracer: T's tricubic Catmull-Rom interpolant along axis-aligned rays.

LaMar, Hamann & Joy (1999), Sections 3-5: for a ray parallel to T's k axis through the fixed
in-plane position (j, i), the bicubic weights in j and i are fixed, so the ray sees a 1-D profile
``g_k = sum_{a,b} C_a(v) C_b(u) T[k, j0+a-1, i0+b-1]`` (16 multiply-adds per plane) and each cell
is the Catmull-Rom segment through g_{k-1..k+2}: a cubic in t (eq. 5), solved analytically.
The cell interval is the min and max of the 64 Bernstein-Bezier coefficients of the cell's
tricubic patch (tensor product of ``M_B^-1 M_C`` per axis, Section 3), which contain the patch
and hence every ray profile through the cell. Border indices are clamped.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.casting.bounds import run_bounds, widen
from isobench.methods.catmull_rom import (  # noqa: F401 - the tracer protocol's names
    LO,
    N_TAPS,
    bernstein,
    dweights,
    segment,
    weights,
)
from isobench.methods.resamplers.shared import clampi

SIXTH = 1.0 / 6.0


@nb.njit(cache=True, inline="always")
def _hull(e0, e1, e2, e3):
    """The hull [lo, hi] of the Bernstein coefficients of the Catmull-Rom segment through
    e0 .. e3 (its cell's end values e1, e2 and inner control points)."""
    b1 = e1 + (e2 - e0) * SIXTH
    b2 = e2 - (e3 - e1) * SIXTH
    return min(min(e1, e2), min(b1, b2)), max(max(e1, e2), max(b1, b2))


@nb.njit(cache=True, nogil=True)
def _bounds_kernel(a0, a1, t, start, stop, base, lo, hi):
    # Axes here are t's own (a, b, c), c fastest. For each row (a, b) of cells, e[m]
    # (m = 4 p + q) holds, at every vertex of the row's window [v0, v1) along c, the (a, b)
    # Bernstein coefficient (p, q) of the stencil column; the c direction is then converted
    # per cell. Only cells in [start, stop) are computed. The loops over the window run from 0
    # on local arrays, which LLVM vectorises.
    na, nb_, nc = t.shape
    for a in range(a0, a1):
        g = np.empty((4, 4, nc))
        e = np.empty((16, nc))
        mn = np.empty(nc)
        mx = np.empty(nc)
        mn2 = np.empty(nc)
        mx2 = np.empty(nc)
        for b in range(nb_ - 1):
            c0 = start[a, b]
            c1 = stop[a, b]
            if c1 <= c0:
                continue
            v0 = max(c0 - 1, 0)
            n = min(c1 + 2, nc) - v0          # window length; local index x = c - v0
            for p in range(4):
                ap = clampi(a - 1 + p, na)
                r0 = t[ap, clampi(b - 1, nb_), v0:]
                r1 = t[ap, b, v0:]
                r2 = t[ap, b + 1, v0:]
                r3 = t[ap, clampi(b + 2, nb_), v0:]
                for x in range(n):
                    g[p, 0, x] = r1[x]
                    g[p, 1, x] = r1[x] + (r2[x] - r0[x]) * SIXTH
                    g[p, 2, x] = r2[x] - (r3[x] - r1[x]) * SIXTH
                    g[p, 3, x] = r2[x]
            for q in range(4):
                for x in range(n):
                    e[q, x] = g[1, q, x]
                    e[4 + q, x] = g[1, q, x] + (g[2, q, x] - g[0, q, x]) * SIXTH
                    e[8 + q, x] = g[2, q, x] - (g[3, q, x] - g[1, q, x]) * SIXTH
                    e[12 + q, x] = g[2, q, x]
            x0 = c0 - v0                       # first and last local cells
            x1 = c1 - v0
            for x in range(n):
                mn[x] = np.inf
                mx[x] = -np.inf
            # interior cells need local vertices x-1 .. x+2; the window's ends are T's ends or
            # hold the needed neighbours, so clamping to the window is clamping to T (and its
            # end cells x = 0 and n - 2 are the range's only at T's ends). The
            # interior's fold writes other arrays than it reads (LLVM vectorises that, not an
            # update in place), alternating between two pairs; after 16 folds, mn / mx
            for m in range(16):
                em = e[m]
                if m % 2 == 0:
                    s_mn, s_mx, d_mn, d_mx = mn, mx, mn2, mx2
                else:
                    s_mn, s_mx, d_mn, d_mx = mn2, mx2, mn, mx
                for x in range(1, n - 2):
                    lo_x, hi_x = _hull(em[x - 1], em[x], em[x + 1], em[x + 2])
                    a_x = s_mn[x]
                    d_mn[x] = a_x if a_x < lo_x else lo_x
                    a_x = s_mx[x]
                    d_mx[x] = a_x if a_x > hi_x else hi_x
                for end in range(2 if n > 2 else 1):
                    x = 0 if end == 0 else n - 2
                    if x < x0 or x >= x1:
                        continue            # not a cell of the row's range
                    lo_x, hi_x = _hull(em[max(x - 1, 0)], em[x], em[x + 1],
                                       em[min(x + 2, n - 1)])
                    a_x = s_mn[x]
                    d_mn[x] = a_x if a_x < lo_x else lo_x
                    a_x = s_mx[x]
                    d_mx[x] = a_x if a_x > hi_x else hi_x
            # through 1-D views of the row (LLVM vectorises that, not the 3-D stores)
            o = v0 - base[a, b]
            row_lo = lo[a, b, o + x0:o + x1]
            row_hi = hi[a, b, o + x0:o + x1]
            for x in range(x1 - x0):
                row_lo[x], row_hi[x] = widen(mn[x0 + x], mx[x0 + x])


def cell_bounds(t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Per T cell: float32 [lo, hi] of the tricubic patch's 64 Bernstein coefficients, widened.

    ``t`` may be in any axis order (its last axis is processed contiguously). Only the cells in
    ``[start, stop)`` along the last axis of each row are computed (default: all); the others
    keep the values already in ``lo`` and ``hi`` (see :func:`methods.casting.bounds.active_ranges`);
    cell c of row (a, b) is stored at ``[a, b, c - base[a, b]]`` (see
    :func:`methods.casting.bounds.run_bounds`).
    """
    return run_bounds(_bounds_kernel, t, start, stop, lo, hi, base)
