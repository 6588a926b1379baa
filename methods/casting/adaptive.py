"""The adaptive-degree caster: trilinear cells where they are within TOL of tricubic, tricubic
elsewhere, watertight where the degree changes (issue 13, item 2).

LaMar, Hamann & Joy (1999), Section 8: "methods to smoothly approximate these regions by
high-degree schemes do not improve smoothness ... we could use low-degree schemes in such
regions". The degree is chosen per *brick* of T cells (:mod:`methods.tracers.adaptive`: from the
Bernstein coefficients of the difference of the two patches, a proven bound). This module holds
the tolerance's syntax (imported by the registry: no numerics here) and the caster kernel of
the ``adaptive`` tracer, rendered by :func:`methods.casting.caster.kernel_for` like the shared
one (the tracer module names this template as its ``KERNEL_TEMPLATE``).

*The kernel* is the shared caster's (:data:`methods.casting.caster.KERNEL_TEMPLATE`: the same
box clipping, caps, two passes, interval skipping, snapping and counters) with two
interpolants per ray: for the pixel (jf, fi) both the bicubic profile ``gC_k`` (Catmull-Rom
weights, stencil k-1 .. k+2) and the bilinear one ``gL_k`` (stencil k, k+1) are kept, and each
cell k uses the one of its brick's degree ``deg[j0 // B, i0 // B, k // B]`` (1: trilinear,
0: tricubic). Every operation of a tricubic cell is the shared kernel's for the tricubic tracer
and of a trilinear cell the shared kernel's for the trilinear tracer, in the same order, so an
all-tricubic map gives the catmull-rom/tricubic image bit for bit and an all-trilinear map the
catmull-rom/trilinear image.

*Watertight where the degree changes.* Rays run along T's k axis, so a ray stays in its column
(j0, i0) of cells: the lateral faces between columns are never crossed by a ray, and the only
place a ray passes from one degree to the other is a k-face, the plane k between cells k-1 and
k of different degree. Along the ray the function is then piecewise: continuous inside each run
of cells of one degree (trilinear and Catmull-Rom patches are C0 across k-faces of one degree)
and with one jump at each degree face, from f(k-) = g_k of cell k-1's degree to f(k+) = g_k of
cell k's (both patches interpolate their profile at the plane: a Catmull-Rom segment is g_k at
its ends, a linear one too). Both are interpolants of the same T values of plane k and differ
by less than TOL there (the brick bound holds on the brick's faces). The rendered solid is
{f > iso}; the ray enters it at the first point where f passes from <= iso to > iso, which is
either a root inside a cell (found by the root solver, as in the shared kernel) or a degree face
where ``(f(k-) > iso) != (f(k+) > iso)``: there the kernel reports the hit *at the face*
(depth k, the normal of the entered cell's interpolant at t = 0). So every ray that enters the
piecewise solid finds its first entry: no ray passes between the two degrees (no crack and no
pinhole at brick borders), and the surface moves by at most TOL / |grad f| from either degree's.

*Skipping stays exact.* Cells are bounded by the tricubic hull of their 64 Bernstein
coefficients (:mod:`methods.tracers.tricubic`), which holds the trilinear patch as well (its 8
vertex values are the hull's corner coefficients). Both f(k-) and f(k+) lie in the hull of cell
k *and* in that of cell k-1: the trilinear face values are the bilinear patch of the 4 shared
vertices, which both cells' trilinear patches take on the face, and the tricubic face values are
the bicubic patch of plane k, which both cells' tricubic patches take on it. So a jump across
iso at face k implies that neither cell's interval excludes iso: a skipped cell (or one outside
a sparse plan) borders no crossing face, and the face test is needed only in tested cells.
The sparse plan and the background ranges are the tricubic tracer's (same stencil, overshoot
(4/3)^3 >= 1), so they hold for both degrees.

*TOL* is relative to the data range of S (max - min of the volume the methods see): ``0.01``
or ``1%`` are 1 % of the range (:func:`tolerance`). 0 gives tricubic everywhere (a brick is
trilinear only where its bound is strictly below TOL).
"""

