"""Known answers for the temporal metrics of metrics.temporal."""

from __future__ import annotations

import numpy as np
import pytest

from isobench.methods.errors import InputError
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import make_volume
from isobench.metrics.temporal import flicker, flicker_free

F, H, W = 5, 6, 7


def _ref():
    rng = np.random.default_rng(11)
    return rng.uniform(20, 80, (F, H, W))


def test_stationary_error_has_zero_flicker():
    ref = _ref()
    ones = np.ones((F, H, W), bool)
    assert flicker(ref, ref, ones, ones) == 0.0
    e = np.random.default_rng(12).normal(0, 3, (H, W))    # the same error in every frame
    assert flicker(ref + e, ref, ones, ones) == pytest.approx(0.0, abs=1e-12)


def test_alternating_error_has_flicker_2d():
    ref = _ref()
    d = 1.75
    sign = np.where(np.arange(F) % 2 == 0, 1.0, -1.0)[:, None, None]
    ones = np.ones((F, H, W), bool)
    assert flicker(ref + d * sign, ref, ones, ones) == pytest.approx(2 * d)


def test_flicker_uses_pixels_hit_in_both_frames_by_both():
    ref = _ref()
    L = ref.copy()
    L[2, 0, 0] += 100.0                 # a huge jump at a pixel the reference misses in frame 2
    m = np.ones((F, H, W), bool)
    r = m.copy()
    r[2, 0, 0] = False
    assert flicker(L, ref, m, r) == 0.0
    r[2, 0, 0] = True                   # now it counts: pairs (1, 2) and (2, 3) see |100|
    n_pairs = (F - 1) * H * W
    assert flicker(L, ref, m, r) == pytest.approx(2 * 100.0 / n_pairs)


def test_flicker_needs_two_frames():
    one = np.ones((1, H, W))
    assert flicker(one, one, one.astype(bool), one.astype(bool)) is None
    nohit = np.zeros((2, H, W), bool)
    assert np.isnan(flicker(np.ones((2, H, W)), np.ones((2, H, W)), nohit, nohit))


def _sphere_frames(views, centre=(20.0, 20.0, 20.0), radius=12.0, shape=(41, 41, 41)):
    """Exact hit buffers of an analytic sphere: per frame mask, depth (first ray-sphere
    intersection, closed form) and eye normals (x - c) / r, with the frames' image planes."""
    vol = make_volume(np.zeros(shape), name="sphere")
    c = np.asarray(centre)
    out = []
    for v in views:
        plane = ImagePlane.of(vol, v)
        o, d = plane.rays_world()
        oc = o - c
        b = oc @ d
        disc = b * b - ((oc ** 2).sum(-1) - radius ** 2)
        mask = disc > 0
        depth = np.where(mask, -b - np.sqrt(np.where(mask, disc, 0.0)), np.nan)
        x = o + np.nan_to_num(depth)[..., None] * d
        n_world = (x - c) / radius
        normal = np.where(mask[..., None], plane.world_to_eye(n_world), 0.0)
        out.append((mask, depth, normal, plane, n_world))
    return out


def _stack(frames):
    return (np.stack([f[0] for f in frames]), np.stack([f[1] for f in frames]),
            np.stack([f[2] for f in frames]), [f[3] for f in frames])


def _tilt(n_world, delta_deg, where):
    """World normals turned by exactly ``delta_deg`` (towards a fixed direction's perpendicular)
    where ``where`` holds."""
    u = np.cross(n_world, [0.3, 0.5, 0.8])
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    a = np.radians(delta_deg)
    return np.where(where[..., None], np.cos(a) * n_world + np.sin(a) * u, n_world)


SPHERE_VIEWS = [View(20.0 + t, 10.0, 0.0, width=96, height=96) for t in range(3)]


def test_flicker_free_of_an_exact_sphere_is_zero():
    """Rotating camera and headlight, fixed surface: ~no flicker. What is left is the bicubic
    interpolation of the normals at the reprojected points: measured 0.0008 degree here
    (radius 12 voxels, 0.72 voxels per pixel; bilinear gave 0.021); asserted below 0.005."""
    m, d, n, planes = _stack(_sphere_frames(SPHERE_VIEWS))
    assert flicker_free(m, d, n, planes) < 0.005


def test_flicker_free_measures_an_injected_normal_perturbation():
    """Frame 0's normals turned by delta at every point: the metric gives delta (the other
    pairs are exact); a perturbation fixed to the object (the same world points in every
    frame) gives ~0: it does not flicker."""
    frames = _sphere_frames(SPHERE_VIEWS[:2])
    delta = 2.5
    mask0, depth0, _, plane0, nw0 = frames[0]
    tilted = plane0.world_to_eye(_tilt(nw0, delta, mask0))
    m, d, n, planes = _stack(frames)
    n[0] = np.where(mask0[..., None], tilted, 0.0)
    assert flicker_free(m, d, n, planes) == pytest.approx(delta, abs=0.005)
    # fixed to the object: the half-space x > c_x, in both frames
    for t, (mask, _, _, plane, nw) in enumerate(frames):
        origins, dirs = plane.rays_world()
        x = origins + np.nan_to_num(d[t])[..., None] * dirs
        n[t] = np.where(mask[..., None], plane.world_to_eye(_tilt(nw, delta, x[..., 2] > 20)),
                        0.0)
    assert flicker_free(m, d, n, planes) < 0.1     # only points next to the seam differ


def test_flicker_free_frame_count_and_occlusion():
    m, d, n, planes = _stack(_sphere_frames(SPHERE_VIEWS[:2]))
    assert flicker_free(m[:1], d[:1], n[:1], planes[:1]) is None
    d2 = d.copy()
    d2[1] += 5.0                        # frame 1 sees something 5 voxels nearer: not the point
    assert np.isnan(flicker_free(m, d2, n, planes))


def test_bad_shapes_are_rejected():
    with pytest.raises(InputError, match="frames"):
        flicker_free(np.zeros((H, W)), np.zeros((H, W)), np.zeros((H, W, 3)), [])
    with pytest.raises(InputError, match="same frames"):
        flicker_free(np.zeros((2, H, W)), np.zeros((2, H, W)), np.zeros((2, H, W, 3)), [None])
    with pytest.raises(InputError, match="shape"):
        flicker(np.zeros((3, H, W)), np.zeros((3, H, W + 1)), np.ones((3, H, W), bool),
                np.ones((3, H, W), bool))
