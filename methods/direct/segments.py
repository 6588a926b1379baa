"""S's interpolant along a ray inside one S cell, as a Bernstein polynomial in the ray parameter.

In S cell c (index corner c, local coordinates ``u = s - c`` in [0, 1]^3) a ray segment
``t in [t0, t1]`` is ``u(tau) = u0 + tau (u1 - u0)``, tau in [0, 1], linear on every axis, with
``u0``, ``u1`` the local coordinates of its ends. The interpolant is a tensor sum
``f = sum_{p,q,r} v_{pqr} w_p(u_z) w_q(u_y) w_r(u_x)`` of 1-D weights of degree d in u, so along
the segment it is a polynomial of degree 3 d in tau:

* trilinear (d = 1; LaMar, Hamann & Joy 1999, eq. (3)): a cubic (Parker et al. 1998, "Interactive
  ray tracing for isosurface rendering"; Marmitt et al. 2004, "Fast and accurate ray-voxel
  intersection techniques for iso-surface ray tracing");
* tricubic Catmull-Rom (d = 3, 64 clamped stencil values as :class:`methods.field.CatmullRomField`;
  Section 3): degree 9, the paper's reason to rotate.

Formed exactly in Bernstein form: a weight of degree d composed with the linear u(tau) has as
its Bernstein coefficients its *blossom* at (u0, .., u0, u1, .., u1) (Ramshaw 1989; Farin,
*Curves and Surfaces for CAGD*, Ch. 4), and products of Bernstein polynomials are convolutions of
the binomially scaled coefficients (:mod:`methods.direct.bernstein`). Every step is a linear
combination with the interpolant's own weights, so the coefficients are as accurate as the
weights and lie in the hull of the cell's Bernstein patch (a line's blossom values in the cell).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.catmull_rom import M_C, dweights, weights
from isobench.methods.resamplers.shared import clampi

#: C(3, j) and C(9, l): the binomial scales of degree-3 and degree-9 Bernstein coefficients
BINOM3 = np.array([1.0, 3.0, 3.0, 1.0])
BINOM9 = np.array([1.0, 9.0, 36.0, 84.0, 126.0, 126.0, 84.0, 36.0, 9.0, 1.0])
#: rows: the power coefficients a_0..a_3 of the Catmull-Rom weights w_0..w_3 (columns)
CR_POWER = np.ascontiguousarray(M_C)
#: Bernstein coefficients within SNAP relative rounding of zero are zero (as the caster snaps its
#: profile: a region equal to iso has no isolated crossing; methods.casting.caster, "Snapping")
SNAP = 256.0 * 2.0**-52


@nb.njit(cache=True)
def _cr_weights_bernstein(u0, u1, cr, out):
    """Scaled Bernstein coefficients ``C(3, j) W_i[j]`` of the Catmull-Rom weights
    w_i(u(tau)), u linear from u0 to u1: the blossom of w_i at (u0^(3-j), u1^j) (module doc)."""
    for j in range(4):
        if j == 0:
            e1, e2, e3 = u0, u0 * u0, u0 * u0 * u0
        elif j == 1:
            e1, e2, e3 = (2.0 * u0 + u1) / 3.0, (u0 * u0 + 2.0 * u0 * u1) / 3.0, u0 * u0 * u1
        elif j == 2:
            e1, e2, e3 = (u0 + 2.0 * u1) / 3.0, (2.0 * u0 * u1 + u1 * u1) / 3.0, u0 * u1 * u1
        else:
            e1, e2, e3 = u1, u1 * u1, u1 * u1 * u1
        for i in range(4):
            out[i, j] = BINOM3[j] * (cr[0, i] + cr[1, i] * e1 + cr[2, i] * e2 + cr[3, i] * e3)


@nb.njit(cache=True)
def _snap(b, n, iso, scale):
    tol = SNAP * max(abs(iso), scale)
    for i in range(n + 1):
        if abs(b[i]) <= tol:
            b[i] = 0.0


@nb.njit(cache=True)
def tricubic_segment(vals, cz, cy, cx, u0, u1, iso, b, work):
    """Bernstein coefficients ``b[:10]`` of ``f - iso`` along the segment from local ``u0`` to
    ``u1`` (3-vectors z, y, x) in cell (cz, cy, cx) of S ``vals``: the tensor Catmull-Rom
    interpolant (clamped stencil), degree 9 (module doc). ``work``: scratch (14, 10)."""
    nz, ny, nx = vals.shape
    wz = work[0:4, 0:4]
    wy = work[4:8, 0:4]
    wx = work[8:12, 0:4]
    hy = work[12]
    acc = work[13]
    iz = (clampi(cz - 1, nz), cz, cz + 1, clampi(cz + 2, nz))
    iy = (clampi(cy - 1, ny), cy, cy + 1, clampi(cy + 2, ny))
    ix = (clampi(cx - 1, nx), cx, cx + 1, clampi(cx + 2, nx))
    for m in range(10):
        acc[m] = 0.0
    _cr_weights_bernstein(u0[0], u1[0], CR_POWER, wz)
    _cr_weights_bernstein(u0[1], u1[1], CR_POWER, wy)
    _cr_weights_bernstein(u0[2], u1[2], CR_POWER, wx)
    scale = 0.0
    for p in range(4):
        zp = iz[p]
        for j in range(7):
            hy[j] = 0.0
        for q in range(4):
            yq = iy[q]
            h0 = 0.0
            h1 = 0.0
            h2 = 0.0
            h3 = 0.0
            for r in range(4):
                v = float(vals[zp, yq, ix[r]])
                scale = max(scale, abs(v))
                h0 += v * wx[r, 0]
                h1 += v * wx[r, 1]
                h2 += v * wx[r, 2]
                h3 += v * wx[r, 3]
            for j in range(4):
                wq = wy[q, j]
                hy[j] += h0 * wq
                hy[j + 1] += h1 * wq
                hy[j + 2] += h2 * wq
                hy[j + 3] += h3 * wq
        for i in range(7):
            for j in range(4):
                acc[i + j] += hy[i] * wz[p, j]
    for m in range(10):
        b[m] = acc[m] / BINOM9[m] - iso
    _snap(b, 9, iso, scale)


@nb.njit(cache=True)
def trilinear_segment(vals, cz, cy, cx, u0, u1, iso, b, work):
    """Bernstein coefficients ``b[:4]`` of ``f - iso`` along the segment (as
    :func:`tricubic_segment`) for the trilinear interpolant of the cell's 8 values: a cubic."""
    hy = work[12]
    acc = work[13]
    for m in range(4):
        acc[m] = 0.0
    scale = 0.0
    for p in range(2):
        wz0 = (1.0 - u0[0]) if p == 0 else u0[0]
        wz1 = (1.0 - u1[0]) if p == 0 else u1[0]
        hy[0] = 0.0
        hy[1] = 0.0
        hy[2] = 0.0
        for q in range(2):
            wy0 = (1.0 - u0[1]) if q == 0 else u0[1]
            wy1 = (1.0 - u1[1]) if q == 0 else u1[1]
            va = float(vals[cz + p, cy + q, cx])
            vb = float(vals[cz + p, cy + q, cx + 1])
            scale = max(scale, max(abs(va), abs(vb)))
            h0 = va * (1.0 - u0[2]) + vb * u0[2]
            h1 = va * (1.0 - u1[2]) + vb * u1[2]
            # (h0, h1) x (wy0, wy1), scaled: C(1, .) = 1, result scaled by C(2, .)
            hy[0] += h0 * wy0
            hy[1] += h0 * wy1 + h1 * wy0
            hy[2] += h1 * wy1
        acc[0] += hy[0] * wz0
        acc[1] += hy[0] * wz1 + hy[1] * wz0
        acc[2] += hy[1] * wz1 + hy[2] * wz0
        acc[3] += hy[2] * wz1
    for m in range(4):
        b[m] = acc[m] / BINOM3[m] - iso
    _snap(b, 3, iso, scale)


