"""methods.per_volume.PerVolume: results kept per (S, key), the most recently used first."""

import gc

import numpy as np
import pytest

from isobench.methods import per_volume
from isobench.methods.per_volume import PerVolume


def _counting():
    calls = []

    def compute(tag, nbytes=8):
        def run():
            calls.append(tag)
            return np.zeros(nbytes // 8)
        return run
    return calls, compute


def test_kept_per_volume_and_key_until_the_oldest_is_evicted():
    calls, compute = _counting()
    kept = PerVolume(entries=2, max_bytes=10**6)
    a, b = np.arange(10.0), np.arange(10.0) + 1
    first = kept.get(a, "k", compute("a-k"))
    assert kept.get(a, "k", compute("again")) is first       # kept: not computed again
    kept.get(a, "other", compute("a-other"))
    kept.get(a, "k", compute("again"))                        # a-k is now the newest
    kept.get(b, "k", compute("b-k"))                          # evicts a-other, the oldest
    kept.get(a, "k", compute("again"))
    kept.get(a, "other", compute("a-other twice"))
    assert calls == ["a-k", "a-other", "b-k", "a-other twice"]
    assert len(kept) == 2


def test_a_volume_changed_in_place_or_an_equal_copy_is_not_the_same():
    calls, compute = _counting()
    kept = PerVolume(entries=4, max_bytes=10**6)
    a = np.arange(10.0)
    kept.get(a, "k", compute("a"))
    kept.get(a.copy(), "k", compute("copy"))          # equal bytes, another array
    a[3] = -1.0
    kept.get(a, "k", compute("changed"))
    assert calls == ["a", "copy", "changed"]


def test_the_byte_cap_keeps_at_least_the_newest_and_dead_volumes_go():
    calls, compute = _counting()
    kept = PerVolume(entries=8, max_bytes=100)
    a, b = np.arange(4.0), np.arange(5.0)
    kept.get(a, "k", compute("a", 80))
    kept.get(b, "k", compute("b", 80))                # 160 bytes > 100: a is evicted
    assert len(kept) == 1
    kept.get(b, "k", compute("b again", 80))
    big = kept.get(a, "huge", compute("huge", 800))   # over the cap alone, still kept
    assert len(kept) == 1 and kept.get(a, "huge", compute("x")) is big
    del b
    gc.collect()
    c = np.arange(3.0)
    kept.get(c, "k", compute("c"))
    assert calls == ["a", "b", "huge", "c"]


def test_derived_is_made_once_per_s_and_again_for_a_changed_s():
    from isobench.methods import per_volume
    s = np.arange(60, dtype=np.float32).reshape(3, 4, 5)
    made = []

    def make():
        made.append(1)
        return np.pad(s, 1, mode="edge")
    first = per_volume.derived("test padded", s, make)
    assert per_volume.derived("test padded", s, make) is first and len(made) == 1
    s[1, 2, 3] += 1.0                          # the same array, changed: another S
    again = per_volume.derived("test padded", s, make)
    assert len(made) == 2 and again[2, 3, 4] == s[1, 2, 3]
    per_volume.forget()
    per_volume.derived("test padded", s, make)
    assert len(made) == 3


def test_a_frame_reads_the_crc_once_and_a_nested_frame_shares_it(monkeypatch):
    import zlib

    from isobench.methods import per_volume, workspace
    calls = []
    real = zlib.crc32
    monkeypatch.setattr(per_volume.zlib, "crc32", lambda b: calls.append(1) or real(b))
    kept = PerVolume(entries=4, max_bytes=10**6)
    s = np.ones((4, 4, 4), np.float32)
    with workspace.frame():
        kept.get(s, "a", lambda: 1)
        with workspace.frame():
            kept.get(s, "b", lambda: 2)
        kept.get(s, "a", lambda: 3)
    assert len(calls) == 1
    kept.get(s, "a", lambda: 4)                # outside a frame: read again
    assert len(calls) == 2


def test_the_fingerprint_is_the_crc32s_of_equal_parts_and_sees_a_change_in_any(monkeypatch):
    import zlib

    from isobench.methods import per_volume
    from isobench.methods.parallel import threads
    monkeypatch.setattr(per_volume, "PART_BYTES", 64)
    s = np.arange(1000, dtype=np.float32).reshape(10, 10, 10)
    got = per_volume.fingerprint(s)
    assert len(got) == min(threads(), 4000 // 64)
    flat = s.view(np.uint8).reshape(-1)
    size = -(-flat.size // len(got))
    assert got == tuple(zlib.crc32(flat[p * size:(p + 1) * size]) for p in range(len(got)))
    for at in (0, 500, 999):
        changed = s.copy()
        changed.flat[at] += 1.0
        assert per_volume.fingerprint(changed) != got


def test_a_volume_s_range_is_kept_and_follows_a_change_in_place():
    from isobench.methods.volume import make_volume
    vol = make_volume(np.arange(27, dtype=np.float32).reshape(3, 3, 3))
    assert vol.value_range == (0.0, 26.0)
    vol.values[1, 1, 1] = 99.0
    assert vol.value_range == (0.0, 99.0)
    vol.values[1, 1, 1] = -1.0
    assert vol.value_range == (-1.0, 26.0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.uint8, np.int16, np.uint16])
@pytest.mark.parametrize("shape", [(2, 2, 2), (3, 5, 7), (40, 9, 33)])
def test_s_range_per_plane_in_parallel_is_numpy_s(dtype, shape):
    rng = np.random.default_rng(sum(shape))
    s = (rng.standard_normal(shape) * 90).astype(dtype)
    per_volume.forget()
    assert per_volume.value_range(s) == (float(s.min()), float(s.max()))
    per_volume.forget()
    # the extremes on S's first and last values (of its first and last planes)
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    s.flat[0], s.flat[-1] = (info.max, info.min) if info else (1e3, -1e3)
    assert per_volume.value_range(s) == (float(s.min()), float(s.max()))


@pytest.mark.parametrize("dtype", [np.float16, np.int32, np.uint64, ">f4"])
def test_s_range_of_other_dtypes_and_byte_orders_is_numpy_s(dtype):
    s = (np.arange(60) * 3 % 17 - 4).astype(dtype).reshape(3, 4, 5)
    per_volume.forget()
    assert per_volume.value_range(s) == (float(s.min()), float(s.max()))


def test_s_range_is_nan_where_s_holds_a_nan_as_numpy_s():
    s = np.random.default_rng(1).standard_normal((9, 8, 7)).astype(np.float32)
    s[4, 3, 2] = np.nan
    per_volume.forget()
    lo, hi = per_volume.value_range(s)
    assert np.isnan(lo) and np.isnan(hi) and np.isnan(s.min()) and np.isnan(s.max())
