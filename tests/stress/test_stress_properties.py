"""Property-based tests (hypothesis) of the interpolants and bounds under random rotations.

* Catmull-Rom resampling reproduces quadratics in 3-D (LaMar, Hamann & Joy 1999, Section 3: the
  tensor-product Catmull-Rom spline reproduces polynomials of degree 2 per axis) at every T
  vertex whose 64-point stencil lies inside S, for any rotation and factor.
* Trilinear resampling reproduces trilinear functions (Section 4, eq. 3) at every T vertex
  inside S.
* The caster never reports a hit in a cell whose interval (Section 5: the Bernstein hull for
  tricubic, the vertex hull for trilinear) excludes the isovalue, and interval skipping does not
  change the image, for random data, rotations and isovalues.

The root solvers' properties are in tests/methods/test_roots.py; the float32 variants' contract in
test_stress_roots.py.
"""

from __future__ import annotations

import importlib

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isobench.methods import registry
from isobench.methods.render import cast, resample
from isobench.methods.resamplers.shared import ray_major
from isobench.methods.view import View
from isobench.methods.volume import make_volume

N = 7
angles = st.floats(-180.0, 180.0, allow_nan=False)
dyadic = st.integers(-8, 8).map(lambda k: k / 8.0)
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def _s_positions(res):
    nk, nj, ni = res.values.shape
    idx = np.indices((nk, nj, ni)).reshape(3, -1).T.astype(float)
    s = idx @ res.t_to_s[:3, :3].T + res.t_to_s[:3, 3]
    return idx.astype(int), s


def _quadratic(c, x):
    """c: 10 coefficients; x: (..., 3) positions relative to the grid centre."""
    z, y, xx = (x[..., a] for a in range(3))
    return (c[0] + c[1] * z + c[2] * y + c[3] * xx + c[4] * z * z + c[5] * y * y
            + c[6] * xx * xx + c[7] * z * y + c[8] * z * xx + c[9] * y * xx)


@SETTINGS
@given(st.lists(dyadic, min_size=10, max_size=10), angles, angles, angles,
       st.floats(0.8, 2.5))
def test_catmull_rom_reproduces_quadratics_under_rotation(c, yaw, pitch, roll, factor):
    grid = np.indices((N, N, N)).transpose(1, 2, 3, 0).astype(float) - (N - 1) / 2
    vol = make_volume(_quadratic(c, grid))           # dyadic values: exact in float32
    res = resample(vol, View(yaw, pitch, roll, 8, 8), "catmull-rom", factor, "float64")
    idx, s = _s_positions(res)
    inner = np.all((s >= 1.0) & (s <= N - 2.0), axis=1)   # the 4^3 stencil lies inside S
    want = _quadratic(c, s[inner] - (N - 1) / 2)
    got = res.values[tuple(idx[inner].T)]
    scale = 1.0 + np.abs(vol.values).max()
    np.testing.assert_allclose(got, want, atol=1e-11 * scale, rtol=0)


def _trilinear(c, x):
    z, y, xx = (x[..., a] for a in range(3))
    return (c[0] + c[1] * z + c[2] * y + c[3] * xx + c[4] * z * y + c[5] * z * xx
            + c[6] * y * xx + c[7] * z * y * xx)


@SETTINGS
@given(st.lists(dyadic, min_size=8, max_size=8), angles, angles, angles, st.floats(0.8, 2.5))
def test_trilinear_reproduces_trilinear_functions_under_rotation(c, yaw, pitch, roll, factor):
    grid = np.indices((N, N, N)).transpose(1, 2, 3, 0).astype(float)
    vol = make_volume(_trilinear(c, grid))
    res = resample(vol, View(yaw, pitch, roll, 8, 8), "trilinear", factor, "float64")
    idx, s = _s_positions(res)
    inside = np.all((s >= 0.0) & (s <= N - 1.0), axis=1)
    want = _trilinear(c, s[inside])
    got = res.values[tuple(idx[inside].T)]
    scale = 1.0 + np.abs(vol.values).max()
    np.testing.assert_allclose(got, want, atol=1e-11 * scale, rtol=0)


def _hit_cells(res, hits):
    """For every hit pixel: (j0, i0, candidate cells k) of the caster's walk."""
    g = res.grid
    jrow, icol = g.pixel_t_coords()
    nk, nj, ni = res.values.shape
    kpos = (hits.depth - g.origin[0] - g.plane.radius) * g.factor
    out = []
    for r, c in zip(*np.nonzero(hits.mask)):
        j0 = min(int(np.floor(jrow[r])), nj - 2)
        i0 = min(int(np.floor(icol[c])), ni - 2)
        k = kpos[r, c]
        ks = {min(max(int(np.floor(k)), 0), nk - 2)}
        if abs(k - round(k)) < 1e-9:               # on a T plane: either adjacent cell
            ks |= {min(max(int(round(k)) - 1, 0), nk - 2), min(int(round(k)), nk - 2)}
        out.append((j0, i0, sorted(ks)))
    return out


@SETTINGS
@given(st.integers(0, 2**32 - 1), angles, angles, angles, st.floats(0.2, 0.8),
       st.sampled_from(["trilinear", "tricubic"]))
def test_caster_never_hits_where_the_bound_excludes_iso(seed, yaw, pitch, roll, iso, tracer):
    rng = np.random.default_rng(seed)
    v = np.zeros((6, 6, 6))
    v[1:-1, 1:-1, 1:-1] = rng.uniform(0, 1, (4, 4, 4))   # faces 0 < iso: no caps
    vol = make_volume(v)
    view = View(yaw, pitch, roll, 24, 24)
    res = resample(vol, view, "catmull-rom", 1.5)
    on = cast(res, iso, tracer, skip=True)
    off = cast(res, iso, tracer, skip=False)
    assert np.array_equal(on.mask, off.mask)
    np.testing.assert_array_equal(on.depth[on.mask], off.depth[off.mask])
    module = importlib.import_module(registry.get_tracer(tracer).module)
    lo, hi = module.cell_bounds(ray_major(res.values))
    for j0, i0, ks in _hit_cells(res, off):
        assert any(lo[j0, i0, k] <= iso <= hi[j0, i0, k] for k in ks), (j0, i0, ks)
