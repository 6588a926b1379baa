"""The mesh pipelines a user would pick instead of the paper's method, written the plain way.

* :func:`skimage_mesh`: ``skimage.measure.marching_cubes`` (Lewiner et al. 2003) of S at the
  isovalue with S's spacing, its own vertex normals; with ``factor`` F > 1, of S upsampled F
  times with the Catmull-Rom interpolant (:func:`metrics.reference.catmull_rom_fine_sampler`,
  every fine z index) at spacing ``world_scale / F``, again with its own normals (the study's
  ``marching-cubes/embree@factor=F`` row, :mod:`bench.study.tasks`);
* :func:`vtk_flying_edges_mesh`: VTK's ``vtkFlyingEdges3D`` (Schroeder et al. 2015) with its
  own normals (``ComputeNormalsOn``), where VTK is installed (the ``bench`` extra);

each traced with Embree (embreex, ``EmbreeScene`` + ``TriangleMesh``: one BVH build, then one
``run`` per view) by :class:`PlainMesh`: depth is Embree's ``tfar`` (float32) along the pixel rays
of :class:`methods.view.ImagePlane`, the normal the barycentric blend of the three vertex
normals, normalised, in eye space, facing the viewer (the conventions of :mod:`methods.hits`).
Nothing here polishes depth, borrows a field's gradient or pads S to close the surface: that is
the reference renderer's job (:mod:`metrics.reference`), not what a user's mesh would have. So
where the isosurface meets one of S's faces the mesh is open (no caps): where the caster and
the reference, which close the solid with the background value, see the face, a ray goes on
through the opening and meets the surface's far side from within, or nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from isobench.methods.hits import HitBuffer
from isobench.methods.registry import positive_integer
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume


@dataclass
class PlainMesh:
    """A triangle mesh in S's world frame (z, y, x) with vertex normals, traced with Embree.
    ``build_s``: meshing plus the Embree scene build (:meth:`commit`; the first query builds
    the BVH)."""

    volume: Volume
    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    build_s: float = 0.0
    label: str = ""
    _scene: object = field(default=None, repr=False)

    def commit(self) -> None:
        """The Embree scene of the triangles, its BVH built (by a first query); :meth:`trace`
        needs it."""
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
        self._scene = rtcore_scene.EmbreeScene()
        if len(self.triangles):
            TriangleMesh(self._scene, self.vertices.astype(np.float32),
                         np.ascontiguousarray(self.triangles, np.int32))
            self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))

    def trace(self, view: View) -> HitBuffer:
        """The hit buffer of ``view``; ``stats["trace_s"]`` its seconds."""
        t0 = time.perf_counter()
        plane = ImagePlane.of(self.volume, view)
        origins, direction = plane.rays_world()
        h, w = origins.shape[:2]
        hits = HitBuffer.empty(h, w)
        if len(self.triangles):
            o = origins.reshape(-1, 3).astype(np.float32)
            d = np.broadcast_to(direction.astype(np.float32), o.shape).copy()
            res = self._scene.run(o, d, output=1)
            prim = np.asarray(res["primID"])
            hit = prim >= 0
            idx = np.flatnonzero(hit)
            tri = self.triangles[prim[idx]]
            u = np.asarray(res["u"], np.float64)[idx, None]
            v = np.asarray(res["v"], np.float64)[idx, None]
            n = ((1 - u - v) * self.normals[tri[:, 0]] + u * self.normals[tri[:, 1]]
                 + v * self.normals[tri[:, 2]])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
            eye = plane.world_to_eye(n)
            eye *= np.where(eye[:, 2:] < 0.0, -1.0, 1.0)
            hits.mask.reshape(-1)[idx] = True
            hits.depth.reshape(-1)[idx] = np.asarray(res["tfar"], np.float64)[idx]
            hits.normal.reshape(-1, 3)[idx] = eye.astype(np.float32)
        hits.stats["trace_s"] = time.perf_counter() - t0
        return hits


def _finish(volume, verts, faces, normals, t0, label, commit: bool = True) -> PlainMesh:
    mesh = PlainMesh(volume, np.asarray(verts, np.float64), np.asarray(faces, np.int32),
                     np.asarray(normals, np.float64), label=label)
    if commit:
        mesh.commit()
    mesh.build_s = time.perf_counter() - t0
    return mesh


def skimage_mesh(volume: Volume, iso: float, factor: int = 1, commit: bool = True) -> PlainMesh:
    """``skimage.measure.marching_cubes`` (Lewiner et al. 2003) at level ``iso`` with its own
    vertex normals, ready to trace: of S (``factor`` 1, spacing ``world_scale``), or of S
    upsampled ``factor`` times with the Catmull-Rom interpolant (``factor`` > 1:
    :func:`metrics.reference.catmull_rom_fine_sampler` over every fine z index, fine index
    ``m`` = world ``m * world_scale / factor``, spacing ``world_scale / factor``). The values
    are meshed as float32 (what ``marching_cubes`` converts them to). ``build_s`` counts the
    upsampling, the meshing and the Embree commit (``commit`` False: not yet committed, and
    ``build_s`` without it; :meth:`PlainMesh.commit` before tracing)."""
    from skimage.measure import marching_cubes
    f = positive_integer(factor, "factor")
    t0 = time.perf_counter()
    if f == 1:
        values = np.asarray(volume.values, np.float32)
    else:
        from isobench.metrics.reference import catmull_rom_fine_sampler, fine_shape
        fine_z = np.arange(fine_shape(volume, f)[0])
        values = catmull_rom_fine_sampler(volume, f)(fine_z).astype(np.float32)
    verts, faces, normals, _ = marching_cubes(values, level=float(iso),
                                              spacing=tuple(np.asarray(volume.world_scale,
                                                                       np.float64) / f))
    label = "skimage marching_cubes + embree" if f == 1 else \
        f"skimage marching_cubes of S upsampled x{f} (Catmull-Rom) + embree"
    return _finish(volume, verts, faces, normals, t0, label, commit)


def vtk_flying_edges_mesh(volume: Volume, iso: float) -> PlainMesh:
    """VTK's ``vtkFlyingEdges3D`` of S with its own normals, ready to trace (needs VTK)."""
    import vtk
    from vtk.util import numpy_support
    t0 = time.perf_counter()
    src = np.ascontiguousarray(volume.values, np.float32)
    nz, ny, nx = src.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    sx, sy, sz = volume.world_scale[::-1]
    img.SetSpacing(float(sx), float(sy), float(sz))
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(src.ravel(), deep=True))
    fe = vtk.vtkFlyingEdges3D()
    fe.SetInputData(img)
    fe.SetValue(0, float(iso))
    fe.ComputeNormalsOn()
    fe.Update()
    poly = fe.GetOutput()
    if poly.GetNumberOfPoints() == 0:
        return _finish(volume, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), t0,
                       "vtkFlyingEdges3D + embree")
    pts = numpy_support.vtk_to_numpy(poly.GetPoints().GetData())[:, ::-1]     # x,y,z -> z,y,x
    cells = numpy_support.vtk_to_numpy(poly.GetPolys().GetConnectivityArray())
    normals = numpy_support.vtk_to_numpy(poly.GetPointData().GetNormals())[:, ::-1]
    return _finish(volume, pts, cells.reshape(-1, 3), normals, t0,
                   "vtkFlyingEdges3D + embree")
