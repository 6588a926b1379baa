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
from isobench.methods.per_volume import PerVolume
from isobench.methods.resamplers.shared import (
    band_shape,
    cell_and_fraction,
    clamp_reach,
    clampi,
    logical,
    prepare,
    vertex_ranges,
)

COND_WARN = 1e12
#: the most bytes of coefficients held at once (one slab, :func:`alpha_slabs`)
ALPHA_BYTES = 512 * 2**20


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
def _hardy_kernel(j0, j1, src_shape, a, bg, reach, site_z, site_y, site_x, ws, r2, alpha, z_lo,
                  z_hi, first, kstart, kstop, row0, out):
    # out's row j is T's row j + row0 (a band); vertices [kstart, kstop) of each row
    nz, ny, nx = src_shape
    rz, ry, rx = reach[0], reach[1], reach[2]
    nj, ni, nk = out.shape
    # the 64 roots first (a loop without a carried sum over contiguous site coordinates: it
    # vectorises, 2.5x faster), then the sum in the sites' order (the same values as one
    # fused loop, bit for bit)
    root = np.empty(64)
    for j in range(j0, j1):
        jt = j + row0
        for i in range(ni):
            for k in range(kstart[j, i], kstop[j, i]):
                sz = a[0, 0] * k + a[0, 1] * jt + a[0, 2] * i + a[0, 3]
                sy = a[1, 0] * k + a[1, 1] * jt + a[1, 2] * i + a[1, 3]
                sx = a[2, 0] * k + a[2, 1] * jt + a[2, 2] * i + a[2, 3]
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
                for m in range(64):
                    dz = pz - site_z[m]
                    dy = py - site_y[m]
                    dx = px - site_x[m]
                    root[m] = np.sqrt(dz * dz + dy * dy + dx * dx + r2)
                cell = alpha[z0 - z_lo, y0, x0]
                acc = 0.0
                for m in range(64):
                    acc += cell[m] * root[m]
                out[j, i, k] = acc


def _alpha_slab(src, ainv, z_lo, z_hi):
    """The coefficients ``alpha = A^-1 f`` (float64, (z, y, x, 64)) of S cells with z in
    ``[z_lo, z_hi)``: one matrix product over the slab's gathered stencils."""
    ny, nx = src.shape[1], src.shape[2]
    stencils = np.empty((z_hi - z_lo, ny - 1, nx - 1, 64))
    run_rows(_gather_stencils, z_hi - z_lo, src, z_lo, stencils)
    return (stencils.reshape(-1, 64) @ ainv.T).reshape(stencils.shape)


#: the kept coefficients (:func:`kept_alpha`): a few S, spacings and R^2 (the default run's
#: three scenes and R^2 sweeps make 7, 0.9 GB; fewer entries recompute them in every pass)
_ALPHA = PerVolume(entries=8, max_bytes=3 * 2**30 // 2)


def alpha_slabs(src, ws: tuple, r2: float, ainv):
    """``(z_lo, z_hi, alpha)`` per slab of S cells, at most :data:`ALPHA_BYTES` each.

    Where all of S fits in one slab its coefficients are kept per S, spacing and R^2
    (:func:`kept_alpha`: they do not depend on the view, so the frames and lazy T's passes
    share them). Larger S: computed slab by slab on every call, so that at most one slab is
    held."""
    alpha = kept_alpha(src, ws, r2, ainv)
    if alpha is not None:
        yield 0, src.shape[0] - 1, alpha
        return
    slab = _slab_planes(src.shape)
    for z_lo in range(0, src.shape[0] - 1, slab):
        z_hi = min(z_lo + slab, src.shape[0] - 1)
        yield z_lo, z_hi, _alpha_slab(src, ainv, z_lo, z_hi)


def _slab_planes(shape) -> int:
    nz, ny, nx = shape
    return max(1, min(nz - 1, ALPHA_BYTES // ((ny - 1) * (nx - 1) * 64 * 8)))


def kept_alpha(src, ws: tuple, r2: float, ainv):
    """The coefficients of all S cells, kept per S, spacing and R^2
    (:class:`methods.per_volume.PerVolume`), or None where they exceed :data:`ALPHA_BYTES`."""
    if _slab_planes(src.shape) < src.shape[0] - 1:
        return None
    return _ALPHA.get(src, (ws, r2), lambda: _alpha_slab(src, ainv, 0, src.shape[0] - 1))


def resample_hardy(values, t_to_s, shape, background=None, dtype=np.float32,
                   world_scale=(1.0, 1.0, 1.0), r2: float | None = None, ranges=None,
                   row0=0, rows=None):
    """Resample S at the vertices of T with Hardy's multiquadric (module docstring).

    The coefficients alpha = A^-1 f of every S cell come from :func:`alpha_slabs`. Emits
    :class:`HardyConditionWarning` when cond(A) exceeds ``COND_WARN``. ``ranges``, ``row0``
    and ``rows``: as :func:`methods.resamplers.trilinear.resample_trilinear`'s (the sparse
    plan's vertex ranges, a band of T's rows; a band's values are T's bit for bit).
    """
    src, a, bg, out = prepare(values, t_to_s, band_shape(shape, row0, rows), background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    ws = tuple(float(x) for x in (world_scale if world_scale is not None else (1, 1, 1)))
    r2 = default_r2(ws) if r2 is None else float(r2)
    ainv, cond = hardy_inverse(ws, r2)
    if cond > COND_WARN:
        warnings.warn(f"hardy: the 64x64 multiquadric system has condition number {cond:.3g} "
                      f"for R^2 = {r2:g}; results may be inaccurate", HardyConditionWarning,
                      stacklevel=2)
    site_z, site_y, site_x = (np.ascontiguousarray(c) for c in stencil_sites(ws).T)
    ws_arr = np.asarray(ws, dtype=np.float64)
    first = True
    for z_lo, z_hi, alpha in alpha_slabs(src, ws, r2, ainv):
        run_rows(_hardy_kernel, out.shape[0], src.shape, a, bg, clamp_reach(a), site_z, site_y,
                 site_x, ws_arr, r2, alpha, z_lo, z_hi, first, kstart, kstop, int(row0), out)
        first = False
    return logical(out)
