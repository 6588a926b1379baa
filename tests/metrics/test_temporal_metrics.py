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


# -- the numba reconstruction against its numpy definition --------------------------------

def _reconstruct_numpy(mask, depth, normals_world, row, col, pixel_size, taps):
    """The definition of metrics.temporal._reconstruct in numpy (its earlier implementation):
    vectorised over the points, the taps summed in the same order."""
    from isobench.methods.catmull_rom import M_C
    from isobench.metrics.temporal import DEPTH_SLOPE

    def weights(t):
        if taps == 2:
            return np.stack([1.0 - t, t], axis=1)
        return np.stack([np.ones_like(t), t, t * t, t ** 3], axis=1) @ M_C

    h, w = mask.shape
    lo = -1 if taps == 4 else 0
    r0 = np.floor(row).astype(np.int64)
    c0 = np.floor(col).astype(np.int64)
    ok = (r0 + lo >= 0) & (c0 + lo >= 0) & (r0 + lo + taps <= h) & (c0 + lo + taps <= w)
    r0, c0 = np.where(ok, r0, -lo), np.where(ok, c0, -lo)
    wr, wc = weights(row - r0), weights(col - c0)
    d = np.zeros(len(row))
    n = np.zeros((len(row), 3))
    dmin, dmax = np.full(len(row), np.inf), np.full(len(row), -np.inf)
    for a in range(taps):
        for b in range(taps):
            r, c = r0 + lo + a, c0 + lo + b
            ok &= mask[r, c]
            wt = wr[:, a] * wc[:, b]
            d += wt * depth[r, c]
            n += wt[:, None] * normals_world[r, c]
            dmin, dmax = np.minimum(dmin, depth[r, c]), np.maximum(dmax, depth[r, c])
    ok &= (dmax - dmin) <= DEPTH_SLOPE * (taps - 1) * pixel_size
    norm = np.linalg.norm(n, axis=1)
    ok &= norm > 0
    return np.where(ok, d, np.nan), n / np.where(norm > 0, norm, 1.0)[:, None], ok


@pytest.mark.parametrize("taps", [4, 2])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_numba_reconstruction_equals_the_numpy_definition(taps, seed):
    """On random frames (holes in the mask, depth steps, points inside, at and beyond the
    image's edges) the kernel's depths and normals equal the numpy definition's exactly (the
    same operations in the same order), and the same points count."""
    from isobench.metrics.temporal import _reconstruct
    rng = np.random.default_rng(seed)
    h, w, n_pts = 23, 31, 4000
    mask = rng.random((h, w)) > 0.15
    yy, xx = np.mgrid[0:h, 0:w]
    depth = 50 + 0.3 * yy + 0.2 * xx + np.where(rng.random((h, w)) > 0.9, 3.0, 0.0)
    depth = np.where(mask, depth, 0.0)
    normals = rng.normal(size=(h, w, 3))
    normals[rng.random((h, w)) > 0.97] = 0.0
    row = rng.uniform(-3, h + 2, n_pts)
    col = rng.uniform(-3, w + 2, n_pts)
    row[:50] = np.round(row[:50])                          # on pixel rows exactly
    pixel = 0.8
    d, n, ok = _reconstruct(mask, depth, normals, row, col, pixel, taps)
    d0, n0, ok0 = _reconstruct_numpy(mask, depth, normals, row, col, pixel, taps)
    assert ok.dtype == bool and np.array_equal(ok, ok0)
    assert 0 < ok.sum() < n_pts                            # both kinds of points occur
    assert np.array_equal(np.isnan(d), np.isnan(d0))
    assert np.array_equal(d[ok], d0[ok]) and np.array_equal(n, n0)


def test_reconstruction_rejects_other_tap_counts():
    from isobench.metrics.temporal import _reconstruct
    with pytest.raises(InputError, match="taps"):
        _reconstruct(np.ones((4, 4), bool), np.zeros((4, 4)), np.zeros((4, 4, 3)),
                     np.zeros(1), np.zeros(1), 1.0, 3)
