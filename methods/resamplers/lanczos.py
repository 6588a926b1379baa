"""Lanczos-3 windowed-sinc resampling: 6 taps per axis, the 216-point stencil of the S cell.

Kernel (Duchon 1979; Turkowski 1990, "Filters for common resampling tasks"):
``L(x) = sinc(x) sinc(x / 3)`` for |x| < 3, else 0, with ``sinc(x) = sin(pi x) / (pi x)``. For a
point at fraction t in its S cell c (per axis), the taps are the samples c-2 .. c+3 at offsets
``o = -2 .. 3`` with raw weights ``l_o = L(t - o)``, normalised ``w_o = l_o / sum l`` so that
constants are reproduced exactly. L(0) = 1 and L(n) = 0 at the other integers, so the filter
interpolates S. The 3-D estimate is the tensor sum (:mod:`methods.resamplers.separable`); border
indices are clamped as for the other resamplers (S padded by 2 edge samples per side).

S-side bound (sparse T, :mod:`methods.casting.sparse`). Let the 6^3 stencil values of cell c lie in
``[m - h, m + h]``. As the weights sum to one, ``f - m = sum w_{pqr} (f_{pqr} - m)``, hence ``|f -
m| <= h sum |w_{pqr}| = h S1(w) S1(v) S1(u) <= W h`` with ``S1(t) = sum_o |w_o(t)|`` and ``W =
(max_t S1(t))^3``. :func:`overshoot_1d` bounds ``max_t S1`` rigorously: S1 = A / N with ``A = sum
|l_o|``, ``N = sum l_o``; ``|L'(x)| <= pi/2 + pi/6`` (|sinc'| <= pi/2 as ``sinc(x) =
int_{-1/2}^{1/2} cos(2 pi x s) ds``, |sinc| <= 1), so A and N are Lipschitz with constant ``K = 6 (2
pi / 3) = 4 pi`` and ``|S1'| <= K (A + N) / N^2``. On a grid of step d the maximum exceeds the
grid's by at most ``d/2`` times that derivative bound, evaluated with A's grid max plus ``K d/2``
and N's grid min minus ``K d/2``. (Numerically max S1 is 1.5436 at t = 1/2, so W is about 3.68.)
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np

from isobench.methods import per_volume
from isobench.methods.resamplers.separable import (
    SeparableField,
    outward_float32,
    resample_separable,
    separable_rows,
    window_extrema,
)
from isobench.methods.resamplers.shared import (
    band_shape,
    edge_padded,
    logical,
    prepare,
    vertex_ranges,
)

TAPS = 6
LO = -2
A = 3.0
#: grid points per unit t of :func:`overshoot_1d`
BOUND_GRID = 4096


@nb.njit(cache=True, nogil=True)
def _sinc(x):
    if x == 0.0:
        return 1.0
    if x == np.floor(x):                     # exact zeros at the other integers
        return 0.0
    return np.sin(np.pi * x) / (np.pi * x)


@nb.njit(cache=True, nogil=True)
def lanczos_weights(t, out):
    """The 6 normalised Lanczos-3 weights of the taps c-2 .. c+3 at fraction t in [0, 1]."""
    total = 0.0
    for m in range(TAPS):
        x = t - (LO + m)
        v = _sinc(x) * _sinc(x / A) if abs(x) < A else 0.0
        out[m] = v
        total += v
    for m in range(TAPS):
        out[m] /= total


def _sinc_np(x):
    """np.sinc with exact zeros at the non-zero integers (as :func:`_sinc`)."""
    return np.where((x == np.floor(x)) & (x != 0.0), 0.0, np.sinc(x))


def kernel(x):
    """L(x) = sinc(x) sinc(x/3) for |x| < 3, else 0 (numpy, vectorised)."""
    x = np.asarray(x, np.float64)
    return np.where(np.abs(x) < A, _sinc_np(x) * _sinc_np(x / A), 0.0)


def _dsinc(x):
    px = np.pi * x
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (np.cos(px) - np.sinc(x)) / x
    return np.where(x == 0.0, 0.0, d)


def weights_and_derivatives(t):
    """Normalised weights (N, 6) at fractions t (N,) and their derivatives d/dt."""
    x = np.asarray(t, np.float64)[:, None] - (LO + np.arange(TAPS))[None, :]
    inside = np.abs(x) < A
    raw = np.where(inside, _sinc_np(x) * _sinc_np(x / A), 0.0)
    draw = np.where(inside, _dsinc(x) * np.sinc(x / A) + np.sinc(x) * _dsinc(x / A) / A, 0.0)
    n = raw.sum(1, keepdims=True)
    dn = draw.sum(1, keepdims=True)
    return raw / n, (draw * n - raw * dn) / n**2


@functools.lru_cache(maxsize=1)
def overshoot_1d() -> float:
    """A proven upper bound of ``max_{t in [0,1]} sum_o |w_o(t)|`` (module docstring)."""
    t = np.linspace(0.0, 1.0, BOUND_GRID + 1)
    raw = kernel(t[:, None] - (LO + np.arange(TAPS))[None, :])
    a_sum = np.abs(raw).sum(1)
    n_sum = raw.sum(1)
    half = 0.5 / BOUND_GRID
    k = 6 * (2.0 * math.pi / 3.0)
    a_max = a_sum.max() + k * half
    n_min = n_sum.min() - k * half
    if not n_min > 0:                                  # pragma: no cover - a proof failure
        raise ArithmeticError("Lanczos-3: the weight sum is not bounded away from 0")
    slope = k * (a_max + n_min) / n_min**2
    return float((a_sum / n_sum).max() + slope * half)


def overshoot() -> float:
    """W = overshoot_1d()^3: the bound of the 3-D sum of absolute weights."""
    return overshoot_1d() ** 3


@nb.njit(nogil=True)       # not cacheable (methods.resamplers.separable.resample_separable)
def _rows(j0, j1, src, a, bg, reach, kstart, kstop, out, row0):
    separable_rows(j0, j1, src, -LO, TAPS, lanczos_weights, a, bg, reach, kstart, kstop, out, row0)


def resample_lanczos3(values, t_to_s, shape, background=None, dtype=np.float32,
                      world_scale=None, ranges=None, row0=0, rows=None):
    """Resample S at the vertices of T with the Lanczos-3 filter (module docstring).

    Same signature as :func:`methods.resamplers.trilinear.resample_trilinear`.
    """
    src, a, bg, out = prepare(values, t_to_s, band_shape(shape, row0, rows), background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    padded = per_volume.derived("lanczos padded", src, lambda: edge_padded(src, -LO))
    resample_separable(_rows, padded, a, bg, out, kstart, kstop, row0)
    return logical(out)


def cell_bounds(values):
    """The S-side bound: per S cell, ``[m - W h, m + W h]`` of its 6^3 stencil (module
    docstring), float32 rounded outward."""
    lo, hi = window_extrema(edge_padded(np.asarray(values, np.float64), -LO), TAPS)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    w = overshoot()
    return outward_float32(mid - w * half, mid + w * half)


def lanczos_field(volume):
    """S's Lanczos-3 interpolant as a :class:`methods.field.Field` (world points)."""
    return SeparableField(edge_padded(np.asarray(volume.values, np.float64), -LO), -LO,
                          weights_and_derivatives, volume.world_scale)
