"""Sparse resampling (methods.casting.sparse): the same images as dense, from far fewer T
vertices."""

import numpy as np
import pytest

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.casting import sparse as sparse_module
from isobench.methods.registry import PluginWarning
from isobench.methods.render import render, resample
from isobench.methods.view import View

CASES = [("skull", View(30, -70, 0, 112, 112), 2.0),
         ("marschner-lobb", View(23, 41, 7, 96, 96), 2.0),
         ("torus", View(10, 20, 30, 80, 80), 1.0),
         ("sphere", View(0, 0, 0, 64, 64), 3.0),          # axis-aligned: S's faces in T's planes
         ("sphere", View(90, 0, 0, 64, 64), 1.5)]
COMBOS = [("catmull-rom", "tricubic"), ("trilinear", "trilinear"),
          ("catmull-rom", "trilinear"), ("trilinear", "tricubic")]


@pytest.mark.parametrize("name,view,factor", CASES)
@pytest.mark.parametrize("resampler,tracer", COMBOS)
def test_sparse_images_identical_to_dense(name, view, factor, resampler, tracer):
    ph = get_phantom(name)
    vol = ph.volume()
    dense = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=False)
    sparse = render(vol, ph.default_iso, view, resampler, tracer, factor, sparse=True)
    assert sparse.hits.stats["sparse"] == "on" and dense.hits.stats["sparse"] == "off"
    assert np.array_equal(dense.hits.mask, sparse.hits.mask)
    assert np.array_equal(dense.hits.depth[dense.hits.mask], sparse.hits.depth[sparse.hits.mask])
    assert np.array_equal(dense.hits.normal, sparse.hits.normal)
    assert np.array_equal(dense.rgb, sparse.rgb)


def test_sparse_models_a_fraction_of_t_on_the_skull():
    ph = get_phantom("skull")
    vol = ph.volume()
    res = resample(vol, View(30, -70, 0), "catmull-rom", 2.0,
                   sparse_for=(ph.default_iso, "tricubic"))
    assert res.plan is not None
    assert res.plan.vertices < 0.5 * res.values.size
    assert res.plan.cells < res.plan.vertices


def test_hardy_stays_dense(monkeypatch):
    monkeypatch.setattr(sparse_module, "_WARNED", set())    # earlier tests may have said it
    ph = get_phantom("sphere")
    with pytest.warns(PluginWarning, match="no S-side bound") as record:
        res = resample(ph.volume(), View(10, 0, 0), "hardy", 1.0, sparse_for=(0.0, "tricubic"))
        resample(ph.volume(), View(20, 0, 0), "hardy", 1.0, sparse_for=(0.0, "tricubic"))
    assert res.plan is None and "hardy" in res.sparse_note
    assert len(record) == 1                          # said once, not per view
