"""A proven interval for Hardy's multiquadric resampler over each S cell.

At a point p of S cell c, :func:`methods.resamplers.hardy.resample_hardy` estimates
``f(p) = sum_i f_i w_i(p)`` with the cell's 64 clamped stencil values f_i and the weights
``w(p) = ainv.T @ phi(p)``, ``phi_m(p) = sqrt(|p - p_m|^2 + R^2)``, which depend only on the
spacing and R^2. With ``c = (max f + min f) / 2`` and ``r = (max f - min f) / 2``,
``f(p) = c s(p) + sum_i w_i(p) (f_i - c)`` with ``s = sum_i w_i``, so

    f(p) in c [s_lo, s_hi] + [-r Lambda, r Lambda],

``Lambda >= sup_p sum_i |w_i(p)|`` (the Lebesgue constant of the cell), ``s_lo <= inf_p s(p)``,
``s_hi >= sup_p s(p)``. :func:`lebesgue_bounds` proves the three numbers over the whole cell by
branch and bound, :func:`cell_bounds` applies them to every cell of S.

The bound on a box of the fraction cube (centre q, half-widths d in world units, |d| its
diagonal half-length) is a Taylor model with a proven remainder, for ``g = sum_m k_m phi_m``:

* first order: every ``phi_m`` is convex with ``||Hess phi_m(x)||_2 = 1 / phi_m(x) <= H_m =
  1 / sqrt(dist(p_m, box)^2 + R^2)``, so ``0 <= phi_m(p) - phi_m(q) - grad phi_m(q).(p - q)
  <= |d|^2 H_m / 2`` and ``g(p) <= g(q) + sum_a |d_a dg/dx_a(q)| + |d|^2 / 2 sum_m max(k_m, 0)
  H_m``;
* second order: g's exact Hessian at q (its quadratic form bounded term by term over the box)
  and a third-order remainder ``|d|^3 / 6 sum_m |k_m| sup_box |D^3 phi_m[u, u, u]|`` with
  ``|D^3 phi_m[u, u, u]| <= 2 / (sqrt(3) phi_m^2) <= 2 H_m^2 / sqrt(3)`` for unit u;

the box's bound is the smaller of the two. The weights' coefficients ``ainv`` are large and of
both signs (cond(A) ~ 1e3..1e5), so the remainder of the first-order model is pessimistic; the
second-order one shrinks as |d|^3 and keeps the search a few hundred boxes deep.

For ``sum_i |w_i|`` the box's bound is the smaller of (i) the bounds of every ``w_i`` and
``-w_i``, summed, and (ii) the bound of the single smooth function ``g = sum_i sigma_i w_i``
with the signs ``sigma_i`` of ``w_i(q)``, plus ``2 max(0, -sigma_i w_i)`` for each weight whose
sign may change on the box. (ii) is second-order at an interior maximum (there the gradients of
the ``|w_i|`` cancel), which (i) is not. A box is closed once its bound is within ``RTOL`` of the
best value found at a box's centre or at the corner its linear model favours; the answer is the
largest bound of the closed boxes (at most ``(1 + RTOL)`` times that value). The stencil is
symmetric about the cell's centre (each axis' reflection t -> 1 - t maps the sites onto
themselves and the weights onto each other), so the half cube [0, 1/2]^3 is searched.

What the proof takes as exact: ``ainv`` as stored (the resampler's own matrix, not the exact
inverse of A: the bound is of the weights the resampler uses); the search's own float64
arithmetic is covered by ``SAFETY``, the resampler's rounding by :func:`cell_bounds`' margin.
"""

from __future__ import annotations

import functools

import numpy as np

from isobench.methods.resamplers.hardy import default_r2, hardy_inverse, stencil_sites

#: relative tolerance of the branch and bound: a box is not split once its upper bound is
#: within this fraction of the best value found (for s: of the best value's distance from 1)
RTOL = 1e-3
#: final relative margin on the three numbers for the rounding of the search's own arithmetic
SAFETY = 1e-9
#: relative margin of :func:`cell_bounds` for the rounding of alpha and of the 64-term sum
ROUND_MARGIN = 1e-6
#: boxes evaluated at once (memory: about 64 * 3 * 8 bytes * a few per box)
CHUNK = 8192
MAX_LEVELS = 40
#: cells per slab of :func:`cell_bounds`' float64 arithmetic
SLAB_CELLS = 1 << 18


