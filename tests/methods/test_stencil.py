"""The vector-load stencil sum (methods.resamplers.stencil) against numpy's einsum on the same
samples."""

import numba as nb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.methods.resamplers.catmull_rom import resample_catmull_rom
from isobench.methods.resamplers.stencil import tensor_stencil
from isobench.methods.resamplers.trilinear import resample_trilinear


@nb.njit(cache=True)
def _sum2(flat, o, sy, sz, wz, wy, wx):
    return tensor_stencil(flat, o, sy, sz, (wz[0], wz[1]), (wy[0], wy[1]), (wx[0], wx[1]))


@nb.njit(cache=True)
def _sum4(flat, o, sy, sz, wz, wy, wx):
    return tensor_stencil(flat, o, sy, sz, (wz[0], wz[1], wz[2], wz[3]),
                          (wy[0], wy[1], wy[2], wy[3]), (wx[0], wx[1], wx[2], wx[3]))


def _expected(vol, z, y, x, w):
    n = len(w[0])
    block = vol[z:z + n, y:y + n, x:x + n].astype(np.float64)
    return np.einsum("p,q,r,pqr->", w[0], w[1], w[2], block)


@settings(max_examples=60, deadline=None)
@given(n=st.sampled_from([2, 4]),
       dtype=st.sampled_from([np.float32, np.float64, np.int16, np.uint8, np.int32]),
       shape=st.tuples(*[st.integers(4, 9)] * 3), seed=st.integers(0, 2**31 - 1))
def test_tensor_stencil_equals_einsum(n, dtype, shape, seed):
    rng = np.random.default_rng(seed)
    info = np.iinfo(dtype) if np.issubdtype(dtype, np.integer) else None
    lo, hi = (info.min, info.max) if info else (-1e3, 1e3)
    vol = rng.uniform(lo, hi, shape).astype(dtype)
    z, y, x = (int(rng.integers(0, s - n + 1)) for s in shape)
    w = [rng.uniform(-1, 2, n) for _ in range(3)]
    nz, ny, nx = shape
    fn = _sum2 if n == 2 else _sum4
    got = fn(vol.ravel(), z * ny * nx + y * nx + x, nx, ny * nx, *w)
    expect = _expected(vol, z, y, x, w)
    assert got == pytest.approx(expect, rel=1e-12, abs=1e-9 * float(np.abs(vol).max()))


@pytest.mark.parametrize("resampler", [resample_trilinear, resample_catmull_rom])
@pytest.mark.parametrize("dtype", [np.int16, np.uint16, np.float64, np.bool_, ">f4"])
def test_resamplers_take_any_numeric_dtype(resampler, dtype):
    # the kernels convert each sample to float64: an integer S resamples as its float copy
    rng = np.random.default_rng(3)
    vol = (rng.uniform(0, 1, (7, 8, 9)) > 0.5) if dtype == np.bool_ else \
        rng.uniform(0, 1000, (7, 8, 9)).astype(dtype)
    t_to_s = np.array([[0.6, 0.1, 0.0, 0.3], [-0.1, 0.6, 0.2, -0.4], [0.05, -0.2, 0.6, 0.5],
                       [0, 0, 0, 1.0]])
    shape = (14, 15, 16)
    got = resampler(vol, t_to_s, shape, dtype=np.float64)
    expect = resampler(vol.astype(np.float64), t_to_s, shape, dtype=np.float64)
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-9)
