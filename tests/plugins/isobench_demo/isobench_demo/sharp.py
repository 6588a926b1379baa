"""The ``sharp-trilinear`` resampler: trilinear weights of sharpened local coordinates.

For a point p with local parameters (u, v, w) in its S cell (methods.resamplers.shared's border
rules: clamped inside S's box and within its reach, the background beyond), the value is

    f(p) = sum_{a, b, c in {0, 1}} S[z0 + c, y0 + b, x0 + a] L_a(s(u)) L_b(s(v)) L_c(s(w)),
    s(t) = t^p / (t^p + (1 - t)^p),   L_0(t) = 1 - t,  L_1(t) = t,

with p the parameter ``sharpness`` (p = 1: trilinear; p -> infinity: nearest neighbour). As
s(t) lies in [0, 1], the eight weights are non-negative and sum to 1: f(p) lies between the
cell's smallest and largest value, the S-side bound the spec declares (the trilinear tracer's
``cell_bounds``, the min / max of the cell's 8 values, widened).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import (
    ROW_CHUNK,
    clamp_reach,
    logical,
    prepare,
    row_cells,
    vertex_ranges,
)


@nb.njit(cache=True)
def sharpen(t, p):
    """s(t) = t^p / (t^p + (1-t)^p), in [0, 1] for t in [0, 1]."""
    a = t ** p
    return a / (a + (1.0 - t) ** p)


@nb.njit(cache=True, nogil=True)
def _rows(j0, j1, src, a, bg, reach, p, kstart, kstop, out):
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
                    if not inside[m]:
                        out[j, i, k0 + m] = bg
                        continue
                    w = sharpen(tz[m], p)
                    v = sharpen(ty[m], p)
                    u = sharpen(tx[m], p)
                    acc = 0.0
                    for c in range(2):
                        wc = w if c else 1.0 - w
                        for bb in range(2):
                            wb = v if bb else 1.0 - v
                            base = off[m] + c * sz_ + bb * sy_
                            acc += wc * wb * ((1.0 - u) * flat[base] + u * flat[base + 1])
                    out[j, i, k0 + m] = acc


def resample_sharp_trilinear(values, t_to_s, shape, background=None, dtype=np.float32,
                             world_scale=None, ranges=None, sharpness=2.0):
    """Resample S at the vertices of T (module docstring); ``sharpness`` is p."""
    src, a, bg, out = prepare(values, t_to_s, shape, background, dtype)
    src = np.ascontiguousarray(src, np.float64)
    kstart, kstop = vertex_ranges(out, ranges)
    run_rows(_rows, out.shape[0], src, a, bg, clamp_reach(a), float(sharpness), kstart, kstop,
             out)
    return logical(out)
