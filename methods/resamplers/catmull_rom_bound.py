"""The S-side bound of the Catmull-Rom resampler: each S cell's Bernstein hull, in float32.

The resampler's value at a point of S cell c is c's tricubic Catmull-Rom patch, which lies in
the hull of its 64 Bernstein-Bezier coefficients (LaMar, Hamann & Joy 1999, Section 3: the
tensor product of ``M_B^-1 M_C`` per axis; the tricubic tracer bounds T's cells the same way,
:func:`methods.tracers.tricubic.cell_bounds`). The sparse plan
(:mod:`methods.casting.sparse`) needs that hull for every cell of S, so here it is computed
in float32, eight lanes a vector where float64 has four, and widened by a proven bound on the
rounding: a coefficient is three nested steps ``e1 + (e2 - e0) / 6`` of the stencil values,
whose magnitudes stay within ``(4/3)^3 V`` (V = max |S|), so each float32 coefficient is
within ``11 u V`` of the exact one (u = 2^-24: about ``2 u V`` per step, grown by 4/3 per
step after it); the hull is widened by ``ROUNDING u V``, three times that. Border indices are
clamped, as the resampler clamps them.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods import per_volume
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import clampi

#: the widening, in units of u max |S| (module docstring: the rounding is below 11)
ROUNDING = 32.0
_SIXTH = np.float32(1.0 / 6.0)


@nb.njit(cache=True, nogil=True, inline="always")
def _fold_hull(em, s_mn, s_mx, d_mn, d_mx, n):
    # d = the extremes of s and of the hull of each cell's segment x through em[x-1 .. x+2]
    # (interior cells 1 .. n-3 of n vertices; d is not s, so that LLVM vectorises)
    for x in range(1, n - 2):
        u0 = em[x - 1]
        u1 = em[x]
        u2 = em[x + 1]
        u3 = em[x + 2]
        b1 = u1 + (u2 - u0) * _SIXTH
        b2 = u2 - (u3 - u1) * _SIXTH
        lo = min(min(u1, u2), min(b1, b2))
        hi = max(max(u1, u2), max(b1, b2))
        a = s_mn[x]
        d_mn[x] = a if a < lo else lo
        a = s_mx[x]
        d_mx[x] = a if a > hi else hi


@nb.njit(cache=True, nogil=True, inline="always")
def _hull_group(e, m0, out_mn, out_mx, t_mn, t_mx, nc):
    # the extremes over the Bernstein rows e[m0], e[m0 + 4], e[m0 + 8], e[m0 + 12] (one y
    # index q = m0, every z index) of each cell's x hull: the interior by four folds ending
    # in out, the end cells with their outer neighbours clamped
    for x in range(nc):
        out_mn[x] = np.inf
        out_mx[x] = -np.inf
    _fold_hull(e[m0], out_mn, out_mx, t_mn, t_mx, nc)
    _fold_hull(e[m0 + 4], t_mn, t_mx, out_mn, out_mx, nc)
    _fold_hull(e[m0 + 8], out_mn, out_mx, t_mn, t_mx, nc)
    _fold_hull(e[m0 + 12], t_mn, t_mx, out_mn, out_mx, nc)
    for x in (0, nc - 2):
        c_lo = np.float32(np.inf)
        c_hi = np.float32(-np.inf)
        for m in range(m0, 16, 4):
            em = e[m]
            u0 = em[max(x - 1, 0)]
            u1 = em[x]
            u2 = em[x + 1]
            u3 = em[min(x + 2, nc - 1)]
            b1 = u1 + (u2 - u0) * _SIXTH
            b2 = u2 - (u3 - u1) * _SIXTH
            c_lo = min(c_lo, min(min(u1, u2), min(b1, b2)))
            c_hi = max(c_hi, max(max(u1, u2), max(b1, b2)))
        out_mn[x] = c_lo
        out_mx[x] = c_hi


@nb.njit(cache=True, nogil=True)
def _hull_rows(a0, a1, v, margin, lo, hi):
    # cells (a, b, 0 .. nc-2) of S (z, y, x) for a in [a0, a1): the Bernstein coefficients
    # along z and y per vertex of the row (e[4 p + q], p along z, q along y), then the hull
    # along x per cell, in four groups of one q each. A row's q = 3 coefficients are the
    # next row's q = 0 (both the y row b + 1's samples, converted along z alike), so that
    # group's extremes carry to the next row instead of being computed again
    na, nb_, nc = v.shape
    g = np.empty((4, 4, nc), np.float32)
    e = np.empty((16, nc), np.float32)
    # each group's extremes in arrays of their own (so that LLVM knows they do not overlap
    # and vectorises the folds), and a scratch pair
    mn0, mx0 = np.empty(nc, np.float32), np.empty(nc, np.float32)
    mn1, mx1 = np.empty(nc, np.float32), np.empty(nc, np.float32)
    mn2, mx2 = np.empty(nc, np.float32), np.empty(nc, np.float32)
    mn3, mx3 = np.empty(nc, np.float32), np.empty(nc, np.float32)
    t_mn, t_mx = np.empty(nc, np.float32), np.empty(nc, np.float32)
    for a in range(a0, a1):
        carried = False
        for b in range(nb_ - 1):
            q_from = 1 if carried else 0
            for p in range(4):
                ap = clampi(a - 1 + p, na)
                r0 = v[ap, clampi(b - 1, nb_)]
                r1 = v[ap, b]
                r2 = v[ap, b + 1]
                r3 = v[ap, clampi(b + 2, nb_)]
                for x in range(nc):
                    g[p, 0, x] = r1[x]
                    g[p, 1, x] = r1[x] + (r2[x] - r0[x]) * _SIXTH
                    g[p, 2, x] = r2[x] - (r3[x] - r1[x]) * _SIXTH
                    g[p, 3, x] = r2[x]
            for q in range(q_from, 4):
                for x in range(nc):
                    e[q, x] = g[1, q, x]
                    e[4 + q, x] = g[1, q, x] + (g[2, q, x] - g[0, q, x]) * _SIXTH
                    e[8 + q, x] = g[2, q, x] - (g[3, q, x] - g[1, q, x]) * _SIXTH
                    e[12 + q, x] = g[2, q, x]
            if carried:                          # the last row's q = 3 group is this q = 0
                mn0, mn3 = mn3, mn0
                mx0, mx3 = mx3, mx0
            else:
                _hull_group(e, 0, mn0, mx0, t_mn, t_mx, nc)
            _hull_group(e, 1, mn1, mx1, t_mn, t_mx, nc)
            _hull_group(e, 2, mn2, mx2, t_mn, t_mx, nc)
            _hull_group(e, 3, mn3, mx3, t_mn, t_mx, nc)
            carried = True
            out_lo = lo[a, b]
            out_hi = hi[a, b]
            for x in range(nc - 1):
                mn = min(min(mn0[x], mn1[x]), min(mn2[x], mn3[x]))
                mx = max(max(mx0[x], mx1[x]), max(mx2[x], mx3[x]))
                out_lo[x] = np.float32(np.float64(mn) - margin)
                out_hi[x] = np.float32(np.float64(mx) + margin)


def cell_bounds(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per S cell, float32 ``(lo, hi)`` holding every value of its Catmull-Rom patch: the hull
    of its 64 Bernstein coefficients computed in float32 and widened by ``ROUNDING u max|S|``
    (module docstring). The :attr:`~methods.registry.ResamplerSpec.s_bound` of
    ``catmull-rom``."""
    v = np.ascontiguousarray(values, np.float32)
    if min(v.shape) < 2:
        raise ValueError(f"S of shape {v.shape}: expected at least 2 samples per axis")
    lo_s, hi_s = per_volume.value_range(v)          # kept: the frame has read S's range
    scale = max(abs(lo_s), abs(hi_s))
    # the float32 of (value -+ margin) moves it by half an ulp of the value at most, within
    # the margin's slack (the rounding bound is a third of it)
    margin = ROUNDING * 2.0**-24 * scale
    shape = tuple(n - 1 for n in v.shape)
    lo = np.empty(shape, np.float32)
    hi = np.empty(shape, np.float32)
    run_rows(_hull_rows, shape[0], v, margin, lo, hi)
    return lo, hi
