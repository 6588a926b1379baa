"""The neutral quintic B-spline field (metrics/fields.py) against independent computations:
scipy's own B-spline evaluation, polynomial reproduction and finite differences."""

import numpy as np
import pytest
from scipy import ndimage

from isobench.methods.errors import InputError
from isobench.metrics.fields import PAD, QuinticSplineField, spline_coefficients


def _poly(p):
    """A polynomial of total degree 5 in (z, y, x) and its gradient."""
    z, y, x = (p[..., 0] - 30.0) / 10.0, (p[..., 1] - 31.0) / 10.0, (p[..., 2] - 29.0) / 10.0
    f = 1.0 + z - 2 * y * x + 0.5 * z**2 * y + x**3 * y**2 - 0.3 * z**5 + 0.2 * y**4 * z
    gz = 1.0 + z * y - 1.5 * z**4 + 0.2 * y**4
    gy = -2 * x + 0.5 * z**2 + 2 * x**3 * y + 0.8 * y**3 * z
    gx = -2 * y + 3 * x**2 * y**2
    return f, np.stack([gz, gy, gx], axis=-1) / 10.0


@pytest.fixture(scope="module")
def poly_field():
    n = 61
    idx = np.stack(np.meshgrid(*(np.arange(n, dtype=float),) * 3, indexing="ij"), axis=-1)
    scale = np.array([2.0, 1.0, 0.5])
    vals = _poly(idx)[0]
    return QuinticSplineField(vals, scale), scale


def test_weights_match_scipy_evaluation():
    rng = np.random.default_rng(1)
    data = rng.normal(size=(9, 10, 11))
    fld = QuinticSplineField(data)
    coef = spline_coefficients(data)
    pts = rng.uniform(0, 1, size=(200, 3)) * (np.array(data.shape) - 1)
    want = ndimage.map_coordinates(coef, (pts + PAD).T, order=5, prefilter=False)
    np.testing.assert_allclose(fld.value(pts), want, rtol=0, atol=1e-12)


def test_interpolates_the_samples_and_extends_the_edges():
    rng = np.random.default_rng(2)
    data = rng.normal(size=(6, 7, 8))
    fld = QuinticSplineField(data, (3.0, 1.0, 1.0))
    idx = np.stack(np.meshgrid(*(np.arange(n) for n in data.shape), indexing="ij"), -1)
    pts = idx.reshape(-1, 3) * np.array([3.0, 1.0, 1.0])
    np.testing.assert_allclose(fld.value(pts), data.ravel(), atol=1e-10)
    # points outside the box are clamped onto it
    np.testing.assert_allclose(fld.value([[-5.0, 0.0, 0.0]]), data[0, 0, 0], atol=1e-10)


def test_reproduces_quintic_polynomials_inside_the_box(poly_field):
    fld, scale = poly_field
    rng = np.random.default_rng(3)
    idx = rng.uniform(27.0, 33.0, size=(300, 3))    # >= 27 samples from every face
    f, g = _poly(idx)
    val, grad = fld.evaluate(idx * scale)
    np.testing.assert_allclose(val, f, rtol=0, atol=1e-9)
    np.testing.assert_allclose(grad, g / scale, rtol=0, atol=1e-9)


def test_gradient_matches_finite_differences():
    rng = np.random.default_rng(4)
    data = rng.normal(size=(12, 13, 14))
    scale = np.array([1.5, 1.0, 1.0])
    fld = QuinticSplineField(data, scale)
    pts = rng.uniform(0.5, 1.0, size=(100, 3)) * (np.array(data.shape) - 2) * scale
    h = 1e-5
    grad = fld.gradient(pts)
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        fd = (fld.value(pts + e) - fld.value(pts - e)) / (2 * h)
        np.testing.assert_allclose(grad[:, a], fd, rtol=1e-6, atol=1e-6)


def test_bad_input():
    with pytest.raises(InputError, match="values"):
        QuinticSplineField(np.zeros((4, 4)))
    with pytest.raises(InputError, match="index_scale"):
        QuinticSplineField(np.zeros((4, 4, 4)), (1.0, 0.0, 1.0))
    with pytest.raises(InputError, match="points"):
        QuinticSplineField(np.zeros((4, 4, 4))).value(np.zeros((3, 2)))


def test_grid_sampler_matches_point_evaluation():
    from isobench.metrics.fields import grid_sampler
    rng = np.random.default_rng(5)
    data = rng.normal(size=(7, 8, 9))
    fld = QuinticSplineField(data, (2.0, 1.0, 1.0))
    shape = (13, 15, 17)                      # half-sample steps
    vals = grid_sampler(fld, 0.5, shape)(np.arange(4, 9))
    zz, yy, xx = np.meshgrid(np.arange(4, 9), np.arange(15), np.arange(17), indexing="ij")
    pts = np.stack([zz, yy, xx], -1).reshape(-1, 3) * 0.5 * np.array([2.0, 1.0, 1.0])
    np.testing.assert_allclose(vals.ravel(), fld.value(pts), atol=1e-11)
