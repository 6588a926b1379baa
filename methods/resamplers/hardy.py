"""Hardy's multiquadric resampling over the 64-point stencil of the S cell containing p.

LaMar, Hamann & Joy (1999), Section 4 (after Hardy 1971; Franke & Nielson 1980): with the 64
stencil sites p_i of the cell (its own 8 vertices and those of its 26 neighbours) and values f_i,
solve ``f_j = sum_i alpha_i sqrt(|p_j - p_i|^2 + R^2)`` and estimate
``f(p) = sum_i alpha_i sqrt(|p - p_i|^2 + R^2)``. For a uniform S spacing the 64x64 matrix is the
same for every cell, so it is inverted once (per spacing and R^2).

Distances are in world units (S voxel units, :mod:`methods.volume`). Default R^2 follows
Franke's rule R = 1.25 D / sqrt(n) (Franke 1982) with D the stencil's diameter and n = 64:
R^2 = (1.25 * 3 |world_scale| / 8)^2, about 0.659 for unit spacing. Border values are clamped
(the sites stay on the virtual grid, so the matrix never degenerates).
"""

from __future__ import annotations

import functools
import warnings

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import (
    cell_and_fraction,
    clamp_reach,
    clampi,
    logical,
    prepare,
)

COND_WARN = 1e12
ALPHA_BYTES = 256 * 2**20


class HardyConditionWarning(UserWarning):
    """Hardy's 64x64 multiquadric system is ill-conditioned for the chosen R^2."""


def stencil_sites(world_scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The 64 stencil sites (a-1, b-1, c-1) * world_scale, a, b, c in 0..3, order (z, y, x)."""
    g = np.arange(4.0) - 1.0
    zz, yy, xx = np.meshgrid(g, g, g, indexing="ij")
    return np.stack([zz.ravel(), yy.ravel(), xx.ravel()], axis=1) * np.asarray(world_scale)


def default_r2(world_scale=(1.0, 1.0, 1.0)) -> float:
    """Franke's R = 1.25 D / sqrt(n) for the 64-point stencil, squared (world units^2)."""
    diameter = 3.0 * float(np.linalg.norm(world_scale))
    return (1.25 * diameter / 8.0) ** 2


def hardy_matrix(world_scale=(1.0, 1.0, 1.0), r2: float | None = None) -> np.ndarray:
    """The 64x64 multiquadric matrix ``sqrt(|p_j - p_i|^2 + R^2)`` of the stencil sites."""
    r2 = default_r2(world_scale) if r2 is None else float(r2)
    p = stencil_sites(world_scale)
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)
    return np.sqrt(d2 + r2)


@functools.lru_cache(maxsize=32)
def _inverse(world_scale: tuple, r2: float):
    a = hardy_matrix(world_scale, r2)
    cond = float(np.linalg.cond(a))
    try:
        inv = np.linalg.inv(a)
    except np.linalg.LinAlgError:
        inv = None
    if inv is None or not np.isfinite(cond) or not np.isfinite(inv).all():
        # For R^2 >> the stencil's squared diameter every entry rounds to R: singular in float64
        from isobench.methods.errors import InputError
        raise InputError(f"r2: Hardy's 64x64 multiquadric system is singular in float64 for "
                         f"R^2 = {r2:g} (condition number {cond:.3g}); expected an R^2 for "
                         f"which it is invertible, e.g. Franke's default "
                         f"{default_r2(world_scale):.3g}")
    return inv, cond


def hardy_inverse(world_scale=(1.0, 1.0, 1.0), r2: float | None = None):
    """The inverse of :func:`hardy_matrix` and its 2-norm condition number (cached)."""
    ws = tuple(float(x) for x in world_scale)
    r2 = default_r2(ws) if r2 is None else float(r2)
    if not (np.isfinite(r2) and r2 > 0):
        from isobench.methods.errors import InputError
        raise InputError(f"r2: expected a positive number, got {r2!r}")
    return _inverse(ws, r2)


@nb.njit(cache=True, nogil=True, inline="always")
def gather_stencil(src, z0, y0, x0, out):
    """The 64 values of S cell (z0, y0, x0)'s stencil into ``out``, indices clamped to S, in
    the order of :func:`stencil_sites`."""
    nz, ny, nx = src.shape
    m = 0
    for a in range(4):
        za = clampi(z0 - 1 + a, nz)
        for b in range(4):
            yb = clampi(y0 - 1 + b, ny)
            for c in range(4):
                out[m] = src[za, yb, clampi(x0 - 1 + c, nx)]
                m += 1