def _key(world_scale, r2):
    # exact floats, not rounded ones: the bound must be that of the very ``ainv`` the resampler
    # uses (``hardy_inverse`` caches on the same exact key), and cond(A) ~ 1e4..1e5 would turn a
    # 1e-12 change of r2 into a change of the weights far above SAFETY
    ws = tuple(float(x) for x in world_scale)
    r2 = default_r2(ws) if r2 is None else float(r2)
    return ws, r2


def _geometry(q, d, sites, r2):
    """phi (N, 64) at the centres, its gradient's three components (N, 64) each, H (N, 64) on
    the boxes of half-widths ``d`` (3,), and phi's Hessian at the centres ({(a, b): (N, 64)})."""
    diff = [q[:, a, None] - sites[None, :, a] for a in range(3)]
    phi = np.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2] + r2)
    inv = 1.0 / phi
    gphi = [x * inv for x in diff]
    gap = [np.maximum(np.abs(x) - d[a], 0.0) for a, x in enumerate(diff)]
    h = 1.0 / np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2] + r2)
    # the Hessian of phi_m at the centre: delta_ab / phi - x_a x_b / phi^3 (x = q - p_m)
    inv3 = inv * inv * inv
    hess = {(a, b): (inv if a == b else 0.0) - diff[a] * diff[b] * inv3
            for a in range(3) for b in range(a, 3)}
    return phi, gphi, h, hess


def _phi(p, sites, r2):
    diff = [p[:, a, None] - sites[None, :, a] for a in range(3)]
    return np.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2] + r2)


def _second_order(val, grad, hk, k_abs_h2, d, rho):
    """Upper bound of ``g`` on the boxes from its value, gradient (N, 3) and Hessian
    ({(a, b): (N,)}) at the centres and ``k_abs_h2 = sum_m |k_m| H_m^2``: the quadratic model's
    maximum over the box (bounded term by term) plus the third-order remainder
    ``|d|^3 / 6 * sum_m |k_m| sup |D^3 phi_m[u, u, u]|``, where along any unit direction u
    ``|D^3 phi_m[u, u, u]| = 3 c |t| / phi^5 <= 2 / (sqrt(3) phi_m^2) <= 2 H_m^2 / sqrt(3)``
    (``t`` = u.(x - p_m), ``c = phi^2 - t^2``, the maximum at ``t = phi / sqrt(3)``)."""
    quad = 0.0
    for (a, b), hab in hk.items():
        if a == b:
            quad = quad + 0.5 * np.maximum(hab, 0.0) * d[a] * d[a]
        else:
            quad = quad + np.abs(hab) * d[a] * d[b]        # the (a, b) and (b, a) terms
    rem3 = (2.0 * rho) ** 1.5 / 6.0 * (2.0 / np.sqrt(3.0)) * k_abs_h2
    return val + np.abs(grad) @ d + quad + rem3


