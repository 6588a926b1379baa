"""Known-answer tests of the analytic phantoms (bench/phantoms.py).

Gradients are checked against central finite differences of the values (an independent
computation); values against closed forms at chosen points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.volumes.phantoms import PHANTOMS, Phantom, get_phantom
from isobench.methods.errors import InputError
from isobench.methods.volume import Volume

NAMES = sorted(PHANTOMS)
FD_STEP = 1e-5


def central_difference(fld, points, h=FD_STEP):
    """Central finite difference of fld.value along each world axis."""
    out = np.empty(points.shape)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        out[:, i] = (fld.value(points + e) - fld.value(points - e)) / (2.0 * h)
    return out


def grid_extent(phantom: Phantom, shape):
    return (np.asarray(shape, dtype=np.float64) - 1.0) * phantom.world_scale


def sample_points(name, shape, rng, n=400):
    """Random world points in the grid box; for the skull, half of them near its surfaces."""
    phantom = PHANTOMS[name]
    ext = grid_extent(phantom, shape)
    pts = rng.uniform(0.0, 1.0, (n, 3)) * ext
    if name == "torus":
        fld = phantom.field(shape)
        q = fld.canonical(pts)
        pts = pts[np.hypot(q[:, 1], q[:, 2]) > 0.5]      # off the cone point on the axis
    if name == "skull":
        fld = phantom.field(shape)
        # points on rays from the centre, at 0.8-1.08 of the outer semi-axes (both skull
        # surfaces and the ramps), plus points around the holes
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        t = rng.uniform(0.8, 1.08, (n, 1))
        q_shell = d * t * np.asarray(phantom.outer_axes)
        q_holes = np.concatenate([np.asarray(c) + rng.uniform(-7, 7, (n // 4, 3))
                                  for c, _ in phantom.holes])
        q = np.concatenate([q_shell, q_holes])
        pts = np.concatenate([pts, q / fld.scale + fld.centre])
    return pts


def scale_of(values):
    return float(np.max(np.abs(values)))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shape", ["default", (30, 35, 50)])
def test_gradient_equals_central_difference(name, shape):
    phantom = PHANTOMS[name]
    shape = phantom.default_shape if shape == "default" else shape
    rng = np.random.default_rng(12345)
    fld = phantom.field(shape)
    pts = sample_points(name, shape, rng)
    g = fld.gradient(pts)
    fd = central_difference(fld, pts)
    assert g.shape == pts.shape and g.dtype == np.float64
    assert np.isfinite(g).all()
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6 * scale_of(fd))


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(NAMES),
       u=st.tuples(*[st.floats(0.02, 0.98) for _ in range(3)]))
def test_gradient_equals_central_difference_hypothesis(name, u):
    phantom = PHANTOMS[name]
    fld = phantom.field()
    p = (np.asarray(u) * grid_extent(phantom, phantom.default_shape))[None, :]
    if name == "torus" and np.hypot(*fld.canonical(p)[0, 1:]) < 0.5:
        return
    g = fld.gradient(p)
    fd = central_difference(fld, p)
    # absolute floor: the gradient of the skull is ~0 (tanh tails) far from its surfaces
    floor = 1e-6 * {"skull": 3000.0}.get(name, 1.0)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=floor)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shape", [None, (21, 30, 26)])
def test_volume_samples_the_field_at_grid_points(name, shape):
    phantom = PHANTOMS[name]
    vol = phantom.volume(shape)
    want_shape = phantom.default_shape if shape is None else shape
    assert isinstance(vol, Volume)
    assert vol.shape == tuple(want_shape)
    assert vol.values.dtype == np.float32
    assert vol.spacing == tuple(phantom.spacing)
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in want_shape], indexing="ij"), -1)
    pts = idx.reshape(-1, 3) * vol.world_scale
    want = phantom.field(want_shape).value(pts).reshape(want_shape)
    np.testing.assert_allclose(vol.values, want, rtol=1e-6, atol=1e-6 * scale_of(want))


def test_sphere_known_values():
    sphere = PHANTOMS["sphere"]
    fld = sphere.field()
    c = np.array([20.0, 20.0, 20.0])
    assert fld.value(c[None])[0] == pytest.approx(1.0, abs=1e-15)
    assert sphere.volume().values[20, 20, 20] == 1.0
    rng = np.random.default_rng(1)
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_allclose(fld.value(c + 14.0 * d), 0.0, atol=1e-12)
    np.testing.assert_allclose(fld.value(c + 7.0 * d), 0.75, atol=1e-12)
    # gradient: -2 (p - c) / rho^2, pointing inward, |grad| = 2 / rho on the sphere
    np.testing.assert_allclose(fld.gradient(c + 14.0 * d), -2.0 * d / 14.0, atol=1e-12)
    assert sphere.default_iso == 0.0 and sphere.default_shape == (41, 41, 41)


def test_sphere_scales_with_shape():
    """At (81, 81, 81) the same sphere spans twice the voxels: radius 28 about index 40."""
    fld = PHANTOMS["sphere"].field((81, 81, 81))
    assert fld.value(np.array([[40.0, 40.0, 40.0]]))[0] == pytest.approx(1.0)
    assert fld.value(np.array([[40.0, 40.0, 68.0]]))[0] == pytest.approx(0.0, abs=1e-12)


def test_torus_known_values():
    torus = PHANTOMS["torus"]
    fld = torus.field()
    c = np.array([20.0, 20.0, 20.0])
    ang = np.linspace(0.0, 2.0 * math.pi, 13)
    ring = np.stack([np.zeros_like(ang), np.sin(ang), np.cos(ang)], -1)   # (z, y, x)
    np.testing.assert_allclose(fld.value(c + 11.0 * ring), 1.0, atol=1e-12)     # centre line
    np.testing.assert_allclose(fld.value(c + 16.0 * ring), 0.0, atol=1e-12)     # outer equator
    np.testing.assert_allclose(fld.value(c + 6.0 * ring), 0.0, atol=1e-12)      # inner equator
    top = c + 11.0 * ring + np.array([5.0, 0.0, 0.0])
    np.testing.assert_allclose(fld.value(top), 0.0, atol=1e-12)                  # tube top
    np.testing.assert_allclose(fld.gradient(top), np.tile([-0.4, 0.0, 0.0], (13, 1)),
                               atol=1e-12)
    # the centre is on the axis: value 1 - R^2 / a^2, finite gradient (radial part 0)
    assert fld.value(c[None])[0] == pytest.approx(1.0 - 121.0 / 25.0)
    np.testing.assert_array_equal(fld.gradient(c[None]), [[0.0, 0.0, 0.0]])


def ml_closed_form(x, y, z, f_m=6.0, alpha=0.25):
    r = math.hypot(x, y)
    rho_r = math.cos(2.0 * math.pi * f_m * math.cos(math.pi * r / 2.0))
    return (1.0 - math.sin(math.pi * z / 2.0) + alpha * (1.0 + rho_r)) / (2.0 * (1.0 + alpha))


def test_marschner_lobb_known_values():
    ml = PHANTOMS["marschner-lobb"]
    assert ml.default_iso == 0.5 and ml.default_shape == (41, 41, 41)
    fld = ml.field()
    vol = ml.volume().values

    def at(z, y, x):   # domain [-1, 1]^3 -> world (index) on the 41^3 grid
        return fld.value(np.array([[(z + 1) * 20.0, (y + 1) * 20.0, (x + 1) * 20.0]]))[0]

    # centre: [1 - 0 + 0.25 (1 + cos(12 pi))] / 2.5 = 1.5 / 2.5 = 0.6
    assert at(0, 0, 0) == pytest.approx(0.6, abs=1e-14)
    assert vol[20, 20, 20] == pytest.approx(0.6, abs=1e-7)
    # z = +1 face: 1 - sin(pi/2) = 0 -> 0.25 (1 + 1) / 2.5 = 0.2; z = -1: (2 + 0.5) / 2.5 = 1
    assert at(1, 0, 0) == pytest.approx(0.2, abs=1e-14)
    assert vol[40, 20, 20] == pytest.approx(0.2, abs=1e-7)
    assert at(-1, 0, 0) == pytest.approx(1.0, abs=1e-14)
    assert vol[0, 20, 20] == pytest.approx(1.0, abs=1e-7)
    # r = 1: cos(pi/2) = 0 -> rho_r = 1 -> 0.6 at z = 0
    assert at(0, 0, 1) == pytest.approx(0.6, abs=1e-14)
    assert at(0, -1, 0) == pytest.approx(0.6, abs=1e-14)
    # corners and arbitrary points against the closed form
    for z, y, x in [(1, 1, 1), (-1, -1, 1), (0.3, -0.7, 0.55), (-0.9, 0.1, -0.2)]:
        assert at(z, y, x) == pytest.approx(ml_closed_form(x, y, z), abs=1e-14)
    idx = (0, 40, 40)
    assert vol[idx] == pytest.approx(ml_closed_form(1.0, 1.0, -1.0), abs=1e-7)


def test_marschner_lobb_gradient_at_centre_uses_domain_scale():
    """d rho / d world_z = -(pi/2) / 2.5 * 2 / (n - 1) at the centre; x, y parts vanish."""
    for n in (41, 21):
        fld = PHANTOMS["marschner-lobb"].field((n, n, n))
        c = np.full((1, 3), (n - 1) / 2.0)
        g = fld.gradient(c)[0]
        assert g[0] == pytest.approx(-(math.pi / 2.0) / 2.5 * 2.0 / (n - 1), rel=1e-14)
        assert g[1] == pytest.approx(0.0, abs=1e-15) and g[2] == pytest.approx(0.0, abs=1e-15)


def test_skull_isosurface_exists_and_is_the_outer_bone_surface():
    skull = PHANTOMS["skull"]
    assert skull.default_shape == (68, 64, 64) and skull.spacing == (1.0, 1.0, 1.0)
    vol = skull.volume()
    v = vol.values
    iso = skull.default_iso
    lo, hi = vol.value_range
    assert lo < iso < hi
    # a 3.5-voxel shell with edges of width w = 1.3 peaks near 3000 sigma(1.75 / w)^2 = 2634
    assert lo == pytest.approx(0.0, abs=1.0) and 2500.0 < hi <= 3000.0
    assert np.count_nonzero(v > iso) > 10_000 and np.count_nonzero(v < iso) > 10_000
    # air at the border, brain at the centre, bone in between
    for face in (v[0], v[-1], v[:, 0], v[:, -1], v[:, :, 0], v[:, :, -1]):
        assert face.max() < 50.0
    assert v[34, 32, 32] == pytest.approx(1000.0, abs=1.0)
    assert np.count_nonzero(v > 2500.0) > 5_000
    # along +z (the top, no hole) the iso crossing is the outer surface, 29 +- bumps from the
    # centre, and then the ray enters bone
    fld = skull.field()
    c = fld.centre
    t = np.linspace(0.0, 33.0, 33001)
    vals = fld.value(c + t[:, None] * np.array([1.0, 0.0, 0.0]))
    outside_in = np.nonzero(vals[::-1] >= iso)[0][0]
    r_hit = t[::-1][outside_in]
    assert 29.0 - 1.3 < r_hit < 29.0 + 1.3
    assert vals[(t > r_hit - 2.5) & (t < r_hit - 1.0)].min() > 2000.0


def test_skull_holes_cut_the_bone():
    skull = PHANTOMS["skull"]
    fld = skull.field()
    c = fld.centre
    for centre, _ in skull.holes:
        # the hole centre lies on the mid-shell ellipsoid, where there would be bone
        assert fld.value(c + np.asarray(centre)[None])[0] < skull.default_iso
        assert fld.value(c + np.asarray(centre)[None])[0] < 1000.0
    # mirror points on the mid-shell without holes are bone
    mid = np.asarray(skull.outer_axes) - skull.thickness / 2.0
    for q in ([mid[0], 0.0, 0.0], [0.0, -mid[1], 0.0], [0.0, 0.0, mid[2]]):
        assert fld.value(c + np.asarray(q)[None])[0] > 2500.0


def test_registry_and_attributes():
    assert set(PHANTOMS) == {"sphere", "torus", "marschner-lobb", "skull"}
    for key, p in PHANTOMS.items():
        assert p.name == key
        assert get_phantom(key) is p
        assert isinstance(p.description, str) and p.description.endswith(".")
        assert p.description.count(". ") == 0          # one sentence
        assert len(p.default_shape) == 3 and isinstance(p.default_iso, float)
        assert len(p.spacing) == 3
        assert p.field().shape == tuple(p.default_shape)
        assert p.volume().meta["phantom"] == key


def test_unknown_phantom_lists_valid_names():
    with pytest.raises(InputError) as exc:
        get_phantom("teapot")
    msg = str(exc.value)
    assert "teapot" in msg
    for name in PHANTOMS:
        assert name in msg


@pytest.mark.parametrize("shape", [(41, 41), (1, 41, 41), (4.5, 5, 5), "abc", (0, 5, 5)])
def test_bad_shape_rejected(shape):
    with pytest.raises(InputError, match="shape"):
        PHANTOMS["sphere"].volume(shape)


def test_bad_points_rejected():
    with pytest.raises(InputError, match="points"):
        PHANTOMS["sphere"].field().value(np.zeros((4, 2)))


def test_field_accepts_leading_dimensions():
    fld = PHANTOMS["torus"].field()
    pts = np.random.default_rng(3).uniform(0, 40, (4, 5, 3))
    assert fld.value(pts).shape == (4, 5)
    assert fld.gradient(pts).shape == (4, 5, 3)
    np.testing.assert_allclose(fld.value(pts).ravel(), fld.value(pts.reshape(-1, 3)))


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_value_and_gradient_in_one_pass_are_the_two_calls(name):
    """PhantomField.value_and_gradient (one pass where the phantom shares its terms, as the
    skull does) gives exactly value() and gradient(); negated, exactly their negatives."""
    from isobench.bench.volumes.phantoms import NegatedField
    ph = get_phantom(name)
    fld = ph.field()
    rng = np.random.default_rng(3)
    pts = rng.uniform(-2, np.asarray(ph.default_shape) + 1, (500, 3))
    v, g = fld.value_and_gradient(pts)
    assert np.array_equal(v, fld.value(pts)) and np.array_equal(g, fld.gradient(pts))
    nv, ng = NegatedField(fld).value_and_gradient(pts)
    assert np.array_equal(nv, -v) and np.array_equal(ng, -g)


def test_skull_value_without_gradients_is_the_value_with_them():
    """The skull's value-only path (no gradient terms) equals the value computed with the
    gradients, bit for bit, on and off the bone: in the compiled kernel and in the numpy
    form."""
    sk = get_phantom("skull")
    q = np.random.default_rng(4).uniform(-34, 34, (2000, 3))
    with_grad = sk._value_of(sk._parts(q, grad=True))
    assert np.array_equal(sk._value_of(sk._parts(q, grad=False)), with_grad)
    assert np.array_equal(sk.canonical_value(q), sk.canonical_value_and_gradient(q)[0])
    assert with_grad.min() < 100 and with_grad.max() > 2500      # air and bone both sampled


def test_the_skull_kernel_is_the_numpy_form_of_its_formulas_to_rounding():
    # bench.volumes.skull_kernel (point by point, compiled) against Skull's numpy form: the
    # same formulas (class docstring) evaluated independently; points all over the grid box
    # and near the bone, the holes and the centre (eps of the ellipsoid depth)
    skull = PHANTOMS["skull"]
    rng = np.random.default_rng(11)
    q = np.concatenate([rng.uniform(-36, 36, (20000, 3)),
                        rng.normal(0, 1, (5000, 3)) * 0.05,
                        np.array([c for c, _ in skull.holes]) + rng.normal(0, 2, (3, 3)),
                        np.zeros((1, 3))])
    f, g = skull.canonical_value_and_gradient(q)
    f0, g0 = skull.numpy_value_and_gradient(q)
    np.testing.assert_allclose(f, f0, rtol=0, atol=1e-12 * skull.bone)
    np.testing.assert_allclose(g, g0, rtol=0, atol=1e-12 * np.abs(g0).max())
    assert np.array_equal(skull.canonical_value(q), f)
    assert np.array_equal(skull.canonical_gradient(q[:25000].reshape(5, -1, 3)),
                          g[:25000].reshape(5, -1, 3))
    assert f.min() < 100 < 2000 < f.max() <= skull.bone          # air and bone sampled
