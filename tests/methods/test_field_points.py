"""The point interpolants of methods.field on T's strided (k, j, i) view."""

import numpy as np


def test_catmull_rom_points_read_a_strided_view_as_its_copy():
    # the resampling error evaluates the tracer's interpolant on T's (k, j, i) view of its
    # ray-major array in place (methods.field.catmull_rom_points): the same values as a copy
    from isobench.methods.field import catmull_rom_points
    rng = np.random.default_rng(0)
    view = rng.random((30, 20, 25)).astype(np.float32).transpose(2, 0, 1)
    assert not view.flags.c_contiguous
    idx = rng.random((5000, 3)) * (np.array(view.shape) - 1) * 1.1 - 0.5    # some outside
    got = catmull_rom_points(view, idx)
    want = catmull_rom_points(np.ascontiguousarray(view), idx)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