class _Objective:
    """What is maximised: ``sum_i |w_i|`` (``k is None``) or ``sum_m k_m phi_m``."""

    def __init__(self, ainv, sites, r2, k=None, base=None):
        self.a = ainv
        self.apos = np.maximum(ainv, 0.0)
        self.aneg = np.maximum(-ainv, 0.0)
        self.aabs = np.abs(ainv)
        self.sites = sites
        self.r2 = r2
        self.k = k
        self.kpos = None if k is None else np.maximum(k, 0.0)
        self.kabs = None if k is None else np.abs(k)
        self.base = base

    def tol(self, best):
        if self.base is None:
            return RTOL * abs(best)
        return RTOL * max(abs(best - self.base), 1e-4)

    def value(self, p):
        phi = _phi(p, self.sites, self.r2)
        if self.k is None:
            return np.abs(phi @ self.a).sum(1)
        return phi @ self.k

    def boxes(self, q, d):
        """For boxes of centres ``q`` (N, 3) and half-widths ``d`` (3,), world units: (the
        value at the centre, an upper bound on the box, the corner the linear model favours)."""
        phi, gphi, h, hess = _geometry(q, d, self.sites, self.r2)
        rho = 0.5 * float(d @ d)
        h2 = h * h
        if self.k is not None:
            val = phi @ self.k
            grad = np.stack([g @ self.k for g in gphi], axis=1)            # (N, 3)
            ub = val + np.abs(grad) @ d + rho * (h @ self.kpos)
            hk = {ab: x @ self.k for ab, x in hess.items()}
            ub = np.minimum(ub, _second_order(val, grad, hk, h2 @ self.kabs, d, rho))
            return val, ub, q + d * np.sign(grad)
        w = phi @ self.a                                                   # (N, 64)
        gw = [g @ self.a for g in gphi]                                    # 3 x (N, 64)
        lin = d[0] * np.abs(gw[0]) + d[1] * np.abs(gw[1]) + d[2] * np.abs(gw[2])
        ep = rho * (h @ self.apos)                         # bound of w_i's remainder
        en = rho * (h @ self.aneg)                         # ... and of -w_i's
        # or, second order: the quadratic term of each w_i over the box and the third-order
        # remainder (symmetric in sign), taken where they are smaller
        quad = 0.0
        for (a, b), x in hess.items():
            hw = x @ self.a
            quad = quad + (0.5 * np.abs(hw) * d[a] * d[a] if a == b
                           else np.abs(hw) * d[a] * d[b])
        rem3 = (2.0 * rho) ** 1.5 / 6.0 * (2.0 / np.sqrt(3.0)) * (h2 @ self.aabs)
        ep = np.minimum(ep, quad + rem3)
        en = np.minimum(en, quad + rem3)
        aw = np.abs(w)
        # (i) each |w_i| on its own
        ub1 = (np.maximum(w + ep, en - w) + lin).sum(1)
        # (ii) the signed sum g = sum_i sigma_i w_i plus the weights that may change sign
        pos = w >= 0.0
        sig = np.where(pos, 1.0, -1.0)
        kg = sig @ self.a.T                                                # g's k_m, per box
        gg = np.stack([(x * sig).sum(1) for x in gw], axis=1)              # (N, 3)
        rem_g = rho * (np.maximum(kg, 0.0) * h).sum(1)
        flip = lin - aw + np.where(pos, en, ep)                            # bound of -sigma_i w_i
        corr = 2.0 * np.maximum(flip, 0.0).sum(1)
        val = aw.sum(1)
        ub2 = val + np.abs(gg) @ d + rem_g + corr
        # (iii) as (ii), with g's Hessian at the centre and a third-order remainder
        hk = {ab: (x * kg).sum(1) for ab, x in hess.items()}
        ub3 = _second_order(val, gg, hk, (np.abs(kg) * h2).sum(1), d, rho) + corr
        return val, np.minimum(np.minimum(ub1, ub2), ub3), q + d * np.sign(gg)


def _maximise(obj, ws, full, n0=4):
    """Branch and bound of ``obj`` over the fraction cube (or its lower half, by symmetry).

    Returns (upper bound, best value found, boxes evaluated)."""
    ws = np.asarray(ws, np.float64)
    extent = 1.0 if full else 0.5
    hw = extent / (2 * n0)
    g = (np.arange(n0) * 2 + 1) * hw
    zz, yy, xx = np.meshgrid(g, g, g, indexing="ij")
    centres = np.stack([zz.ravel(), yy.ravel(), xx.ravel()], axis=1)   # fractions
    best = -np.inf
    bound = -np.inf              # the largest upper bound of the boxes already closed
    evaluated = 0
    offsets = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    for _level in range(MAX_LEVELS):
        n = len(centres)
        evaluated += n
        d = hw * ws
        vals = np.empty(n)
        ubs = np.empty(n)
        for s in range(0, n, CHUNK):
            q = centres[s:s + CHUNK] * ws
            v, ub, corner = obj.boxes(q, d)
            vals[s:s + CHUNK] = v
            ubs[s:s + CHUNK] = ub
            best = max(best, float(v.max()), float(obj.value(corner).max()))
        keep = ubs > best + obj.tol(best)
        if (~keep).any():
            bound = max(bound, float(ubs[~keep].max()))
        if not keep.any():
            break
        hw *= 0.5
        centres = (centres[keep][:, None, :] + hw * offsets[None, :, :]).reshape(-1, 3)
    else:
        # the search was cut off: the open boxes' upper bounds still bound the maximum
        bound = max(bound, float(ubs[keep].max()))
    return max(bound, best), best, evaluated


