"""Sure caps: the rays whose cap S's own intervals prove, so that lazy T resamples nothing for them.

The caster closes the solid {f > iso} at S's box (:mod:`methods.casting.caster`, "Clipping"): a
ray whose interpolant is above iso where it enters the box ends there, at a *cap*, with the
face's normal. Deciding that reads the T values of the entry cell's stencil, so lazy T
resamples every cap column's entry cells (:func:`methods.casting.lazy.first_windows`), though
most caps are far from any doubt (Marschner-Lobb's default view: 98 % of its hits are caps).

*The proof.* Let the ray at fractional T position (jf, fi) enter at k_in, in cell k_c, of
column (j0, i0), as the caster computes them. Its cap value is the tracer's interpolant of the
stencil's T values, indices ``cell + LO .. cell + LO + N_TAPS - 1`` per axis clamped to T, so
every T vertex it reads lies in that index box, and its S position in the box's bounding box
in S (an affine image; widened by ``POSITION_EPS`` for the resampler's own rounding of the
positions). Where that box lies within ``clamp_reach`` of S's box (the index distance of
:data:`methods.resamplers.shared.CLAMP_REACH` T steps), each of those values is the
resampler's value at the point clamped to S's box (:mod:`methods.resamplers.shared`), which
lies in the S-side interval of the S cell holding it (the resampler's declared bound,
:attr:`methods.registry.ResamplerSpec.s_bound`). So all of them lie in U, the union of the
intervals of the S cells that the clamped box meets, and the interpolant in ``[mid(U) - W
half(U), mid(U) + W half(U)]``, W the tracer's overshoot factor
(:attr:`methods.registry.TracerSpec.overshoot`), as in the sparse plan
(:mod:`methods.casting.sparse`). Where the lower end exceeds iso by ``CAP_MARGIN`` of the
magnitudes (above T's float32 rounding, the caster's float64 profile sums and its snapping of
values within 64 eps of iso), the caster's cap test passes whatever T holds: the cap is *sure*.
The caster then records it as it records any cap, without reading T
(:func:`methods.render.cast`, ``sure``), and a column whose every ray has a sure cap needs no
window. A ray is sure only where its entry cell lies in the plan's range of its column, where
the sparse plan's caster tests its cap (the plan keeps the cells near S's faces whose range
reaches above iso), so the image is the sparse plan's bit for bit (tested).

*Face shells.* The intervals are read from the ``SHELL_DEPTH`` layers of S cells next to each
face of S, kept with the plan's S side (:func:`methods.casting.sparse._active_for`): a cap's
stencil lies within a few cells of its face. A ray whose box lies in no shell is not sure (the
caster decides its cap from T, as before).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import clamp_reach

#: layers of S cells per face kept for the test (a stencil of 4 T steps spans about 1.3 cells
#: at the default factor; a coarser T reaches deeper and is then tested within 4 or not at all)
SHELL_DEPTH = 4
#: relative distance above iso by which a sure cap's lower bound must clear it (module doc)
CAP_MARGIN = 1e-6
#: S index units by which the stencil's box is widened: the resampler computes positions with
#: another order of float64 operations (~1e-13)
POSITION_EPS = 1e-9


@dataclass
class FaceShells:
    """S's cell intervals in the ``depth`` layers next to each face, united from the face
    inward: ``lo[f, q, u, v]`` (and ``hi``) for face ``f = 2 d + side`` of S axis d (side 0 at
    index 0, 1 at the last) is the least lo (greatest hi) of the cells 0 .. q from the face
    whose other two axes' indices are ``(u, v)``, in order (float32; the arrays are padded to
    the largest face)."""

    lo: np.ndarray
    hi: np.ndarray
    depth: int

    @property
    def nbytes(self) -> int:
        return int(self.lo.nbytes + self.hi.nbytes)


@nb.njit(cache=True, nogil=True, inline="always")
def _layer(row_lo, row_hi, lo, hi, f, q, u):
    # layer q of shell f at row u (its cells along the fastest axis): the row's intervals
    # united with layer q - 1's
    for x in range(row_lo.shape[0]):
        a = row_lo[x]
        b = row_hi[x]
        if q > 0:
            a = min(a, lo[f, q - 1, u, x])
            b = max(b, hi[f, q - 1, u, x])
        lo[f, q, u, x] = a
        hi[f, q, u, x] = b


@nb.njit(cache=True, nogil=True)
def _z_shells(y0, y1, s_lo, s_hi, lo, hi):
    # the shells of the z faces (0, 1) in S's cell rows y0 .. y1-1
    depth = lo.shape[1]
    cz = s_lo.shape[0]
    for y in range(y0, y1):
        for side in range(2):
            for q in range(depth):
                z = q if side == 0 else cz - 1 - q
                _layer(s_lo[z, y], s_hi[z, y], lo, hi, side, q, y)


@nb.njit(cache=True, nogil=True)
def _side_shells(z0, z1, s_lo, s_hi, lo, hi):
    # the shells of the y and x faces (2 .. 5) in S's cell planes z0 .. z1-1: each plane's
    # prefixes from its y and x ends
    depth = lo.shape[1]
    cz, cy, cx = s_lo.shape
    for z in range(z0, z1):
        for side in range(2):
            for q in range(depth):
                y = q if side == 0 else cy - 1 - q
                _layer(s_lo[z, y], s_hi[z, y], lo, hi, 2 + side, q, z)
        for y in range(cy):
            row_lo = s_lo[z, y]
            row_hi = s_hi[z, y]
            for side in range(2):
                a = np.inf
                b = -np.inf
                for q in range(depth):
                    x = q if side == 0 else cx - 1 - q
                    a = min(a, row_lo[x])
                    b = max(b, row_hi[x])
                    lo[4 + side, q, z, y] = a
                    hi[4 + side, q, z, y] = b


def face_shells(s_lo: np.ndarray, s_hi: np.ndarray, depth: int = SHELL_DEPTH) -> FaceShells:
    """The :class:`FaceShells` of S's cell intervals ``s_lo``, ``s_hi`` (S's cell shape)."""
    s_lo = np.ascontiguousarray(s_lo, np.float32)
    s_hi = np.ascontiguousarray(s_hi, np.float32)
    cells = s_lo.shape
    depth = max(1, min(int(depth), min(cells)))
    na = max(n for n in cells)
    lo = np.full((6, depth, na, na), np.nan, np.float32)
    hi = np.full_like(lo, np.nan)
    run_rows(_z_shells, cells[1], s_lo, s_hi, lo, hi)
    run_rows(_side_shells, cells[0], s_lo, s_hi, lo, hi)
    return FaceShells(lo, hi, depth)


@nb.njit(cache=True, inline="always")
def _cell_range(smin, smax, n):
    # the S cells [c0, c1] holding the points of [smin, smax] clamped to S's box [0, n-1]
    # (a point on the upper face is in the last cell, as the resamplers clamp it)
    c0 = int(np.floor(min(max(smin, 0.0), n - 1.0)))
    c1 = int(np.floor(min(max(smax, 0.0), n - 1.0)))
    return min(c0, n - 2), min(c1, n - 2)


def entry_faces(a: np.ndarray, s_shape) -> np.ndarray:
    """Per S axis d, ``(face, slope)``: the coordinate of the face of S's box a ray along T's k
    enters through along d and its k step along d, ``a[d, 0]`` (the caster's
    k_in is the largest of ``(face - base) / slope`` over the axes,
    :func:`methods.casting.box.box_interval`); a row of NaN where T's k does not cross d."""
    out = np.full((3, 2), np.nan)
    for d in range(3):
        slope = a[d, 0]
        if slope != 0.0:
            out[d] = (0.0 if slope > 0.0 else s_shape[d] - 1.0), slope
    return out


