"""Known answers for the temporal metrics of metrics.temporal."""

from __future__ import annotations

import numpy as np
import pytest

from isobench.methods.errors import InputError
from isobench.metrics.temporal import flicker, flicker_free

F, H, W = 5, 6, 7


def _ref():
    rng = np.random.default_rng(11)
    return rng.uniform(20, 80, (F, H, W))


def test_stationary_error_has_zero_flicker():
    ref = _ref()
    ones = np.ones((F, H, W), bool)
    assert flicker(ref, ref, ones, ones) == 0.0
    e = np.random.default_rng(12).normal(0, 3, (H, W))    # the same error in every frame
    assert flicker(ref + e, ref, ones, ones) == pytest.approx(0.0, abs=1e-12)


def test_alternating_error_has_flicker_2d():
    ref = _ref()
    d = 1.75
    sign = np.where(np.arange(F) % 2 == 0, 1.0, -1.0)[:, None, None]
    ones = np.ones((F, H, W), bool)
    assert flicker(ref + d * sign, ref, ones, ones) == pytest.approx(2 * d)


def test_flicker_uses_pixels_hit_in_both_frames_by_both():
    ref = _ref()
    L = ref.copy()
    L[2, 0, 0] += 100.0                 # a huge jump at a pixel the reference misses in frame 2
    m = np.ones((F, H, W), bool)
    r = m.copy()
    r[2, 0, 0] = False
    assert flicker(L, ref, m, r) == 0.0
    r[2, 0, 0] = True                   # now it counts: pairs (1, 2) and (2, 3) see |100|
    n_pairs = (F - 1) * H * W
    assert flicker(L, ref, m, r) == pytest.approx(2 * 100.0 / n_pairs)


def test_flicker_needs_two_frames():
    one = np.ones((1, H, W))
    assert flicker(one, one, one.astype(bool), one.astype(bool)) is None
    nohit = np.zeros((2, H, W), bool)
    assert np.isnan(flicker(np.ones((2, H, W)), np.ones((2, H, W)), nohit, nohit))


def test_flicker_free_linear_motion_is_zero_alternation_is_4d():
    t = np.arange(F)[:, None, None]
    base = np.random.default_rng(13).uniform(20, 80, (1, H, W))
    ones = np.ones((F, H, W), bool)
    assert flicker_free(base + 0.7 * t, ones) == pytest.approx(0.0, abs=1e-12)
    d = 0.5
    sign = np.where(np.arange(F) % 2 == 0, 1.0, -1.0)[:, None, None]
    assert flicker_free(base + 0.7 * t + d * sign, ones) == pytest.approx(4 * d)


def test_flicker_free_masks_and_frame_count():
    L = np.zeros((3, H, W))
    L[1, 0, 0] = 10.0                   # |0 - 20 + 0| = 20 at one pixel
    m = np.ones((3, H, W), bool)
    assert flicker_free(L, m) == pytest.approx(20.0 / (H * W))
    m[0, 0, 0] = False                  # not hit in all three frames: excluded
    assert flicker_free(L, m) == 0.0
    assert flicker_free(L[:2], m[:2]) is None


def test_bad_shapes_are_rejected():
    with pytest.raises(InputError, match="frames"):
        flicker_free(np.zeros((H, W)), np.zeros((H, W), bool))
    with pytest.raises(InputError, match="shape"):
        flicker(np.zeros((3, H, W)), np.zeros((3, H, W + 1)), np.ones((3, H, W), bool),
                np.ones((3, H, W), bool))
