"""The bspline3 tracer (methods.tracers.bspline): T's interpolating cubic B-spline, against scipy.

The independent computation throughout is :func:`scipy.ndimage.map_coordinates` with
``order=3, mode="reflect"``: on T's values (it prefilters them itself) for the interpolant, on
coefficients with ``prefilter=False`` for a patch of given coefficients.
"""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.ndimage import map_coordinates

from isobench.bench.study.scenes import parse_method
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods import registry
from isobench.methods.casting.sparse import why_dense
from isobench.methods.registry import PluginWarning
from isobench.methods.render import cast, render, resample
from isobench.methods.tracers import bspline
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import make_volume

MODE = "reflect"


def _scipy(values, points, prefilter=True):
    return map_coordinates(np.asarray(values, np.float64), np.asarray(points).T, order=3,
                           mode=MODE, prefilter=prefilter)


def _random_points(shape, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 1.0, (n, 3)) * (np.asarray(shape) - 1.0)


# -- the interpolant ---------------------------------------------------------------------------

def test_points_equal_scipy_map_coordinates_and_their_gradient_its_difference_quotient():
    t = np.random.default_rng(0).uniform(-50, 50, (9, 11, 13))
    p = _random_points(t.shape, 300, 1)
    p[:6] = [[0, 0, 0], [8, 10, 12], [0, 10, 6.5], [8, 0.25, 12], [4, 5, 0], [3.5, 10, 12]]
    val, grad = bspline.bspline_points(t, p)
    np.testing.assert_allclose(val, _scipy(t, p), rtol=0, atol=1e-10 * np.abs(t).max())
    h = 1e-5
    inner = np.all((p > h) & (p < np.asarray(t.shape) - 1 - h), axis=1)
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        diff = (_scipy(t, p[inner] + e) - _scipy(t, p[inner] - e)) / (2 * h)
        np.testing.assert_allclose(grad[inner, axis], diff, atol=1e-5)
    # interpolating: at T's vertices the spline is T
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in t.shape], indexing="ij"), -1)
    np.testing.assert_allclose(bspline.bspline_points(t, idx.reshape(-1, 3))[0], t.ravel(),
                               atol=1e-10 * np.abs(t).max())


def test_prefilter_keeps_dtype_shape_and_the_half_sample_symmetry():
    t = np.random.default_rng(4).standard_normal((6, 7, 8)).astype(np.float32)
    c = bspline.prefilter(t)
    assert c.dtype == np.float32 and c.shape == t.shape
    # the coefficients of the reflected data are the reflected coefficients: padding them by
    # one clamped sample is their exact extension (the caster's clamped indices)
    # (the padded array's own border is 20 samples out: its effect is (2 - sqrt 3)^20 ~ 4e-12)
    big = np.pad(t.astype(np.float64), 20, mode="symmetric")
    cb = bspline.prefilter(big)[19:-19, 19:-19, 19:-19]
    np.testing.assert_allclose(cb[1:-1, 1:-1, 1:-1], c, atol=1e-5)
    np.testing.assert_allclose(cb, np.pad(c, 1, mode="edge"), atol=1e-5)


def _profile_segment(c, k, jf, fi):
    """The caster's view of a ray: the profile at planes k-1..k+2 and the tracer's segment."""
    wj = np.empty(4)
    wi = np.empty(4)
    j0, i0 = int(jf), int(fi)
    bspline.weights(jf - j0, wj)
    bspline.weights(fi - i0, wi)
    nk, nj, ni = c.shape
    g = np.empty(4)
    for p in range(4):
        kk = min(max(k - 1 + p, 0), nk - 1)
        js = np.clip(np.arange(j0 - 1, j0 + 3), 0, nj - 1)
        iis = np.clip(np.arange(i0 - 1, i0 + 3), 0, ni - 1)
        g[p] = wj @ c[kk][np.ix_(js, iis)] @ wi
    return bspline.segment(g)


