"""bench.study.spread: median / min / max of hand-made samples, the frame-major order, the
record's timings, the bit-for-bit check of repeated renders."""

import math
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.study.spread import (
    FRAME_STAGES,
    SPREAD_STAGES,
    bit_identical,
    frame_samples,
    render_digest,
    spread,
    timing_record,
)
from isobench.methods.hits import HitBuffer


def test_spread_of_hand_made_samples():
    assert spread([3.0, 1.0, 2.0]) == {"median": 2.0, "min": 1.0, "max": 3.0,
                                       "samples": [3.0, 1.0, 2.0]}
    # an even count: the mean of the two middle values
    assert spread([4, 1, 3, 2])["median"] == 2.5
    assert spread([0.5]) == {"median": 0.5, "min": 0.5, "max": 0.5, "samples": [0.5]}
    with pytest.raises(ValueError):
        spread([])


@settings(deadline=None)   # no timing in tests: a loaded machine is slow
@given(st.lists(st.floats(0, 1e3, allow_nan=False), min_size=1, max_size=30))
def test_spread_agrees_with_numpy(xs):
    s = spread(xs)
    assert s["min"] == min(xs) and s["max"] == max(xs) and s["samples"] == xs
    assert math.isclose(s["median"], float(np.median(xs)), rel_tol=1e-12, abs_tol=1e-12)
    assert s["min"] <= s["median"] <= s["max"]


def _frame(base, repeats=3, peak=1.0):
    """A frame's samples: stage k of repeat r is base + 10 * stage index + r."""
    t = {k: [base + 10 * i + r for r in range(repeats)] for i, k in enumerate(FRAME_STAGES)}
    t["peak_mem_mb"] = peak
    return t


def test_frame_samples_are_frame_major():
    per_frame = [_frame(0.0), _frame(100.0)]
    assert frame_samples(per_frame, "resample_s") == [0, 1, 2, 100, 101, 102]
    assert frame_samples(per_frame, "bounds_s") == [10, 11, 12, 110, 111, 112]


def test_timing_record_of_hand_made_samples():
    per_frame = [_frame(0.0, peak=2.0), _frame(100.0, peak=5.0)]
    t = timing_record(per_frame, [7.0, 5.0, 6.0], 3)
    assert set(t) == set(SPREAD_STAGES) | {"peak_mem_mb", "repeats", "loadavg", "spread"}
    assert t["loadavg"] is None
    assert t["repeats"] == 3 and t["peak_mem_mb"] == 5.0
    # resample samples 0 1 2 100 101 102: median (2 + 100) / 2
    assert t["resample_s"] == 51.0
    assert t["spread"]["resample_s"] == {"median": 51.0, "min": 0.0, "max": 102.0,
                                         "samples": [0, 1, 2, 100, 101, 102]}
    assert t["spread"]["total_s"]["min"] == 40.0 and t["spread"]["total_s"]["max"] == 142.0
    assert t["build_s"] == 6.0 and t["spread"]["build_s"]["samples"] == [7.0, 5.0, 6.0]
    for k in SPREAD_STAGES:
        assert t[k] == statistics.median(t["spread"][k]["samples"])


def test_timing_record_without_a_build_has_zero_builds():
    t = timing_record([_frame(1.0, repeats=2)], None, 2)
    assert t["build_s"] == 0.0 and t["spread"]["build_s"]["samples"] == [0.0, 0.0]


def _hits(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((4, 5)) > 0.5
    depth = np.where(mask, rng.random((4, 5)), np.nan).astype(np.float32)
    normal = rng.random((4, 5, 3)).astype(np.float32)
    return HitBuffer(mask, depth, normal), rng.random((4, 5, 3)).astype(np.float32)


def test_bit_identical():
    (h, rgb), (h2, rgb2) = _hits(1), _hits(1)
    assert bit_identical(h, rgb, h2, rgb2)              # equal, NaNs included
    rgb2 = rgb2.copy()
    rgb2[0, 0, 0] = np.nextafter(rgb2[0, 0, 0], np.float32(2))   # one ulp
    assert not bit_identical(h, rgb, h2, rgb2)
    d = h.depth.copy()
    d[~h.mask] = 0.0                                    # NaN -> 0 where missed
    assert not bit_identical(h, rgb, HitBuffer(h.mask, d, h.normal), rgb)


def test_render_digest_is_bit_for_bit():
    (h, rgb), (h2, rgb2) = _hits(2), _hits(2)
    assert render_digest(h, rgb) == render_digest(h2, rgb2)
    rgb2 = rgb2.copy()
    rgb2[1, 1, 1] = np.nextafter(rgb2[1, 1, 1], np.float32(2))
    assert render_digest(h, rgb) != render_digest(h2, rgb2)
    assert render_digest(h, rgb.astype(np.float64)) != render_digest(h, rgb)   # dtype counts
