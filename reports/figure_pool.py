"""The report's charts on two cores: a helper process draws some while the caller draws others.

Matplotlib draws on one core and is not thread-safe, and the report's charts take seconds
(the speed / accuracy small multiples most: a layout pass, the label placement's draw and the
SVG's two). :class:`FigurePool` runs chart functions (module-level functions of
:mod:`reports.figures` or :mod:`reports.history` that take plain data and a path and write
one SVG) in one helper
process, forked from the caller (so it starts at once, with matplotlib loaded, and sees the
same styles: :func:`reports.figures.prime_styles` before the first submit), while the caller
draws the rest. The charts are deterministic SVGs (fixed hash salt, no date), so a file is the
same bytes whichever process wrote it. Where the machine has one CPU, or processes cannot be
forked, the functions run in the caller when submitted (the same files).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os


class _Done:
    """A finished call's result with the interface of a future."""

    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)


class FigurePool:
    """``submit(fn, *args, **kwargs)`` returns an object whose ``result()`` is ``fn``'s return
    value (raising what ``fn`` raised); ``close()`` (or the ``with`` block's end) waits for the
    helper and stops it."""

    def __init__(self, helper: bool | None = None):
        if helper is None:
            helper = _cpus() > 1 and "fork" in mp.get_all_start_methods()
        self._pool = cf.ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) \
            if helper else None

    def submit(self, fn, *args, **kwargs):
        if self._pool is None:
            return _Done(fn(*args, **kwargs))
        return self._pool.submit(fn, *args, **kwargs)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
