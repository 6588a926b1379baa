"""Parallel work over rows: the paper's job queue of scanline indices.

LaMar, Hamann & Joy (1999), Section 6: "we use a job queue that consists of scan line indices.
A processor reads a scan line index from the job queue and casts rays for all the pixels in the
scan line." isobench's kernels are serial numba functions compiled with ``nogil=True`` that
take a row range ``[r0, r1)`` as their first two arguments; :func:`run_rows` cuts the rows
into small chunks and lets a pool of threads take them from a queue, so the load balances as
in the paper. (Serial kernels also compile several times faster than numba ``prange`` ones.)

The number of threads is ``$ISOBENCH_THREADS``, else ``$NUMBA_NUM_THREADS``, else the number of
CPUs; :func:`set_threads` changes it at run time (the benchmarks compare 1 and 2 threads).
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor

_POOL: ThreadPoolExecutor | None = None
_THREADS = int(os.environ.get("ISOBENCH_THREADS") or os.environ.get("NUMBA_NUM_THREADS")
               or os.cpu_count() or 1)
CHUNKS_PER_THREAD = 8


def threads() -> int:
    """The number of worker threads kernels run on."""
    return _THREADS


def set_threads(n: int) -> None:
    """Use ``n`` worker threads from now on."""
    global _THREADS, _POOL
    n = max(1, int(n))
    if n != _THREADS and _POOL is not None:
        _POOL.shutdown(wait=True)
        _POOL = None
    _THREADS = n


def _forget_pool() -> None:
    # a forked child has none of the pool's threads: it starts its own when it needs them
    global _POOL
    _POOL = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_THREADS, thread_name_prefix="isobench")
    return _POOL


def run_rows(kernel, n_rows: int, *args, chunk: int | None = None) -> None:
    """Run ``kernel(r0, r1, *args)`` over ``[0, n_rows)`` in chunks of ``chunk`` rows.

    The job queue is a shared counter of chunk indices: each of the threads (the calling
    thread among them) takes the next chunk until none is left, so there is one task per
    thread, not per chunk (a task costs tens of microseconds; a chunk a few).
    """
    if n_rows <= 0:
        return
    if chunk is None:
        chunk = max(1, -(-n_rows // (CHUNKS_PER_THREAD * _THREADS)))
    n_jobs = -(-n_rows // chunk)
    if _THREADS == 1 or n_jobs == 1:
        kernel(0, n_rows, *args)
        return
    jobs = itertools.count()            # next() on it is atomic under the GIL

    def worker():
        while True:
            j = next(jobs)
            if j >= n_jobs:
                return
            kernel(j * chunk, min((j + 1) * chunk, n_rows), *args)

    futures = [_pool().submit(worker) for _ in range(min(_THREADS, n_jobs) - 1)]
    try:
        worker()
    finally:
        for f in futures:
            f.result()
