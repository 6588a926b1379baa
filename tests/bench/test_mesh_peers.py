"""The plain mesh peers (bench.study.mesh_peers) against the analytic truth, and against each
other: marching cubes and flying edges put their vertices on the same edge crossings."""

import numpy as np
import pytest

from isobench.bench.study.mesh_peers import skimage_mesh, vtk_flying_edges_mesh
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.view import View
from isobench.metrics.groundtruth import GroundTruth
from isobench.metrics.image import coverage, depth_error, normal_error

vtk = pytest.importorskip("vtk", reason="VTK (the bench extra) is not installed")


@pytest.fixture(scope="module", params=[(1.0, 1.0, 1.0), (2.0, 1.0, 1.0)])
def scene(request):
    ph = get_phantom("sphere")
    shape = (12, 24, 24) if request.param[0] == 2.0 else (24, 24, 24)
    vol = ph.volume(shape)
    vol = type(vol)(vol.values, request.param, vol.name) if request.param[0] != 1.0 else vol
    return ph, vol


@pytest.mark.parametrize("build", [skimage_mesh, vtk_flying_edges_mesh])
def test_against_the_truth(build):
    ph = get_phantom("sphere")
    vol = ph.volume((24, 24, 24))
    fld = ph.field(vol.shape)
    mesh = build(vol, ph.default_iso)
    assert mesh.build_s > 0 and len(mesh.triangles) > 100
    truth = GroundTruth(fld, vol, ph.default_iso)
    view = View(30, 20, 0, width=64, height=48)
    hits, ref = mesh.trace(view), truth.trace(view)
    cov = coverage(hits.mask[None], ref.mask[None])
    # an inscribed polygonal mesh loses a few silhouette pixels (8 of 532 here), gains none
    assert cov["fp"] < 0.005 and cov["fn"] < 0.03
    common = hits.mask & ref.mask
    # marching cubes of a 24^3 quadratic field: well under a tenth of a voxel (a wrong frame
    # or axis order would be off by voxels)
    assert 0 < depth_error(hits.depth, ref.depth, common)["mean"] < 0.1
    assert 0 < normal_error(hits.normal, ref.normal, common)["mean"] < 2.0
    assert (hits.normal[hits.mask][:, 2] >= 0).all()


def test_the_two_meshes_share_their_vertices(scene):
    ph, vol = scene
    a, b = skimage_mesh(vol, ph.default_iso), vtk_flying_edges_mesh(vol, ph.default_iso)
    extent = (np.asarray(vol.shape) - 1) * vol.world_scale          # world frame, (z, y, x)
    assert (a.vertices.max(axis=0) <= extent + 1e-9).all() and a.vertices.min() >= 0
    assert np.allclose(a.vertices.max(axis=0), b.vertices.max(axis=0), atol=1e-4)
    va = np.unique(np.round(a.vertices, 4), axis=0)
    vb = np.unique(np.round(b.vertices, 4), axis=0)
    assert va.shape == vb.shape and np.allclose(va, vb, atol=2e-4)
    view = View(10, 50, 0, width=40, height=40)
    ha, hb = a.trace(view), b.trace(view)
    common = ha.mask & hb.mask
    assert common.sum() > 0.99 * max(ha.mask.sum(), hb.mask.sum())