def test_segment_along_k_equals_the_3d_evaluation_on_the_ray():
    rng = np.random.default_rng(5)
    c = rng.uniform(-3, 3, (8, 7, 9))                  # coefficients, traced as given
    s = np.linspace(0, 1, 9)
    for _ in range(40):
        k = int(rng.integers(0, c.shape[0] - 1))
        jf = rng.uniform(0, c.shape[1] - 1)
        fi = rng.uniform(0, c.shape[2] - 1)
        c0, c1, c2, c3 = _profile_segment(c, k, jf, fi)
        poly = c0 + s * (c1 + s * (c2 + s * c3))
        pts = np.stack([k + s, np.full_like(s, jf), np.full_like(s, fi)], 1)
        np.testing.assert_allclose(poly, _scipy(c, pts, prefilter=False), atol=1e-12)


def test_weights_and_their_derivatives():
    w = np.empty(4)
    dw = np.empty(4)
    h = 1e-6
    for t in np.linspace(0, 1, 13):
        bspline.dweights(t, dw)
        wp, wm = np.empty(4), np.empty(4)
        bspline.weights(min(t + h, 1.0), wp)
        bspline.weights(max(t - h, 0.0), wm)
        np.testing.assert_allclose(dw, (wp - wm) / (min(t + h, 1.0) - max(t - h, 0.0)),
                                   atol=2e-6)       # O(h): one-sided at t = 0, 1
        bspline.weights(t, w)
        assert np.all(w >= 0) and w.sum() == pytest.approx(1.0, abs=1e-15)
        assert abs(dw.sum()) < 1e-15


def test_reproduces_cubic_polynomials_in_the_interior():
    n = 40
    x = np.stack(np.meshgrid(*[np.arange(n, dtype=float)] * 3, indexing="ij"), -1)

    def cubic(p):
        u = (p - 20.0) / 10.0
        return (u[..., 0] ** 3 - 2 * u[..., 0] * u[..., 1] * u[..., 2] + 0.5 * u[..., 1] ** 2
                - u[..., 2] ** 3 + 3 * u[..., 0] + 1.0)

    t = cubic(x)
    # 17 samples from every face the boundary's effect is below (2 - sqrt 3)^17 ~ 2e-10
    p = 17.0 + _random_points((7, 7, 7), 200, 6)
    val, grad = bspline.bspline_points(t, p)
    np.testing.assert_allclose(val, cubic(p), atol=1e-8)
    h = 1e-6
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = h
        np.testing.assert_allclose(grad[:, axis], (cubic(p + e) - cubic(p - e)) / (2 * h),
                                   atol=1e-6)


# -- the cell bound -----------------------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(2, 6), st.integers(2, 6), st.integers(2, 6)),
              elements=st.floats(-100, 100)))
def test_cell_bounds_contain_the_patch_sampled_densely(c):
    lo, hi = bspline.cell_bounds(c)
    s = np.linspace(0, 1, 6)
    local = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
    cells = np.stack(np.meshgrid(*[np.arange(n - 1) for n in c.shape], indexing="ij"),
                     -1).reshape(-1, 3)
    pts = (cells[:, None, :] + local[None]).reshape(-1, 3)
    v = _scipy(c, pts, prefilter=False).reshape(len(cells), -1)
    lo_c = lo[tuple(cells.T)].astype(np.float64)
    hi_c = hi[tuple(cells.T)].astype(np.float64)
    tol = 1e-13 * (1.0 + np.abs(c).max())      # scipy's own rounding of its B-spline weights
    assert np.all(v.min(1) >= lo_c - tol) and np.all(v.max(1) <= hi_c + tol)


def test_cell_bounds_are_the_patchs_bernstein_extremes_within_the_coefficient_hull():
    # Bernstein coefficients of the patch, independently: scipy's patch at the 4^3 points
    # {0, 1/3, 2/3, 1}^3 of the cell, solved in the tensor Bernstein basis
    c = np.random.default_rng(7).standard_normal((6, 5, 7))
    lo, hi = bspline.cell_bounds(c)
    s = np.array([0.0, 1 / 3, 2 / 3, 1.0])
    basis_inv = np.linalg.inv(np.stack([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s),
                                        s**3], 1))
    local = np.stack(np.meshgrid(s, s, s, indexing="ij"), -1).reshape(-1, 3)
    for k, j, i in [(0, 0, 0), (2, 1, 3), (4, 3, 5), (1, 2, 0), (4, 3, 0)]:
        vals = _scipy(c, np.array([k, j, i]) + local, prefilter=False).reshape(4, 4, 4)
        bern = np.einsum("ap,bq,cr,pqr->abc", basis_inv, basis_inv, basis_inv, vals)
        assert lo[k, j, i] <= bern.min() and bern.min() - lo[k, j, i] < 1e-5
        assert hi[k, j, i] >= bern.max() and hi[k, j, i] - bern.max() < 1e-5
        idx = [np.clip(np.arange(a - 1, a + 3), 0, m - 1) for a, m in zip((k, j, i), c.shape)]
        block = c[np.ix_(*idx)]
        assert block.min() <= bern.min() and bern.max() <= block.max()


