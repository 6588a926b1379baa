"""Continuous scalar fields: value and gradient at arbitrary world points.

DESIGN.md: the reference renderer takes a *field*; phantoms supply their analytic field. Here
are S's own interpolants of the built-in schemes (trilinear, Catmull-Rom, Hardy), which the
resamplers' specs declare as their ``field`` (the resampling error compares T's interpolant with
them, :mod:`metrics.resampling_error`; the tracers' specs declare :func:`trilinear_points` and
:func:`catmull_rom_points`, the same interpolants over T at fractional indices). Points and
gradients are world (z, y, x) arrays of shape (N, 3), in the world frame of the volume (S index
times ``Volume.world_scale``).
"""

from __future__ import annotations

from typing import Protocol

import numba as nb
import numpy as np

from isobench.methods.catmull_rom import dweights, weights
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.hardy import gather_stencil
from isobench.methods.resamplers.shared import cell_and_fraction, clampi


class Field(Protocol):
    """A scalar field over world space."""

    def value(self, points: np.ndarray) -> np.ndarray:
        """Field values at points (N, 3) world (z, y, x): shape (N,), float64."""

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Gradient d f / d world (z, y, x) at points (N, 3): shape (N, 3), float64."""

    # optional: ``value_and_gradient(points) -> (values, gradients)``, both in one evaluation
    # (metrics.resampling_error uses it where a field has it)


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


@nb.njit(cache=True, nogil=True, inline="always")
def _multiquadric(n, w, v, u, alpha, sites, ws, r2, out_val, out_grad):
    # the sum and its world gradient at fraction (w, v, u) of a cell with coefficients alpha
    pz = w * ws[0]
    py = v * ws[1]
    px = u * ws[2]
    val = 0.0
    gz = 0.0
    gy = 0.0
    gx = 0.0
    for i in range(64):
        dz = pz - sites[i, 0]
        dy = py - sites[i, 1]
        dx = px - sites[i, 2]
        root = np.sqrt(dz * dz + dy * dy + dx * dx + r2)
        val += alpha[i] * root
        q = alpha[i] / root
        gz += q * dz
        gy += q * dy
        gx += q * dx
    out_val[n] = val
    out_grad[n, 0] = gz
    out_grad[n, 1] = gy
    out_grad[n, 2] = gx


@nb.njit(cache=True, nogil=True)
def _hardy_points(n0, n1, src, pts, ainv, sites, ws, r2, out_val, out_grad):
    """:class:`HardyField` at fractional indices ``pts[n0:n1]``: the cell's 64 clamped stencil
    values, ``alpha = A^-1 f``, then the multiquadric sum and its world gradient."""
    nz, ny, nx = src.shape
    stencil = np.empty(64)
    alpha = np.empty(64)
    for n in range(n0, n1):
        z0, w = cell_and_fraction(pts[n, 0], nz)
        y0, v = cell_and_fraction(pts[n, 1], ny)
        x0, u = cell_and_fraction(pts[n, 2], nx)
        gather_stencil(src, z0, y0, x0, stencil)
        for i in range(64):
            acc = 0.0
            for j in range(64):
                acc += ainv[i, j] * stencil[j]
            alpha[i] = acc
        _multiquadric(n, w, v, u, alpha, sites, ws, r2, out_val, out_grad)


@nb.njit(cache=True, nogil=True)
def _hardy_points_kept(n0, n1, shape, pts, alpha, sites, ws, r2, out_val, out_grad):
    """:func:`_hardy_points` with every cell's coefficients ``alpha`` (z, y, x, 64) given."""
    nz, ny, nx = shape[0], shape[1], shape[2]
    for n in range(n0, n1):
        z0, w = cell_and_fraction(pts[n, 0], nz)
        y0, v = cell_and_fraction(pts[n, 1], ny)
        x0, u = cell_and_fraction(pts[n, 2], nx)
        _multiquadric(n, w, v, u, alpha[z0, y0, x0], sites, ws, r2, out_val, out_grad)


class CatmullRomField:
    """The tricubic Catmull-Rom interpolant of S as a :class:`Field` (clamped borders).

    LaMar, Hamann & Joy (1999), Section 3: the tensor-product Catmull-Rom spline through S's
    values. Points outside S are clamped to its box (the interpolant is extended constantly).
    """

    def __init__(self, volume):
        self.values = volume.values
        self.scale = volume.world_scale

    def value_and_gradient(self, points):
        idx = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3) / self.scale)
        val = np.empty(len(idx))
        grad = np.empty((len(idx), 3))
        run_rows(_catmull_rom_points, len(idx), self.values, idx, val, grad)
        return val, grad / self.scale

    def value(self, points):
        return self.value_and_gradient(points)[0]

    def gradient(self, points):
        return self.value_and_gradient(points)[1]


# -- the point interpolants of the built-in schemes (resampling error, paper Sec. 8) -----------



