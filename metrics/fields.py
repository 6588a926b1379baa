"""Neutral reference fields: interpolants of sampled data that no method under test uses.

DESIGN.md, "The house": no method is judged by its own interpolant. Where a scene has neither
an analytic field nor finer data, or to give finer data a continuous field (value, gradient
for the vertex normals and the Newton polish of :mod:`metrics.reference`), the reference uses
the *quintic B-spline interpolant* of the samples (Unser 1999, "Splines: a perfect fit for signal
and image processing", IEEE Signal Processing Magazine 16(6); Thevenaz, Blu & Unser 2000,
"Interpolation revisited", IEEE TMI 19(7)). No resampler or tracer of isobench is a B-spline of
degree 5 (trilinear, Catmull-Rom, Hardy's multiquadric; the tracers are trilinear and
Catmull-Rom), so it judges them all alike.

Definition (per axis; the 3-D field is the tensor product). With beta5 the centred quintic
B-spline, ``beta5(t) = (1/120) sum_{k=0..6} (-1)^k C(6, k) (t + 3 - k)_+^5``,

    f(x) = sum_k c_k beta5(x - k),    f'(x) = sum_k c_k beta5'(x - k),
    beta5'(t) = (1/24) sum_{k=0..6} (-1)^k C(6, k) (t + 3 - k)_+^4 = beta4(t + 1/2) - beta4(t - 1/2)

where the coefficients ``c`` make f interpolate the samples, f(i) = s_i
(:func:`scipy.ndimage.spline_filter`, ``order=5``). f reproduces every polynomial of degree
<= 5 (away from the borders, below) and is C^4.

*Borders.* The caster clamps S's indices (the Catmull-Rom stencil repeats the edge sample,
:mod:`methods.resamplers.shared`). The spline does the nearest thing: it interpolates S
extended by its edge values on every side. The data are padded by :data:`PAD` edge samples
and filtered with ``mode='mirror'``; the mirror image of a constant pad is the same constant,
so the coefficients are exactly those of the infinitely edge-extended data, and every tap of a
point in S's box falls inside the padded array. Points outside S's box are clamped to it, as
in :class:`methods.field.CatmullRomField`. Near the faces the edge extension is not polynomial;
its effect on polynomial reproduction decays like ``0.43^d`` at ``d`` samples from a face (the
filter's larger pole, z1 = -0.4306).

Evaluation: ``scipy.ndimage.map_coordinates(order=5, prefilter=False)`` evaluates the same sum
(used in the tests as the independent check); here a numba kernel evaluates value and gradient
in one pass (216 taps), since scipy has no derivative and its ``order`` is one for all axes.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy import ndimage

from isobench.methods.errors import InputError
from isobench.methods.parallel import run_rows

PAD = 12


@nb.njit(cache=True, nogil=True)
def _beta5_weights(u, w, dw):
    """Weights ``beta5(u + 2 - j)`` and derivatives ``beta5'(u + 2 - j)``, j = 0..5, of the
    taps ``floor(x) - 2 + j`` for the fraction ``u`` in [0, 1) (module docstring)."""
    binom = (1.0, 6.0, 15.0, 20.0, 15.0, 6.0, 1.0)
    for j in range(6):
        t = u + 2.0 - j
        s5 = 0.0
        s4 = 0.0
        for k in range(7):
            a = t + 3.0 - k
            if a > 0.0:
                sign = 1.0 if k % 2 == 0 else -1.0
                a2 = a * a
                s4 += sign * binom[k] * a2 * a2
                s5 += sign * binom[k] * a2 * a2 * a
        w[j] = s5 / 120.0
        dw[j] = s4 / 24.0


@nb.njit(cache=True, nogil=True)
def _quintic_points(n0, n1, coef, pts, hi, pad, out_val, out_grad):
    wz = np.empty(6)
    wy = np.empty(6)
    wx = np.empty(6)
    dz = np.empty(6)
    dy = np.empty(6)
    dx = np.empty(6)
    for n in range(n0, n1):
        z = min(max(pts[n, 0], 0.0), hi[0]) + pad
        y = min(max(pts[n, 1], 0.0), hi[1]) + pad
        x = min(max(pts[n, 2], 0.0), hi[2]) + pad
        z0 = int(np.floor(z))
        y0 = int(np.floor(y))
        x0 = int(np.floor(x))
        _beta5_weights(z - z0, wz, dz)
        _beta5_weights(y - y0, wy, dy)
        _beta5_weights(x - x0, wx, dx)
        val = 0.0
        gz = 0.0
        gy = 0.0
        gx = 0.0
        for p in range(6):
            for q in range(6):
                sx = 0.0
                sdx = 0.0
                for r in range(6):
                    c = coef[z0 - 2 + p, y0 - 2 + q, x0 - 2 + r]
                    sx += wx[r] * c
                    sdx += dx[r] * c
                val += wz[p] * wy[q] * sx
                gz += dz[p] * wy[q] * sx
                gy += wz[p] * dy[q] * sx
                gx += wz[p] * wy[q] * sdx
        out_val[n] = val
        out_grad[n, 0] = gz
        out_grad[n, 1] = gy
        out_grad[n, 2] = gx


def spline_coefficients(values: np.ndarray) -> np.ndarray:
    """Quintic B-spline coefficients of ``values`` edge-padded by :data:`PAD` on every side
    (module docstring, *Borders*), float64."""
    v = np.asarray(values, np.float64)
    if v.ndim != 3 or min(v.shape) < 2:
        raise InputError(f"values: expected a 3-D array with at least 2 samples per axis, "
                         f"got shape {v.shape}")
    padded = np.pad(v, PAD, mode="edge")
    return ndimage.spline_filter(padded, order=5, mode="mirror", output=np.float64)


class QuinticSplineField:
    """The quintic B-spline interpolant of sampled data as a :class:`methods.field.Field`.

    ``values`` (nz, ny, nx) are samples at index points; ``index_scale`` (z, y, x) is the
    length of one index step in the caller's world units, so world point ``p`` is index
    ``p / index_scale``. For S itself that is ``volume.world_scale``; for full-resolution data
    seen by the methods every D-th sample it is ``S.world_scale / D`` (the same world frame as
    S: S index i is data index D i). Value and gradient d f / d world, module docstring.
    """

    def __init__(self, values, index_scale=(1.0, 1.0, 1.0)):
        self.shape = tuple(int(n) for n in np.shape(values))
        self.coef = np.ascontiguousarray(spline_coefficients(values))
        self.scale = np.asarray(index_scale, np.float64).reshape(3)
        if not np.all(np.isfinite(self.scale) & (self.scale > 0)):
            raise InputError(f"index_scale: expected three positive numbers, got {index_scale!r}")
        self._hi = np.asarray(self.shape, np.float64) - 1.0

    @classmethod
    def of_volume(cls, volume) -> QuinticSplineField:
        """The neutral interpolant of a :class:`methods.volume.Volume` in its world frame."""
        return cls(volume.values, volume.world_scale)

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray]:
        """``(value (N,), gradient (N, 3))`` at world points (N, 3) (z, y, x), float64."""
        p = np.asarray(points, np.float64)
        if p.ndim == 0 or p.shape[-1] != 3:
            raise InputError(f"points: expected an array of shape (N, 3) world (z, y, x), "
                             f"got shape {p.shape}")
        idx = np.ascontiguousarray(p.reshape(-1, 3) / self.scale)
        val = np.empty(len(idx))
        grad = np.empty((len(idx), 3))
        run_rows(_quintic_points, len(idx), self.coef, idx, self._hi, float(PAD), val, grad)
        return val.reshape(p.shape[:-1]), (grad / self.scale).reshape(p.shape)

    def value_and_gradient(self, points) -> tuple[np.ndarray, np.ndarray]:
        return self.evaluate(points)

    def value(self, points) -> np.ndarray:
        return self.evaluate(points)[0]

    def gradient(self, points) -> np.ndarray:
        return self.evaluate(points)[1]

    def __repr__(self) -> str:
        return f"QuinticSplineField(shape={self.shape}, index_scale={tuple(self.scale)})"


def _beta5(t: np.ndarray) -> np.ndarray:
    """The centred quintic B-spline at ``t`` (truncated powers, module docstring)."""
    out = np.zeros_like(t, dtype=np.float64)
    for k, c in enumerate((1.0, -6.0, 15.0, -20.0, 15.0, -6.0, 1.0)):
        out += c * np.maximum(t + 3.0 - k, 0.0) ** 5
    return np.where(np.abs(t) < 3.0, out / 120.0, 0.0)


def _axis_matrix(n_fine: int, step: float, n: int) -> np.ndarray:
    """(n_fine, n + 2 PAD): row m holds the beta5 weights of data index ``m step`` (clamped to
    [0, n - 1]) over the padded coefficients."""
    t = np.clip(np.arange(n_fine) * step, 0.0, n - 1.0) + PAD
    cols = np.arange(n + 2 * PAD)
    return _beta5(t[:, None] - cols[None, :])


def grid_sampler(fld: QuinticSplineField, step: float, fine_shape: tuple[int, int, int]):
    """A slab sampler for :meth:`metrics.reference.ReferenceMesh.build`: the field's values on
    the grid of data indices ``m step`` (m = 0 .. fine_shape - 1 per axis), by three tensor
    products with per-axis weight matrices (the same sum as :meth:`QuinticSplineField.value`,
    much faster on a grid). ``sample(z_indices)`` returns the slab's (len, ny, nx) values."""
    nz, ny, nx = fld.shape
    wz = _axis_matrix(fine_shape[0], step, nz)
    wy = _axis_matrix(fine_shape[1], step, ny)
    wx = _axis_matrix(fine_shape[2], step, nx)

    def sample(z_indices):
        rows = wz[np.asarray(z_indices)]
        used = np.flatnonzero(rows.any(axis=0))
        lo, hi = int(used.min()), int(used.max()) + 1
        slab = np.tensordot(rows[:, lo:hi], fld.coef[lo:hi], axes=(1, 0))   # (l, Py, Px)
        slab = slab @ wx.T                                                    # (l, Py, fx)
        return np.einsum("fy,lyx->lfx", wy, slab, optimize=True)

    return sample