# -- rendering ---------------------------------------------------------------------------------

def _bumpy_sphere(n=33, seed=8):
    """A sphere field (iso 0, radius 10) with a smooth random perturbation, away from S's faces."""
    g = np.arange(n, dtype=float) - (n - 1) / 2
    z, y, x = np.meshgrid(g, g, g, indexing="ij")
    bump = 0.04 * np.sin(0.7 * x + 0.3) * np.cos(0.5 * y - 0.2 * z)
    noise = np.random.default_rng(seed).uniform(-0.01, 0.01, (n, n, n))
    return make_volume(1.0 - (x * x + y * y + z * z) / 100.0 + bump + noise, (1.0, 1.0, 1.0))


def test_hits_lie_on_scipys_spline_of_t():
    vol = _bumpy_sphere()
    view = View(27, -14, 9, 72, 64)
    res = resample(vol, view, "catmull-rom", 1.6, "float64")
    hits = cast(res, 0.0, "bspline3")
    assert hits.mask.sum() > 400
    jrow, icol = res.grid.pixel_t_coords()
    r, c = np.nonzero(hits.mask)
    k = (hits.depth[r, c] - res.grid.origin[0] - res.grid.plane.radius) * res.grid.factor
    pts = np.stack([k, jrow[r], icol[c]], 1)
    np.testing.assert_allclose(_scipy(res.values, pts), 0.0, atol=1e-9)
    # the normal is the spline's gradient, from the same interpolant (scipy's, differenced)
    h = 1e-5
    grad = np.stack([(_scipy(res.values, pts + h * e) - _scipy(res.values, pts - h * e)) / (2 * h)
                     for e in np.eye(3)], 1)
    eye = np.stack([grad[:, 2], -grad[:, 1], -grad[:, 0]], 1)
    eye /= np.linalg.norm(eye, axis=1, keepdims=True)
    eye *= np.sign(eye[:, 2:3])
    np.testing.assert_allclose(hits.normal[r, c], eye, atol=1e-5)


def _analytic_sphere(vol, view, radius=14.0):
    plane = ImagePlane.of(vol, view)
    down, right = plane.pixel_camera()
    rr = down[:, None] ** 2 + right[None, :] ** 2
    depth = plane.radius - np.sqrt(np.maximum(radius ** 2 - rr, 0))
    normal = np.stack(np.broadcast_arrays(right[None, :], -down[:, None],
                                          np.sqrt(np.maximum(radius ** 2 - rr, 0))), -1) / radius
    return rr < radius ** 2, rr < (radius - 1) ** 2, depth, normal


# (max depth error in voxels, max normal error in degrees) on interior pixels of the sphere
# f = 1 - r^2/14^2 (41^3, view (20, 10, 5), factor 2). Catmull-Rom resampling reproduces the
# quadratic, the spline of T reproduces cubics away from T's borders: exact up to float32 T.
# The bspline3 resampler's spline of S has S's mirror boundary (a mirrored quadratic is none):
# about (2 - sqrt 3)^6 of the field's curvature at the sphere, 6 voxels from S's faces. (The
# normals are float32: arccos resolves about 0.01 degrees near 0.)
SPHERE_TOLERANCES = {"catmull-rom": (1e-5, 0.05), "bspline3": (1e-3, 0.05)}


