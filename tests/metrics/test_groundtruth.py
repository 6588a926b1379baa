"""The analytic ground truth against closed-form ray / sphere intersections, and its closure of
surfaces at S's faces."""

from __future__ import annotations

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.view import ImagePlane, View
from isobench.metrics.groundtruth import GroundTruth, ray_box
from isobench.metrics.image import normal_angle


def test_sphere_ground_truth_matches_closed_form():
    ph = get_phantom("sphere")
    vol = ph.volume()
    view = View(25.0, -15.0, 5.0, 64, 64)
    hits = GroundTruth(ph.field(), vol, ph.default_iso).trace(view)
    plane = ImagePlane.of(vol, view)
    o, d = plane.rays_world()
    c = (np.asarray(vol.shape) - 1) / 2.0                # the sphere's centre, world
    rho = ph.radius
    oc = c - o
    b = oc @ d
    disc = rho**2 - (np.sum(oc * oc, axis=-1) - b**2)
    inside = disc > 0
    t = b - np.sqrt(np.where(inside, disc, 0.0))
    # pixels grazing the sphere within the bracketing step can differ; away from them: same
    clear = np.abs(disc) > 1.0
    assert np.array_equal(hits.mask[clear], inside[clear])
    both = hits.mask & inside & clear
    assert both.sum() > 500
    np.testing.assert_allclose(hits.depth[both], t[both], atol=1e-8)
    p = o + t[..., None] * d
    n_eye = plane.world_to_eye(c - p)                  # the gradient points inwards
    n_eye = np.where(n_eye[..., 2:3] < 0, -n_eye, n_eye)
    assert np.nanmax(normal_angle(hits.normal[both], n_eye[both])) < 1e-4
    # hit-buffer conventions
    assert np.isnan(hits.depth[~hits.mask]).all()
    assert (hits.normal[~hits.mask] == 0).all()
    np.testing.assert_allclose(np.linalg.norm(hits.normal[hits.mask], axis=-1), 1.0, atol=1e-6)
    assert (hits.normal[..., 2] >= 0).all()


def test_surfaces_close_at_the_faces_of_s():
    # Marschner-Lobb at 0.5 fills the bottom of the box (z < 0): seen from rotation 0 (looking
    # along +z from the z = 0 face) every ray that enters the z = 0 face hits that face.
    ph = get_phantom("marschner-lobb")
    vol = ph.volume()
    view = View(0.0, 0.0, 0.0, 48, 48)
    gt = GroundTruth(ph.field(), vol, ph.default_iso)
    hits = gt.trace(view)
    plane = ImagePlane.of(vol, view)
    o, d = plane.rays_world()
    t_in, t_out, axis = ray_box(o.reshape(-1, 3), d, np.zeros(3), np.full(3, 40.0))
    enters = (t_in <= t_out).reshape(48, 48)
    assert hits.stats["face_hits"] == enters.sum() > 0
    np.testing.assert_allclose(hits.depth[enters], t_in.reshape(48, 48)[enters], atol=1e-12)
    np.testing.assert_allclose(hits.normal[enters], [[0.0, 0.0, 1.0]] * int(enters.sum()),
                               atol=1e-6)


def test_ray_box_slabs():
    o = np.array([[-1.0, 0.5, 0.5], [0.5, 0.5, 0.5], [-1.0, 2.0, 0.5]])
    d = np.array([1.0, 0.0, 0.0])
    t_in, t_out, axis = ray_box(o, d, np.zeros(3), np.ones(3))
    assert (t_in[0], t_out[0], axis[0]) == (1.0, 2.0, 0)
    assert t_in[1] == -0.5 and t_out[1] == 0.5
    assert t_in[2] > t_out[2]                             # misses


def test_bad_parameters():
    ph = get_phantom("sphere")
    with pytest.raises(InputError, match="step"):
        GroundTruth(ph.field(), ph.volume(), 0.0, step=0.0)
    with pytest.raises(InputError, match="iso"):
        GroundTruth(ph.field(), ph.volume(), float("nan"))
