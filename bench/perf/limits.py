"""Where the resampling kernels stand against their limits (issue: performance, "find the real
limit"), single-threaded, ns per computed T vertex:

* *arithmetic*: the kernel's per-vertex work (the cell pass of
  :func:`methods.resamplers.shared.row_cells` and the stencil sum
  :func:`methods.resamplers.stencil.tensor_stencil`) on one small S that stays in L1, positions
  walking a line through it as a ray does;
* *the kernel* on Marschner-Lobb S of growing size (64^3: S in L2; 256^3: 64 MB, far beyond
  L2), over the T vertices within reach of S (the others are background stores);
* *memory bandwidth*: a streaming write of a large array; a T vertex is 4 bytes written (the
  stencil's reads stay in cache), so this bounds the output rate from above.

Rows ``{kernel, case, ns_per_vertex, mvox_s}``, used by :mod:`bench.perf`.
"""

from __future__ import annotations

import time

import numba as nb
import numpy as np

from isobench.methods.catmull_rom import weights4
from isobench.methods.parallel import set_threads, threads
from isobench.methods.render import resample
from isobench.methods.resamplers.shared import (
    ROW_CHUNK,
    clamp_reach,
    prepare,
    resample_rows,
    row_cells,
    vertex_ranges,
)
from isobench.methods.resamplers.stencil import tensor_stencil


@nb.njit(cache=True)
def _l1_loop(flat, sy, sz, n_taps, n, out):
    # n vertices along a line through a 20^3 float32 S (32 KB: in L1)
    b = np.array([5.3, 5.1, 5.2])
    d = np.array([0.011, 0.007, 0.013])
    dims = np.array([20, 20, 20])
    reach = np.zeros(3)
    off = np.empty(ROW_CHUNK, np.int64)
    tz = np.empty(ROW_CHUNK)
    ty = np.empty(ROW_CHUNK)
    tx = np.empty(ROW_CHUNK)
    inside = np.empty(ROW_CHUNK, np.bool_)
    acc = 0.0
    for k0 in range(0, n, ROW_CHUNK):
        row_cells(b, d, k0 % 256, ROW_CHUNK, dims, reach, sz, sy, off, tz, ty, tx, inside)
        for m in range(ROW_CHUNK):
            if n_taps == 4:
                acc += tensor_stencil(flat, off[m], sy, sz, weights4(tz[m]), weights4(ty[m]),
                                      weights4(tx[m]))
            else:
                w, v, u = tz[m], ty[m], tx[m]
                acc += tensor_stencil(flat, off[m], sy, sz, (1.0 - w, w), (1.0 - v, v),
                                      (1.0 - u, u))
    out[0] = acc


@nb.njit(cache=True)
def _within_reach(a, shape, reach, nj, ni, nk):
    count = 0
    for j in range(nj):
        for i in range(ni):
            for k in range(nk):
                ok = True
                for r in range(3):
                    s = a[r, 0] * k + a[r, 1] * j + a[r, 2] * i + a[r, 3]
                    if s < -reach[r] or s > shape[r] - 1 + reach[r]:
                        ok = False
                        break
                count += ok
    return count


def _best(fn, repeat=3):
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _kernel_rows(volume, view):
    ref = resample(volume, view, "trilinear", 2.0)
    vol = volume
    src, a, bg, out = prepare(vol.values, ref.t_to_s, ref.values.shape, None, np.float32)
    del ref
    reach = clamp_reach(a)
    nj, ni, nk = out.shape
    computed = _within_reach(a, np.array(src.shape, np.float64), reach, nj, ni, nk)
    ks, ke = vertex_ranges(out)
    rows = []
    for name, arr, pad in (("catmull-rom", np.pad(src, 1, mode="edge"), 1),
                           ("trilinear", src, 0)):
        t = _best(lambda: resample_rows(0, nj, arr, pad, pad == 1, a, bg, reach, ks,  # noqa: B023
                                        ke, out), 1)
        size = (f"{vol.shape[0]}^3" if len(set(vol.shape)) == 1
                else "x".join(map(str, vol.shape)))
        rows.append({"kernel": name, "case": f"kernel: S {size}",
                     "ns_per_vertex": t / computed * 1e9, "mvox_s": computed / t / 1e6})
    return rows


def limits_table(volumes, view, memory_bytes=2**30):
    """The rows (module docstring) for each volume of ``volumes`` seen from ``view``."""
    rows = []
    saved = threads()
    set_threads(1)
    try:
        s = np.random.default_rng(0).uniform(0, 1, (20, 20, 20)).astype(np.float32)
        out = np.zeros(1)
        n = 4_000_000
        for name, taps in (("catmull-rom", 4), ("trilinear", 2)):
            t = _best(lambda tp=taps: _l1_loop(s.ravel(), 20, 400, tp, n, out))
            rows.append({"kernel": name, "case": "arithmetic: S in L1",
                         "ns_per_vertex": t / n * 1e9, "mvox_s": n / t / 1e6})
        for volume in volumes:
            rows.extend(_kernel_rows(volume, view))
        big = np.empty(memory_bytes // 4, np.float32)
        t = _best(lambda: big.fill(1.0), 2)
        rows.append({"kernel": "memory", "case": f"write bandwidth {big.nbytes / t / 1e9:.1f} GB/s",
                     "ns_per_vertex": t / big.size * 1e9, "mvox_s": big.size / t / 1e6})
    finally:
        set_threads(saved)
    return rows