def _search(ws, r2, full=False):
    ainv = hardy_inverse(ws, r2)[0]
    sites = stencil_sites(ws)
    ksum = ainv.sum(1)                       # s = sum_i w_i = sum_m (sum_i ainv[m, i]) phi_m
    lam = _maximise(_Objective(ainv, sites, r2), ws, full)
    shi = _maximise(_Objective(ainv, sites, r2, ksum, 1.0), ws, full)
    slo = _maximise(_Objective(ainv, sites, r2, -ksum, -1.0), ws, full)
    return lam, shi, slo


def _phi_max(ws, r2):
    """Per site, the largest phi_m over the cell [0, ws]."""
    sites = stencil_sites(ws)
    far = np.maximum(np.abs(sites), np.abs(sites - np.asarray(ws)))
    return np.sqrt((far * far).sum(1) + r2)


def asymmetry(world_scale=(1.0, 1.0, 1.0), r2: float | None = None) -> float:
    """How far the stored ``ainv`` is from the stencil's reflection symmetry: the largest, over
    the 7 reflections P (of one, two or three axes), of ``sum_m phi_max_m sum_i |(P ainv
    P^T - ainv)_mi|``, which bounds the change of ``sum_i |w_i|`` and of ``s`` between a point
    of the cell and its mirror image computed with the mirrored matrix. ``inv`` pivots, so the
    stored inverse is symmetric only to about cond(A) eps."""
    ws, r2 = _key(world_scale, r2)
    ainv = hardy_inverse(ws, r2)[0]
    idx = np.arange(64).reshape(4, 4, 4)
    pmax = _phi_max(ws, r2)
    worst = 0.0
    for axes in ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2)):
        perm = np.flip(idx, axis=axes).ravel()
        delta = ainv[np.ix_(perm, perm)] - ainv
        worst = max(worst, float(pmax @ np.abs(delta).sum(1)))
    return worst


@functools.lru_cache(maxsize=64)
def _lebesgue(ws: tuple, r2: float, full: bool):
    lam, shi, slo = _search(ws, r2, full)
    # the half cube stands for the whole one only as far as the stored ainv is symmetric; the
    # float64 rounding of the weights' sums (phi @ ainv, its derivatives) is about
    # _rounding(ws, r2) in absolute terms, taken twice
    extra = (0.0 if full else asymmetry(ws, r2)) + 2.0 * _rounding(ws, r2)

    def up(m):
        return m + extra + SAFETY * abs(m)

    return up(lam[0]), -up(slo[0]), up(shi[0])


def lebesgue_bounds(world_scale=(1.0, 1.0, 1.0), r2: float | None = None, *, full: bool = False):
    """Proven ``(Lambda, s_lo, s_hi)`` of Hardy's weights over an S cell (module docstring).

    ``Lambda >= sup_p sum_i |w_i(p)|``, ``s_lo <= inf_p s(p) <= sup_p s(p) <= s_hi`` with
    ``s = sum_i w_i``, over the whole cell, for spacing ``world_scale`` and ``r2`` (default
    :func:`methods.resamplers.hardy.default_r2`). Each is within about ``RTOL`` of the true
    extremum (for s: of its distance from 1). ``full`` searches the whole cube instead of the
    half cube that the stencil's symmetry allows (for tests). Cached.
    """
    ws, r2 = _key(world_scale, r2)
    hardy_inverse(ws, r2)                    # validates r2 (InputError)
    return _lebesgue(ws, r2, bool(full))


