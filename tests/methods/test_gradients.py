"""The gradient estimators for shading (methods.gradients): analytic and central differences."""

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.render import render
from isobench.methods.view import View
from isobench.methods.volume import make_volume
from isobench.metrics.image import normal_angle
from isobench.metrics.temporal import surface_points

VIEW = View(20, 30, 0, 64, 64)


def _true_normals(field, r):
    """Eye-space unit normals of the analytic field at the hit points, facing the viewer."""
    plane = r.grid.plane
    g = plane.world_to_eye(field.gradient(surface_points(r.hits.mask, r.hits.depth, plane)))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    return g * np.where(g[:, 2] < 0, -1.0, 1.0)[:, None]


def _normals(name, tracer):
    ph = get_phantom(name)
    vol = ph.volume()
    a = render(vol, ph.default_iso, VIEW, "catmull-rom", tracer, 2.0)
    c = render(vol, ph.default_iso, VIEW, "catmull-rom", tracer, 2.0, gradient="central")
    assert np.array_equal(a.hits.mask, c.hits.mask) and a.hits.mask.sum() > 300
    assert np.array_equal(a.hits.depth, c.hits.depth, equal_nan=True)   # the same hits
    m = a.hits.mask
    truth = _true_normals(ph.field(), a)
    return (normal_angle(a.hits.normal[m], truth), normal_angle(c.hits.normal[m], truth),
            normal_angle(a.hits.normal[m], c.hits.normal[m]))


@pytest.mark.parametrize("tracer,analytic_bound", [("tricubic", 1e-3), ("trilinear", 2.0)])
def test_both_estimators_on_the_quadratic_sphere(tracer, analytic_bound):
    # Catmull-Rom holds the quadratic, so tricubic's analytic normal is exact up to float32
    # (measured max 4.5e-6 deg); trilinear's gradient is piecewise bilinear (max 1.45 deg).
    # Central differences of a quadratic are exact at the vertices and the gradient is linear,
    # which the trilinear interpolation reproduces: central is exact too (max 3.6e-6 deg)
    ang_a, ang_c, _ = _normals("sphere", tracer)
    assert ang_a.max() < analytic_bound and ang_c.max() < 1e-3


@pytest.mark.parametrize("name,tracer,least", [("sphere", "trilinear", 0.5),
                                               ("torus", "tricubic", 0.1)])
def test_central_is_another_estimator(name, tracer, least):
    # on the quartic torus neither is exact (measured max: analytic 0.30, central 0.18 deg,
    # apart by up to 0.37 deg); with trilinear cells the two differ by the bilinear error
    ang_a, ang_c, apart = _normals(name, tracer)
    assert apart.max() > least
    assert ang_c.max() < 0.5


@pytest.mark.parametrize("view", [View(0, 0, 0, 48, 48), View(23, 41, 7, 48, 48)])
def test_central_is_exact_for_a_linear_field(view):
    z, y, x = np.meshgrid(*(np.arange(24.0),) * 3, indexing="ij")
    g = np.array([0.8, 0.3, -0.5])
    vol = make_volume(g[0] * z + g[1] * y + g[2] * x, (1.0, 1.0, 1.0))
    r = render(vol, 7.5, view, "trilinear", "trilinear", 1.5, gradient="central")
    # hits 2 voxels inside S's faces: the differences read only T vertices inside S, where T
    # is the linear field (outside, T holds the clamped extension, which is not linear), and
    # no caps (a cap keeps its face's normal)
    p = surface_points(r.hits.mask, r.hits.depth, r.grid.plane)
    deep = np.all((p >= 2) & (p <= 21), axis=1)
    assert deep.sum() > 100
    eye = r.grid.plane.world_to_eye(g / np.linalg.norm(g))
    eye = eye * (-1.0 if eye[2] < 0 else 1.0)
    got = r.hits.normal[r.hits.mask][deep]
    assert normal_angle(got, np.broadcast_to(eye, got.shape)).max() < 1e-3


def test_sparse_central_equals_dense_and_falls_back_for_short_stencils():
    ph = get_phantom("sphere")
    vol = ph.volume()
    for tracer in ("tricubic", "trilinear"):
        s = render(vol, ph.default_iso, VIEW, "catmull-rom", tracer, 2.0, gradient="central")
        d = render(vol, ph.default_iso, VIEW, "catmull-rom", tracer, 2.0, gradient="central",
                   sparse=False)
        assert s.hits.stats["sparse"] == ("on" if tracer == "tricubic" else "off")
        assert np.array_equal(s.hits.normal, d.hits.normal)


def test_unknown_gradient_is_an_input_error():
    ph = get_phantom("sphere")
    with pytest.raises(InputError, match="gradient: expected one of analytic, central"):
        render(ph.volume(), 0.0, VIEW, gradient="sobel")


def test_cli_render_takes_the_gradient_and_refuses_others(tmp_path):
    import subprocess
    import sys
    base = [sys.executable, "-m", "isobench.bench.cli", "render", "sphere", "--size", "32",
            "-o", str(tmp_path / "s.png")]
    ok = subprocess.run(base + ["--gradient", "central"], capture_output=True, text=True,
                        timeout=600)
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "s.png").exists()
    bad = subprocess.run(base + ["--gradient", "sobel"], capture_output=True, text=True,
                         timeout=600)
    assert bad.returncode == 2 and "--gradient" in bad.stderr


def test_score_records_the_gradient_and_measures_its_normals():
    from isobench.bench.study.scoring import score
    ph = get_phantom("sphere")
    vol = ph.volume()
    kw = dict(view=View(20, 30, 0, 48, 48), size=(48, 48), ref_factor=2)
    a = score(vol, ph.field(), ph.default_iso, "catmull-rom", "trilinear", **kw)
    c = score(vol, ph.field(), ph.default_iso, "catmull-rom", "trilinear", gradient="central",
              **kw)
    assert "gradient" not in a.params and c.params["gradient"] == "central"
    # trilinear cells' own normals err by about a degree; central differences are exact for
    # the quadratic (the reference mesh's normals are the field's)
    assert c.metrics["normal_err_deg_mean"] < a.metrics["normal_err_deg_mean"]
