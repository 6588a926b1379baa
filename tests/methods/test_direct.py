"""The direct path (no rotation step): rays through S's cells, against closed forms and the
rotated path (issue 13, item 1)."""

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.render import render, resample
from isobench.methods.view import ImagePlane, View


def _analytic_sphere(vol, view, radius=14.0):
    """Depth and eye normal of the sphere phantom's isosurface |p - c| = radius per pixel."""
    plane = ImagePlane.of(vol, view)
    down, right = plane.pixel_camera()
    rr = down[:, None] ** 2 + right[None, :] ** 2
    z = np.sqrt(np.maximum(radius ** 2 - rr, 0))
    normal = np.stack(np.broadcast_arrays(right[None, :], -down[:, None], z), -1) / radius
    return rr < radius ** 2, rr < (radius - 1) ** 2, plane.radius - z, normal


@pytest.fixture(scope="module")
def sphere():
    ph = get_phantom("sphere")
    return ph, ph.volume()


@pytest.mark.parametrize("rotate", [(20, 10, 5), (0, 0, 0), (45, 45, 0), (-33, 71, 12)])
def test_tricubic_sphere_exact_to_float32(sphere, rotate):
    # f = 1 - r^2/14^2 is quadratic: S's Catmull-Rom interpolant reproduces it, so the
    # degree-9 roots are the analytic sphere up to float32 storage of S (as the rotated path)
    ph, vol = sphere
    view = View(*rotate, 96, 96)
    r = render(vol, ph.default_iso, view, "direct", "tricubic")
    assert r.resampled is None and r.timings["resample_s"] == 0.0
    mask, inner, depth, normal = _analytic_sphere(vol, view)
    assert r.hits.mask[inner].all()
    assert not r.hits.mask[~_analytic_sphere(vol, view, 15.0)[0]].any()
    assert np.abs(r.hits.depth - depth)[inner].max() < 1e-5
    cos = np.clip((r.hits.normal * normal).sum(-1), -1, 1)[inner]
    assert np.degrees(np.arccos(cos)).max() < 0.05


def test_trilinear_sphere_close(sphere):
    # linear interpolation of -x^2/196 over a unit cell errs by x (1 - x)/196 <= 1/784 per axis,
    # so the trilinear interpolant of f = 1 - r^2/14^2 lies within e = 3/784 below f. Its root
    # along a ray is then at most e / (|grad f| cos) behind the sphere, |grad f| = 2 * 14/196
    # and cos the angle between ray and normal (first order; 2 % for the curvature)
    ph, vol = sphere
    view = View(20, 10, 5, 96, 96)
    r = render(vol, ph.default_iso, view, "direct", "trilinear")
    mask, inner, depth, normal = _analytic_sphere(vol, view)
    assert r.hits.mask[inner].all()
    err = (r.hits.depth - depth)[inner]
    bound = 3 / 784 / (2 * 14 / 196) / normal[..., 2][inner]
    assert (err >= -1e-6).all()                 # the interpolant is below f: the surface shrinks
    assert (err <= 1.02 * bound + 1e-6).all(), (err / bound).max()


@pytest.mark.parametrize("tracer", ["trilinear", "tricubic"])
@pytest.mark.parametrize("phantom", ["marschner-lobb", "skull"])
def test_skipping_on_and_off_identical(tracer, phantom):
    ph = get_phantom(phantom)
    vol = ph.volume()
    view = View(30, 20, 0, 64, 64)
    on = render(vol, ph.default_iso, view, "direct", tracer, skip=True).hits
    off = render(vol, ph.default_iso, view, "direct", tracer, skip=False).hits
    assert on.mask.sum() > 100
    np.testing.assert_array_equal(on.mask, off.mask)
    np.testing.assert_array_equal(on.depth[on.mask], off.depth[off.mask])
    np.testing.assert_array_equal(on.normal, off.normal)
    assert off.stats["cells_skipped"] == 0
    assert on.stats["cells_tested"] * 2 < off.stats["cells_tested"]


def test_direct_trilinear_converges_to_rotated():
    # trilinear/trilinear at factor F resamples S's trilinear interpolant onto T exactly at T's
    # vertices; between them T's trilinear interpolant differs from S's by O(1/F) at S's cell
    # faces (S's interpolant is only C0 there). So the rotated depth tends to the direct one:
    # the mean difference must shrink with F, and at F = 8 equal (within 25 %) the resampling
    # error metrics.resampling_error measures for that render: the mean depth shift from T's
    # root to the root of S's trilinear interpolant, which is the direct path's own.
    from isobench.metrics.resampling_error import measure_render, pooled
    ph = get_phantom("skull")               # a closed surface inside S (no caps)
    vol = ph.volume()
    view = View(30, 20, 0, 96, 96)
    direct = render(vol, ph.default_iso, view, "direct", "trilinear").hits
    plane = ImagePlane.of(vol, view)
    origins, d = plane.rays_world()
    means = []
    for factor in (2.0, 4.0, 8.0):
        r = render(vol, ph.default_iso, view, "trilinear", "trilinear", factor=factor,
                   keep_t=True)         # the resampling error reads T after the render
        both = direct.mask & r.hits.mask
        # inside S by one voxel (where the resampling error is measured)
        x = (origins + direct.depth[..., None] * d) / vol.world_scale
        inside = np.all((x >= 1) & (x <= np.asarray(vol.shape) - 2), -1)
        diff = np.abs(direct.depth - r.hits.depth)[both & inside]
        assert len(diff) > 1000
        means.append(diff.mean())
        if factor == 8.0:
            m, _ = pooled([measure_render(r, vol, ph.default_iso, "trilinear", "trilinear")],
                          np.ptp(vol.value_range))
            shift = m["resample_depth_shift_mean_vs_scheme"]
            assert abs(diff.mean() - shift) <= 0.25 * shift + 1e-6, (diff.mean(), shift)
            assert np.median(diff) < 0.01
    # measured here: 0.016, 0.0037, 0.0006 voxels at F = 2, 4, 8 (about 1/F^2)
    assert means[1] < means[0] / 3 and means[2] < means[1] / 3


def test_seam_registration_and_refusals(sphere):
    ph, vol = sphere
    spec = registry.get_resampler("direct")
    assert spec.direct and spec.pairs_with("tricubic") and not spec.pairs_with("keys6")
    with pytest.raises(InputError, match="makes no T"):
        resample(vol, View(), "direct")
    with pytest.raises(InputError, match="pairs only with"):
        spec.check_tracer("keys6")
    with pytest.raises(InputError, match="gradient"):
        render(vol, ph.default_iso, View(width=8, height=8), "direct", "tricubic",
               gradient="central")
    from isobench.bench.study.scenes import _all_methods, parse_method
    names = _all_methods(2.0)
    assert "direct/tricubic" in names and "direct/trilinear" in names
    assert all(n.split("/")[1] in spec.tracers for n in names if n.startswith("direct/"))
    assert parse_method("direct/tricubic").resampler is spec


def test_score_has_no_resampling_error(sphere):
    from isobench.bench.study.scoring import score
    ph, vol = sphere
    s = score(vol, ph.field(), ph.default_iso, "direct", "tricubic", View(20, 10, 5),
              size=(48, 48), keep_frames=False)
    rs = {k: v for k, v in s.metrics.items() if k.startswith("resample_")}
    assert rs and all(v is None for v in rs.values())
    assert s.metrics["depth_err_mean"] is not None and s.metrics["depth_err_mean"] < 1e-3
