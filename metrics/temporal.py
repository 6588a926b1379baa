"""Temporal metrics over an animation: how much a method's artifacts ripple from frame to frame.

LaMar, Hamann & Joy (1999), Section 7: trilinear resampling leaves stripes that "ripple" when the
object turns; tricubic resampling and tracing make them nearly vanish. These metrics put a number
on it (DESIGN.md, "Metric definitions"). Inputs are stacks over frames t = 0 .. F-1 of a camera
path in small rotation steps (:mod:`bench.study.animation`): for :func:`flicker`, CIE L* images
(F, H, W) (:func:`metrics.image.lightness` of the shaded linear RGB) and hit masks (F, H, W);
for :func:`flicker_free`, the hit buffers' masks, depths and eye normals and each frame's
:class:`methods.view.ImagePlane` (the known camera).

A metric that needs more frames than given returns ``None`` (not 0: a single frame shows no
flicker, it does not show the absence of flicker); over an empty pixel set it is NaN.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.catmull_rom import M_C
from isobench.methods.errors import InputError


def _frames(a, what, dtype=None):
    a = np.asarray(a, dtype)
    if a.ndim != 3:
        raise InputError(f"{what}: expected a stack of frames (F, H, W), got shape {a.shape}")
    return a


def flicker(L, ref_L, mask, ref_mask) -> float | None:
    """Reference-based temporal flicker in L* units.

    Definition: with the error image ``e_t = L*_method,t - L*_ref,t``,
    ``flicker = mean |e_{t+1} - e_t|`` pooled over all consecutive pairs (t, t+1) and, in each
    pair, over the pixels hit by the method and by the reference in both frames
    (``M_t & R_t & M_{t+1} & R_{t+1}``). A stationary error (the same e in every frame) gives 0;
    an error alternating between +d and -d gives 2d. ``None`` for fewer than 2 frames.
    """
    L = _frames(L, "L", np.float64)
    R = _frames(ref_L, "ref_L", np.float64)
    M = _frames(mask, "mask", bool)
    MR = _frames(ref_mask, "ref_mask", bool)
    if not (L.shape == R.shape == M.shape == MR.shape):
        raise InputError(f"flicker: frame stacks differ in shape: {L.shape}, {R.shape}, "
                         f"{M.shape}, {MR.shape}")
    if len(L) < 2:
        return None
    e = L - R
    both = M & MR
    valid = both[1:] & both[:-1]
    if not valid.any():
        return float("nan")
    return float(np.abs(e[1:] - e[:-1])[valid].mean())



#: Visibility test of a reprojected point (S voxel units): its predicted depth in frame t+1
#: agrees with frame t+1's (bilinearly interpolated) depth within this.
DEPTH_TOL = 0.5
#: The pixels a reprojected point is interpolated from differ in depth by at most this many
#: pixel sizes per pixel step (no interpolation across a depth discontinuity or at grazing
#: incidence: surface slopes up to about 63 degrees count).
DEPTH_SLOPE = 2.0
#: Taps per axis of the reconstruction at a reprojected point: 4 (bicubic Catmull-Rom,
#: O(px^3) for a smooth normal field) or 2 (bilinear, O(px^2)).
TAPS = 4


def eye_to_world(normals_eye, plane) -> np.ndarray:
    """Rotate eye vectors (x right, y up, z toward the viewer) of ``plane``'s view to world
    (z, y, x): the inverse of :meth:`methods.view.ImagePlane.world_to_eye`."""
    n = np.asarray(normals_eye, np.float64)
    cam = np.stack([-n[..., 2], -n[..., 1], n[..., 0]], axis=-1)       # (depth, down, right)
    return cam @ np.asarray(plane.camera_to_world).T


def surface_points(mask, depth, plane) -> np.ndarray:
    """World points (N, 3) ``o + depth d`` of the hit pixels (row-major order of ``mask``)."""
    origins, direction = plane.rays_world()
    return origins[mask] + np.asarray(depth)[mask][:, None] * direction


def project(points, plane) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fractional pixel (row, column) and image depth of world points in ``plane``'s view:
    the inverse of the pixel mapping of :class:`methods.view.ImagePlane`."""
    cam = (np.asarray(points, np.float64) - plane.center) @ plane.camera_to_world
    v = plane.view
    row = cam[:, 1] / plane.pixel_size + v.height / 2.0 - 0.5
    col = cam[:, 2] / plane.pixel_size + v.width / 2.0 - 0.5
    return row, col, cam[:, 0] + plane.radius