@functools.lru_cache(maxsize=64)
def _rounding(ws: tuple, r2: float) -> float:
    """A relative bound (to max |f_i|) on the float64 rounding of ``alpha = ainv f`` and of
    ``sum_m alpha_m phi_m``: about 2 gamma_67 sup_p sum_m phi_m(p) sum_j |ainv[m, j]|."""
    ainv = hardy_inverse(ws, r2)[0]
    kappa = float(_phi_max(ws, r2) @ np.abs(ainv).sum(1))
    u = np.finfo(np.float64).eps / 2
    gamma = 70 * u / (1 - 70 * u)
    return 2.0 * gamma * kappa


def _window(a, axis, op):
    """Per cell along ``axis`` the ``op`` (np.minimum / np.maximum) over vertices c-1..c+2,
    clamped to the array (output length n - 1)."""
    n = a.shape[axis]
    if n < 2:
        shape = list(a.shape)
        shape[axis] = 0
        return np.empty(shape, a.dtype)
    pad = [(0, 0)] * a.ndim
    pad[axis] = (1, 1)
    p = np.pad(a, pad, mode="edge")

    def sl(k):
        idx = [slice(None)] * a.ndim
        idx[axis] = slice(k, k + n - 1)
        return p[tuple(idx)]

    return op(op(sl(0), sl(1)), op(sl(2), sl(3)))


def _stencil_extrema(values):
    """Per S cell the min and max of its 64-point clamped stencil in the values' own floating
    dtype (exact): running min / max of 4 along each axis in turn."""
    v = np.asarray(values)
    if not np.issubdtype(v.dtype, np.floating):
        v = v.astype(np.float64)
    lo, hi = v, v
    for ax in range(v.ndim):
        lo = _window(lo, ax, np.minimum)
        hi = _window(hi, ax, np.maximum)
    return lo, hi


def stencil_min_max(values):
    """Per S cell the min and max of its 64-point clamped stencil (float64, cell shape): the
    vertices c-1 .. c+2 of every axis, clamped to S, as
    :func:`methods.resamplers.hardy.gather_stencil` gathers them."""
    lo, hi = _stencil_extrema(values)
    return lo.astype(np.float64), hi.astype(np.float64)


def cell_bounds(values, world_scale=(1.0, 1.0, 1.0), r2: float | None = None):
    """Per S cell an interval ``(lo, hi)`` (float32, shape n - 1 per axis) that holds Hardy's
    estimate everywhere in the cell: ``c [s_lo, s_hi] + [-r Lambda, r Lambda]`` from the
    min and max of the cell's 64-point clamped stencil (:func:`lebesgue_bounds`), widened by
    ``ROUND_MARGIN`` (or a larger proven rounding bound) of the cell's magnitude and rounded
    outward to float32.
    """
    ws, r2 = _key(world_scale, r2)
    lam, s_lo, s_hi = lebesgue_bounds(ws, r2)
    rel = max(ROUND_MARGIN, _rounding(ws, r2))
    # the stencil's min / max in the values' own dtype (exact), the arithmetic in float64 a
    # slab of cells at a time (its temporaries stay small)
    mins, maxs = _stencil_extrema(values)
    lo32 = np.empty(mins.shape, np.float32)
    hi32 = np.empty(mins.shape, np.float32)
    step = max(1, SLAB_CELLS // max(1, int(np.prod(mins.shape[1:]))))
    for z in range(0, mins.shape[0], step):
        vmin = mins[z:z + step].astype(np.float64)
        vmax = maxs[z:z + step].astype(np.float64)
        c = 0.5 * (vmax + vmin)
        r = 0.5 * (vmax - vmin)
        a, b = c * s_lo, c * s_hi
        lo = np.minimum(a, b) - r * lam
        hi = np.maximum(a, b) + r * lam
        scale = np.maximum(np.maximum(np.abs(lo), np.abs(hi)),
                           np.maximum(np.abs(vmin), np.abs(vmax)))
        lo -= rel * scale
        hi += rel * scale
        l32 = lo.astype(np.float32)
        h32 = hi.astype(np.float32)
        lo32[z:z + step] = np.where(l32 > lo, np.nextafter(l32, np.float32(-np.inf)), l32)
        hi32[z:z + step] = np.where(h32 < hi, np.nextafter(h32, np.float32(np.inf)), h32)
    return lo32, hi32
