"""Tricubic Catmull-Rom resampling: the 64-point tensor stencil of the S cell containing p.

LaMar, Hamann & Joy (1999), Section 4: ``f(p) = sum_{i,j,k=0..3} f_{x0+i-1, y0+j-1, z0+k-1} C_i(u)
C_j(v) C_k(w)`` with the Catmull-Rom blending functions C_i of Section 3 (see
:mod:`methods.catmull_rom`). Border indices are clamped (VTK's vtkImageInterpolator cubic mode with
the default clamp border mode computes the same values): the kernel reads S padded by one edge
sample per side, so every stencil is 16 contiguous rows of 4 and the sum is
:func:`methods.resamplers.stencil.tensor_stencil` (one vector load per row), in the kernel shared
with trilinear, :func:`methods.resamplers.shared.resample_rows`.
"""

from __future__ import annotations

import numpy as np

from isobench.methods import per_volume
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import (
    band_shape,
    clamp_reach,
    edge_padded,
    logical,
    prepare,
    resample_rows,
    vertex_ranges,
)


def resample_catmull_rom(values, t_to_s, shape, background=None, dtype=np.float32,
                         world_scale=None, ranges=None, row0=0, rows=None):
    """Resample S at the vertices of T with the tricubic Catmull-Rom spline (module docstring).

    Same signature as :func:`methods.resamplers.trilinear.resample_trilinear`.
    """
    src, a, bg, out = prepare(values, t_to_s, band_shape(shape, row0, rows), background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    padded = per_volume.derived("catmull-rom padded", src, lambda: edge_padded(src, 1))
    run_rows(resample_rows, out.shape[0], padded, 1, True, a, bg,
             clamp_reach(a), kstart, kstop, out, row0)
    return logical(out)
