"""Large per-frame buffers, kept from one frame to the next.

Touching fresh memory is costly: every new page faults and is zeroed by the kernel (on this
2-core VM, writing 430 MB scattered over the 1.7 GB T of a 256^3 volume at factor 2 costs
about 2 s in page faults, as long as resampling it). T and the cell intervals are allocated anew
for every frame and freed after it, so an animation would pay that every frame. :func:`empty`
instead hands out a view of a buffer kept per ``name`` and reuses it when nobody holds the
previous frame's array any more (its reference count says so), so later frames write into
memory that is already mapped. The contents are undefined, as with ``np.empty``.

Buffers smaller than :data:`MIN_BYTES` are plain ``np.empty``. :func:`release` drops the kept
buffers (their memory returns to the system once no array uses it).
"""

from __future__ import annotations

import mmap
import sys
import threading
from contextlib import contextmanager

import numpy as np

MIN_BYTES = 64 * 2**20
_KEPT: dict[str, np.ndarray] = {}
_LOCK = threading.Lock()
_PINNED = threading.local()         # per thread: name -> array (reuse), small_pages


def empty(name: str, shape, dtype) -> np.ndarray:
    """An uninitialised array of ``shape`` and ``dtype`` (C order), backed by the buffer kept
    for ``name`` when that buffer is large enough and no longer referenced elsewhere."""
    shape = tuple(int(n) for n in shape)
    dtype = np.dtype(dtype)
    pinned = getattr(_PINNED, "arrays", {}).get(name)
    if pinned is not None and pinned.shape == shape and pinned.dtype == dtype:
        return pinned
    nbytes = dtype.itemsize * int(np.prod(shape, dtype=np.int64))
    if nbytes < MIN_BYTES:
        return np.empty(shape, dtype)
    with _LOCK:
        buf = _KEPT.get(name)
        # references: _KEPT, ``buf`` and getrefcount's argument; any array made from it adds one
        if buf is None or buf.nbytes < nbytes or sys.getrefcount(buf) > 3:
            # a little headroom: the next view's T is a little larger or smaller
            buf = _allocate(nbytes + nbytes // 8)
            _KEPT[name] = buf
        return buf[:nbytes].view(dtype).reshape(shape)


def _allocate(nbytes: int) -> np.ndarray:
    """Fresh private anonymous memory of ``nbytes``, advised for transparent huge pages
    (``MADV_HUGEPAGE``) unless :func:`small_pages` says 4 KiB pages (``MADV_NOHUGEPAGE``).

    A 2 MiB page faults once where 4 KiB pages fault 512 times, but its first write zeroes all
    2 MiB: right for a T written whole, wrong for lazy T, which writes a few dozen vertices
    of each row. Measured here (ML 256^3 at 1024^2, first frame, T 1.7 GB): catmull-rom/tricubic
    8.7 s with huge pages against 4.2 s with small ones. But a band of lazy T
    (:data:`methods.tgrid.BAND_BYTES`) has most of its pages touched, rows of T being shorter
    than a page: there 4 KiB pages fault 49152 times for 192 MiB (120 ms here, 2.5 us each),
    2 MiB pages in 19 ms. (numpy's own ``np.empty`` asks for huge
    pages on Linux, so it is not used for either.) Private memory: shared anonymous memory
    would take no huge pages where the system's ``shmem_enabled`` is ``never``."""
    small = getattr(_PINNED, "small_pages", False)
    try:
        region = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except (OSError, ValueError, OverflowError):
        raise MemoryError(f"could not map {nbytes / 2**30:.1f} GiB") from None
    try:
        region.madvise(mmap.MADV_NOHUGEPAGE if small else mmap.MADV_HUGEPAGE)
    except (AttributeError, OSError, ValueError):
        pass
    return np.frombuffer(region, np.uint8)


@contextmanager
def reuse(name: str, array: np.ndarray):
    """Within the block, :func:`empty` for ``name`` with ``array``'s shape and dtype returns
    ``array`` itself, contents kept, in the calling thread only: a caller that fills one array
    in several calls (lazy T, :mod:`methods.casting.lazy`)."""
    arrays = _PINNED.__dict__.setdefault("arrays", {})
    previous = arrays.get(name)
    arrays[name] = array
    try:
        yield array
    finally:
        if previous is None:
            arrays.pop(name, None)
        else:
            arrays[name] = previous


@contextmanager
def frame():
    """Within the block (in the calling thread), :func:`memo` keeps what it makes: one frame
    that resamples S in several passes (lazy T) reads what it derives from S once. S must not
    change within the block. A block inside another shares the outer one's memo."""
    if getattr(_PINNED, "memo", None) is not None:
        yield
        return
    _PINNED.memo = {}
    try:
        yield
    finally:
        _PINNED.memo = None


def memo(name: str, source: np.ndarray, make):
    """``make()``, kept for ``name`` and the array ``source`` within a :func:`frame` block
    (made anew outside one)."""
    cache = getattr(_PINNED, "memo", None)
    if cache is None:
        return make()
    key = (name, id(source), source.shape, source.dtype.str)
    if key not in cache:
        cache[key] = (source, make())       # holding source keeps its id unique
    return cache[key][1]


@contextmanager
def small_pages(on: bool = True):
    """Within the block (in the calling thread), new kept buffers use 4 KiB pages: for a
    caller that writes only a small part of each row of one (lazy T)."""
    before = getattr(_PINNED, "small_pages", False)
    _PINNED.small_pages = bool(on)
    try:
        yield
    finally:
        _PINNED.small_pages = before


def release() -> None:
    """Forget every kept buffer."""
    with _LOCK:
        _KEPT.clear()


def kept_bytes() -> int:
    """Bytes held by kept buffers."""
    with _LOCK:
        return sum(b.nbytes for b in _KEPT.values())