@nb.njit(cache=True)
def bernstein3_to_power(b):
    """Power coefficients (c0, c1, c2, c3) of the cubic with Bernstein coefficients b[:4]."""
    return (b[0], 3.0 * (b[1] - b[0]), 3.0 * (b[2] - 2.0 * b[1] + b[0]),
            b[3] - 3.0 * b[2] + 3.0 * b[1] - b[0])


@nb.njit(cache=True)
def value_gradient(vals, cz, cy, cx, uz, uy, ux, cubic, out, work):
    """S's interpolant at local (uz, uy, ux) of cell (cz, cy, cx): ``out = (f, df/dz, df/dy,
    df/dx)`` per S index step; ``cubic``: tensor Catmull-Rom (clamped stencil), else trilinear.
    ``work``: scratch (14, 10)."""
    nz, ny, nx = vals.shape
    n = 4 if cubic else 2
    lo = -1 if cubic else 0
    w = work[0:3, 0:4]
    dw = work[4:7, 0:4]
    uu = (uz, uy, ux)
    for a in range(3):
        if cubic:
            weights(uu[a], w[a])
            dweights(uu[a], dw[a])
        else:
            w[a, 0] = 1.0 - uu[a]
            w[a, 1] = uu[a]
            dw[a, 0] = -1.0
            dw[a, 1] = 1.0
    for k in range(4):
        out[k] = 0.0
    for p in range(n):
        zp = clampi(cz + lo + p, nz)
        for q in range(n):
            yq = clampi(cy + lo + q, ny)
            sx = 0.0
            sdx = 0.0
            for r in range(n):
                v = float(vals[zp, yq, clampi(cx + lo + r, nx)])
                sx += w[2, r] * v
                sdx += dw[2, r] * v
            out[0] += w[0, p] * w[1, q] * sx
            out[1] += dw[0, p] * w[1, q] * sx
            out[2] += w[0, p] * dw[1, q] * sx
            out[3] += w[0, p] * w[1, q] * sdx
