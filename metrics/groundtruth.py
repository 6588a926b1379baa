"""Analytic ground truth: the first root of the continuous field along every pixel ray.

For a phantom (an analytic field, DESIGN.md "The house") the isosurface image is known up to
root-finding precision. For each pixel ray ``x(t) = o + t d`` of
:meth:`methods.view.ImagePlane.rays_world` (``o`` on the image plane, ``d`` the unit view
direction, so ``t`` is the depth in S voxel units):

1. *Clip* the ray to S's box ``[0, (n - 1) world_scale]`` (slab method): ``[t_in, t_out]``. 2.
*Closure at the faces.* As in the caster (:mod:`methods.resamplers.shared`: outside S the value is
   the *background*, by default S's minimum), the field is taken to be ``background`` outside the
   box. So if ``f(x(t_in)) - iso`` and ``background - iso`` lie on different sides of 0 (the
   *inside* of the surface is ``f >= iso``), the ray hits S's face at ``t_in``; its normal is the
   face's axis.
3. *Bracket.* Otherwise sample ``f`` at ``t_in + k step`` (and ``t_out``) and take the first pair
   of consecutive samples on different sides (``f >= iso`` vs ``f < iso``).
4. *Refine* the bracket by vectorised bisection to ``tol`` (an interval of ``step`` halved until
   it is below ``tol``; scipy.optimize.brentq per pixel gives the same root but costs a Python call
   per pixel).
5. *Normal*: the analytic gradient at the root, rotated to eye space
   (:meth:`ImagePlane.world_to_eye`), normalised and flipped to face the viewer, as in
   :mod:`methods.hits`.

Limitation: two roots closer than ``step`` along a ray (a surface grazed within ``step``) can be
missed; ``step`` defaults to 0.05 S voxels, far below the phantoms' feature sizes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from isobench.methods.errors import InputError
from isobench.methods.hits import HitBuffer
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume

DEFAULT_STEP = 0.05
DEFAULT_TOL = 1e-10
BLOCK = 64                  # samples per ray per marching pass (fewer for many rays)
MAX_BLOCK_POINTS = 1 << 21  # field evaluations per marching pass, to bound memory


def ray_box(origins: np.ndarray, direction: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Slab-method ray / box clip: ``t_in``, ``t_out`` (N,) and the entry axis (N,) of the rays
    ``origins + t direction`` against the axis-aligned box [lo, hi]; ``t_in > t_out`` on a
    miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / direction
        t0 = (lo - origins) * inv
        t1 = (hi - origins) * inv
    tnear = np.minimum(t0, t1)
    tfar = np.maximum(t0, t1)
    # an axis the ray runs parallel to: all of t if the origin lies in that slab, else none
    flat = np.broadcast_to(direction == 0, origins.shape)
    in_slab = (origins >= lo) & (origins <= hi)
    tnear = np.where(flat, np.where(in_slab, -np.inf, np.inf), tnear)
    tfar = np.where(flat, np.where(in_slab, np.inf, -np.inf), tfar)
    axis = np.argmax(tnear, axis=1)
    return tnear.max(axis=1), tfar.min(axis=1), axis


@dataclass
class GroundTruth:
    """Analytic ground truth renderer of ``fld == iso`` over ``volume``'s box (module docstring).

    ``fld``: a :class:`methods.field.Field` in ``volume``'s world frame (a phantom's analytic
    field); ``background``: the value outside S (default S's minimum, as the caster);
    ``step``: bracketing step along the ray (S voxels); ``tol``: bisection tolerance on t.
    """

    fld: object
    volume: Volume
    iso: float
    background: float | None = None
    step: float = DEFAULT_STEP
    tol: float = DEFAULT_TOL
    trace_s: float = 0.0

    def __post_init__(self):
        self.iso = float(self.iso)
        if not np.isfinite(self.iso):
            raise InputError(f"iso: expected a finite number, got {self.iso!r}")
        if not (np.isfinite(self.step) and self.step > 0):
            raise InputError(f"step: expected a positive number, got {self.step!r}")
        if self.background is None:
            self.background = float(self.volume.values.min())

    def _inside(self, pts):
        return np.asarray(self.fld.value(pts), np.float64) >= self.iso

    def trace(self, view: View) -> HitBuffer:
        """The ground-truth :class:`methods.hits.HitBuffer` of ``view`` (module docstring)."""
        t_start = time.perf_counter()
        plane = ImagePlane.of(self.volume, view)
        origins, d = plane.rays_world()
        hgt, wid = origins.shape[:2]
        o = origins.reshape(-1, 3)
        n = len(o)
        ext = (np.asarray(self.volume.shape, np.float64) - 1.0) * self.volume.world_scale
        t_in, t_out, axis = ray_box(o, d, np.zeros(3), ext)
        root_t = np.full(n, np.nan)
        face = np.zeros(n, bool)
        rays = np.flatnonzero(t_in <= t_out)
        bg_inside = self.background >= self.iso
        lo_t = np.empty(0)
        hi_t = np.empty(0)
        lo_in = np.empty(0, bool)
        bracket_rays = np.empty(0, np.int64)
        if len(rays):
            entry_in = self._inside(o[rays] + t_in[rays, None] * d)
            at_face = entry_in != bg_inside
            face[rays[at_face]] = True
            root_t[rays[at_face]] = t_in[rays[at_face]]
            active = rays[~at_face]
            prev_t = t_in[active]
            prev_in = entry_in[~at_face]
            los, his, lins, found_rays = [], [], [], []
            k = 1
            while len(active):
                block = int(min(BLOCK, max(2, MAX_BLOCK_POINTS // len(active))))
                ks = k + np.arange(block)
                ts = t_in[active, None] + ks[None, :] * self.step
                ts = np.minimum(ts, t_out[active, None])
                ins = self._inside(o[active, None, :] + ts[..., None] * d).reshape(ts.shape)
                prev = np.concatenate([prev_in[:, None], ins[:, :-1]], axis=1)
                change = ins != prev
                has = change.any(axis=1)
                first = np.argmax(change, axis=1)
                rows = np.flatnonzero(has)
                c = first[rows]
                tprev = np.where(c > 0, ts[rows, np.maximum(c - 1, 0)], prev_t[rows])
                los.append(tprev)
                his.append(ts[rows, c])
                lins.append(prev[rows, c])
                found_rays.append(active[rows])
                done = has | (ts[:, -1] >= t_out[active])
                prev_t = ts[~done, -1]
                prev_in = ins[~done, -1]
                active = active[~done]
                k += block
            if found_rays:
                lo_t = np.concatenate(los)
                hi_t = np.concatenate(his)
                lo_in = np.concatenate(lins)
                bracket_rays = np.concatenate(found_rays)
        if len(bracket_rays):
            oo = o[bracket_rays]
            while True:
                width = hi_t - lo_t
                if not (width > self.tol).any():
                    break
                mid = 0.5 * (lo_t + hi_t)
                mid_in = self._inside(oo + mid[:, None] * d)
                same = mid_in == lo_in
                lo_t = np.where(same, mid, lo_t)
                hi_t = np.where(same, hi_t, mid)
            root_t[bracket_rays] = 0.5 * (lo_t + hi_t)
        hit = np.isfinite(root_t)
        normals_world = np.zeros((n, 3))
        field_hits = np.flatnonzero(hit & ~face)
        if len(field_hits):
            pts = o[field_hits] + root_t[field_hits, None] * d
            normals_world[field_hits] = np.asarray(self.fld.gradient(pts), np.float64)
        face_hits = np.flatnonzero(face)
        normals_world[face_hits, axis[face_hits]] = 1.0
        eye = plane.world_to_eye(normals_world)
        norm = np.linalg.norm(eye, axis=1, keepdims=True)
        eye = np.where(norm > 0, eye / np.where(norm > 0, norm, 1.0), np.array([0.0, 0.0, 1.0]))
        eye = np.where(eye[:, 2:3] < 0, -eye, eye)
        eye[~hit] = 0.0
        out = HitBuffer(hit.reshape(hgt, wid), np.where(hit, root_t, np.nan).reshape(hgt, wid),
                        eye.astype(np.float32).reshape(hgt, wid, 3))
        self.trace_s = time.perf_counter() - t_start
        out.stats = {"pixels_hit": int(hit.sum()), "face_hits": int(face.sum()),
                     "trace_s": self.trace_s}
        return out
