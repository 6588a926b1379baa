"""Adaptive degree (issue 13, item 2): the Bernstein bound, the identities at TOL = 0 and at a
huge TOL, the tolerance's syntax, and the hit at a degree face."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods import registry
from isobench.methods.casting.adaptive import tolerance
from isobench.methods.errors import InputError
from isobench.methods.field import catmull_rom_points, trilinear_points
from isobench.methods.render import render
from isobench.methods.tracers.adaptive import BRICK, brick_bounds, degree_map
from isobench.methods.view import View

SIZE = 64


def _same_image(a, b) -> bool:
    return (np.array_equal(a.hits.mask, b.hits.mask)
            and np.array_equal(a.hits.depth, b.hits.depth, equal_nan=True)
            and np.array_equal(a.hits.normal, b.hits.normal) and np.array_equal(a.rgb, b.rgb))


@pytest.fixture(scope="module", params=["marschner-lobb", "skull"])
def scene(request):
    ph = get_phantom(request.param)
    view = View(*ph.default_rotate, width=SIZE, height=SIZE, zoom=ph.default_zoom)
    return ph.volume(), ph.default_iso, view


@pytest.mark.parametrize("sparse", [True, False])
def test_tol_zero_is_the_tricubic_image_bit_for_bit(scene, sparse):
    vol, iso, view = scene
    ref = render(vol, iso, view, "catmull-rom", "tricubic", sparse=sparse)
    r = render(vol, iso, view, "catmull-rom", "adaptive", sparse=sparse, tol=0.0)
    assert r.hits.stats["cells_trilinear"] == 0 and r.hits.stats["cells_tricubic"] > 0
    assert _same_image(r, ref)


def test_huge_tol_is_the_trilinear_image_bit_for_bit(scene):
    vol, iso, view = scene
    ref = render(vol, iso, view, "catmull-rom", "trilinear")
    r = render(vol, iso, view, "catmull-rom", "adaptive", tol=1e9)
    assert r.hits.stats["cells_tricubic"] == 0 and r.hits.stats["cells_trilinear"] > 0
    assert _same_image(r, ref)


def test_mixed_degrees_change_the_image_between_the_two(scene):
    """At an intermediate TOL both degrees occur and the image is neither's."""
    vol, iso, view = scene
    r = render(vol, iso, view, "catmull-rom", "adaptive", tol=0.01)
    s = r.hits.stats
    assert s["cells_trilinear"] > 0 and s["cells_tricubic"] > 0
    assert s["adaptive_tol_abs"] == pytest.approx(0.01 * np.ptp(vol.value_range))
    cubic = render(vol, iso, view, "catmull-rom", "tricubic")
    linear = render(vol, iso, view, "catmull-rom", "trilinear")
    assert not _same_image(r, cubic) and not _same_image(r, linear)


@settings(max_examples=25, deadline=None)
@given(arrays(np.float32, st.tuples(st.integers(2, 6), st.integers(2, 6), st.integers(2, 6)),
              elements=st.floats(-100, 100, width=32)), st.integers(0, 2**31 - 1))
def test_bernstein_bound_holds_against_dense_sampling(values, seed):
    """max |D| of every cell bounds |tricubic - trilinear| sampled densely in it (both
    interpolants evaluated by methods.field, independently of the bound's code)."""
    _, _, cells = brick_bounds(values, keep_cells=True)
    rng = np.random.default_rng(seed)
    n = 64
    for c in np.ndindex(cells.shape):
        pts = np.asarray(c, float) + np.vstack([rng.random((n, 3)),
                                                np.array(np.meshgrid(*[[0, 0.5, 1]] * 3)
                                                         ).reshape(3, -1).T])
        cubic, _ = catmull_rom_points(values, pts)
        lin, _ = trilinear_points(values, pts)
        diff = np.abs(cubic - lin).max()
        assert diff <= cells[c] * (1 + 1e-9) + 1e-9 * (1 + np.abs(values).max())


def test_bound_of_a_quadratic_is_a_third_of_its_second_difference():
    """f = k^2 along one axis: D = [0, -2/6, -2/6, 0] on interior cells (module doc), so the
    bound is 1/3 exactly; the true maximum |f_cr - f_lin| is 1/4 (at the cell's middle)."""
    k = np.arange(12, dtype=np.float32)
    values = np.broadcast_to(k ** 2, (3, 3, 12)).copy()
    _, _, cells = brick_bounds(values, keep_cells=True)
    assert np.allclose(cells[:, :, 1:-1], 1.0 / 3.0, rtol=1e-12)
    lin = np.broadcast_to(2.0 * k, (3, 3, 12)).astype(np.float32)        # linear: no difference
    _, _, zero = brick_bounds(lin, keep_cells=True)
    assert np.allclose(zero[:, :, 1:-1], 0.0, atol=1e-12)


def test_brick_bound_is_the_maximum_of_its_cells_and_the_map_is_strict():
    rng = np.random.default_rng(3)
    values = rng.normal(size=(19, 11, 20)).astype(np.float32)
    bound, count, cells = brick_bounds(values, keep_cells=True)
    assert bound.shape == (3, 2, 3)
    for b in np.ndindex(bound.shape):
        sl = tuple(slice(x * BRICK, (x + 1) * BRICK) for x in b)
        assert bound[b] == cells[sl].max() and count[b] == cells[sl].size
    deg = degree_map(bound, float(np.median(bound)))
    assert set(np.unique(deg)) == {0, 1}
    assert np.array_equal(degree_map(bound, 0.0), np.zeros_like(deg))    # strict: < TOL


def test_tolerance_syntax():
    assert tolerance("1%") == pytest.approx(0.01)
    assert tolerance("0.01") == 0.01 and tolerance(0) == 0.0 and tolerance(" 2.5% ") == 0.025
    for bad in ("-1", -0.5, "abc", "%", float("nan"), True, None):
        with pytest.raises(InputError, match="tol"):
            tolerance(bad)
    spec = registry.get_tracer("adaptive")
    assert spec.resolve_params({}) == {"tol": 0.01}
    with pytest.raises(InputError, match="r2"):
        spec.check_params({"r2": 1.0})


def test_render_rejects_a_bad_tol(scene):
    vol, iso, view = scene
    with pytest.raises(InputError, match="tol"):
        render(vol, iso, view, "catmull-rom", "adaptive", tol=-1)
