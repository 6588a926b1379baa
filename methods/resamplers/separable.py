"""Separable tensor-product resampling with any 1-D kernel of n taps (Lanczos-3, B-spline).

A separable resampler estimates ``f(p) = sum_{p,q,r < n} wz_p(w) wy_q(v) wx_r(u)
a[z0+LO+p, y0+LO+q, x0+LO+r]`` over the n^3 stencil of the S cell (z0, y0, x0) holding p (local
fractions w, v, u), with ``a`` S's values (Lanczos) or S's spline coefficients (B-spline) and
one 1-D weight function ``weights(t, out)`` per method (LaMar, Hamann & Joy 1999, Section 4,
generalised from the 4-tap Catmull-Rom sum). Borders follow :mod:`methods.resamplers.shared`:
``a`` comes padded by ``-LO`` samples per side (the caller chooses the padding: edge samples
for clamped values, mirrored ones for spline coefficients), positions are clamped to S's box and
vertices beyond the clamp reach get the background.

:func:`separable_rows` is the numba kernel over T's ray-major rows (the weight function is a
numba first-class function argument of it, bound in each method's own numba ``rows`` function,
so each method compiles its own specialisation);
:func:`separable_points` the same sum and its gradient at arbitrary points in numpy (a method's
``field``, the resampling error's "vs scheme").
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.resamplers.shared import ROW_CHUNK, clamp_reach, row_cells

POINT_CHUNK = 4096


@nb.njit(nogil=True)
def separable_rows(j0, j1, src, pad, taps, weights, a, bg, reach, kstart, kstop, out,
                   row0=0):
    """T rows j0..j1-1 (ray-major ``out``), vertices ``[kstart, kstop)`` of each row.

    ``src``: the coefficient array padded by ``pad`` = -LO samples per side, so that the stencil
    of S cell c starts at ``src``'s index c; ``weights(t, w)`` fills the ``taps`` weights.
    ``out``'s row j is T's row ``j + row0`` (:func:`methods.resamplers.shared.resample_rows`).
    """
    pz, py, px = src.shape
    dims = np.array([pz - 2 * pad, py - 2 * pad, px - 2 * pad])
    flat = src.ravel()
    sy_ = px
    sz_ = py * px
    nj, ni, nk = out.shape
    d = np.empty(3)
    b = np.empty(3)
    for r in range(3):
        d[r] = a[r, 0]
    off = np.empty(ROW_CHUNK, np.int64)
    tz = np.empty(ROW_CHUNK)
    ty = np.empty(ROW_CHUNK)
    tx = np.empty(ROW_CHUNK)
    inside = np.empty(ROW_CHUNK, np.bool_)
    wz = np.empty(taps)
    wy = np.empty(taps)
    wx = np.empty(taps)
    for j in range(j0, j1):
        for i in range(ni):
            for r in range(3):
                b[r] = a[r, 1] * (j + row0) + a[r, 2] * i + a[r, 3]
            for k0 in range(kstart[j, i], kstop[j, i], ROW_CHUNK):
                n = min(ROW_CHUNK, kstop[j, i] - k0)
                row_cells(b, d, k0, n, dims, reach, sz_, sy_, off, tz, ty, tx, inside)
                for m in range(n):
                    if not inside[m]:
                        out[j, i, k0 + m] = bg
                        continue
                    weights(tz[m], wz)
                    weights(ty[m], wy)
                    weights(tx[m], wx)
                    acc = 0.0
                    for p in range(taps):
                        plane = off[m] + p * sz_
                        for q in range(taps):
                            row = plane + q * sy_
                            s = 0.0
                            for r in range(taps):
                                s += wx[r] * flat[row + r]
                            acc += wz[p] * wy[q] * s
                    out[j, i, k0 + m] = acc


def resample_separable(rows, src_padded, a, bg, out, kstart, kstop, row0=0):
    """Run a method's ``rows`` kernel over all of T's rows (in parallel, :func:`run_rows`).

    ``rows(j0, j1, src, a, bg, reach, kstart, kstop, out, row0)`` is the method's own numba function
    calling :func:`separable_rows` with its padding, taps and weight function: the weight
    function is then a compile-time constant of ``rows``. Neither is cached on disk: numba
    cannot cache a function that holds a function pointer (a dispatcher passed from Python as
    an argument would even add a new cache entry in every process), so each process compiles
    them once, about 1-2 s per method here.
    """
    from isobench.methods.parallel import run_rows
    run_rows(rows, out.shape[0], np.ascontiguousarray(src_padded), a, bg, clamp_reach(a),
             kstart, kstop, out, row0)


def separable_points(src_padded, pad, idx, weights_np):
    """The separable sum and its gradient d/d index at fractional S indices ``idx`` (N, 3).

    ``src_padded``: as for :func:`separable_rows`; ``weights_np(t) -> (w, dw)``, arrays (N, n)
    of the weights and their derivatives at fractions t (N,). Indices are clamped to S's box
    (the clamped extension; the gradient there is that of the clamped point).
    """
    idx = np.asarray(idx, np.float64).reshape(-1, 3)
    shape = np.asarray(src_padded.shape) - 2 * pad
    s = np.clip(idx, 0.0, shape - 1.0)
    cell = np.minimum(np.floor(s), shape - 2.0).astype(np.int64)
    frac = s - cell
    val = np.empty(len(idx))
    grad = np.empty((len(idx), 3))
    for a0 in range(0, len(idx), POINT_CHUNK):
        sl = slice(a0, a0 + POINT_CHUNK)
        val[sl], grad[sl] = _points_chunk(src_padded, cell[sl], frac[sl], weights_np)
    return val, grad


def _points_chunk(src, cell, frac, weights_np):
    (wz, dz), (wy, dy), (wx, dx) = (weights_np(frac[:, axis]) for axis in range(3))
    n = wz.shape[1]
    o = np.arange(n)
    iz = cell[:, 0, None, None, None] + o[None, :, None, None]
    iy = cell[:, 1, None, None, None] + o[None, None, :, None]
    ix = cell[:, 2, None, None, None] + o[None, None, None, :]
    f = np.asarray(src[iz, iy, ix], np.float64)                       # (N, n, n, n)
    val = np.einsum("np,nq,nr,npqr->n", wz, wy, wx, f)
    grad = np.stack([np.einsum("np,nq,nr,npqr->n", dz, wy, wx, f),
                     np.einsum("np,nq,nr,npqr->n", wz, dy, wx, f),
                     np.einsum("np,nq,nr,npqr->n", wz, wy, dx, f)], axis=1)
    return val, grad


class SeparableField:
    """A separable interpolant over S as a :class:`methods.field.Field` (world points):
    :func:`separable_points` of ``padded`` (pad ``pad``) with ``weights_np``."""

    def __init__(self, padded, pad, weights_np, world_scale):
        self.padded = padded
        self.pad = pad
        self.weights_np = weights_np
        self.scale = np.asarray(world_scale, np.float64)

    def value_and_gradient(self, points):
        p = np.asarray(points, np.float64).reshape(-1, 3)
        val, grad = separable_points(self.padded, self.pad, p / self.scale, self.weights_np)
        return val, grad / self.scale

    def value(self, points):
        return self.value_and_gradient(points)[0]

    def gradient(self, points):
        return self.value_and_gradient(points)[1]


def window_extrema(c: np.ndarray, taps: int) -> tuple[np.ndarray, np.ndarray]:
    """Per S cell, the min and max of the ``taps``^3 stencil of the padded array ``c`` (the
    window starting at the cell's index), as float64 arrays of S's cell shape."""
    lo = hi = np.asarray(c, np.float64)
    for axis in range(3):
        m = lo.shape[axis] - taps + 1
        take = [slice(None)] * 3

        def shifted(x, s, take=take, axis=axis, m=m):
            take[axis] = slice(s, s + m)
            return x[tuple(take)]
        lo = np.minimum.reduce([shifted(lo, s) for s in range(taps)])
        hi = np.maximum.reduce([shifted(hi, s) for s in range(taps)])
    return lo, hi


def outward_float32(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi]`` as float32 arrays that contain the float64 interval (rounded outward)."""
    lo32 = lo.astype(np.float32)
    hi32 = hi.astype(np.float32)
    lo32 = np.where(lo32 > lo, np.nextafter(lo32, np.float32(-np.inf)), lo32)
    hi32 = np.where(hi32 < hi, np.nextafter(hi32, np.float32(np.inf)), hi32)
    return lo32.astype(np.float32), hi32.astype(np.float32)
