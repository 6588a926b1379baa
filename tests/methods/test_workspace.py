"""Kept frame buffers (methods.workspace): reused only when nobody holds the previous array."""

import numpy as np

from isobench.methods import workspace


def test_small_buffers_are_fresh_and_large_ones_reused_once_released():
    small = workspace.empty("test-small", (4, 5), np.float32)
    assert small.shape == (4, 5) and small.dtype == np.float32
    n = workspace.MIN_BYTES // 4 + 1000
    first = workspace.empty("test-big", (n,), np.float32)
    first[:3] = [1, 2, 3]
    held = workspace.empty("test-big", (n,), np.float32)
    assert not np.shares_memory(first, held)      # ``first`` is alive: a new buffer
    address = held.__array_interface__["data"][0]
    del held
    again = workspace.empty("test-big", ((n - 10) // 4, 2), np.float64)   # fits
    assert again.__array_interface__["data"][0] == address
    assert again.shape == ((n - 10) // 4, 2) and again.dtype == np.float64
    np.testing.assert_array_equal(first[:3], [1, 2, 3])
    view = again.T                                   # a view keeps the buffer in use too
    del again
    other = workspace.empty("test-big", (n,), np.float32)
    assert not np.shares_memory(other, view)
    del first, view, other
    workspace.release()
    assert workspace.kept_bytes() == 0


def test_consecutive_renders_with_a_held_result_do_not_share_t(monkeypatch):
    monkeypatch.setattr(workspace, "MIN_BYTES", 2**20)
    from isobench.methods.render import resample
    from isobench.methods.view import View
    from isobench.methods.volume import make_volume
    rng = np.random.default_rng(0)
    vol = make_volume(rng.uniform(0, 1, (30, 30, 30)), (1.0, 1.0, 1.0))
    a = resample(vol, View(10, 20, 0), "trilinear", 2.0)
    a_copy = a.values.copy()
    b = resample(vol, View(40, -20, 5), "trilinear", 2.0)
    assert a.values.nbytes >= workspace.MIN_BYTES
    assert not np.shares_memory(a.values, b.values)
    np.testing.assert_array_equal(a.values, a_copy)
    b_copy = b.values.copy()
    del a
    c = resample(vol, View(40, -20, 5), "trilinear", 2.0)     # a's buffer is free again
    np.testing.assert_array_equal(c.values, b_copy)
    workspace.release()


def test_memo_keeps_within_a_frame_only():
    src = np.arange(6.0)
    made = []

    def make():
        made.append(1)
        return src * 2

    first = workspace.memo("test", src, make)
    again = workspace.memo("test", src, make)
    assert len(made) == 2 and first is not again             # outside a frame: made anew
    with workspace.frame():
        a = workspace.memo("test", src, make)
        b = workspace.memo("test", src, make)
        c = workspace.memo("test", src.copy(), make)          # another array: made for it
        assert a is b and c is not a and len(made) == 4
    np.testing.assert_array_equal(a, src * 2)
    workspace.memo("test", src, make)
    assert len(made) == 5
