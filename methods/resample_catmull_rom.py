"""Tricubic Catmull-Rom resampling: the 64-point tensor stencil of the S cell containing p.

LaMar, Hamann & Joy (1999), Section 4: ``f(p) = sum_{i,j,k=0..3} f_{x0+i-1, y0+j-1, z0+k-1}
C_i(u) C_j(v) C_k(w)`` with the Catmull-Rom blending functions C_i of Section 3 (see
:mod:`methods.catmull_rom`). Border indices are clamped (VTK's vtkImageInterpolator cubic mode
with the default clamp border mode computes the same values): the kernel reads S padded by
one edge sample per side, so every stencil is 16 contiguous rows of 4 and the sum is
:func:`methods.stencil.tensor_stencil` (one vector load per row).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .parallel import run_rows
from .resampling import ROW_CHUNK, clamp_reach, logical, prepare, row_cells, vertex_ranges
from .stencil import tensor_stencil


@nb.njit(cache=True)
def _weights4(t):
    """The four Catmull-Rom blending functions at t, as scalars (kept in registers)."""
    t2 = t * t
    t3 = t2 * t
    return (0.5 * (-t + 2.0 * t2 - t3), 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
            0.5 * (t + 4.0 * t2 - 3.0 * t3), 0.5 * (-t2 + t3))


@nb.njit(cache=True, nogil=True)
def _catmull_rom_kernel(j0, j1, padded, a, bg, reach, kstart, kstop, out):
    pz, py, px = padded.shape
    dims = np.array([pz - 2, py - 2, px - 2])
    flat = padded.ravel()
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
    for j in range(j0, j1):
        for i in range(ni):
            for r in range(3):
                b[r] = a[r, 1] * j + a[r, 2] * i + a[r, 3]
            for k0 in range(kstart[j, i], kstop[j, i], ROW_CHUNK):
                n = min(ROW_CHUNK, kstop[j, i] - k0)
                # stencil c-1..c+2 of S is c..c+3 of the padded array: offsets of cell c
                row_cells(b, d, k0, n, dims, reach, sz_, sy_, off, tz, ty, tx, inside)
                for m in range(n):
                    if inside[m]:
                        out[j, i, k0 + m] = tensor_stencil(
                            flat, off[m], sy_, sz_, _weights4(tz[m]), _weights4(ty[m]),
                            _weights4(tx[m]))
                    else:
                        out[j, i, k0 + m] = bg


def resample_catmull_rom(values, t_to_s, shape, background=None, dtype=np.float32,
                         world_scale=None, ranges=None):
    """Resample S at the vertices of T with the tricubic Catmull-Rom spline (module docstring).

    Same signature as :func:`methods.resample_trilinear.resample_trilinear`.
    """
    src, a, bg, out = prepare(values, t_to_s, shape, background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    padded = np.pad(src, 1, mode="edge")
    run_rows(_catmull_rom_kernel, out.shape[0], padded, a, bg, clamp_reach(a), kstart,
             kstop, out)
    return logical(out)
