"""The shared caster with all six resampler x tracer combinations (paper Sections 4-6)."""

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import cast, render, resample
from isobench.methods.view import ImagePlane, View

COMBOS = [(r, t) for r in ("trilinear", "catmull-rom", "hardy") for t in ("trilinear", "tricubic")]
# (max depth error in voxels, max normal error in degrees) on interior pixels of the sphere
# f = 1 - r^2/14^2 sampled at 41^3, view (20, 10, 5), factor 2. Catmull-Rom reproduces
# quadratics, so catmull-rom/tricubic is exact up to float32 storage of T.
TOLERANCES = {("catmull-rom", "tricubic"): (1e-5, 0.05)}
DEFAULT_TOL = (0.1, 4.0)


@pytest.fixture(scope="module")
def sphere():
    ph = get_phantom("sphere")
    return ph, ph.volume()


def _analytic_sphere(vol, view, radius=14.0):
    plane = ImagePlane.of(vol, view)
    down, right = plane.pixel_camera()
    rr = down[:, None] ** 2 + right[None, :] ** 2
    depth = plane.radius - np.sqrt(np.maximum(radius ** 2 - rr, 0))
    normal = np.stack(np.broadcast_arrays(right[None, :], -down[:, None],
                                          np.sqrt(np.maximum(radius ** 2 - rr, 0))), -1) / radius
    return rr < radius ** 2, rr < (radius - 1) ** 2, depth, normal


@pytest.mark.parametrize("resampler,tracer", COMBOS)
def test_sphere_depth_and_normals(sphere, resampler, tracer):
    ph, vol = sphere
    view = View(20, 10, 5, 96, 96)
    r = render(vol, ph.default_iso, view, resampler, tracer)
    mask, inner, depth, normal = _analytic_sphere(vol, view)
    # silhouettes may differ by a pixel; interior pixels must all hit, far outside none
    assert r.hits.mask[inner].all()
    outer = ~_analytic_sphere(vol, view, 15.0)[0]
    assert not r.hits.mask[outer].any()
    d = np.abs(r.hits.depth - depth)[inner]
    ang = np.degrees(np.arccos(np.clip((r.hits.normal * normal).sum(-1), -1, 1)))[inner]
    dmax, amax = TOLERANCES.get((resampler, tracer), DEFAULT_TOL)
    assert d.max() < dmax, d.max()
    assert ang.max() < amax, ang.max()
    assert np.isfinite(r.rgb).all() and r.rgb[inner].min() > 0


@pytest.mark.parametrize("tracer", ["trilinear", "tricubic"])
@pytest.mark.parametrize("phantom", ["torus", "marschner-lobb"])
def test_skipping_on_and_off_identical(tracer, phantom):
    ph = get_phantom(phantom)
    vol = ph.volume()
    res = resample(vol, View(33, -21, 12, 80, 72), "catmull-rom", 2.0)
    on = cast(res, ph.default_iso, tracer, skip=True)
    off = cast(res, ph.default_iso, tracer, skip=False)
    assert np.array_equal(on.mask, off.mask)
    np.testing.assert_array_equal(on.depth[on.mask], off.depth[off.mask])
    np.testing.assert_array_equal(on.normal, off.normal)
    assert on.stats["cells_skipped"] > 0 and off.stats["cells_skipped"] == 0
    assert on.stats["cells_tested"] < off.stats["cells_tested"]
    # every pixel's ray accounts for its cells: tested + skipped <= cells in a column
    assert ((on.cells_tested + on.cells_skipped) <= res.values.shape[0] - 1).all()


def test_cardano_and_robust_agree_on_smooth_scene():
    ph = get_phantom("torus")
    vol = ph.volume()
    res = resample(vol, View(10, 40, 0, 64, 64), "catmull-rom", 2.0)
    a = cast(res, ph.default_iso, "tricubic", solver="cardano")
    b = cast(res, ph.default_iso, "tricubic", solver="robust")
    assert (a.mask != b.mask).sum() <= 2
    both = a.mask & b.mask
    assert np.nanmax(np.abs(a.depth - b.depth)[both]) < 1e-4


def test_depth_is_measured_from_image_plane():
    # A slab f = z (world), iso at z = 10: at rotation 0 the depth is 10 + radius - centre_z.
    z = np.arange(21.0)[:, None, None] * np.ones((21, 21, 21))
    from isobench.methods.volume import make_volume
    vol = make_volume(z)
    view = View(0, 0, 0, 16, 16)
    r = render(vol, 10.0, view, "catmull-rom", "tricubic")
    plane = ImagePlane.of(vol, view)
    expect = 10.0 - plane.center[0] + plane.radius
    hit = r.hits.mask
    assert hit.sum() > 0
    np.testing.assert_allclose(r.hits.depth[hit], expect, atol=1e-5)
    np.testing.assert_allclose(r.hits.normal[hit], [[0, 0, 1]] * hit.sum(), atol=1e-6)


def test_hit_depths_are_depth_of_k_where_hit_and_nan_elsewhere():
    # kpos unset (any value, NaN, inf) where there is no hit: the caster leaves it so
    from isobench.methods.tgrid import make_tgrid
    from isobench.methods.volume import make_volume
    grid = make_tgrid(make_volume(np.zeros((9, 10, 11))), View(20, 30, 40, 16, 16), 1.7)
    rng = np.random.default_rng(5)
    kpos = rng.uniform(0.0, grid.shape[0] - 1.0, (37, 23))
    mask = rng.random(kpos.shape) < 0.5
    kpos[~mask] = rng.choice([np.nan, np.inf, -1e300, 3.0], int((~mask).sum()))
    got = grid.depth_of_hits(kpos, mask)
    want = np.where(mask, grid.depth_of_k(kpos), np.nan)
    np.testing.assert_array_equal(got, want)          # bit for bit, NaN where no hit
    assert np.isnan(got[~mask]).all() and np.isfinite(got[mask]).all()


@pytest.mark.parametrize("tracer", ["tricubic", "trilinear"])
def test_deep_surface_beyond_interval_capacity_renders_as_without_skipping(tracer):
    # a sphere of radius 8 at the centre of a 100^3 box, dense T at factor 2: a ray crosses at
    # least 2 * (50 - 8) = 84 non-background cells before the sphere, more than the interval
    # storage holds (PREFIX_CAPACITY), so its window slides (methods.casting.bounds.prefix_bounds)
    from isobench.methods.casting.bounds import PREFIX_CAPACITY
    from isobench.methods.volume import make_volume
    assert PREFIX_CAPACITY < 84
    n = 100
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float32) - (n - 1) / 2
    vol = make_volume(8.0 - np.sqrt(z * z + y * y + x * x), (1.0, 1.0, 1.0))
    view = View(20, 10, 0, 120, 120)
    on = render(vol, 0.0, view, "catmull-rom", tracer, 2.0, sparse=False)
    off = render(vol, 0.0, view, "catmull-rom", tracer, 2.0, skip=False)
    assert on.hits.mask.sum() > 50
    np.testing.assert_array_equal(on.hits.mask, off.hits.mask)
    np.testing.assert_array_equal(on.hits.depth, off.hits.depth)
    np.testing.assert_array_equal(on.hits.normal, off.hits.normal)
    # the intervals still skip the empty cells in front of the sphere
    assert on.hits.stats["cells_tested"] * 10 < off.hits.stats["cells_tested"]
