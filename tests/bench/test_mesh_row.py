"""The study's mesh row (``marching-cubes/embree@factor=F``) is the plain pipeline a user writes:
scikit-image's marching cubes of S (or of S upsampled with Catmull-Rom) with its own normals,
traced with Embree (bench.study.mesh_peers), with no caps where the surface meets S's faces."""

import numpy as np
import pytest
from skimage.measure import marching_cubes

from isobench.bench.study.mesh_peers import skimage_mesh
from isobench.bench.study.scenes import scene_from_dict
from isobench.bench.study.tasks import _build_mesh, scene_views, scene_volume, task_frames
from isobench.methods.errors import InputError

SCENE = {"name": "plain-mesh", "volume": "torus", "shape": [16, 20, 24], "size": [40, 32],
         "methods": ["marching-cubes/embree@factor=1", "marching-cubes/embree@factor=2"],
         "ref_factor": 2, "sweeps": False, "repeats": 1,
         "camera": {"rotate": [20, 30, 0], "frames": 2, "step": 3.0}}


def _upsample_catmull_rom_x2(values: np.ndarray) -> np.ndarray:
    """S upsampled twice along every axis with the Catmull-Rom spline (a = -1/2), borders
    clamped, written out here: the even fine samples are S's, the odd ones the spline's
    midpoints, -1/16, 9/16, 9/16, -1/16 of the four neighbours (one axis after the other:
    the tricubic spline is the tensor product)."""
    out = np.asarray(values, np.float64)
    for axis in range(3):
        v = np.moveaxis(out, axis, 0)
        n = v.shape[0]
        p = np.concatenate([v[:1], v, v[-1:], v[-1:]])              # clamped: p[i + 1] = v[i]
        mid = (-p[0:n - 1] + 9 * p[1:n] + 9 * p[2:n + 1] - p[3:n + 2]) / 16
        fine = np.empty((2 * n - 1,) + v.shape[1:])
        fine[0::2], fine[1::2] = v, mid
        out = np.moveaxis(fine, 0, axis)
    return out


def test_factor_1_is_skimage_mesh_traced_by_plain_mesh():
    scene = scene_from_dict(SCENE)
    method = scene.method("marching-cubes/embree@factor=1")
    vol = scene_volume(scene)
    out = task_frames(scene, method, (0, 1), "", 0)
    mesh = skimage_mesh(vol, scene.iso)
    assert out["stats"]["triangles"] == len(mesh.triangles) > 100
    assert out["stats"]["vertices"] == len(mesh.vertices)
    assert out["build_s"] == out["stats"]["build_s"] > 0
    for t, view in enumerate(scene_views(scene)):
        hits = mesh.trace(view)
        assert hits.mask.any()
        for k in ("mask", "depth", "normal"):
            assert out[k][t].tobytes() == getattr(hits, k).tobytes(), (t, k)   # bit for bit
    # the build is amortised over the scene's frames as each frame's resample_s
    assert all(t["resample_s"] == out["build_s"] / scene.frames for t in out["timings"])
    assert all(t["bounds_s"] == 0.0 and t["trace_s"] > 0 for t in out["timings"])


def test_factor_2_meshes_s_upsampled_with_catmull_rom():
    scene = scene_from_dict(SCENE)
    method = scene.method("marching-cubes/embree@factor=2")
    vol = scene_volume(scene)
    mesh = _build_mesh(scene, method, vol)
    fine = _upsample_catmull_rom_x2(vol.values)
    assert fine.shape == tuple(2 * n - 1 for n in vol.shape)
    verts, faces, normals, _ = marching_cubes(fine.astype(np.float32), level=scene.iso,
                                              spacing=tuple(vol.world_scale / 2))
    assert len(faces) > 1000
    # the same samples to the bit (the spline's weights at 0 and 1/2 are exact binary
    # fractions), so the same triangles, vertices and normals
    assert np.array_equal(mesh.triangles, faces)
    assert np.array_equal(mesh.vertices, verts)
    assert np.array_equal(mesh.normals, normals)
    out = task_frames(scene, method, (0,), "", 0)
    assert out["stats"]["triangles"] == len(faces) and out["stats"]["vertices"] == len(verts)


def test_the_plain_mesh_has_no_caps_at_s_faces():
    """A solid cut by S's x = 0 face: the user's mesh is open there (boundary edges), and a ray
    along x into the cut goes through the opening to the ball's far side, where a capped mesh
    (the caster's and the reference's closure) would stop on the face."""
    from isobench.methods.volume import Volume
    z, y, x = np.meshgrid(*(np.arange(12.0),) * 3, indexing="ij")
    r2 = (z - 5.5) ** 2 + (y - 5.5) ** 2 + (x + 2.0) ** 2     # the centre is outside x = 0
    mesh = skimage_mesh(Volume((40.0 - r2).astype(np.float32)), 0.0)
    edges = np.sort(np.concatenate([mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]],
                                    mesh.triangles[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert (uses == 1).sum() > 10                     # open: edges of only one triangle
    origin = np.array([[5.5, 5.5, -5.0]], np.float32)                  # (z, y, x)
    hit = mesh._scene.run(origin, np.array([[0.0, 0.0, 1.0]], np.float32), output=1)
    far_side = -2.0 + np.sqrt(40.0)                   # x of the sphere on the ray, ~4.32
    assert hit["primID"][0] >= 0
    assert abs(float(hit["tfar"][0]) - (far_side + 5.0)) < 0.1        # not 5.0: no cap


def test_factor_is_checked():
    scene = scene_from_dict(SCENE)
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(InputError, match="factor"):
            skimage_mesh(scene_volume(scene), scene.iso, bad)


def test_a_record_of_the_old_mesh_pipeline_is_not_reused():
    """The record key holds the code version, a hash of every source file that shapes results:
    the mesh row's (tasks, mesh_peers) and the reference renderer's that it used to borrow;
    and, for the mesh row only, the versions of the libraries that make a user's mesh."""
    import embreex  # noqa: F401 - installed: its version is known
    import skimage

    from isobench.bench.study import cache
    names = {p.relative_to(cache.ROOT).as_posix() for p in cache.code_files()}
    assert {"bench/study/tasks.py", "bench/study/mesh_peers.py",
            "metrics/reference.py"} <= names
    versions = cache.mesh_library_versions()
    assert versions[0] == f"scikit-image=={skimage.__version__}"
    assert versions[1].startswith("embreex==") and "unknown" not in versions[1]
    scene = scene_from_dict(SCENE)
    keys = {cache.record_key(scene, m) for m in scene.methods}
    assert len(keys) == len(scene.methods) == 2
