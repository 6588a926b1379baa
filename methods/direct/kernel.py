"""The direct caster's kernel: each pixel's ray walks S's cells front to back (no T).

*Rays.* Pixel (r, c) of :class:`methods.view.ImagePlane` starts on the image plane at world
``o = centre + M (-R, down_r, right_c)`` (M: camera to world) and runs along the unit world
direction ``d = M[:, 0]``; t is the world distance from o, so the hit's depth is t itself,
in the same units as the rotated path's (:meth:`methods.tgrid.TGrid.depth_of_k`). In S index
space the ray is ``s(t) = o / ws + t d / ws`` (ws: :attr:`methods.volume.Volume.world_scale`).

*Clipping and caps*, as the rotated path (:mod:`methods.casting.caster`, "Clipping"): the ray is
clipped to S's box [0, n-1]^3; where it enters the box with the interpolant above iso the face
is the surface (a cap, normal: the face's axis).

*Traversal* (Amanatides & Woo 1987, "A fast voxel traversal algorithm for ray tracing"): the
walk steps to the neighbour across the nearest of the three next cell boundaries ``tmax``; a
cell's segment [t0, t1] is computed from the cell itself (not accumulated), so the segments tile
[t_in, t_out] without gaps and are the same whichever way the walk reached the cell. Per cell
the interpolant along its segment is a Bernstein polynomial (:mod:`methods.direct.segments`):
trilinear, a cubic solved by the project's robust cubic solver
(:func:`methods.casting.roots.robust_in`); tricubic, degree 9, by
:func:`methods.direct.bernstein.first_root`. The first root is the hit.

*Empty-space skipping.* A cell whose interval (``lo``, ``hi``: the tracer's proven per-cell
bound on S) excludes iso is not formed; a *macro cell* of ``macro``^3 cells whose interval (the
union of its cells') excludes iso is crossed in one step: the walk restarts at the ray's exit
from it, in the cell across the exit face. Neither changes the image (the bounds are proven and
widened, :mod:`methods.casting.bounds`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.casting.roots import robust_in
from isobench.methods.direct.bernstein import first_root, root_workspace
from isobench.methods.direct.segments import (
    bernstein3_to_power,
    tricubic_segment,
    trilinear_segment,
    value_gradient,
)

BOX_EPS = 1e-6
#: per-cell codes of the walk (:func:`trace_rows`)
TEST, SKIP_CELL, SKIP_MACRO = 0, 1, 2


@nb.njit(cache=True)
def box_interval(o, d, dims):
    """The t interval of the ray ``o + t d`` (S index) inside [0, n-1]^3 and the S axis of the
    face it enters through (-1: parallel rays inside, entering at t = 0)."""
    t_in = -np.inf
    t_out = np.inf
    face = -1
    for a in range(3):
        hi = dims[a] - 1.0
        if d[a] == 0.0:
            if o[a] < -BOX_EPS or o[a] > hi + BOX_EPS:
                return 1.0, 0.0, -1
            continue
        t0 = (0.0 - o[a]) / d[a]
        t1 = (hi - o[a]) / d[a]
        if t0 > t1:
            t0, t1 = t1, t0
        if t0 > t_in:
            t_in = t0
            face = a
        t_out = min(t_out, t1)
    return max(t_in, 0.0), t_out, face


@nb.njit(cache=True)
def _start_cell(o, d, inv, t, dims, cell, tmax):
    """The cell the ray is in just after t (ties broken along the direction) and its tmax."""
    for a in range(3):
        x = o[a] + t * d[a]
        c = int(np.floor(x))
        if d[a] < 0.0 and x == c:
            c -= 1
        cell[a] = min(max(c, 0), int(dims[a]) - 2)
        _set_tmax(o, d, inv, cell, a, tmax)


@nb.njit(cache=True)
def _set_tmax(o, d, inv, cell, a, tmax):
    """The ray's exit from ``cell`` through its far face on axis a (``inv``: 1 / d)."""
    if d[a] > 0.0:
        tmax[a] = (cell[a] + 1.0 - o[a]) * inv[a]
    elif d[a] < 0.0:
        tmax[a] = (cell[a] - o[a]) * inv[a]
    else:
        tmax[a] = np.inf


