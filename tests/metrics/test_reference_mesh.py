"""The Embree reference (metrics.reference) against the analytic ground truth
(metrics.groundtruth) on the sphere and torus phantoms, and its construction details.

Measured (160 x 160, view (30, 20, 10), interior pixels: ground-truth hit with all 8 neighbours
hit, no depth jump > 3 voxels in the 3 x 3 window, n_z > 0.3):

===========  ==========  =======================  ====================  ====================
phantom      ref_factor  raw mesh depth mean/max  polished depth max    normal mean/max (deg)
===========  ==========  =======================  ====================  ====================
sphere       2           6.6e-3 / 1.9e-2          2e-10                 0.018 / 0.071
sphere       4           1.7e-3 / 4.8e-3          5e-11                 0.006 / 0.022
sphere       8           4.1e-4 / 1.2e-3          --                    0.005 / 0.021
torus        2           1.0e-2 / 3.1e-2          8e-9                  0.063 / 0.307
torus        4           2.5e-3 / 7.7e-3          7e-11                 0.016 / 0.071
torus        8           6.4e-4 / 1.9e-3          --                    0.006 / 0.024
===========  ==========  =======================  ====================  ====================

So the raw mesh needs ref_factor 8 for a *mean* depth error below 1e-3 voxel (the maximum is
1.2e-3 / 1.9e-3 there); the default two Newton steps on the field reach 1e-8 at ref_factor 2.
Normals are within 0.5 degree from ref_factor 2 and within 0.1 degree at 4.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage as ndi

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.field import CatmullRomField
from isobench.methods.view import View
from isobench.metrics.groundtruth import GroundTruth
from isobench.metrics.image import normal_angle
from isobench.metrics.reference import (
    ReferenceMesh,
    catmull_rom_fine_sampler,
    fine_shape,
    reference_for,
)

VIEW = View(30.0, 20.0, 10.0, 160, 160)


def interior(gt):
    """Ground-truth hits away from silhouettes, depth jumps and grazing angles."""
    m = ndi.binary_erosion(gt.mask, np.ones((3, 3), bool), border_value=0)
    dmax = ndi.maximum_filter(np.where(gt.mask, gt.depth, -1e9), 3)
    dmin = ndi.minimum_filter(np.where(gt.mask, gt.depth, 1e9), 3)
    return m & ((dmax - dmin) < 3.0) & (gt.normal[..., 2] > 0.3)


@pytest.fixture(scope="module", params=["sphere", "torus"])
def scene(request):
    ph = get_phantom(request.param)
    vol = ph.volume()
    fld = ph.field()
    gt = GroundTruth(fld, vol, ph.default_iso).trace(VIEW)
    mesh = ReferenceMesh.build(fld, vol, ph.default_iso, ref_factor=4)
    return request.param, vol, fld, gt, mesh


# raw-mesh bounds at ref_factor 4: measured means 1.7e-3 / 2.5e-3, maxima 4.8e-3 / 7.7e-3
RAW_BOUNDS = {"sphere": (2.5e-3, 7e-3), "torus": (3.5e-3, 1e-2)}


def test_raw_mesh_depth_and_normals_at_ref_factor_4(scene):
    name, vol, fld, gt, mesh = scene
    ref = mesh.trace(VIEW, newton_steps=0)
    sel = interior(gt) & ref.mask
    assert sel.sum() > 2500
    err = np.abs(ref.depth - gt.depth)[sel]
    mean_bound, max_bound = RAW_BOUNDS[name]
    assert err.mean() < mean_bound and err.max() < max_bound
    ang = normal_angle(ref.normal[sel], gt.normal[sel])
    assert ang.mean() < 0.05 and ang.max() < 0.5


def test_polished_mesh_matches_ground_truth_to_1e_8(scene):
    name, vol, fld, gt, mesh = scene
    ref = mesh.trace(VIEW)                  # default: two Newton steps along the ray
    assert ref.stats["polished"] > 0.95 * ref.stats["pixels_hit"]
    sel = interior(gt)
    assert ref.mask[sel].all()
    assert np.abs(ref.depth - gt.depth)[sel].max() < 1e-8
    assert normal_angle(ref.normal[sel], gt.normal[sel]).max() < 0.5
    # coverage: the same pixels, but for a handful on the silhouette
    assert (ref.mask != gt.mask).sum() <= 0.005 * gt.mask.sum()


def test_hit_buffer_conventions_and_reuse(scene):
    name, vol, fld, gt, mesh = scene
    build_s = mesh.build_s
    a = mesh.trace(VIEW)
    b = mesh.trace(VIEW.rotated(d_yaw=1.0))
    assert mesh.build_s == build_s > 0.0           # built once, traced twice
    assert a.stats["trace_s"] > 0.0 and b.stats["build_s"] == build_s
    assert not np.array_equal(a.depth, b.depth, equal_nan=True)
    for h in (a, b):
        assert h.depth.dtype == np.float64 and h.normal.dtype == np.float32
        assert np.isnan(h.depth[~h.mask]).all() and (h.normal[~h.mask] == 0).all()
        np.testing.assert_allclose(np.linalg.norm(h.normal[h.mask], axis=-1), 1.0, atol=1e-6)
        assert (h.normal[..., 2] >= 0).all()


def test_slabs_give_the_same_mesh_image():
    ph = get_phantom("torus")
    vol, fld = ph.volume(), ph.field()
    one = ReferenceMesh.build(fld, vol, 0.0, ref_factor=2)
    many = ReferenceMesh.build(fld, vol, 0.0, ref_factor=2, max_points=20000)  # 3-layer slabs
    assert len(many.triangles) == len(one.triangles)
    a, b = one.trace(VIEW, 0), many.trace(VIEW, 0)
    assert np.array_equal(a.mask, b.mask)
    np.testing.assert_allclose(a.depth[a.mask], b.depth[b.mask], atol=1e-9)


def test_caps_lie_in_the_faces_of_s():
    ph = get_phantom("marschner-lobb")
    vol, fld = ph.volume(), ph.field()
    view = View(0.0, 0.0, 0.0, 48, 48)                # looking at the filled z = 0 face
    gt = GroundTruth(fld, vol, ph.default_iso).trace(view)
    mesh = ReferenceMesh.build(fld, vol, ph.default_iso, ref_factor=2)
    ref = mesh.trace(view)
    assert mesh.stats["cap_vertices"] > 0
    sel = ndi.binary_erosion(gt.mask, np.ones((3, 3), bool), border_value=0)
    assert ref.mask[sel].all()
    np.testing.assert_allclose(ref.depth[sel], gt.depth[sel], atol=1e-9)
    assert normal_angle(ref.normal[sel], gt.normal[sel]).max() < 1e-3


def test_catmull_rom_sampler_agrees_with_the_field():
    ph = get_phantom("skull")
    vol = ph.volume((20, 18, 16))
    rf = 3
    nz, ny, nx = fine_shape(vol, rf)
    zi = np.arange(10, 14)
    slab = catmull_rom_fine_sampler(vol, rf)(zi)
    zz, yy, xx = np.meshgrid(zi, np.arange(ny), np.arange(nx), indexing="ij")
    pts = np.stack([zz, yy, xx], axis=-1).reshape(-1, 3) / rf * vol.world_scale
    expect = CatmullRomField(vol).value(pts).reshape(slab.shape)
    np.testing.assert_allclose(slab, expect, rtol=0, atol=1e-9 * np.ptp(vol.values))
    # and the mesh built from it matches the one built by point evaluation
    a = reference_for(vol, 1500.0, None, rf, kind="catmull-rom")
    b = ReferenceMesh.build(CatmullRomField(vol), vol, 1500.0, rf)
    assert len(a.triangles) == len(b.triangles)
    np.testing.assert_allclose(a.vertices, b.vertices, atol=1e-9)


def test_bad_ref_factor():
    ph = get_phantom("sphere")
    with pytest.raises(InputError, match="ref_factor"):
        ReferenceMesh.build(ph.field(), ph.volume(), 0.0, ref_factor=0)
    with pytest.raises(InputError, match="ref_factor"):
        ReferenceMesh.build(ph.field(), ph.volume(), 0.0, ref_factor=2.5)


def test_a_mesh_rebuilt_from_its_arrays_traces_the_same(scene):
    name, vol, fld, gt, mesh = scene
    again = ReferenceMesh.from_arrays(mesh.vertices, mesh.triangles, mesh.normals, vol,
                                      mesh.iso, mesh.ref_factor, fld, cap=mesh.cap,
                                      build_s=mesh.build_s, stats=mesh.stats)
    lazy = ReferenceMesh(mesh.vertices, mesh.triangles, mesh.normals, vol, mesh.iso,
                         mesh.ref_factor, fld, 2, mesh.cap)      # scene built on first trace
    a = mesh.trace(VIEW)
    for other in (again, lazy):
        b = other.trace(VIEW)
        assert np.array_equal(a.mask, b.mask)
        np.testing.assert_array_equal(a.depth[a.mask], b.depth[b.mask])
        np.testing.assert_array_equal(a.normal, b.normal)


def test_reference_kinds_are_the_schemas():
    """The results schema (reports, which may not import metrics) lists the same kinds."""
    from isobench.metrics import REFERENCE_KINDS
    from isobench.reports.schema import REFERENCE_KINDS as SCHEMA_KINDS
    assert SCHEMA_KINDS == REFERENCE_KINDS
