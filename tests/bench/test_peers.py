"""isobench's resamplers equal the peers that implement the same scheme."""

import numpy as np
import pytest

from isobench.bench.perf.peers import scipy_affine, vtk_available, vtk_reslice
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import resample
from isobench.methods.view import View


def _inside_s(res, volume):
    """T vertices inside S's box: there the peers and isobench interpolate the same data
    (outside, isobench holds the clamped extension where VTK and scipy hold the background)."""
    k, j, i = np.indices(res.values.shape)
    s = np.tensordot(res.t_to_s[:3, :3], np.stack([k, j, i]), 1) \
        + res.t_to_s[:3, 3, None, None, None]
    hi = np.array(volume.shape)[:, None, None, None] - 1
    return np.all((s >= 1e-6) & (s <= hi - 1e-6), axis=0)


@pytest.fixture(scope="module")
def volume():
    return get_phantom("marschner-lobb").volume((24, 25, 26))


@pytest.mark.skipif(not vtk_available(), reason="VTK (the optional 'bench' extra) is not installed")
@pytest.mark.parametrize("mode,method", [("cubic", "catmull-rom"), ("linear", "trilinear")])
def test_equals_vtk_image_reslice(volume, mode, method):
    # VTK's cubic interpolation is Catmull-Rom (a = -1/2) with clamped borders (DESIGN.md).
    res = resample(volume, View(30, 20, 10), method, 2.0, "float64")
    ref = vtk_reslice(volume.values, res.t_to_s, res.values.shape, res.background, mode)
    inside = _inside_s(res, volume)
    assert inside.mean() > 0.2
    np.testing.assert_allclose(res.values[inside], ref[inside], atol=1e-5)


def test_trilinear_equals_scipy_order_1(volume):
    res = resample(volume, View(-40, 15, 70), "trilinear", 1.5, "float64")
    ref = scipy_affine(volume.values, res.t_to_s, res.values.shape, res.background, order=1)
    inside = _inside_s(res, volume)
    np.testing.assert_allclose(res.values[inside], ref[inside], atol=1e-5)
