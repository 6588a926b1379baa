"""methods.per_volume.PerVolume: results kept per (S, key), the most recently used first."""

import gc

import numpy as np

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

