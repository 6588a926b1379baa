"""What every resampler shares: the T -> S mapping of a voxel and the border rules.

LaMar, Hamann & Joy (1999), Section 4: T's values are estimated from S at the vertices of T.
A T vertex (k, j, i) maps to S index ``s = A (k, j, i, 1)`` with the affine ``t_to_s`` of
:class:`methods.tgrid.TGrid`. Border handling follows VTK's default: a point inside S's box
``[0, n-1]`` per axis is interpolated with stencil indices *clamped* to the grid. A point
outside the box but within ``CLAMP_REACH`` T steps of it takes the value of the clamped
extension (the interpolant at the nearest point of the box, per axis), so that T is continuous
across S's faces for every cell a ray inside the box can test; a point farther out gets the
*background* value (by default the minimum of S). The caster clips rays to S's box and closes
the solid there (:mod:`methods.casting.caster`, "Clipping"), so no value outside S is ever seen: a
step to a background value just outside S would make the cubic interpolants overshoot and draw
surfaces that are not in the data.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods import workspace
from isobench.methods.catmull_rom import weights4
from isobench.methods.errors import InputError
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.stencil import tensor_stencil

INSIDE_EPS = 1e-6
#: T steps outside S's box within which T holds the clamped extension (a cell's stencil reach)
CLAMP_REACH = 3.0


def clamp_reach(a: np.ndarray) -> np.ndarray:
    """Per S axis, the index distance outside S's box that ``CLAMP_REACH`` T steps can span
    (any combination of T axes, from the affine ``a``), plus ``INSIDE_EPS``."""
    return CLAMP_REACH * np.abs(np.asarray(a)[:3, :3]).sum(axis=1) + INSIDE_EPS


@nb.njit(cache=True)
def clampi(v, n):
    """Clamp integer index ``v`` to [0, n-1]."""
    return 0 if v < 0 else (n - 1 if v > n - 1 else v)


@nb.njit(cache=True)
def cell_and_fraction(s, n):
    """For S position s on an axis of n samples: cell c in [0, n-2] and t = s - c in [0, 1]."""
    if s < 0.0:
        s = 0.0
    elif s > n - 1.0:
        s = n - 1.0
    c = int(np.floor(s))
    if c > n - 2:
        c = n - 2
    return c, s - c


#: T vertices per pass of :func:`row_cells` (its scratch arrays stay in L1)
ROW_CHUNK = 64


@nb.njit(cache=True, nogil=True, inline="always")
def _clamp_to(s, hi):
    s = s if s > 0.0 else 0.0
    return s if s < hi else hi


@nb.njit(cache=True, nogil=True)
def row_cells(b, d, k0, n, dims, reach, sz_, sy_, off, tz, ty, tx, inside):
    """The S cells of the T vertices ``k0 .. k0+n-1`` of one ray-major row, in one branch-free
    (vectorised) pass; a resampler's kernel then sums each cell's stencil.

    The vertex at k is at S index ``b + k d`` (``b``, ``d``: 3-vectors z, y, x). Per vertex m:
    ``inside[m]``: within ``reach`` of S's box (else it gets the background); the position
    clamped to the box, its cell c = :func:`cell_and_fraction`'s and fractions ``tz, ty, tx``;
    ``off[m] = c_z sz_ + c_y sy_ + c_x``, the cell's flat index for strides ``sz_, sy_``.
    """
    nz, ny, nx = dims[0], dims[1], dims[2]
    for m in range(n):
        kf = float(k0 + m)
        sz = b[0] + d[0] * kf
        sy = b[1] + d[1] * kf
        sx = b[2] + d[2] * kf
        inside[m] = ((sz >= -reach[0]) & (sz <= nz - 1 + reach[0]) & (sy >= -reach[1])
                     & (sy <= ny - 1 + reach[1]) & (sx >= -reach[2]) & (sx <= nx - 1 + reach[2]))
        cz = _clamp_to(sz, nz - 1.0)
        cy = _clamp_to(sy, ny - 1.0)
        cx = _clamp_to(sx, nx - 1.0)
        fz = min(np.floor(cz), nz - 2.0)
        fy = min(np.floor(cy), ny - 2.0)
        fx = min(np.floor(cx), nx - 2.0)
        tz[m] = cz - fz
        ty[m] = cy - fy
        tx[m] = cx - fx
        off[m] = int(fz) * sz_ + int(fy) * sy_ + int(fx)


@nb.njit(cache=True, nogil=True)
def resample_rows(j0, j1, src, pad, cubic, a, bg, reach, kstart, kstop, out, row0=0):
    """The resampling kernel of the trilinear and Catmull-Rom resamplers, over the ray-major
    rows j0..j1-1 of T (``out``), vertices ``[kstart, kstop)`` of each row.

    ``src`` is S padded by ``pad`` edge samples per side (Catmull-Rom: 1, so that the stencil
    c-1..c+2 of every cell c is ``src``'s c..c+3 whatever the border; trilinear: 0). A vertex within
    ``reach`` of S's box gets the tensor sum of its cell's stencil
    (:func:`methods.resamplers.stencil.tensor_stencil`) with the Catmull-Rom weights (``cubic``) or
    the linear ones; the others get ``bg``. ``out``'s row j is T's row ``j + row0`` (a band of T,
    :mod:`methods.casting.lazy`; the position is computed from T's row, so a band's values
    are T's bit for bit).
    """
    pz, py, px = src.shape
    dims = np.array([pz - 2 * pad, py - 2 * pad, px - 2 * pad])
    flat = src.ravel()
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
                b[r] = a[r, 1] * (j + row0) + a[r, 2] * i + a[r, 3]
            for k0 in range(kstart[j, i], kstop[j, i], ROW_CHUNK):
                n = min(ROW_CHUNK, kstop[j, i] - k0)
                row_cells(b, d, k0, n, dims, reach, sz_, sy_, off, tz, ty, tx, inside)
                for m in range(n):
                    w, v, u = tz[m], ty[m], tx[m]
                    if not inside[m]:
                        out[j, i, k0 + m] = bg
                    elif cubic:
                        out[j, i, k0 + m] = tensor_stencil(flat, off[m], sy_, sz_, weights4(w),
                                                           weights4(v), weights4(u))
                    else:
                        out[j, i, k0 + m] = tensor_stencil(flat, off[m], sy_, sz_, (1.0 - w, w),
                                                           (1.0 - v, v), (1.0 - u, u))


@nb.njit(cache=True, nogil=True)
def _edge_rows(z0, z1, src, pad, out):
    nz, ny, nx = src.shape
    for zo in range(z0, z1):
        zs = clampi(zo - pad, nz)
        for yo in range(out.shape[1]):
            row = src[zs, clampi(yo - pad, ny)]
            dst = out[zo, yo]
            for x in range(pad):
                dst[x] = row[0]
                dst[pad + nx + x] = row[nx - 1]
            dst[pad:pad + nx] = row


def edge_padded(values: np.ndarray, pad: int) -> np.ndarray:
    """``values`` padded by ``pad`` edge samples per side: ``np.pad(values, pad, mode="edge")``,
    in parallel over planes (:func:`methods.parallel.run_rows`)."""
    values = np.ascontiguousarray(values)
    out = np.empty(tuple(n + 2 * pad for n in values.shape), values.dtype)
    run_rows(_edge_rows, out.shape[0], values, int(pad), out)
    return out


def band_shape(shape, row0: int, rows: int | None):
    """T's ``shape`` (k, j, i), or that of its rows ``row0 .. row0 + rows - 1`` along j (a band,
    ``rows`` not None): the shape a resampler's output takes."""
    if rows is None:
        return shape
    nk, nj, ni = (int(n) for n in shape)
    if not (0 <= row0 and rows >= 2 and row0 + rows <= nj):
        raise InputError(f"row0, rows: expected a band of T's {nj} rows, got {row0}, {rows}")
    return (nk, int(rows), ni)


def prepare(values, t_to_s, shape, background, dtype):
    """Validate common resampler inputs; return (S array, affine, background, output array).

    The output (:func:`methods.workspace.empty`: reused from frame to frame) is in T's
    *ray-major* memory layout (j, i, k): depth is the fastest axis, so a ray's samples are
    contiguous for the caster. Resamplers return the (k, j, i) view ``out.transpose(2, 0, 1)`` (see
    :func:`logical`).
    """
    values = np.ascontiguousarray(values)
    if values.dtype.kind not in "iuf" or not values.dtype.isnative:
        values = values.astype(np.float32 if values.dtype.kind not in "iuf"
                               else values.dtype.newbyteorder("="))
    if values.ndim != 3 or min(values.shape) < 2:
        raise InputError(f"volume: expected a 3-D array with every axis >= 2, got {values.shape}")
    a = np.ascontiguousarray(np.asarray(t_to_s, dtype=np.float64))
    if a.shape != (4, 4):
        raise InputError(f"t_to_s: expected a 4x4 affine, got shape {a.shape}")
    if background is None:
        background = float(values.min())
    nk, nj, ni = (int(n) for n in shape)
    out = workspace.empty("T", (nj, ni, nk), dtype)
    return values, a, float(background), out


def vertex_ranges(out: np.ndarray, ranges=None):
    """Per ray-major row (j, i) of T, the k range [start, stop) of vertices to compute:
    ``ranges`` (a sparse plan's vertex ranges, :mod:`methods.casting.sparse`) or all of them."""
    if ranges is not None:
        return ranges
    nj, ni, nk = out.shape
    return np.zeros((nj, ni), np.int64), np.full((nj, ni), nk, np.int64)


def logical(out: np.ndarray) -> np.ndarray:
    """The (k, j, i) view of a ray-major (j, i, k) array."""
    return out.transpose(2, 0, 1)


def ray_major(t: np.ndarray) -> np.ndarray:
    """T values (k, j, i) as a C-contiguous ray-major (j, i, k) array (free for built-ins)."""
    return np.ascontiguousarray(np.asarray(t).transpose(1, 2, 0))
