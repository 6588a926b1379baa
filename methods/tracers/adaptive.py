"""The adaptive-degree tracer: trilinear bricks where trilinear is within TOL of tricubic
Catmull-Rom everywhere in the brick, tricubic elsewhere (issue 13, item 2).

LaMar, Hamann & Joy (1999), Section 8 (future work: low-degree schemes where high degree buys no
smoothness). T's cells are grouped in bricks of ``BRICK``^3 = 8^3 cells; a brick is traced
trilinearly when the *proven* bound of |tricubic - trilinear| over every one of its cells is
strictly below TOL (in data units: TOL times S's data range), tricubically otherwise.

*The bound* (proven, not sampled). On a cell with local coordinates (u, v, w) in [0, 1]^3, the
tricubic Catmull-Rom patch is ``sum_{pqr} B_pqr b_p(u) b_q(v) b_r(w)`` with the cubic Bernstein
polynomials b_0..b_3 and coefficients ``B = (P x P x P) f`` over the 4^3 stencil f, P = M_B^-1
M_C per axis (:mod:`methods.catmull_rom`: rows [f1], [f1 + (f2 - f0)/6], [f2 - (f3 - f1)/6],
[f2] on the taps f0..f3 = k-1 .. k+2). The trilinear patch, degree-elevated to tricubic, has
``E = (Q x Q x Q) f`` with Q's rows [f1], [(2 f1 + f2)/3], [(f1 + 2 f2)/3], [f2] (the linear
segment from f1 to f2 in cubic Bernstein form; Farin, *Curves and Surfaces for CAGD*, degree
elevation). Their difference is the tricubic polynomial with coefficients D = B - E; the
Bernstein basis is non-negative and sums to 1, so ``|tricubic - trilinear| <= max |D_pqr|`` on
the whole cell (the convex-hull property). The brick's bound is the maximum over its cells; a
brick whose cells all lie outside the ranges a ray can walk has bound 0. (In 1-D, D = [0,
-(f0 - 2 f1 + f2)/6, -(f1 - 2 f2 + f3)/6, 0]: the difference is the second differences'.)

The interpolant the caster traces, its proof of watertightness at degree faces and why the
tricubic cell hull keeps skipping exact: :mod:`methods.casting.adaptive` (the kernel template).
The tracer protocol's names below are the tricubic tracer's (stencil k-1 .. k+2, its cell
bounds), which the sparse plan and the background ranges use for both degrees.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.casting.adaptive import KERNEL_TEMPLATE  # noqa: F401 - kernel_for's
from isobench.methods.catmull_rom import (  # noqa: F401 - the tracer protocol's names
    LO,
    N_TAPS,
    dweights,
    segment,
    weights,
)
from isobench.methods.errors import InputError
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import clampi
from isobench.methods.tracers.tricubic import cell_bounds  # noqa: F401 - the hull of both

#: cells per brick edge
BRICK = 8
SIXTH = 1.0 / 6.0
THIRD = 1.0 / 3.0


@nb.njit(cache=True)
def _both(f0, f1, f2, f3):
    """The Catmull-Rom Bernstein coefficients P f and the elevated linear ones Q f of 4 taps
    (float64)."""
    f0 = np.float64(f0)
    f1 = np.float64(f1)
    f2 = np.float64(f2)
    f3 = np.float64(f3)
    return ((f1, f1 + (f2 - f0) * SIXTH, f2 - (f3 - f1) * SIXTH, f2),
            (f1, (2.0 * f1 + f2) * THIRD, (f1 + 2.0 * f2) * THIRD, f2))


@nb.njit(cache=True)
def _column(t, j, i, v0, v1, ap, aq):
    """For the vertex planes k in [v0, v1) of cell column (j, i): ap[4p+q, k-v0] the (j, i)
    coefficient (p, q) of P x P over the 4 x 4 lateral stencil, aq[...] that of Q x Q."""
    nj, ni, nk = t.shape
    rp = np.empty((4, 4))
    rq = np.empty((4, 4))
    for kk in range(v0, v1):
        for a in range(4):
            ja = clampi(j - 1 + a, nj)
            bp, bq = _both(t[ja, clampi(i - 1, ni), kk], t[ja, i, kk], t[ja, i + 1, kk],
                           t[ja, clampi(i + 2, ni), kk])
            for q in range(4):
                rp[a, q] = bp[q]
                rq[a, q] = bq[q]
        for q in range(4):
            bp, _ = _both(rp[0, q], rp[1, q], rp[2, q], rp[3, q])
            _, bq = _both(rq[0, q], rq[1, q], rq[2, q], rq[3, q])
            for p in range(4):
                ap[4 * p + q, kk - v0] = bp[p]
                aq[4 * p + q, kk - v0] = bq[p]


@nb.njit(cache=True, nogil=True)
def _brick_kernel(b0, b1, t, cstart, cstop, bound, count, cells, keep):
    # Brick rows [b0, b1) along j: per cell of the walkable ranges, max |D| (module doc) into
    # cells[j, i, k] (with keep) and the brick maxima into bound; count holds
    # the walkable cells per brick. Jobs own whole brick rows, so no two write one brick.
    nj, ni, nk = t.shape
    ap = np.empty((16, nk))
    aq = np.empty((16, nk))
    for bj in range(b0, b1):
        for j in range(bj * BRICK, min(bj * BRICK + BRICK, nj - 1)):
            for i in range(ni - 1):
                k0 = cstart[j, i]
                k1 = cstop[j, i]
                if k1 <= k0:
                    continue
                v0 = max(k0 - 1, 0)
                v1 = min(k1 + 2, nk)
                _column(t, j, i, v0, v1, ap, aq)
                bi = i // BRICK
                for k in range(k0, k1):
                    km = max(k - 1, 0) - v0
                    kc = k - v0
                    kp = k + 1 - v0
                    kq = min(k + 2, nk - 1) - v0
                    d = 0.0
                    for m in range(16):
                        bp, _ = _both(ap[m, km], ap[m, kc], ap[m, kp], ap[m, kq])
                        _, bq = _both(aq[m, km], aq[m, kc], aq[m, kp], aq[m, kq])
                        for r in range(4):
                            d = max(d, abs(bp[r] - bq[r]))
                    if keep:
                        cells[j, i, k] = d
                    bk = k // BRICK
                    bound[bj, bi, bk] = max(bound[bj, bi, bk], d)
                    count[bj, bi, bk] += 1


def brick_shape(t_shape) -> tuple[int, int, int]:
    """The brick grid of a ray-major T of shape (nj, ni, nk): ceil((n - 1) / BRICK) per axis."""
    return tuple(-(-(n - 1) // BRICK) for n in t_shape)


def brick_bounds(t: np.ndarray, cstart=None, stop=None, keep_cells: bool = False):
    """Per brick of the ray-major T ``t`` (j, i, k): the bound of |tricubic - trilinear| over its
    cells in ``[cstart, stop)`` of each row (default all; module doc), and the number of those
    cells; with ``keep_cells`` also every cell's own bound (T's cell shape; NaN elsewhere).
    Returns ``(bound, count, cells)``."""
    t = np.ascontiguousarray(t)
    cell_shape = tuple(n - 1 for n in t.shape)
    if cstart is None:
        cstart = np.zeros(cell_shape[:2], np.int64)
        stop = np.full(cell_shape[:2], cell_shape[2], np.int64)
    shape = brick_shape(t.shape)
    bound = np.zeros(shape)
    count = np.zeros(shape, np.int64)
    cells = np.full(cell_shape if keep_cells else (1, 1, 1), np.nan)
    run_rows(_brick_kernel, shape[0], t, cstart, stop, bound, count, cells, keep_cells,
             chunk=1)
    return bound, count, cells


def degree_map(bound: np.ndarray, tol_abs: float) -> np.ndarray:
    """The brick degrees the caster reads: 1 (trilinear) where ``bound < tol_abs``, else 0."""
    return (bound < tol_abs).astype(np.uint8)


def kernel_args(t: np.ndarray, resampled, cstart, cstop, tol: float):
    """The adaptive caster's extra argument (the brick degrees, :func:`degree_map`) for T
    ``t`` (ray-major) of ``resampled`` at tolerance ``tol`` (a fraction of S's data range),
    and the statistics: ``cells_trilinear`` / ``cells_tricubic`` (walkable cells of each
    degree), ``bricks_trilinear`` / ``bricks_tricubic`` (bricks with walkable cells),
    ``adaptive_tol_abs`` (TOL in data units). Returns ``((deg,), stats)``."""
    value_range = getattr(resampled, "value_range", None)
    if value_range is None:
        raise InputError("tracer 'adaptive': T carries no data range of S to scale TOL by")
    tol_abs = float(tol) * float(value_range[1] - value_range[0])
    bound, count, _ = brick_bounds(t, cstart, cstop)
    deg = degree_map(bound, tol_abs)
    low = deg == 1
    used = count > 0
    stats = {"cells_trilinear": int(count[low].sum()), "cells_tricubic": int(count[~low].sum()),
             "bricks_trilinear": int((low & used).sum()),
             "bricks_tricubic": int((~low & used).sum()), "adaptive_tol_abs": tol_abs}
    return (deg,), stats
