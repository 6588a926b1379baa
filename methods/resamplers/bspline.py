"""Interpolating cubic B-spline resampling: prefiltered coefficients, the 4^3 B-spline sum.

Unser, Aldroubi & Eden (1991), "Fast B-spline transforms for continuous image representation and
interpolation": the cubic spline interpolating S is ``f(p) = sum_{i,j,k} c_{ijk} B(z - i) B(y - j)
B(x - k)`` with the uniform cubic B-spline B and coefficients c obtained from S by the recursive
prefilter, here :func:`scipy.ndimage.spline_filter` (``order=3``, ``mode="mirror"``: S extended by
whole-sample symmetry, ``c[-k] = c[k]``, the classic boundary of Unser et al.). For a point at
fraction t of its S cell c (per axis) the four taps c-1 .. c+2 carry the weights

    b_0 = (1 - t)^3 / 6,  b_1 = (3 t^3 - 6 t^2 + 4) / 6,  b_2 = (-3 t^3 + 3 t^2 + 3 t + 1) / 6, b_3
    = t^3 / 6,

non-negative with sum 1; the result is C^2 and equals S at the grid points. Positions are
clamped to S's box as for the other resamplers (:mod:`methods.resamplers.shared`); the
coefficients are padded by one mirrored sample per side, as ``map_coordinates(order=3,
mode="mirror")`` extends them.

S-side bound (sparse T): the weights are non-negative and sum to one, so every value in cell c
lies in the hull of its 64 *coefficients* ``c[c-1 .. c+2]^3`` (not of S's values: the spline
overshoots S): :func:`cell_bounds`.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import ndimage

from isobench.methods import per_volume
from isobench.methods.resamplers.separable import (
    SeparableField,
    outward_float32,
    resample_separable,
    separable_rows,
    window_extrema,
)
from isobench.methods.resamplers.shared import band_shape, logical, prepare, vertex_ranges

TAPS = 4
LO = -1
MODE = "mirror"


def coefficients(values) -> np.ndarray:
    """S's cubic B-spline coefficients (float64), padded by one mirrored sample per side."""
    c = ndimage.spline_filter(np.asarray(values, np.float64), order=3, mode=MODE,
                              output=np.float64)
    return np.pad(c, -LO, mode="reflect")       # numpy "reflect" is scipy's "mirror"


def kept_coefficients(values) -> np.ndarray:
    """:func:`coefficients` of S, made once per S for the resampler, its S-side bound and its
    field (:func:`methods.per_volume.derived`)."""
    values = np.ascontiguousarray(values)
    return per_volume.derived("bspline coefficients", values, lambda: coefficients(values))


@nb.njit(cache=True, nogil=True)
def bspline_weights(t, out):
    """The uniform cubic B-spline weights of the taps c-1 .. c+2 at fraction t in [0, 1]."""
    s = 1.0 - t
    t2 = t * t
    out[0] = s * s * s / 6.0
    out[1] = (3.0 * t2 * t - 6.0 * t2 + 4.0) / 6.0
    out[2] = (-3.0 * t2 * t + 3.0 * t2 + 3.0 * t + 1.0) / 6.0
    out[3] = t2 * t / 6.0


def weights_and_derivatives(t):
    """The weights (N, 4) at fractions t (N,) and their derivatives d/dt."""
    t = np.asarray(t, np.float64)[:, None]
    s = 1.0 - t
    w = np.concatenate([s**3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3],
                       axis=1) / 6.0
    dw = np.concatenate([-s**2, 3 * t**2 - 4 * t, -3 * t**2 + 2 * t + 1, t**2], axis=1) / 2.0
    return w, dw


@nb.njit(nogil=True)       # not cacheable (methods.resamplers.separable.resample_separable)
def _rows(j0, j1, src, a, bg, reach, kstart, kstop, out, row0):
    separable_rows(j0, j1, src, -LO, TAPS, bspline_weights, a, bg, reach, kstart, kstop, out, row0)


def resample_bspline3(values, t_to_s, shape, background=None, dtype=np.float32,
                      world_scale=None, ranges=None, row0=0, rows=None):
    """Resample S at the vertices of T with its interpolating cubic B-spline (module docstring).

    Same signature as :func:`methods.resamplers.trilinear.resample_trilinear`.
    """
    src, a, bg, out = prepare(values, t_to_s, band_shape(shape, row0, rows), background, dtype)
    kstart, kstop = vertex_ranges(out, ranges)
    coeffs = kept_coefficients(src)
    resample_separable(_rows, coeffs, a, bg, out, kstart, kstop, row0)
    return logical(out)


def cell_bounds(values):
    """The S-side bound: per S cell, the hull of its 64 spline coefficients (float32, rounded
    outward)."""
    return outward_float32(*window_extrema(kept_coefficients(values), TAPS))


def bspline_field(volume):
    """S's interpolating cubic B-spline as a :class:`methods.field.Field` (world points)."""
    return SeparableField(kept_coefficients(volume.values), -LO,
                          weights_and_derivatives, volume.world_scale)