@nb.njit(cache=True)
def _entry(o, d, inv, cell, t_in):
    """Where the ray enters ``cell`` (not before t_in): a function of the cell alone, with the
    same arithmetic as the previous cell's exit (:func:`_set_tmax`), so the cells' segments tile
    the ray exactly and do not depend on the path taken to them (skipping changes no bit)."""
    t = t_in
    for a in range(3):
        if d[a] > 0.0:
            t = max(t, (cell[a] - o[a]) * inv[a])
        elif d[a] < 0.0:
            t = max(t, (cell[a] + 1.0 - o[a]) * inv[a])
    return t


@nb.njit(cache=True)
def _macro_exit(o, d, inv, cell, macro, dims):
    """The ray's exit t from the macro cell holding ``cell`` and the axis it leaves through."""
    te = np.inf
    axis = 0
    for a in range(3):
        m0 = (cell[a] // macro) * macro
        if d[a] > 0.0:
            t = (min(m0 + macro, dims[a] - 1.0) - o[a]) * inv[a]
        elif d[a] < 0.0:
            t = (m0 - o[a]) * inv[a]
        else:
            continue
        if t < te:
            te = t
            axis = a
    return te, axis


@nb.njit(cache=True)
def _jump(o, d, inv, t, dims, cell, tmax, step, ax, macro):
    """Move the walk to t, the exit from the macro cell of ``cell`` through axis ``ax``: the
    cell there, never behind the old one along the direction, and past the macro cell on
    ``ax`` (so every jump makes progress whatever the rounding). False: past S's box."""
    m0 = (cell[ax] // macro) * macro
    nxt = m0 + macro if step[ax] > 0 else m0 - 1
    if nxt < 0 or nxt > dims[ax] - 2.0:
        return False
    for a in range(3):
        x = o[a] + t * d[a]
        c = int(np.floor(x))
        if d[a] < 0.0 and x == c:
            c -= 1
        c = max(c, cell[a]) if step[a] > 0 else min(c, cell[a])
        if a == ax:
            c = max(c, nxt) if step[a] > 0 else min(c, nxt)
        cell[a] = min(max(c, 0), int(dims[a]) - 2)
        _set_tmax(o, d, inv, cell, a, tmax)
    return True


@nb.njit(cache=True)
def _one_sign(b, n):
    """True if every b_i > 0 or every b_i < 0 (then p has no root in [0, 1])."""
    pos = b[0] > 0.0
    for i in range(n + 1):
        if b[i] == 0.0 or (b[i] > 0.0) != pos:
            return False
    return True


@nb.njit(cache=True)
def _root_in_cell(vals, cell, o, d, t0, t1, iso, cubic, u0, u1, b, roots, work, stack, a_s,
                  d_s):
    """The first root in [t0, t1] of the interpolant along the ray in ``cell``, or -1.0."""
    for a in range(3):
        u0[a] = o[a] + t0 * d[a] - cell[a]
        u1[a] = o[a] + t1 * d[a] - cell[a]
    if cubic:
        tricubic_segment(vals, cell[0], cell[1], cell[2], u0, u1, iso, b, work)
        tau = first_root(b, 9, stack, a_s, d_s)
    else:
        trilinear_segment(vals, cell[0], cell[1], cell[2], u0, u1, iso, b, work)
        if _one_sign(b, 3):
            return -1.0                 # the hull excludes zero: no root (convex hull)
        c0, c1, c2, c3 = bernstein3_to_power(b)
        n = robust_in(c0, c1, c2, c3, 0.0, 1.0, roots)
        tau = roots[0] if n > 0 else -1.0
    if tau < 0.0:
        return -1.0
    return t0 + tau * (t1 - t0)


@nb.njit(cache=True, nogil=True)
def trace_rows(r0, r1, vals, code, macro, down, right, centre, radius, m, ws, iso, cubic, mask,
               depth, grad, tested, skipped):
    """Trace the image rows r0..r1-1 (module doc); ``grad`` gets the camera-frame gradient
    (depth, down, right) of the interpolant at each hit (a cap: its face's axis). ``code`` per
    S cell: :data:`TEST` (form and solve), :data:`SKIP_CELL` (its interval excludes iso),
    :data:`SKIP_MACRO` (its macro cell's interval does; all zero: no skipping)."""
    dims = np.array([float(n) for n in vals.shape])
    d = np.empty(3)
    inv = np.empty(3)
    for a in range(3):
        d[a] = m[a, 0] / ws[a]
        inv[a] = 1.0 / d[a] if d[a] != 0.0 else np.inf
    o = np.empty(3)
    cell = np.empty(3, np.int64)
    tmax = np.empty(3)
    step = np.empty(3, np.int64)
    for a in range(3):
        step[a] = 1 if d[a] > 0.0 else -1
    u0 = np.empty(3)
    u1 = np.empty(3)
    b = np.empty(10)
    roots = np.empty(3)
    vg = np.empty(4)
    work = np.empty((14, 10))
    stack, a_s, d_s = root_workspace()
    for r in range(r0, r1):
        for c in range(right.shape[0]):
            for a in range(3):
                w = centre[a] - radius * m[a, 0] + down[r] * m[a, 1] + right[c] * m[a, 2]
                o[a] = w / ws[a]
            t_in, t_out, face = box_interval(o, d, dims)
            if t_out < t_in:
                continue
            _start_cell(o, d, inv, t_in, dims, cell, tmax)
            for a in range(3):
                u0[a] = o[a] + t_in * d[a] - cell[a]
            value_gradient(vals, cell[0], cell[1], cell[2], u0[0], u0[1], u0[2], cubic, vg,
                           work)
            if vg[0] > iso:                       # a cap: the solid is closed by S's box
                mask[r, c] = True
                depth[r, c] = t_in
                if face < 0:
                    grad[r, c, 0] = 1.0
                else:
                    for k in range(3):
                        grad[r, c, k] = m[face, k]
                continue
            t0 = t_in
            ntest = 0
            nskip = 0
            while True:
                kind = code[cell[0], cell[1], cell[2]]
                if kind == SKIP_MACRO:
                    te, ax = _macro_exit(o, d, inv, cell, macro, dims)
                    nskip += 1
                    if te >= t_out or not _jump(o, d, inv, te, dims, cell, tmax, step, ax,
                                                macro):
                        break
                    t0 = _entry(o, d, inv, cell, t_in)
                    continue
                t1 = min(min(tmax[0], tmax[1]), min(tmax[2], t_out))
                if t1 > t0 and kind == TEST:
                    ntest += 1
                    t_hit = _root_in_cell(vals, cell, o, d, t0, t1, iso, cubic, u0, u1, b,
                                          roots, work, stack, a_s, d_s)
                    if t_hit >= 0.0:
                        mask[r, c] = True
                        depth[r, c] = t_hit
                        for a in range(3):
                            u0[a] = o[a] + t_hit * d[a] - cell[a]
                        value_gradient(vals, cell[0], cell[1], cell[2], u0[0], u0[1], u0[2],
                                       cubic, vg, work)
                        for k in range(3):      # world gradient, then camera = M^T world
                            grad[r, c, k] = (m[0, k] * vg[1] / ws[0] + m[1, k] * vg[2] / ws[1]
                                             + m[2, k] * vg[3] / ws[2])
                        break
                elif t1 > t0:
                    nskip += 1
                if t1 >= t_out:
                    break
                a = 0 if tmax[0] <= tmax[1] and tmax[0] <= tmax[2] else (
                    1 if tmax[1] <= tmax[2] else 2)
                # the next cell's entry, _entry(cell) bit for bit: the exit through axis a
                # is the same expression, the other axes' entries are at most t0
                t0 = max(t0, tmax[a])
                cell[a] += step[a]
                if cell[a] < 0 or cell[a] > dims[a] - 2.0:
                    break
                _set_tmax(o, d, inv, cell, a, tmax)
            tested[r, c] = ntest
            skipped[r, c] = nskip
