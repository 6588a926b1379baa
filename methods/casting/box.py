"""The k interval of an axis-aligned ray inside S's box (:mod:`methods.casting.caster`,
"Clipping"), shared by the caster kernels (the generated ones import it)."""

from __future__ import annotations

import numba as nb
import numpy as np

#: S index units by which a ray parallel to a face may lie outside the box and still count
BOX_EPS = 1e-6


@nb.njit(cache=True)
def box_interval(a, s_shape, jf, fi):
    """The k interval ``(k_in, k_out)`` of the ray at fractional T position ``(jf, fi)``
    inside S's box [0, n-1]^3 (``a``: T index -> S index, ``s_shape``: S's shape), and the S
    axis of the face it enters through (-1 if it starts inside, i.e. at T's first plane); an
    empty interval ``(1, 0)`` for a ray parallel to a face outside the box."""
    k_in = -np.inf
    k_out = np.inf
    axis = -1
    for d in range(3):
        base = a[d, 1] * jf + a[d, 2] * fi + a[d, 3]
        slope = a[d, 0]
        hi = s_shape[d] - 1.0
        if slope == 0.0:
            if base < -BOX_EPS or base > hi + BOX_EPS:
                return 1.0, 0.0, -1
            continue
        k0 = (0.0 - base) / slope
        k1 = (hi - base) / slope
        if k0 > k1:
            k0, k1 = k1, k0
        if k0 > k_in:
            k_in = k0
            axis = d
        k_out = min(k_out, k1)
    return k_in, k_out, axis


@nb.njit(cache=True, inline="always")
def record_cap(r, c, k_in, face, m, mask, kpos, grad):
    """Record pixel (r, c)'s hit at its cap: at ``k_in`` on the face of S axis ``face`` (-1:
    T's first plane), with the face's normal in T index axes (``m``: camera_to_world) or T's k
    axis."""
    mask[r, c] = True
    kpos[r, c] = k_in
    if face < 0:
        grad[r, c, 0] = 1.0     # entering through T's first plane
    else:
        grad[r, c, 0] = m[face, 0]
        grad[r, c, 1] = m[face, 1]
        grad[r, c, 2] = m[face, 2]