def _cells(idx: np.ndarray, shape) -> tuple[np.ndarray, np.ndarray]:
    """Per axis, the cell c in [0, n-2] and fraction t in [0, 1] of clamped fractional indices
    (as :func:`methods.resamplers.shared.cell_and_fraction`)."""
    n = np.asarray(shape, np.float64)
    s = np.clip(idx, 0.0, n - 1.0)
    c = np.minimum(np.floor(s), n - 2.0).astype(np.int64)
    return c, s - c


def trilinear_points(values: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trilinear interpolant of ``values`` (z, y, x) at fractional indices ``idx`` (N, 3):
    values (N,) and the gradient d/d index (N, 3). Indices are clamped to the grid (VTK's border
    rule, :mod:`methods.resamplers.shared`). LaMar et al. (1999), Section 4, eq. (3)."""
    idx = np.asarray(idx, np.float64).reshape(-1, 3)
    c, t = _cells(idx, values.shape)
    val = np.zeros(len(idx))
    grad = np.zeros((len(idx), 3))
    for a in (0, 1):
        for b in (0, 1):
            for d in (0, 1):
                f = np.asarray(values[c[:, 0] + a, c[:, 1] + b, c[:, 2] + d], np.float64)
                wz = t[:, 0] if a else 1.0 - t[:, 0]
                wy = t[:, 1] if b else 1.0 - t[:, 1]
                wx = t[:, 2] if d else 1.0 - t[:, 2]
                val += wz * wy * wx * f
                grad[:, 0] += (1.0 if a else -1.0) * wy * wx * f
                grad[:, 1] += (1.0 if b else -1.0) * wz * wx * f
                grad[:, 2] += (1.0 if d else -1.0) * wz * wy * f
    return val, grad


def catmull_rom_points(values: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tensor Catmull-Rom interpolant of ``values`` at fractional indices (N, 3): values and
    gradient d/d index (clamped borders; the kernel of :class:`methods.field.CatmullRomField`).
    ``values`` may be a strided view (T's (k, j, i) view of its ray-major array): the kernel
    reads it in place, where a contiguous copy of T took longer than the points."""
    idx = np.ascontiguousarray(np.asarray(idx, np.float64).reshape(-1, 3))
    val = np.empty(len(idx))
    grad = np.empty((len(idx), 3))
    run_rows(_catmull_rom_points, len(idx), np.asarray(values), idx, val, grad)
    return val, grad


class TrilinearField:
    """S's trilinear interpolant as a :class:`methods.field.Field` (world points)."""

    def __init__(self, volume):
        self.values = volume.values
        self.scale = volume.world_scale

    def value_and_gradient(self, points):
        p = np.asarray(points, np.float64).reshape(-1, 3)
        val, grad = trilinear_points(self.values, p / self.scale)
        return val, grad / self.scale

    def value(self, points):
        return self.value_and_gradient(points)[0]

    def gradient(self, points):
        return self.value_and_gradient(points)[1]


class HardyField:
    """S's Hardy multiquadric interpolant as a :class:`methods.field.Field` (world points).

    Exactly the estimate of :func:`methods.resamplers.hardy.resample_hardy` at any point p of
    S cell c (fraction w): ``f(p) = sum_m alpha_m sqrt(|w ws - p_m|^2 + R^2)`` with the cell's
    coefficients ``alpha = A^-1 f_stencil`` (64 clamped stencil values), and its gradient
    ``sum_m alpha_m (w ws - p_m) / sqrt(...)``. LaMar et al. (1999), Section 4; Hardy (1971).
    Where S's coefficients fit :data:`methods.resamplers.hardy.ALPHA_BYTES` they are the
    resampler's own, kept (:func:`methods.resamplers.hardy.kept_alpha`), so the field at a T
    vertex is T's value there bit for bit; otherwise each point solves its cell's.
    """

    def __init__(self, volume, r2: float | None = None):
        from isobench.methods.resamplers.hardy import default_r2, hardy_inverse, stencil_sites
        self.values = volume.values
        self.scale = np.asarray(volume.world_scale, np.float64)
        ws = tuple(float(x) for x in self.scale)
        self.r2 = default_r2(ws) if r2 is None else float(r2)
        self.ainv = hardy_inverse(ws, self.r2)[0]
        self.sites = stencil_sites(ws)

    def value_and_gradient(self, points):
        from isobench.methods.resamplers.hardy import kept_alpha
        idx = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3) / self.scale)
        val = np.empty(len(idx))
        grad = np.empty((len(idx), 3))
        src = np.ascontiguousarray(self.values)
        sites, scale = np.ascontiguousarray(self.sites), np.ascontiguousarray(self.scale)
        alpha = kept_alpha(src, tuple(float(x) for x in self.scale), self.r2, self.ainv)
        if alpha is None:               # S's coefficients exceed ALPHA_BYTES: per point
            run_rows(_hardy_points, len(idx), src, idx, np.ascontiguousarray(self.ainv),
                     sites, scale, self.r2, val, grad)
        else:
            run_rows(_hardy_points_kept, len(idx), np.array(src.shape), idx, alpha, sites,
                     scale, self.r2, val, grad)
        return val, grad

    def value(self, points):
        return self.value_and_gradient(points)[0]

    def gradient(self, points):
        return self.value_and_gradient(points)[1]
