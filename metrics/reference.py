"""The reference renderer: a fine marching-cubes mesh of a continuous field, traced with Embree.

DESIGN.md, "The house": the reference renderer takes a *field* (value and gradient callables,
:class:`methods.field.Field`), and **no method is judged by its own interpolant**. It shares
nothing with the caster but the pixel rays (:meth:`methods.view.ImagePlane.rays_world`) and the
hit-buffer conventions (:mod:`methods.hits`), so it is an independent check of every resampler /
tracer pair of LaMar, Hamann & Joy (1999). The kinds of reference (:data:`REFERENCE_KINDS`,
chosen by :func:`reference_for`):

* ``analytic``: a phantom's closed-form field and gradient.
* ``decimated``: real data seen by the methods every D-th sample (S = full[::D, ::D, ::D], spacing
  times D, the same world frame: S index i is full index D i); the reference is built from the
  *full-resolution* data. Choice: the reference surface is the isosurface of the quintic
  B-spline interpolant of the full data (:class:`metrics.fields.QuinticSplineField`, index scale
  ``S.world_scale / D``). With ``ref_factor = D`` (the default of such scenes) its fine grid *is*
  the full grid, so the mesh is marching cubes of the full-resolution samples themselves (the
  spline interpolates them): the trilinear interpolant of data D times finer than the methods'.
  The Newton polish then puts each hit on the spline's isosurface, and the vertex normals are
  the spline's analytic gradient. Why not marching cubes with central-difference normals
  alone: its depth is off by O(h^2 kappa) of the full grid (chord sag) and its normals are
  those of a first-order scheme; the spline gives a C^4 surface with exact normals of the same
  data. Neither is a method under test (no resampler or tracer is a quintic B-spline, and the
  methods never see the full data).
* ``neutral``: where neither an analytic field nor finer data exist, the quintic B-spline of S
  itself (same reasoning: no method under test uses it).
* ``catmull-rom``: the tricubic Catmull-Rom interpolant of S
  (:class:`methods.field.CatmullRomField`, sampled by :func:`catmull_rom_fine_sampler`). It
  *is* the catmull-rom resampler's and the tricubic tracer's interpolant, so it is only an
  explicit opt-in, and every method that shares it is flagged "judged by its own interpolant" in the
  results.

Construction (:meth:`ReferenceMesh.build`):

1. *Fine grid.* The field is sampled on a grid ``ref_factor`` times finer than S, in S's own
   frame (no rotation): fine index ``m`` on an axis is world coordinate ``m h`` with
   ``h = world_scale / ref_factor`` (S index ``m / ref_factor``), ``m = 0 .. (n - 1) ref_factor``.
   Sampling goes in z-slabs of at most ``max_points`` samples, so memory stays bounded for large
   grids; each slab is meshed on its own (below) and only triangles accumulate.
2. *Closure at S's faces.* The caster gives T vertices outside S the *background* value (by
   default S's minimum, :mod:`methods.resamplers.shared`), which closes surfaces that S's faces cut.
   The reference does the same: the fine grid is padded with one layer of ``background``, and
   the cap vertices that marching cubes puts between a face sample and the pad are moved onto the
   face (so the cap lies exactly in S's face plane, as in :mod:`metrics.groundtruth`); their
   normal is the face's axis, oriented like a gradient (towards higher values).
3. *Mesh.* :func:`skimage.measure.marching_cubes` (Lewiner et al. 2003) at level ``iso`` with
   ``spacing = h``. Slabs overlap by one fine layer, and a vertex on a shared layer is computed
   from the same samples in both slabs, so the union of the slab meshes is crack-free.
4. *Normals.* Vertex normals are the field's gradient at the vertices (not the triangles'
   normals); at a hit they are interpolated with the hit's barycentric coordinates (Phong
   normal interpolation) and normalised.

Tracing (:meth:`ReferenceMesh.trace`): one orthographic ray per pixel from the image plane
(``ImagePlane.of(volume, view).rays_world()``) with Embree's robust intersector
(``embreex.rtcore_scene.EmbreeScene``, ``scene.run(origins, dirs, output=1)``: ``primID``, ``u``,
``v``, ``tfar``). Embree works in float32; for each hit the ray / triangle intersection is then
recomputed in float64 with the Moeller-Trumbore formulae (Moeller & Trumbore 1997) on the
triangle Embree found, giving the depth ``t`` (ray parameter = distance from the image plane
in S voxel units, the direction being a unit vector) and the barycentrics ``(1 - u - v, u, v)``
of vertices 0, 1, 2. Normals are rotated to eye space (:meth:`ImagePlane.world_to_eye`) and
flipped to face the viewer (z >= 0), exactly as in :mod:`methods.hits`.

*Depth polish* (``newton_steps``, default 2): the mesh finds the hit (which surface, which
sheet); its depth is then refined by Newton's method on ``field(o + t d) = iso`` along the ray,
``t <- t - (f - iso) / (grad f . d)``, starting from the mesh depth. A step is kept only if it is
not grazing (``|grad f . d| >= 0.1 |grad f|``), moves less than one fine cell in total, lowers
the residual and stays in S's box; otherwise the mesh depth stands. Cap hits are never polished.
Normals stay the interpolated vertex normals.

Accuracy (``tests/metrics/test_reference_mesh.py``, against :mod:`metrics.groundtruth` on the
sphere and torus phantoms, 160 x 160, interior pixels): the raw mesh (``newton_steps=0``) is
O(h^2 kappa) off (edge interpolation and chord sag, kappa the curvature): mean depth error
1.7e-3 (sphere) and 2.5e-3 (torus) voxels at ``ref_factor`` 4, 4e-4 and 6e-4 at 8; two Newton
steps bring it to ~1e-10 at ``ref_factor`` 2 and 4. Normal errors are below 0.1 degree (max) at
``ref_factor`` 4 and 0.3 degree at 2.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np

from isobench.methods.errors import InputError
from isobench.methods.hits import HitBuffer
from isobench.methods.registry import positive_integer
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume
from isobench.metrics import DEFAULT_REF_FACTOR, REFERENCE_KINDS  # noqa: F401 - re-exported

DEFAULT_MAX_POINTS = 1 << 22
DEFAULT_NEWTON_STEPS = 2


def fine_shape(volume: Volume, ref_factor: int) -> tuple[int, int, int]:
    """Shape of the fine grid: ``(n - 1) ref_factor + 1`` samples per axis."""
    return tuple((n - 1) * ref_factor + 1 for n in volume.shape)


def sample_field_slab(fld, z_indices: np.ndarray, shape_yx: tuple[int, int],
                      h: np.ndarray) -> np.ndarray:
    """Field values on the fine-grid slab of the fine z indices ``z_indices`` (float64)."""
    ny, nx = shape_yx
    yy, xx = np.meshgrid(np.arange(ny) * h[1], np.arange(nx) * h[2], indexing="ij")
    out = np.empty((len(z_indices), ny, nx))
    for a, m in enumerate(z_indices):
        pts = np.stack([np.full(yy.size, m * h[0]), yy.ravel(), xx.ravel()], axis=-1)
        out[a] = np.asarray(fld.value(pts), dtype=np.float64).reshape(ny, nx)
    return out


def catmull_rom_fine_sampler(volume: Volume, ref_factor: int):
    """A slab sampler for the Catmull-Rom interpolant of S, by
    :func:`methods.resamplers.catmull_rom.resample_catmull_rom` with a pure scaling affine
    (fine index ``m`` -> S index ``m / ref_factor``): the same values as
    :class:`methods.field.CatmullRomField` at the fine grid points, much faster."""
    from isobench.methods.resamplers.catmull_rom import resample_catmull_rom

    ny, nx = fine_shape(volume, ref_factor)[1:]

    def sample(z_indices):
        a = np.diag([1.0 / ref_factor] * 3 + [1.0])
        a[0, 3] = z_indices[0] / ref_factor
        return resample_catmull_rom(volume.values, a, (len(z_indices), ny, nx),
                                    dtype=np.float64).astype(np.float64)

    return sample


@dataclass
class ReferenceMesh:
    """A triangle mesh of the isosurface ``field == iso`` over S's box, ready to trace.

    See the module docstring. ``vertices`` (V, 3) float64 world (z, y, x); ``triangles`` (F, 3)
    int32; ``normals`` (V, 3) float64 unit gradient directions; ``cap`` (V,) bool, the vertices
    moved onto S's faces; ``field`` and ``newton_steps`` for the depth polish; ``build_s`` the
    seconds spent sampling, meshing and building the scene (``stats`` splits out sampling);
    ``trace_s`` the seconds of the latest :meth:`trace`. Build once per scene (volume, field,
    isovalue) and trace every frame with it.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    volume: Volume
    iso: float
    ref_factor: int
    field: object = None
    newton_steps: int = DEFAULT_NEWTON_STEPS
    cap: np.ndarray | None = None
    build_s: float = 0.0
    trace_s: float = 0.0
    stats: dict = dc_field(default_factory=dict)
    _scene: object = dc_field(default=None, repr=False)

    @classmethod
    def build(cls, fld, volume: Volume, iso: float, ref_factor: int = DEFAULT_REF_FACTOR,
              background: float | None = None, max_points: int = DEFAULT_MAX_POINTS,
              sampler=None, newton_steps: int = DEFAULT_NEWTON_STEPS) -> ReferenceMesh:
        """Sample ``fld`` on the fine grid, mesh the level ``iso`` and build the Embree scene.

        ``fld`` is a :class:`methods.field.Field` in ``volume``'s world frame (its gradient gives
        the vertex normals). ``background`` (default: S's minimum, as the caster) closes
        surfaces at S's faces; ``max_points`` bounds the samples held at once; ``sampler``
        (optional) maps an array of fine z indices to the slab's values (e.g.
        :func:`catmull_rom_fine_sampler`), replacing point evaluation of ``fld``.
        """
        from skimage.measure import marching_cubes

        ref_factor = positive_integer(ref_factor, "ref_factor")
        iso = float(iso)
        if not np.isfinite(iso):
            raise InputError(f"iso: expected a finite number, got {iso!r}")
        t0 = time.perf_counter()
        bg = float(volume.values.min()) if background is None else float(background)
        h = volume.world_scale / ref_factor
        shape = fine_shape(volume, ref_factor)
        nz, ny, nx = shape
        ext = (np.asarray(volume.shape, np.float64) - 1.0) * volume.world_scale
        slab = max(2, int(max_points // ((ny + 2) * (nx + 2))))
        if sampler is None:
            def sampler(zi):
                return sample_field_slab(fld, zi, (ny, nx), h)
        verts, tris = [], []
        nvert = 0
        start = 0
        sampling_s = 0.0
        while start < nz - 1:
            stop = min(nz - 1, start + slab - 1)           # fine layers start..stop inclusive
            ts = time.perf_counter()
            vals = sampler(np.arange(start, stop + 1))
            sampling_s += time.perf_counter() - ts
            pad_lo = 1 if start == 0 else 0
            pad_hi = 1 if stop == nz - 1 else 0
            block = np.pad(vals, ((pad_lo, pad_hi), (1, 1), (1, 1)), constant_values=bg)
            v = np.zeros((0, 3))
            if block.min() <= iso <= block.max() and block.min() < block.max():
                try:
                    v, f, _, _ = marching_cubes(block, iso, spacing=tuple(h),
                                                allow_degenerate=True)
                except RuntimeError:            # "No surface found at the given iso value."
                    v = np.zeros((0, 3))
            if len(v):
                v = v - np.array([pad_lo, 1, 1]) * h
                v[:, 0] += start * h[0]
                verts.append(v)
                tris.append(f + nvert)
                nvert += len(v)
            start = stop
        if verts:
            vertices = np.concatenate(verts)
            triangles = np.concatenate(tris).astype(np.int32)
        else:
            vertices = np.zeros((0, 3))
            triangles = np.zeros((0, 3), np.int32)
        # cap vertices (between a face sample and the background pad): onto the face
        eps = 1e-9 * max(1.0, float(ext.max()))
        below = vertices < -eps
        above = vertices > ext + eps
        cap = below | above
        clipped = np.clip(vertices, 0.0, ext)
        normals = np.zeros_like(clipped)
        on_side = ~cap.any(axis=1)
        if on_side.any():
            normals[on_side] = np.asarray(fld.gradient(clipped[on_side]), np.float64)
        # a gradient of the closed field points from the background into S where the inside
        # is the higher side; inward normal of the z = 0 face is +z, of the z = ext face -z
        inward = below.astype(np.float64) - above.astype(np.float64)
        sign = 1.0 if iso > bg else -1.0
        normals[~on_side] = sign * inward[~on_side]
        norm = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(norm > 0, normals / np.where(norm > 0, norm, 1.0), 0.0)
        mesh = cls(clipped, triangles, normals, volume, iso, ref_factor, fld, newton_steps,
                   ~on_side)
        mesh._scene = mesh._make_scene()
        mesh.build_s = time.perf_counter() - t0
        mesh.stats = {"vertices": len(clipped), "triangles": len(triangles),
                      "cap_vertices": int((~on_side).sum()), "fine_shape": shape,
                      "sampling_s": sampling_s, "build_s": mesh.build_s}
        return mesh

    @classmethod
    def from_arrays(cls, vertices, triangles, normals, volume: Volume, iso: float,
                    ref_factor: int, fld=None, newton_steps: int = DEFAULT_NEWTON_STEPS,
                    cap=None, build_s: float = 0.0, stats: dict | None = None) -> ReferenceMesh:
        """A mesh from saved arrays (e.g. a cache of :meth:`build`'s ``vertices``,
        ``triangles``, ``normals`` and ``cap``), with its Embree scene built now."""
        vertices = np.ascontiguousarray(vertices, np.float64)
        cap = np.zeros(len(vertices), bool) if cap is None else np.asarray(cap, bool)
        mesh = cls(vertices, np.ascontiguousarray(triangles, np.int32),
                   np.asarray(normals, np.float64), volume, float(iso),
                   positive_integer(ref_factor, "ref_factor"), fld, int(newton_steps), cap,
                   float(build_s), stats=dict(stats or {}))
        mesh._scene = mesh._make_scene()
        return mesh

    def _polish(self, origins, direction, t, steps):
        """Newton steps on ``field(o + t d) = iso`` along each ray from the mesh depth ``t``.

        ``t <- t - (f - iso) / (grad f . d)``; a ray keeps its mesh depth unless every step has
        ``|grad f . d| >= 0.1 |grad f|`` (not grazing), the total move stays within one fine
        cell (``max(h)``), the final residual ``|f - iso|`` is no larger than the mesh's and the
        point stays in S's box. Hits on cap triangles (a vertex on S's faces) are not polished.
        """
        limit = float(np.max(self.volume.world_scale)) / self.ref_factor
        tt = t.copy()
        ok = np.ones(len(t), bool)
        f0 = None
        for _ in range(steps):
            x = origins + tt[:, None] * direction
            f = np.asarray(self.field.value(x), np.float64) - self.iso
            if f0 is None:
                f0 = np.abs(f)
            g = np.asarray(self.field.gradient(x), np.float64)
            gd = g @ direction
            gn = np.linalg.norm(g, axis=1)
            good = np.abs(gd) >= 0.1 * gn
            ok &= good & (gn > 0)
            tt = np.where(ok, tt - f / np.where(ok, gd, 1.0), tt)
            ok &= np.abs(tt - t) <= limit
        x = origins + tt[:, None] * direction
        f1 = np.abs(np.asarray(self.field.value(x), np.float64) - self.iso)
        ext = (np.asarray(self.volume.shape, np.float64) - 1.0) * self.volume.world_scale
        ok &= (f1 <= f0) & np.all((x >= 0.0) & (x <= ext), axis=1)
        return np.where(ok, tt, t), ok

    def _make_scene(self):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        scene = rtcore_scene.EmbreeScene(robust=True)
        if len(self.triangles):
            TriangleMesh(scene, self.vertices.astype(np.float32),
                         np.ascontiguousarray(self.triangles, np.int32))
            # Embree commits (builds its BVH) on the first query: do it here, in build_s
            scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))
        return scene

    def trace(self, view: View, newton_steps: int | None = None) -> HitBuffer:
        """Trace the pixel rays of ``view`` and return the :class:`methods.hits.HitBuffer`.

        Depth is the float64 Moeller-Trumbore ``t`` on the triangle Embree hit (distance from
        the image plane, S voxel units); normals are the barycentric interpolation of the vertex
        normals, normalised, in eye space, facing the viewer. ``stats`` holds ``trace_s``.
        """
        t0 = time.perf_counter()
        if self._scene is None:             # constructed from arrays: build the scene once
            self._scene = self._make_scene()
        plane = ImagePlane.of(self.volume, view)
        origins, direction = plane.rays_world()
        h, w = origins.shape[:2]
        hits = HitBuffer.empty(h, w)
        n_polished = 0
        if len(self.triangles):
            o = origins.reshape(-1, 3)
            dirs = np.broadcast_to(direction.astype(np.float32), o.shape).copy()
            res = self._scene.run(o.astype(np.float32), dirs, output=1)
            prim = np.asarray(res["primID"])
            hit = prim >= 0
            idx = np.flatnonzero(hit)
            tri = self.triangles[prim[idx]]
            v0, v1, v2 = (self.vertices[tri[:, a]] for a in range(3))
            oh = o[idx]
            e1, e2 = v1 - v0, v2 - v0
            p = np.cross(direction, e2)
            det = np.einsum("ij,ij->i", e1, p)
            ok = np.abs(det) > 0
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            s = oh - v0
            u = np.einsum("ij,ij->i", s, p) * inv
            q = np.cross(s, e1)
            v = (q @ direction) * inv
            t = np.einsum("ij,ij->i", e2, q) * inv
            # degenerate (zero-area) triangles keep Embree's float32 answer
            t = np.where(ok, t, np.asarray(res["tfar"], np.float64)[idx])
            u = np.where(ok, u, np.asarray(res["u"], np.float64)[idx])
            v = np.where(ok, v, np.asarray(res["v"], np.float64)[idx])
            steps = self.newton_steps if newton_steps is None else int(newton_steps)
            polished = np.zeros(len(t), bool)
            if steps > 0 and self.field is not None:
                side = (np.ones(len(tri), bool) if self.cap is None
                        else ~self.cap[tri].any(axis=1))   # caps lie in S's faces: keep them
                t[side], polished[side] = self._polish(oh[side], direction, t[side], steps)
            u = np.clip(u, 0.0, 1.0)
            v = np.clip(v, 0.0, 1.0 - u)
            n = ((1.0 - u - v)[:, None] * self.normals[tri[:, 0]] + u[:, None]
                 * self.normals[tri[:, 1]] + v[:, None] * self.normals[tri[:, 2]])
            n = plane.world_to_eye(n)
            norm = np.linalg.norm(n, axis=1, keepdims=True)
            n = np.where(norm > 0, n / np.where(norm > 0, norm, 1.0), np.array([0.0, 0.0, 1.0]))
            n = np.where(n[:, 2:3] < 0, -n, n)
            mask = hits.mask.reshape(-1)
            depth = hits.depth.reshape(-1)
            normal = hits.normal.reshape(-1, 3)
            n_polished = int(polished.sum())
            mask[idx] = True
            depth[idx] = t
            normal[idx] = n.astype(np.float32)
        self.trace_s = time.perf_counter() - t0
        hits.stats = {"pixels_hit": int(hits.mask.sum()), "trace_s": self.trace_s,
                      "polished": int(n_polished),
                      "build_s": self.build_s, "triangles": int(len(self.triangles))}
        return hits


