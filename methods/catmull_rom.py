"""The cubic Catmull-Rom spline and its Bernstein-Bezier form.

LaMar, Hamann & Joy (1999), Section 3. With knots at the integers and k = floor(x), the segment
on [k, k+1] is ``f(x) = [1, t, t^2, t^3] M_C [f_{k-1}, f_k, f_{k+1}, f_{k+2}]^T``, t = x - k, with

    M_C = 1/2 [[ 0,  2,  0,  0],
               [-1,  0,  1,  0],
               [ 2, -5,  4, -1],
               [-1,  3, -3,  1]].

It interpolates f_k at t = 0 and its knot derivative is the central difference (f_{k+1}-f_{k-1})/2.
The Bernstein-Bezier control coefficients are ``b = M_B^{-1} M_C f`` with the power-to-Bernstein
matrix ``M_B`` (DESIGN.md erratum: its third row is [3, -6, 3, 0]); in closed form

    b = [f_k, f_k + (f_{k+1} - f_{k-1})/6, f_{k+1} - (f_{k+2} - f_k)/6, f_{k+1}],

and by the convex hull property the segment lies within [min b, max b]. The tensor-product
(tricubic) spline applies the same per axis (Section 3, last paragraph). This is Keys' cubic
convolution with a = -1/2, the "cubic" mode of VTK's vtkImageInterpolator.
"""

from __future__ import annotations

import numba as nb
import numpy as np

M_C = 0.5 * np.array([[0, 2, 0, 0], [-1, 0, 1, 0], [2, -5, 4, -1], [-1, 3, -3, 1]], float)
M_B = np.array([[1, 0, 0, 0], [-3, 3, 0, 0], [3, -6, 3, 0], [-1, 3, -3, 1]], float)
BB_FROM_VALUES = np.linalg.solve(M_B, M_C)   # rows: b_0..b_3 in terms of f_{k-1}..f_{k+2}

N_TAPS = 4
LO = -1


@nb.njit(cache=True)
def weights(t, out):
    """Catmull-Rom blending functions C_0..C_3 at t in [0, 1]: ``[1 t t^2 t^3] M_C``."""
    t2 = t * t
    t3 = t2 * t
    out[0] = 0.5 * (-t + 2.0 * t2 - t3)
    out[1] = 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3)
    out[2] = 0.5 * (t + 4.0 * t2 - 3.0 * t3)
    out[3] = 0.5 * (-t2 + t3)


@nb.njit(cache=True)
def weights4(t):
    """The four blending functions at t as a tuple (kept in registers): ``[1 t t^2 t^3] M_C``."""
    t2 = t * t
    t3 = t2 * t
    return (0.5 * (-t + 2.0 * t2 - t3), 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
            0.5 * (t + 4.0 * t2 - 3.0 * t3), 0.5 * (-t2 + t3))


@nb.njit(cache=True)
def dweights(t, out):
    """Derivatives dC_i/dt of the Catmull-Rom blending functions."""
    t2 = t * t
    out[0] = 0.5 * (-1.0 + 4.0 * t - 3.0 * t2)
    out[1] = 0.5 * (-10.0 * t + 9.0 * t2)
    out[2] = 0.5 * (1.0 + 8.0 * t - 9.0 * t2)
    out[3] = 0.5 * (-2.0 * t + 3.0 * t2)


@nb.njit(cache=True)
def segment(g):
    """Power-basis coefficients (c0, c1, c2, c3) of the segment through g[0..3]: ``M_C g``."""
    g0, g1, g2, g3 = g[0], g[1], g[2], g[3]
    return (g1, 0.5 * (g2 - g0), 0.5 * (2.0 * g0 - 5.0 * g1 + 4.0 * g2 - g3),
            0.5 * (-g0 + 3.0 * g1 - 3.0 * g2 + g3))


@nb.njit(cache=True)
def bernstein(f0, f1, f2, f3):
    """Bernstein-Bezier control coefficients of the segment through f0..f3 (M_B^-1 M_C f)."""
    return f1, f1 + (f2 - f0) / 6.0, f2 - (f3 - f1) / 6.0, f2


def evaluate_1d(values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Evaluate the Catmull-Rom spline through ``values`` (clamped ends) at positions ``x``."""
    values = np.asarray(values, float)
    n = len(values)
    x = np.clip(np.asarray(x, float), 0, n - 1)
    k = np.minimum(np.floor(x).astype(int), n - 2)
    t = x - k
    idx = np.clip(k[:, None] + np.arange(-1, 3)[None, :], 0, n - 1)
    basis = np.stack([np.ones_like(t), t, t * t, t ** 3], axis=1) @ M_C
    return np.einsum("ij,ij->i", basis, values[idx])
