"""Trilinear resampling: the 8 vertices of the S cell containing p.

LaMar, Hamann & Joy (1999), Section 4, eq. (3) and the formula after it: ``f(p) = sum_{i,j,k in
{0,1}} f_{x0+i, y0+j, z0+k} L_i(u) L_j(v) L_k(w)`` with ``L_0(t) = 1 - t``, ``L_1(t) = t`` and (u,
v, w) p's local parameters in its S cell, the sum :func:`methods.resamplers.stencil.tensor_stencil`
(one vector load per pair of x-neighbours) in the kernel shared with Catmull-Rom,
:func:`methods.resamplers.shared.resample_rows`.
"""

from __future__ import annotations

import numpy as np

from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import (
    band_shape,
    clamp_reach,
    logical,
    prepare,
    resample_rows,
    vertex_ranges,
)


def resample_trilinear(values, t_to_s, shape, background=None, dtype=np.float32,
                       world_scale=None, ranges=None, row0=0, rows=None):
    """Resample S at the vertices of T by trilinear interpolation (see module docstring).

    ``values`` is S (z, y, x); ``t_to_s`` the 4x4 affine from T index to S index; ``shape`` T's
    shape. Returns T's values as ``dtype``. ``world_scale`` is accepted for a uniform signature.
    With ``rows``, only T's rows ``row0 .. row0 + rows - 1`` along j (a band of lazy T,
    :mod:`methods.casting.lazy`): the result has that band's shape, its values T's there.
    """
    src, a, bg, out = prepare(values, t_to_s, band_shape(shape, row0, rows), background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    run_rows(resample_rows, out.shape[0], src, 0, False, a, bg, clamp_reach(a), kstart, kstop,
             out, row0)
    return logical(out)