@nb.njit(cache=True, inline="always")
def _entry_range(a, faces, j, i):
    # bounds (lo, hi) of the caster's entry k, max(k_in, 0), over the rays of column (j, i),
    # at (jf, fi) in [j, j + 1] x [i, i + 1]: k_in is the largest over the axes of a linear
    # function of (jf, fi), so it is at most the largest of their maxima and at least the
    # largest of their minima, taken at the corners (each computed as the caster does, base
    # first; widened for rounding)
    lo = -np.inf
    hi = -np.inf
    for d in range(3):
        slope = faces[d, 1]
        if slope == slope:                      # not NaN: T's k crosses this axis
            least = np.inf
            most = -np.inf
            for cj in range(2):
                for ci in range(2):
                    base = a[d, 1] * (j + cj) + a[d, 2] * (i + ci) + a[d, 3]
                    k = (faces[d, 0] - base) / slope
                    least = min(least, k)
                    most = max(most, k)
            lo = max(lo, least)
            hi = max(hi, most)
    lo -= POSITION_EPS * (1.0 + abs(lo))
    hi += POSITION_EPS * (1.0 + abs(hi))
    return max(lo, 0.0), max(hi, 0.0)


@nb.njit(cache=True, nogil=True)
def _sure_rows(j0, j1, a, faces, s_shape, reach, nk, nj, ni, lo_off, n_taps, cstart, cstop,
               shell_lo, shell_hi, iso, weight, sure):
    for j in range(j0, j1):
        for i in range(cstart.shape[1]):
            sure[j, i] = cstop[j, i] > cstart[j, i] and _sure(
                a, faces, s_shape, reach, j, i, nk, nj, ni, lo_off, n_taps, cstart[j, i],
                cstop[j, i], shell_lo, shell_hi, iso, weight)