@nb.njit(cache=True, nogil=True)
def _gather_stencils(r0, r1, src, z_lo, out):
    ny, nx = src.shape[1], src.shape[2]
    for zc in range(r0, r1):
        for y0 in range(ny - 1):
            for x0 in range(nx - 1):
                gather_stencil(src, z_lo + zc, y0, x0, out[zc, y0, x0])


@nb.njit(cache=True, nogil=True)
def _hardy_kernel(j0, j1, src_shape, a, bg, reach, sites, ws, r2, alpha, z_lo, z_hi, first,
                  out):
    nz, ny, nx = src_shape
    rz, ry, rx = reach[0], reach[1], reach[2]
    nj, ni, nk = out.shape
    for j in range(j0, j1):
        for i in range(ni):
            for k in range(nk):
                sz = a[0, 0] * k + a[0, 1] * j + a[0, 2] * i + a[0, 3]
                sy = a[1, 0] * k + a[1, 1] * j + a[1, 2] * i + a[1, 3]
                sx = a[2, 0] * k + a[2, 1] * j + a[2, 2] * i + a[2, 3]
                if (sz < -rz or sz > nz - 1 + rz or sy < -ry or sy > ny - 1 + ry or sx < -rx
                        or sx > nx - 1 + rx):
                    if first:
                        out[j, i, k] = bg
                    continue
                z0, w = cell_and_fraction(sz, nz)
                if z0 < z_lo or z0 >= z_hi:
                    continue
                y0, v = cell_and_fraction(sy, ny)
                x0, u = cell_and_fraction(sx, nx)
                pz = w * ws[0]
                py = v * ws[1]
                px = u * ws[2]
                acc = 0.0
                for m in range(64):
                    dz = pz - sites[m, 0]
                    dy = py - sites[m, 1]
                    dx = px - sites[m, 2]
                    acc += alpha[z0 - z_lo, y0, x0, m] * np.sqrt(dz * dz + dy * dy + dx * dx + r2)
                out[j, i, k] = acc


def resample_hardy(values, t_to_s, shape, background=None, dtype=np.float32,
                   world_scale=(1.0, 1.0, 1.0), r2: float | None = None):
    """Resample S at the vertices of T with Hardy's multiquadric (module docstring).

    The coefficients alpha = A^-1 f of every S cell are computed with one matrix product per
    slab of S cells (at most ``ALPHA_BYTES`` of coefficients at a time). Emits
    :class:`HardyConditionWarning` when cond(A) exceeds ``COND_WARN``.
    """
    src, a, bg, out = prepare(values, t_to_s, shape, background, dtype)
    ws = tuple(float(x) for x in (world_scale if world_scale is not None else (1, 1, 1)))
    r2 = default_r2(ws) if r2 is None else float(r2)
    ainv, cond = hardy_inverse(ws, r2)
    if cond > COND_WARN:
        warnings.warn(f"hardy: the 64x64 multiquadric system has condition number {cond:.3g} "
                      f"for R^2 = {r2:g}; results may be inaccurate", HardyConditionWarning,
                      stacklevel=2)
    sites = stencil_sites(ws)
    ws_arr = np.asarray(ws, dtype=np.float64)
    nz, ny, nx = src.shape
    per_z = (ny - 1) * (nx - 1) * 64 * 8
    slab = max(1, min(nz - 1, ALPHA_BYTES // per_z))
    first = True
    for z_lo in range(0, nz - 1, slab):
        z_hi = min(z_lo + slab, nz - 1)
        stencils = np.empty((z_hi - z_lo, ny - 1, nx - 1, 64))
        run_rows(_gather_stencils, z_hi - z_lo, src, z_lo, stencils)
        alpha = (stencils.reshape(-1, 64) @ ainv.T).reshape(stencils.shape)
        run_rows(_hardy_kernel, out.shape[0], src.shape, a, bg, clamp_reach(a), sites, ws_arr,
                 r2, alpha, z_lo, z_hi, first, out)
        first = False
    return logical(out)
