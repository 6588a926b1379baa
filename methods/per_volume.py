"""What is computed from S alone and no view, kept for the next frames: :class:`PerVolume`.

The S side of the sparse plan (:mod:`methods.casting.sparse`) and Hardy's coefficients
(:mod:`methods.resamplers.hardy`) depend on S and a few settings but not on the view, so every
frame of an animation, and every pass over it, can share them. A run renders several methods
of one volume in turn (the study interleaves its passes, ``bench.study.tasks``), so a few
entries are kept, not only the last.

S is known again by identity (a live weak reference to the very array) and by CRC-32s of its
bytes (:func:`fingerprint`): an array changed in place is not the same S. Within one frame
(:func:`methods.workspace.frame`, in which S must not change) they are computed once, however
many kept results the frame looks up.
"""

from __future__ import annotations

import weakref
import zlib
from collections import OrderedDict

import numba as nb
import numpy as np

from isobench.methods import workspace
from isobench.methods.parallel import run_rows, threads

#: every PerVolume made (:func:`forget`)
_ALL: weakref.WeakSet = weakref.WeakSet()


def forget() -> None:
    """Drop everything every :class:`PerVolume` keeps: the next frame starts afresh, as a first
    frame does."""
    for kept in list(_ALL):
        kept.clear()


#: the least bytes of S per CRC of :func:`fingerprint`
PART_BYTES = 2**22


def _crc_parts(p0, p1, flat, size, out):
    for p in range(p0, p1):
        out[p] = zlib.crc32(flat[p * size:(p + 1) * size])


def fingerprint(values: np.ndarray) -> tuple:
    """The CRC-32s of the bytes of ``values`` (C-contiguous) in as many equal parts as there
    are worker threads (:mod:`methods.parallel`; parts of at least :data:`PART_BYTES`), each on
    its own thread (zlib does not hold the GIL over a large buffer)."""
    flat = values.view(np.uint8).reshape(-1)
    parts = max(1, min(threads(), flat.size // PART_BYTES))
    size = -(-flat.size // parts)
    out = [0] * parts
    run_rows(_crc_parts, parts, flat, size, out, chunk=1)
    return tuple(out)


def _nbytes(result) -> int:
    if isinstance(result, (tuple, list)):
        return sum(_nbytes(r) for r in result)
    return int(getattr(result, "nbytes", 0))


class PerVolume:
    """Results of ``compute()`` per (S, ``key``), the ``entries`` most recently used, within
    ``max_bytes`` (the newest is kept whatever its size)."""

    def __init__(self, entries: int, max_bytes: int):
        self.entries, self.max_bytes = int(entries), int(max_bytes)
        self._items: OrderedDict = OrderedDict()
        _ALL.add(self)

    def get(self, values: np.ndarray, key, compute):
        """The kept result for S ``values`` (C-contiguous) and ``key``, or ``compute()``'s,
        then kept. An array type without weak references is never kept."""
        crc = workspace.memo("crc32", values, lambda: fingerprint(values))
        full = (key, values.shape, values.dtype.str, crc)
        item = self._items.get(full)
        if item is not None and item[0]() is values:
            self._items.move_to_end(full)
            return item[1]
        result = compute()
        try:
            ref = weakref.ref(values)
        except TypeError:
            return result
        self._items[full] = (ref, result)
        self._items.move_to_end(full)
        self._evict()
        return result

    def _evict(self) -> None:
        for k in [k for k, (ref, _) in self._items.items() if ref() is None]:
            del self._items[k]              # that S is gone

        def total():
            return sum(_nbytes(r) for _, r in self._items.values())
        while len(self._items) > 1 and (len(self._items) > self.entries
                                        or total() > self.max_bytes):
            self._items.popitem(last=False)

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)


#: S as a resampler reads it (padded by edge samples, or prefiltered into spline coefficients):
#: made once per S and kept for the next frames (:func:`derived`)
_DERIVED = PerVolume(entries=6, max_bytes=2**31)


def derived(name: str, values: np.ndarray, make):
    """``make()`` of S ``values`` (C-contiguous) for ``name`` (e.g. "catmull-rom padded"),
    kept per S (:class:`PerVolume`)."""
    return _DERIVED.get(values, name, make)


#: S's (min, max) (:func:`value_range`)
_RANGES = PerVolume(entries=16, max_bytes=2**20)


#: the dtypes :func:`_plane_ranges` compiles for (numba has no float16); numpy reads the others
_KERNEL_DTYPES = frozenset(np.dtype(t) for t in (np.float32, np.float64, np.int8, np.uint8,
                                                 np.int16, np.uint16, np.int32, np.uint32,
                                                 np.int64, np.uint64))


@nb.njit(cache=True, nogil=True)
def _plane_ranges(z0, z1, values, lo, hi):
    # per plane its least and greatest value, NaN where it holds a NaN (numpy's min and max);
    # a NaN test of its own, as the comparisons pass over NaN and so vectorise
    for z in range(z0, z1):
        flat = values[z].ravel()
        a = flat[0]
        b = flat[0]
        nan = False
        for v in flat:
            a = v if v < a else a
            b = v if v > b else b
            nan |= v != v
        lo[z] = np.nan if nan else a
        hi[z] = np.nan if nan else b


def value_range(values: np.ndarray) -> tuple[float, float]:
    """S's (min, max) as floats, as numpy's ``values.min()`` and ``values.max()`` give them (NaN
    if S holds one), kept per S (C-contiguous; another array is read anew). Computed per plane
    in parallel (:func:`methods.parallel.run_rows`)."""
    def make():
        if (values.ndim != 3 or values.size == 0 or values.dtype not in _KERNEL_DTYPES
                or not values.flags.c_contiguous):
            return float(values.min()), float(values.max())
        lo = np.empty(values.shape[0])
        hi = np.empty(values.shape[0])
        run_rows(_plane_ranges, values.shape[0], values, lo, hi)
        return float(lo.min()), float(hi.max())
    if not values.flags.c_contiguous:
        return make()
    return _RANGES.get(values, "value range", make)
