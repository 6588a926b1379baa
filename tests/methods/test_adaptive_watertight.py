"""Adaptive degree is watertight where the degree changes (methods.casting.adaptive): no
interior pinholes (metrics.image.pinhole_map) on every stress scene and every phantom at
several TOL, against the reference and against the pixels both pure degrees hit; and the
hit at a degree face is exercised (Marschner-Lobb, where jumps cross the isovalue)."""

import warnings

import numpy as np
import pytest

from isobench.bench.stress.scenes import _reference, stress_scenes
from isobench.bench.volumes.phantoms import PHANTOMS, get_phantom
from isobench.methods.render import cast, check_iso, resample
from isobench.methods.tracers.adaptive import BRICK
from isobench.methods.view import View
from isobench.metrics.image import pinhole_map

TOLS = (0.01, 0.1, 1.0)
STRESS = {s.name: s for s in stress_scenes()}


def _pinholes(mask, ref_mask) -> int:
    return int(pinhole_map(mask, ref_mask).sum())


def _check(vol, fld, iso, view, factor=2.0):
    ref, _ = _reference(vol, fld, iso, view, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")              # dense-T notes of the stress volumes
        t = resample(vol, view, "catmull-rom", factor, "float32")
    cubic = cast(t, iso, "tricubic")
    linear = cast(t, iso, "trilinear")
    worst = max(_pinholes(cubic.mask, ref.mask), _pinholes(linear.mask, ref.mask))
    for tol in TOLS:
        a = cast(t, iso, "adaptive", tol=tol)
        assert _pinholes(a.mask, cubic.mask & linear.mask) == 0, tol
        assert _pinholes(a.mask, ref.mask) <= worst, tol


@pytest.mark.parametrize("name", sorted(STRESS))
def test_no_pinholes_on_the_stress_scenes(name):
    s = STRESS[name]
    vol, fld = s.build()
    _check(vol, fld, check_iso(vol, s.iso, "iso"), View(*s.rotate, 32, 32), s.factor)


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_no_pinholes_on_the_phantoms(name):
    ph = get_phantom(name)
    vol = ph.volume()
    _check(vol, ph.field(vol.shape), ph.default_iso,
           View(*ph.default_rotate, width=96, height=96, zoom=ph.default_zoom))


def test_hits_at_degree_faces_close_the_surface():
    """Marschner-Lobb at 256^2, TOL 10 %: some rays enter the solid at a degree face (depth an
    exact brick plane); none of them, nor any other pixel, opens a pinhole among the pixels
    that both pure degrees hit."""
    ph = get_phantom("marschner-lobb")
    vol = ph.volume()
    view = View(*ph.default_rotate, width=256, height=256, zoom=ph.default_zoom)
    t = resample(vol, view, "catmull-rom", 2.0)
    a = cast(t, ph.default_iso, "adaptive", tol=0.1)
    g = t.grid
    k = (a.depth - g.origin[0] - g.plane.radius) * g.factor
    on_face = a.mask & np.isfinite(k) & (np.abs(k - np.round(k)) < 1e-7) & (
        np.round(np.nan_to_num(k)) % BRICK == 0)
    assert on_face.sum() >= 10
    both = cast(t, ph.default_iso, "tricubic").mask & cast(t, ph.default_iso, "trilinear").mask
    assert _pinholes(a.mask, both) == 0
    # some face hits are pixels that one pure degree misses entirely: the face closes them
    assert not np.all(both[on_face])