def reference_field(kind: str, volume: Volume, fld=None, full=None, decimate: int = 1):
    """The field of a reference of ``kind`` (module docstring) in ``volume``'s (S's) world frame.

    ``fld``: the analytic field (``analytic``); ``full``: the full-resolution values, of shape
    ``(n - 1) decimate + 1`` per axis for S's shape n (``decimated``).
    """
    from isobench.metrics.fields import QuinticSplineField

    if kind == "analytic":
        if fld is None:
            raise InputError("reference 'analytic': expected an analytic field (a phantom)")
        return fld
    if kind == "decimated":
        full = _check_full(volume, full, decimate)
        return QuinticSplineField(full, volume.world_scale / decimate)
    if kind == "neutral":
        return QuinticSplineField.of_volume(volume)
    if kind == "catmull-rom":
        from isobench.methods.field import CatmullRomField
        return CatmullRomField(volume)
    raise InputError(f"reference: expected one of {', '.join(REFERENCE_KINDS)}, got {kind!r}")


def _check_full(volume: Volume, full, decimate) -> np.ndarray:
    if full is None:
        raise InputError("reference 'decimated': expected the full-resolution data")
    d = positive_integer(decimate, "ref_factor")
    want = fine_shape(volume, d)
    full = np.asarray(full)
    if full.shape != want:
        raise InputError(f"reference 'decimated': expected full-resolution data of shape "
                         f"{want} for S {volume.shape} decimated {d}x, got {full.shape}")
    return full