def _reconstruct(mask, depth, normals_world, row, col, pixel_size, taps=TAPS):
    """Frame t+1's depth and world normal at fractional pixels (row, col): the tensor
    Catmull-Rom (``taps`` 4) or bilinear (2) interpolant of its pixels, and which points can be
    interpolated (every tap a hit within the image, depth slope bounded by ``DEPTH_SLOPE``).

    Per point, with ``r0 = floor(row)``, ``c0 = floor(col)`` and the weights ``w_r``, ``w_c``
    of :func:`_weights` at ``row - r0`` and ``col - c0``: ``d = sum_ab w_r[a] w_c[b]
    depth[r0 + lo + a, c0 + lo + b]`` (``lo`` -1 for 4 taps, 0 for 2, the sum in row-major
    tap order), the normal the same sum of ``normals_world`` divided by its length; the point
    counts where its taps lie in the image, all are hits, their depths span at most
    ``DEPTH_SLOPE (taps - 1) pixel_size`` and the summed normal is not zero; elsewhere ``d``
    is NaN. The weights in numpy, the sums over the taps in one numba pass over the points
    (:func:`_tap_sums`: the same operations in the same order as numpy's, so the same
    numbers; the tests keep the all-numpy form)."""
    if taps not in (2, 4):
        raise InputError(f"taps: expected 2 or 4, got {taps!r}")
    h, w = mask.shape
    lo = -1 if taps == 4 else 0
    r0 = np.floor(row).astype(np.int64)
    c0 = np.floor(col).astype(np.int64)
    ok = (r0 + lo >= 0) & (c0 + lo >= 0) & (r0 + lo + taps <= h) & (c0 + lo + taps <= w)
    r0, c0 = np.where(ok, r0, -lo), np.where(ok, c0, -lo)
    wr, wc = _weights(row - r0, taps), _weights(col - c0, taps)
    d, n, ok = _tap_sums(np.ascontiguousarray(mask, np.bool_),
                         np.ascontiguousarray(depth, np.float64),
                         np.ascontiguousarray(normals_world, np.float64), r0 + lo, c0 + lo,
                         np.ascontiguousarray(wr), np.ascontiguousarray(wc), ok,
                         float(DEPTH_SLOPE * (taps - 1) * pixel_size))
    return np.where(ok, d, np.nan), n, ok


def _weights(t, taps):
    """(N, taps) interpolation weights at fractions t: Catmull-Rom ``[1 t t^2 t^3] M_C`` or
    linear."""
    if taps == 2:
        return np.stack([1.0 - t, t], axis=1)
    return np.stack([np.ones_like(t), t, t * t, t ** 3], axis=1) @ M_C


@nb.njit(cache=True, nogil=True)
def _tap_sums(mask, depth, normals, r_first, c_first, wr, wc, ok_in, slope_limit):
    """Per point p: ``sum_ab wr[p, a] wc[p, b] X[r_first[p] + a, c_first[p] + b]`` of the
    depth and of the normals (taps summed a-major), the normal divided by its length, and
    ``ok_in[p]`` and-ed with: every tap a hit, the taps' depth span <= ``slope_limit``, a
    non-zero normal sum (:func:`_reconstruct`)."""
    taps = wr.shape[1]
    n_pts = wr.shape[0]
    d_out = np.empty(n_pts)
    n_out = np.empty((n_pts, 3))
    ok_out = np.empty(n_pts, np.bool_)
    for p in range(n_pts):
        ok = ok_in[p]
        d = 0.0
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        dmin = np.inf
        dmax = -np.inf
        for a in range(taps):
            r = r_first[p] + a
            for b in range(taps):
                c = c_first[p] + b
                if not mask[r, c]:
                    ok = False
                wt = wr[p, a] * wc[p, b]
                z = depth[r, c]
                d = d + wt * z
                n0 = n0 + wt * normals[r, c, 0]
                n1 = n1 + wt * normals[r, c, 1]
                n2 = n2 + wt * normals[r, c, 2]
                dmin = min(dmin, z)
                dmax = max(dmax, z)
        if not (dmax - dmin <= slope_limit):
            ok = False
        norm = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if not (norm > 0):
            ok = False
        scale = norm if norm > 0 else 1.0
        n_out[p, 0] = n0 / scale
        n_out[p, 1] = n1 / scale
        n_out[p, 2] = n2 / scale
        d_out[p] = d
        ok_out[p] = ok
    return d_out, n_out, ok_out