@pytest.mark.parametrize("resampler", ["catmull-rom", "bspline3"])
def test_sphere_depth_and_normals_against_the_analytic_sphere(resampler):
    ph = get_phantom("sphere")
    vol = ph.volume()
    view = View(20, 10, 5, 96, 96)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        r = render(vol, ph.default_iso, view, resampler, "bspline3")
    mask, inner, depth, normal = _analytic_sphere(vol, view)
    assert r.hits.mask[inner].all()
    assert not r.hits.mask[~_analytic_sphere(vol, view, 15.0)[0]].any()
    d = np.abs(r.hits.depth - depth)[inner]
    ang = np.degrees(np.arccos(np.clip((r.hits.normal * normal).sum(-1), -1, 1)))[inner]
    dmax, amax = SPHERE_TOLERANCES[resampler]
    assert d.max() < dmax, d.max()
    assert ang.max() < amax, ang.max()
    assert "prefilters all of T" in r.hits.stats["sparse"]


@pytest.mark.parametrize("phantom", ["torus", "marschner-lobb"])
def test_skipping_on_and_off_identical(phantom):
    ph = get_phantom(phantom)
    res = resample(ph.volume(), View(33, -21, 12, 80, 72), "catmull-rom", 2.0)
    on = cast(res, ph.default_iso, "bspline3", skip=True)
    off = cast(res, ph.default_iso, "bspline3", skip=False)
    assert np.array_equal(on.mask, off.mask)
    np.testing.assert_array_equal(on.depth[on.mask], off.depth[off.mask])
    np.testing.assert_array_equal(on.normal, off.normal)
    assert on.stats["cells_skipped"] > 0 and off.stats["cells_skipped"] == 0
    assert on.stats["cells_tested"] < off.stats["cells_tested"]


def test_central_gradient_reads_t_values_not_coefficients():
    # T = a linear field plus a checkerboard eps (-1)^(k+j+i): the checkerboard cancels in
    # every central difference, so the central normals are the plane's exactly, while the
    # spline's gradient (the analytic normals, from the coefficients) sees it
    vol = _bumpy_sphere()
    res = resample(vol, View(27, -14, 9, 64, 64), "catmull-rom", 1.6, "float64")
    shape = np.array(res.values.shape)
    k, j, i = np.meshgrid(*[np.arange(n) for n in shape], indexing="ij")
    a = res.t_to_s                                      # the plane through S's centre
    centre = np.linalg.solve(a[:3, :3], (np.array(vol.shape) - 1) / 2 - a[:3, 3])
    slope = np.array([0.3, -0.2, 0.1])
    res.values[...] = slope[0] * k + slope[1] * j + slope[2] * i - slope @ centre + \
        0.02 * (-1.0) ** (k + j + i)
    central = cast(res, 0.0, "bspline3", gradient="central")
    analytic = cast(res, 0.0, "bspline3")
    expect = np.array([-0.1, -0.2, 0.3]) / np.linalg.norm([0.1, 0.2, 0.3])
    jrow, icol = res.grid.pixel_t_coords()
    r, c = np.nonzero(central.mask)
    kk = (central.depth[r, c] - res.grid.origin[0] - res.grid.plane.radius) * res.grid.factor
    cell = np.floor(np.stack([kk, jrow[r], icol[c]], 1))
    # not a cap (the face's normal), not in a cell on T's border (one-sided differences there)
    keep = (np.abs(central.normal[r, c] @ expect) > 0.999) & \
        np.all((cell >= 1) & (cell <= shape - 3), axis=1)
    assert keep.sum() > 0.5 * len(r) and keep.sum() > 500
    np.testing.assert_allclose(central.normal[r[keep], c[keep]],
                               np.broadcast_to(expect, (keep.sum(), 3)), atol=1e-9)
    off = np.degrees(np.arccos(np.clip(analytic.normal[r[keep], c[keep]] @ expect, -1, 1)))
    assert np.median(off) > 0.5


# -- the registration ---------------------------------------------------------------------------

def test_spec_shares_its_interpolant_with_the_resampler_and_stays_dense():
    spec = registry.get_tracer("bspline3")
    assert spec.interpolant_name == registry.get_resampler("bspline3").interpolant_name
    assert spec.overshoot is None and spec.prefilter is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)
        note = why_dense(registry.get_resampler("catmull-rom"), spec)
    assert note is not None and "prefilters all of T" in note
    m = parse_method("bspline3/bspline3")
    assert (m.resample, m.trace, m.label) == ("bspline3", "bspline3", "bspline3/bspline3")
