"""Gradient estimators for shading: the tracer's analytic gradient, or central differences of T.

The caster's normals are the gradient of the tracer's interpolant at the hit (``analytic``, the
default; LaMar, Hamann & Joy 1999, Section 7). Many renderers shade instead with *central
differences* of the sampled grid, interpolated to the hit (Levoy 1988, "Display of surfaces from
volume data", Sec. 3; Höhne & Bernstein 1986): ``central`` is that estimator on T, a post-pass
on the hit buffer that does not depend on the caster. At every T vertex v (index (k, j, i))

    g_a(v) = (T[v + e_a] - T[v - e_a]) / 2

(one-sided, ``T[v + e_a] - T[v]`` or ``T[v] - T[v - e_a]``, on T's first and last planes), and
the gradient at the hit is the trilinear interpolant of g over the T cell holding the hit. It is
exact for a field linear in T's coordinates and second-order accurate otherwise; for a curved
surface it differs from the analytic gradient (it is another estimator).

It reads the vertices c-1 .. c+2 of the hit cell c per axis: a sparse T (:mod:`methods.casting
.sparse`) holds them only if the tracer's stencil reaches as far (:func:`sparse_holds_central`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.defaults import GRADIENTS
from isobench.methods.errors import InputError


def check_gradient(gradient) -> str:
    """``gradient`` if it names an estimator, else InputError naming the choices."""
    if gradient not in GRADIENTS:
        raise InputError(f"gradient: expected one of {', '.join(GRADIENTS)}, got {gradient!r}")
    return gradient


def sparse_holds_central(tracer_module) -> bool:
    """Whether the sparse plan of a tracer with offsets ``LO .. LO + N_TAPS - 1`` covers the
    vertices c-1 .. c+2 that central differences read."""
    return tracer_module.LO <= -1 and tracer_module.LO + tracer_module.N_TAPS >= 3


@nb.njit(cache=True, nogil=True)
def _difference(t, j, i, k, axis, jb, nj):
    # T's row j (of nj) is t's row j - jb
    ni, nk = t.shape[1], t.shape[2]
    n = (nk, nj, ni)[axis]
    x = (k, j, i)[axis]
    lo = max(x - 1, 0)
    hi = min(x + 1, n - 1)
    if axis == 0:
        return (float(t[j - jb, i, hi]) - float(t[j - jb, i, lo])) / (hi - lo)
    if axis == 1:
        return (float(t[hi - jb, i, k]) - float(t[lo - jb, i, k])) / (hi - lo)
    return (float(t[j - jb, hi, k]) - float(t[j - jb, lo, k])) / (hi - lo)


@nb.njit(cache=True, nogil=True)
def _cell(x, n):
    c = min(max(int(np.floor(x)), 0), n - 2)
    return c, min(max(x - c, 0.0), 1.0)


@nb.njit(cache=True, nogil=True)
def _central_kernel(r0, r1, t, jrow, icol, kpos, which, grad, jb, nj):
    ni, nk = t.shape[1], t.shape[2]
    for r in range(r0, r1):
        j0, v = _cell(jrow[r], nj)
        for c in range(len(icol)):
            if not which[r, c]:
                continue
            i0, u = _cell(icol[c], ni)
            k0, w = _cell(kpos[r, c], nk)
            for axis in range(3):
                acc = 0.0
                for a in range(2):
                    wa = w if a else 1.0 - w
                    for b in range(2):
                        wb = v if b else 1.0 - v
                        for d in range(2):
                            wd = u if d else 1.0 - u
                            acc += wa * wb * wd * _difference(t, j0 + b, i0 + d, k0 + a, axis, jb,
                                                           nj)
                grad[r, c, axis] = acc


def central_gradient(t, jrow, icol, kpos, which, grad, jb: int = 0,
                     nj: int | None = None) -> None:
    """Overwrite ``grad[r, c]`` (T index order k, j, i) with the central-difference gradient
    of the ray-major T ``t`` (j, i, k) at the hits ``(jrow[r], icol[c], kpos[r, c])`` where
    ``which[r, c]`` (module docstring). ``t`` may hold T's rows ``jb ..`` only (a band, of T's
    ``nj`` rows; default all)."""
    from isobench.methods.parallel import run_rows
    run_rows(_central_kernel, len(jrow), t, np.ascontiguousarray(jrow, np.float64),
             np.ascontiguousarray(icol, np.float64), np.ascontiguousarray(kpos, np.float64),
             np.ascontiguousarray(which), grad, int(jb), t.shape[0] if nj is None else int(nj))