def _reference_sampler(kind: str, volume: Volume, fld, ref_factor: int, full, decimate):
    """The fine-grid slab sampler of a reference of ``kind`` (module docstring)."""
    from isobench.metrics.fields import grid_sampler

    shape = fine_shape(volume, ref_factor)
    if kind == "decimated":
        if ref_factor == decimate:          # the fine grid is the full grid: its own samples
            def sample(zi):
                return np.asarray(full[np.asarray(zi)], np.float64)
            return sample
        return grid_sampler(fld, decimate / ref_factor, shape)
    if kind == "neutral":
        return grid_sampler(fld, 1.0 / ref_factor, shape)
    if kind == "catmull-rom":
        return catmull_rom_fine_sampler(volume, ref_factor)
    return None                              # analytic: point evaluation of the field


def reference_for(volume: Volume, iso: float, fld=None, ref_factor: int = DEFAULT_REF_FACTOR,
                  kind: str | None = None, full=None, decimate: int = 1,
                  **kwargs) -> ReferenceMesh:
    """Build the reference mesh of ``volume`` (S) at ``iso`` (module docstring for the kinds).

    ``kind`` defaults to ``analytic`` if ``fld`` is given, else ``decimated`` if ``full`` (the
    full-resolution data, S being every ``decimate``-th sample of it) is given, else
    ``neutral``; ``catmull-rom`` only when asked for. ``ref_factor`` is the fine grid's
    refinement over S (for ``decimated``, ``ref_factor == decimate`` meshes the full samples
    themselves). ``kwargs`` go to :meth:`ReferenceMesh.build`.
    """
    if kind is None:
        kind = "analytic" if fld is not None else ("decimated" if full is not None
                                                    else "neutral")
    ref_factor = positive_integer(ref_factor, "ref_factor")
    field = reference_field(kind, volume, fld, full, decimate)
    if kind == "decimated":
        full = _check_full(volume, full, decimate)
    sampler = _reference_sampler(kind, volume, field, ref_factor, full, int(decimate))
    if sampler is not None:
        kwargs.setdefault("sampler", sampler)
    mesh = ReferenceMesh.build(field, volume, iso, ref_factor, **kwargs)
    mesh.stats["kind"] = kind
    return mesh
