"""Continuous scalar fields: value and gradient at arbitrary world points.

DESIGN.md: the reference renderer takes a *field*; phantoms supply their analytic field, real
data the Catmull-Rom interpolant of S. Points and gradients are world (z, y, x) arrays of shape
(N, 3), in the world frame of the volume (S index times ``Volume.world_scale``).
"""

from __future__ import annotations

from typing import Protocol

import numba as nb
import numpy as np

from isobench.methods.catmull_rom import dweights, weights
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import cell_and_fraction, clampi


class Field(Protocol):
    """A scalar field over world space."""

    def value(self, points: np.ndarray) -> np.ndarray:
        """Field values at points (N, 3) world (z, y, x): shape (N,), float64."""

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Gradient d f / d world (z, y, x) at points (N, 3): shape (N, 3), float64."""


@nb.njit(cache=True, nogil=True)
def _catmull_rom_points(n0, n1, src, pts, out_val, out_grad):
    nz, ny, nx = src.shape
    for n in range(n0, n1):
        wz = np.empty(4)
        wy = np.empty(4)
        wx = np.empty(4)
        dz = np.empty(4)
        dy = np.empty(4)
        dx = np.empty(4)
        z0, w = cell_and_fraction(pts[n, 0], nz)
        y0, v = cell_and_fraction(pts[n, 1], ny)
        x0, u = cell_and_fraction(pts[n, 2], nx)
        weights(w, wz)
        weights(v, wy)
        weights(u, wx)
        dweights(w, dz)
        dweights(v, dy)
        dweights(u, dx)
        val = 0.0
        gz = 0.0
        gy = 0.0
        gx = 0.0
        for p in range(4):
            zp = clampi(z0 - 1 + p, nz)
            for q in range(4):
                yq = clampi(y0 - 1 + q, ny)
                sx = 0.0
                sdx = 0.0
                for r in range(4):
                    f = src[zp, yq, clampi(x0 - 1 + r, nx)]
                    sx += wx[r] * f
                    sdx += dx[r] * f
                val += wz[p] * wy[q] * sx
                gz += dz[p] * wy[q] * sx
                gy += wz[p] * dy[q] * sx
                gx += wz[p] * wy[q] * sdx
        out_val[n] = val
        out_grad[n, 0] = gz
        out_grad[n, 1] = gy
        out_grad[n, 2] = gx


class CatmullRomField:
    """The tricubic Catmull-Rom interpolant of S as a :class:`Field` (clamped borders).

    LaMar, Hamann & Joy (1999), Section 3: the tensor-product Catmull-Rom spline through S's
    values. Points outside S are clamped to its box (the interpolant is extended constantly).
    """

    def __init__(self, volume):
        self.values = volume.values
        self.scale = volume.world_scale

    def _eval(self, points):
        idx = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3) / self.scale)
        val = np.empty(len(idx))
        grad = np.empty((len(idx), 3))
        run_rows(_catmull_rom_points, len(idx), self.values, idx, val, grad)
        return val, grad / self.scale

    def value(self, points):
        return self._eval(points)[0]

    def gradient(self, points):
        return self._eval(points)[1]