from __future__ import annotations

import math

from isobench.methods.errors import InputError

#: The default tolerance (a fraction of the data range) and the default TOL sweep.
DEFAULT_TOL = 0.01
TOL_SWEEP = (0.0, 0.001, 0.01, 0.03, 0.1)


def tolerance(value, name: str = "tol") -> float:
    """A :attr:`methods.registry.Param.check`: the adaptive tolerance as a fraction of the data
    range, from a number >= 0 (``0.01``) or a percentage (``"1%"``); else InputError."""
    v = math.nan
    if isinstance(value, str):
        text = value.strip()
        try:
            v = float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
        except ValueError:
            v = math.nan
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise InputError(f"{name}: expected a tolerance >= 0 relative to the data range, as a "
                         f"fraction (0.01) or a percentage (1%), got {value!r}")
    return v


KERNEL_TEMPLATE = '''\
# Generated by methods.casting.caster from methods.casting.adaptive for tracer module {module},
# solver {solver}. Do not edit.
# Sources it depends on (numba's cache does not track them): {dependencies}
import numba as nb
import numpy as np

from isobench.methods.catmull_rom import dweights as _dweights_c
from isobench.methods.catmull_rom import segment as _segment_c
from isobench.methods.catmull_rom import weights as _weights_c
from isobench.methods.tracers.trilinear import dweights as _dweights_l
from isobench.methods.tracers.trilinear import segment as _segment_l
from isobench.methods.tracers.trilinear import weights as _weights_l
from {module} import BRICK
from isobench.methods.casting.box import box_interval as _box_interval
from isobench.methods.casting.box import record_cap as _record_cap
from isobench.methods.resamplers.shared import clampi
from {solver_module} import {solver_attr} as _solve


@nb.njit(cache=True, inline="always")
def _plane4(t, kk, jidx, iidx, wj, wi):
    # the shared kernel's _plane for 4 and for 2 taps (constant loops, the same sums)
    acc = 0.0
    for a in range(4):
        s = 0.0
        for b in range(4):
            s += wi[b] * t[jidx[a], iidx[b], kk]
        acc += wj[a] * s
    return acc


@nb.njit(cache=True, inline="always")
def _plane2(t, kk, jidx, iidx, wj, wi):
    acc = 0.0
    for a in range(2):
        s = 0.0
        for b in range(2):
            s += wi[b] * t[jidx[a], iidx[b], kk]
        acc += wj[a] * s
    return acc


@nb.njit(cache=True, inline="always")
def _value(t, kk, jidx, iidx, wj, wi, prof, have, stamp, iso, snap, cubic):
    # the bicubic (cubic) or bilinear profile at plane kk, cached per pixel, snapped to iso
    # within rounding
    if have[kk] != stamp:
        v = _plane4(t, kk, jidx, iidx, wj, wi) if cubic else _plane2(t, kk, jidx, iidx, wj, wi)
        if abs(v - iso) <= snap * max(abs(v), abs(iso)):
            v = iso
        prof[kk] = v
        have[kk] = stamp
    return prof[kk]


@nb.njit(cache=True, inline="always")
def _cell(t, k, cubic, jc, ic, wjc, wic, pc, hc, gc, jl, il, wjl, wil, pl, hl, gl, stamp,
          iso, snap):
    # the power-basis segment of cell k in its degree, its profile into gc or gl
    nk = t.shape[2]
    if cubic:
        for p in range(4):
            gc[p] = _value(t, clampi(k - 1 + p, nk), jc, ic, wjc, wic, pc, hc, stamp, iso,
                           snap, True)
        return _segment_c(gc)
    for p in range(2):
        gl[p] = _value(t, clampi(k + p, nk), jl, il, wjl, wil, pl, hl, stamp, iso, snap, False)
    return _segment_l(gl)


@nb.njit(cache=True, inline="always")
def _gradient(t, k, lo, tt, jidx, iidx, wj, dwj, wi, dwi, wk, dwk, g, cubic):
    # the gradient (k, j, i) of the cell's interpolant at t = tt (the shared kernel's sums)
    nk = t.shape[2]
    n = g.shape[0]
    if cubic:
        _weights_c(tt, wk)
        _dweights_c(tt, dwk)
    else:
        _weights_l(tt, wk)
        _dweights_l(tt, dwk)
    gk = 0.0
    gj = 0.0
    gi = 0.0
    for p in range(n):
        kk = clampi(k + lo + p, nk)
        gk += dwk[p] * g[p]
        sj = 0.0
        si = 0.0
        for q in range(n):
            for b in range(n):
                val = t[jidx[q], iidx[b], kk]
                sj += dwj[q] * wi[b] * val
                si += wj[q] * dwi[b] * val
        gj += wk[p] * sj
        gi += wk[p] * si
    return gk, gj, gi


@nb.njit(cache=True, nogil=True)
def cast(r0, r1, t, cell_lo, cell_hi, first, done, base, cstart, cstop, jrow, icol, iso, snap,
         skip, a, m, s_shape, mask, kpos, grad, tested, skipped, need, walk, caps_only, jb,
         nj_all, sure, deg):
    # The shared kernel's contract (methods.casting.caster), plus deg: the degree of every
    # brick of B^3 cells (1 trilinear, 0 tricubic), indexed [j0 // B, i0 // B, k // B].
    ni, nk = t.shape[1], t.shape[2]
    nj = nj_all                         # t holds T's rows from jb on
    width = icol.shape[0]
    for r in range(r0, r1):
        jf = jrow[r]
        if not (jf >= 0.0 and jf <= nj - 1.0):
            continue
        j0 = min(int(np.floor(jf)), nj - 2)
        jcell = j0 - jb                # j0's row in t's band
        wjc = np.empty(4)
        dwjc = np.empty(4)
        wic = np.empty(4)
        dwic = np.empty(4)
        wkc = np.empty(4)
        dwkc = np.empty(4)
        jc = np.empty(4, np.int64)
        ic = np.empty(4, np.int64)
        wjl = np.empty(2)
        dwjl = np.empty(2)
        wil = np.empty(2)
        dwil = np.empty(2)
        wkl = np.empty(2)
        dwkl = np.empty(2)
        jl = np.empty(2, np.int64)
        il = np.empty(2, np.int64)
        _weights_c(jf - j0, wjc)
        _dweights_c(jf - j0, dwjc)
        _weights_l(jf - j0, wjl)
        _dweights_l(jf - j0, dwjl)
        for q in range(4):
            jc[q] = clampi(j0 - 1 + q, nj) - jb
        for q in range(2):
            jl[q] = clampi(j0 + q, nj) - jb
        pc = np.empty(nk)
        hc = np.zeros(nk, np.int64)
        pl = np.empty(nk)
        hl = np.zeros(nk, np.int64)
        gc = np.zeros(4)
        gl = np.zeros(2)
        roots = np.empty(3)
        dj = deg[j0 // BRICK]
        for c in range(width):
            if not caps_only and not walk[r, c]:
                continue
            fi = icol[c]
            if not (fi >= 0.0 and fi <= ni - 1.0):
                continue
            i0 = min(int(np.floor(fi)), ni - 2)
            dcol = dj[i0 // BRICK]
            k_range0 = cstart[jcell, i0]
            k_range1 = cstop[jcell, i0]
            k_in, k_out, face = _box_interval(a, s_shape, jf, fi)
            k_in = max(k_in, 0.0)
            k_out = min(k_out, nk - 1.0)
            if caps_only and sure.shape[0] > 0 and sure[jcell, i0] and k_out >= k_in:
                _record_cap(r, c, k_in, face, m, mask, kpos, grad)
                continue
            if k_range1 <= k_range0 or k_out < k_in:
                continue
            _weights_c(fi - i0, wic)
            _weights_l(fi - i0, wil)
            for q in range(4):
                ic[q] = clampi(i0 - 1 + q, ni)
            for q in range(2):
                il[q] = clampi(i0 + q, ni)
            stamp = c + 1
            k_cell = min(int(np.floor(k_in)), nk - 2)
            if caps_only and k_cell >= k_range0 and k_cell < k_range1:
                cubic = dcol[k_cell // BRICK] == 0
                c0, c1, c2, c3 = _cell(t, k_cell, cubic, jc, ic, wjc, wic, pc, hc, gc, jl, il,
                                       wjl, wil, pl, hl, gl, stamp, iso, snap)
                tt = k_in - k_cell
                if c0 + tt * (c1 + tt * (c2 + tt * c3)) > iso:
                    _record_cap(r, c, k_in, face, m, mask, kpos, grad)
                    continue
            if caps_only:
                need[jcell, i0] = 1
                walk[r, c] = 1
                continue
            k_first = max(k_range0, k_cell)
            k_last = min(k_range1, int(np.floor(k_out)) + 1, nk - 1)
            if skip:
                fc = first[jcell, i0]
                if fc < 0:
                    skipped[r, c] = max(k_last - k_first, 0)
                    continue
                nskip = max(min(fc, k_last) - k_first, 0)
                k_first = max(k_first, fc)
            else:
                nskip = 0
            ntest = 0
            for k in range(k_first, k_last):
                if skip and k < done[jcell, i0] and (iso < cell_lo[jcell, i0, k - base[jcell, i0]]
                                                  or iso > cell_hi[jcell, i0, k - base[jcell, i0]]):
                    nskip += 1
                    continue
                ntest += 1
                cubic = dcol[k // BRICK] == 0
                hit_t = -1.0
                if k > k_in and k % BRICK == 0 and dcol[k // BRICK - 1] != dcol[k // BRICK]:
                    # a degree face inside the ray: f(k-), f(k+) are the two profiles at k
                    fl = _value(t, k, jl, il, wjl, wil, pl, hl, stamp, iso, snap, False)
                    fc3 = _value(t, k, jc, ic, wjc, wic, pc, hc, stamp, iso, snap, True)
                    before = fc3 if cubic else fl
                    after = fl if cubic else fc3
                    if (before > iso) != (after > iso):
                        hit_t = 0.0
                c0, c1, c2, c3 = _cell(t, k, cubic, jc, ic, wjc, wic, pc, hc, gc, jl, il, wjl,
                                       wil, pl, hl, gl, stamp, iso, snap)
                if hit_t < 0.0:
                    lo_t = max(k_in - k, 0.0)
                    hi_t = min(k_out - k, 1.0)
                    if hi_t < lo_t:
                        continue
                    n = _solve(c0 - iso, c1, c2, c3, lo_t, hi_t, roots)
                    if n == 0:
                        continue
                    hit_t = roots[0]
                mask[r, c] = True
                kpos[r, c] = k + hit_t
                if cubic:
                    _dweights_c(fi - i0, dwic)
                    gk, gj, gi = _gradient(t, k, -1, hit_t, jc, ic, wjc, dwjc, wic, dwic, wkc,
                                           dwkc, gc, True)
                else:
                    _dweights_l(fi - i0, dwil)
                    gk, gj, gi = _gradient(t, k, 0, hit_t, jl, il, wjl, dwjl, wil, dwil, wkl,
                                           dwkl, gl, False)
                grad[r, c, 0] = gk
                grad[r, c, 1] = gj
                grad[r, c, 2] = gi
                break
            tested[r, c] = ntest
            skipped[r, c] = nskip
'''