@nb.njit(cache=True, inline="always")
def _axis_cells(a, d, k0, k1, j0, j1, i0, i1, n, reach):
    # the S cells [c0, c1] along axis d that T's index box [k0, k1] x [j0, j1] x [i0, i1]
    # meets, clamped to S's box; ok False where the box reaches past ``reach`` of S's box
    smin = a[d, 3] + min(a[d, 0] * k0, a[d, 0] * k1) + min(a[d, 1] * j0, a[d, 1] * j1) \
        + min(a[d, 2] * i0, a[d, 2] * i1) - POSITION_EPS
    smax = a[d, 3] + max(a[d, 0] * k0, a[d, 0] * k1) + max(a[d, 1] * j0, a[d, 1] * j1) \
        + max(a[d, 2] * i0, a[d, 2] * i1) + POSITION_EPS
    ok = smin >= -reach and smax <= n - 1.0 + reach
    c0, c1 = _cell_range(smin, smax, int(n))
    return ok, c0, c1


@nb.njit(cache=True, inline="always")
def _sure(a, faces, s_shape, reach, j, i, nk, nj, ni, lo_off, n_taps, start, stop, shell_lo,
          shell_hi, iso, weight):
    # the test of the module doc for the rays of column (j, i)
    k_lo, k_hi = _entry_range(a, faces, j, i)
    if not k_hi <= nk - 1.0:
        return False                            # (a ray past T's end has no cap)
    cell_lo = min(int(np.floor(k_lo)), nk - 2)
    cell_hi = min(int(np.floor(k_hi)), nk - 2)
    if not (cell_lo >= start and cell_hi < stop):
        return False                            # as the plan's caster would test them
    # the stencils' T indices, clamped to T as the caster clamps them
    k0, k1 = max(cell_lo + lo_off, 0), min(cell_hi + lo_off + n_taps - 1, nk - 1)
    j0, j1 = max(j + lo_off, 0), min(j + lo_off + n_taps - 1, nj - 1)
    i0, i1 = max(i + lo_off, 0), min(i + lo_off + n_taps - 1, ni - 1)
    ok_z, z0, z1 = _axis_cells(a, 0, k0, k1, j0, j1, i0, i1, s_shape[0], reach[0])
    ok_y, y0, y1 = _axis_cells(a, 1, k0, k1, j0, j1, i0, i1, s_shape[1], reach[1])
    ok_x, x0, x1 = _axis_cells(a, 2, k0, k1, j0, j1, i0, i1, s_shape[2], reach[2])
    if not (ok_z and ok_y and ok_x):
        return False                            # a vertex may hold the background
    # a shell that holds the box: from its face to the box's far side (a superset)
    depth = shell_lo.shape[1]
    nz, ny, nx = int(s_shape[0]), int(s_shape[1]), int(s_shape[2])
    if z1 < depth:
        face, q, u0, u1, v0, v1 = 0, z1, y0, y1, x0, x1
    elif z0 >= nz - 1 - depth:
        face, q, u0, u1, v0, v1 = 1, nz - 2 - z0, y0, y1, x0, x1
    elif y1 < depth:
        face, q, u0, u1, v0, v1 = 2, y1, z0, z1, x0, x1
    elif y0 >= ny - 1 - depth:
        face, q, u0, u1, v0, v1 = 3, ny - 2 - y0, z0, z1, x0, x1
    elif x1 < depth:
        face, q, u0, u1, v0, v1 = 4, x1, z0, z1, y0, y1
    elif x0 >= nx - 1 - depth:
        face, q, u0, u1, v0, v1 = 5, nx - 2 - x0, z0, z1, y0, y1
    else:
        return False
    m = np.inf
    big = -np.inf
    for u in range(u0, u1 + 1):
        row_lo = shell_lo[face, q, u]
        row_hi = shell_hi[face, q, u]
        for v in range(v0, v1 + 1):
            m = min(m, np.float64(row_lo[v]))
            big = max(big, np.float64(row_hi[v]))
    mid = 0.5 * (m + big)
    half = 0.5 * (big - m) * weight
    margin = CAP_MARGIN * max(abs(m), abs(big), abs(iso))
    return mid - half - margin > iso


def sure_columns(plan, grid, s_shape, iso: float, weight: float, lo_off: int,
                 n_taps: int) -> np.ndarray:
    """Per column of T cells of ``plan`` (``(nj - 1, ni - 1)``, bool) whether every ray
    through it that enters S's box has a sure cap (module doc). ``plan``: a bounded sparse plan
    of all of T's rows, with its :class:`FaceShells`
    (:attr:`methods.casting.sparse.SparsePlan.shells`); ``s_shape``: S's shape; ``weight``:
    the tracer's overshoot; ``lo_off``, ``n_taps``: its stencil."""
    nk, nj, ni = grid.shape
    a = np.ascontiguousarray(grid.t_to_s, np.float64)
    sure = np.empty(plan.cell_start.shape, np.bool_)
    s_shape = np.asarray(s_shape, np.float64)
    run_rows(_sure_rows, sure.shape[0], a, entry_faces(a, s_shape), s_shape, clamp_reach(a),
             int(nk), int(nj), int(ni), int(lo_off), int(n_taps), plan.cell_start, plan.stops,
             plan.shells.lo, plan.shells.hi, float(iso), float(weight), sure)
    return sure
