"""Trilinear resampling: the 8 vertices of the S cell containing p.

LaMar, Hamann & Joy (1999), Section 4, eq. (3) and the formula after it:
``f(p) = sum_{i,j,k in {0,1}} f_{x0+i, y0+j, z0+k} L_i(u) L_j(v) L_k(w)`` with
``L_0(t) = 1 - t``, ``L_1(t) = t`` and (u, v, w) p's local parameters in its S cell, the sum
:func:`methods.stencil.tensor_stencil` (one vector load per pair of x-neighbours).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .parallel import run_rows
from .resampling import ROW_CHUNK, clamp_reach, logical, prepare, row_cells, vertex_ranges
from .stencil import tensor_stencil


@nb.njit(cache=True, nogil=True)
def _trilinear_kernel(j0, j1, src, a, bg, reach, kstart, kstop, out):
    nz, ny, nx = src.shape
    dims = np.array([nz, ny, nx])
    flat = src.ravel()
    sy_ = nx
    sz_ = ny * nx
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
    for j in range(j0, j1):
        for i in range(ni):
            for r in range(3):
                b[r] = a[r, 1] * j + a[r, 2] * i + a[r, 3]
            for k0 in range(kstart[j, i], kstop[j, i], ROW_CHUNK):
                n = min(ROW_CHUNK, kstop[j, i] - k0)
                row_cells(b, d, k0, n, dims, reach, sz_, sy_, off, tz, ty, tx, inside)
                for m in range(n):
                    if inside[m]:
                        w, v, u = tz[m], ty[m], tx[m]
                        out[j, i, k0 + m] = tensor_stencil(flat, off[m], sy_, sz_, (1.0 - w, w),
                                                           (1.0 - v, v), (1.0 - u, u))
                    else:
                        out[j, i, k0 + m] = bg


def resample_trilinear(values, t_to_s, shape, background=None, dtype=np.float32,
                       world_scale=None, ranges=None):
    """Resample S at the vertices of T by trilinear interpolation (see module docstring).

    ``values`` is S (z, y, x); ``t_to_s`` the 4x4 affine from T index to S index; ``shape`` T's
    shape. Returns T's values as ``dtype``. ``world_scale`` is accepted for a uniform signature.
    """
    src, a, bg, out = prepare(values, t_to_s, shape, background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    run_rows(_trilinear_kernel, out.shape[0], src, a, bg, clamp_reach(a), kstart, kstop, out)
    return logical(out)
