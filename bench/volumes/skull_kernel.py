"""The skull phantom's function and gradient, point by point in one compiled pass.

The same formulas as :class:`bench.volumes.phantoms.Skull` (its docstring defines them), which
evaluates them with numpy array operations: a dozen passes over the points and their
temporaries. Here each point's value (and gradient) is one loop over its terms, on the job
queue of :mod:`methods.parallel`. The two agree to rounding (tested against the numpy form:
``tests/bench/test_phantoms.py``); the reference meshes and the resampling error's truth, which
sample the skull at millions of points, are several times faster for it.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows

#: points per job of the queue
CHUNK = 4096


@nb.njit(cache=True, nogil=True)
def _depth(z, y, x, az, ay, ax, m, eps):
    # the ellipsoid depth D = m (rho - 1) of phantoms._ellipsoid_depth and its gradient
    rz = z / az
    ry = y / ay
    rx = x / ax
    rho = math.sqrt(rz * rz + ry * ry + rx * rx + eps * eps)
    return (m * (rho - 1.0), m * z / (az * az) / rho, m * y / (ay * ay) / rho,
            m * x / (ax * ax) / rho)


@nb.njit(cache=True, nogil=True)
def _points(c0, c1, q, outer, inner, bumps, holes, w, air, brain, bone, eps, grad, f, g):
    # outer, inner: (az, ay, ax, m); bumps: rows (amp, kz, ky, kx, phase); holes: rows
    # (cz, cy, cx, az, ay, ax, m); points c0*CHUNK .. of q (N, 3) into f (N,), g (N, 3)
    n = q.shape[0]
    nh = holes.shape[0]
    s_h = np.empty(nh)
    gs_h = np.empty((nh, 3))
    for c in range(c0, c1):
        for p in range(c * CHUNK, min((c + 1) * CHUNK, n)):
            z, y, x = q[p, 0], q[p, 1], q[p, 2]
            do, gz, gy, gx = _depth(z, y, x, outer[0], outer[1], outer[2], outer[3], eps)
            for b in range(bumps.shape[0]):
                amp, kz, ky, kx = bumps[b, 0], bumps[b, 1], bumps[b, 2], bumps[b, 3]
                arg = z * kz + y * ky + x * kx + bumps[b, 4]
                do -= amp * math.sin(arg)
                if grad:
                    cb = amp * math.cos(arg)
                    gz -= cb * kz
                    gy -= cb * ky
                    gx -= cb * kx
            di, hz, hy, hx = _depth(z, y, x, inner[0], inner[1], inner[2], inner[3], eps)
            # s = sigma(-d / w), grad s = -sigma'(-d / w) grad d / w
            th = math.tanh(-do / w)
            so = 0.5 * (1.0 + th)
            dso = -0.5 * (1.0 - th * th) / w
            th = math.tanh(-di / w)
            si = 0.5 * (1.0 + th)
            dsi = -0.5 * (1.0 - th * th) / w
            hole = 1.0
            for k in range(nh):
                dk, kz_, ky_, kx_ = _depth(z - holes[k, 0], y - holes[k, 1], x - holes[k, 2],
                                           holes[k, 3], holes[k, 4], holes[k, 5], holes[k, 6],
                                           eps)
                th = math.tanh(-dk / w)
                s_h[k] = 0.5 * (1.0 + th)
                dsk = -0.5 * (1.0 - th * th) / w
                gs_h[k, 0] = dsk * kz_
                gs_h[k, 1] = dsk * ky_
                gs_h[k, 2] = dsk * kx_
                hole *= 1.0 - s_h[k]
            inner_v = bone * (1.0 - si) * hole + brain * si
            f[p] = so * inner_v + air * (1.0 - so)
            if not grad:
                continue
            for a in range(3):
                gh = 0.0
                for k in range(nh):
                    others = 1.0
                    for j in range(nh):
                        if j != k:
                            others *= 1.0 - s_h[j]
                    gh -= others * gs_h[k, a]
                gso = dso * (gz if a == 0 else gy if a == 1 else gx)
                gsi = dsi * (hz if a == 0 else hy if a == 1 else hx)
                ginner = (brain - bone * hole) * gsi + bone * (1.0 - si) * gh
                g[p, a] = (inner_v - air) * gso + so * ginner


def skull_points(skull, q: np.ndarray, grad: bool):
    """The value (..., ) of :class:`~bench.volumes.phantoms.Skull` ``skull`` at canonical points
    ``q`` (..., 3), and its gradient (..., 3) if ``grad`` (else None)."""
    q = np.asarray(q, np.float64)
    flat = np.ascontiguousarray(q.reshape(-1, 3))
    ao = np.asarray(skull.outer_axes, np.float64)
    ai = ao - skull.thickness
    outer = np.array([*ao, np.exp(np.mean(np.log(ao)))])
    inner = np.array([*ai, np.exp(np.mean(np.log(ai)))])
    bumps = np.array([[amp, *(2.0 * math.pi / wl * np.asarray(d)), phase]
                      for amp, d, wl, phase in skull.bumps], np.float64)
    holes = np.array([[*c, *ax, float(np.mean(ax))] for c, ax in skull.holes], np.float64)
    f = np.empty(len(flat))
    g = np.empty((len(flat), 3)) if grad else np.empty((1, 3))
    run_rows(_points, -(-len(flat) // CHUNK), flat, outer, inner, bumps, holes,
             float(skull.width), float(skull.air), float(skull.brain), float(skull.bone), 1e-6,
             bool(grad), f, g)
    return f.reshape(q.shape[:-1]), (g.reshape(q.shape) if grad else None)