def pair_normal_angles(mask0, depth0, normal0, plane0, mask1, depth1, normal1,
                       plane1) -> np.ndarray:
    """Angles in degrees between the object-space normal of each surface point of frame 0 and
    that of the same world point in frame 1 (reprojected; only points visible in both)."""
    pts = surface_points(mask0, depth0, plane0)
    n0 = eye_to_world(np.asarray(normal0)[mask0], plane0)
    row, col, d_pred = project(pts, plane1)
    n1w = eye_to_world(normal1, plane1)
    depth1 = np.where(mask1, depth1, 0.0)
    d1, n1, ok = _reconstruct(np.asarray(mask1, bool), depth1, n1w, row, col,
                              plane1.pixel_size)
    ok &= np.abs(np.where(ok, d1, 0.0) - d_pred) <= DEPTH_TOL
    n0 = n0[ok] / np.linalg.norm(n0[ok], axis=1)[:, None]
    cos = np.abs((n0 * n1[ok]).sum(axis=1))
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def flicker_free(masks, depths, normals, planes) -> float | None:
    """Reference-free, motion- and lighting-compensated flicker: how much the object-space
    normal at a fixed surface point changes from frame to frame, in degrees.

    Definition: for each consecutive pair (t, t+1) of views (``planes``:
    :class:`methods.view.ImagePlane` of each frame), every hit pixel of frame t gives a world
    point ``x = o + depth d`` and a world normal (the eye normal rotated back with frame t's
    camera, :func:`eye_to_world`). ``x`` is projected into frame t+1 (:func:`project`), where
    depth and world normal are interpolated from the 4 x 4 pixels around it (bicubic
    Catmull-Rom, ``TAPS``); the point counts if all are hits, their depths change by at most
    ``DEPTH_SLOPE`` pixel sizes per pixel and the interpolated depth agrees with x's depth in
    frame t+1 within ``DEPTH_TOL`` S voxels (visible in both frames). Its value is the angle
    between the two unit normals, ignoring orientation (each frame faces its normals to its own
    viewer): ``arccos |n_t . n_{t+1}|``.
    ``flicker_free`` is the mean over all counted points of all pairs.

    A surface that does not change under the camera motion scores ~0 whatever the lighting
    (the headlight turns with the camera; the object-space normal of a point does not), while
    artifacts fixed to T's grid, which turns with the camera, move against the surface and
    change its normals (LaMar et al. 1999, Section 7: stripes that "ripple"). DESIGN.md,
    "Metric definitions". ``None`` for fewer than 2 frames; NaN if no point counts.
    """
    M = _frames(masks, "masks", bool)
    D = _frames(depths, "depths", np.float64)
    N = np.asarray(normals, np.float64)
    if D.shape != M.shape or N.shape != M.shape + (3,) or len(planes) != len(M):
        raise InputError(f"flicker_free: masks {M.shape}, depths {D.shape}, normals {N.shape} "
                         f"and {len(planes)} planes do not describe the same frames")
    if len(M) < 2:
        return None
    angles = [pair_normal_angles(M[t], D[t], N[t], planes[t], M[t + 1], D[t + 1], N[t + 1],
                                 planes[t + 1]) for t in range(len(M) - 1)]
    angles = np.concatenate(angles)
    return float(angles.mean()) if angles.size else float("nan")
