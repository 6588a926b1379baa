"""Interval bounds for empty-space skipping (LaMar, Hamann & Joy 1999, Sections 3 and 5).

Each T cell carries an interval [lo, hi] containing every value its interpolant takes; each
*column of cells* (all cells an axis-aligned ray crosses, Section 5 footnote) carries the union
of its cells' intervals. A ray skips a column, and a cell, whose interval excludes the isovalue.

Intervals are stored float32 and widened outward by ``MARGIN`` (relative), which exceeds float32
rounding, so a stored interval always contains the exact one: skipping never changes an image.

Arrays here are ray-major: T is (j, i, k) and cells are (j, i, k) with k along the ray. Two exact
economies, neither of which changes any interval:

* *background runs*: a cell whose whole stencil holds the background value (T far outside the
  rotated S) cannot hold a crossing; :func:`active_ranges` finds, per row of cells, the range
  of k outside which that holds, and only that range is bounded and walked;
* *first candidate*: for a given isovalue, :func:`prefix_bounds` finds per column the index of
  the first cell whose interval holds it (-1 if none: the column interval excludes it), so a
  ray starts its walk there, and bounds each column only up to one chunk past it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows

MARGIN = 1e-6


@nb.njit(cache=True)
def widen(lo, hi):
    """Widen [lo, hi] outward by MARGIN of its magnitude (plus the smallest normal float32)."""
    m = MARGIN * max(abs(lo), abs(hi)) + 1.2e-38
    return lo - m, hi + m


@nb.njit(cache=True, nogil=True)
def _row_extents(j0, j1, t, bg, first, last):
    nj, ni, nk = t.shape
    for j in range(j0, j1):
        for i in range(ni):
            row = t[j, i]
            f = nk
            for k in range(nk):
                if row[k] != bg:
                    f = k
                    break
            g = -1
            for k in range(nk - 1, f - 1, -1):
                if row[k] != bg:
                    g = k
                    break
            first[j, i] = f
            last[j, i] = g


@nb.njit(cache=True, nogil=True)
def _cell_ranges(j0, j1, first, last, lo_off, n_taps, nk, start, stop):
    nj, ni = first.shape
    for j in range(j0, j1):
        for i in range(ni - 1):
            f = nk
            g = -1
            for a in range(n_taps):
                jj = min(max(j + lo_off + a, 0), nj - 1)
                for b in range(n_taps):
                    ii = min(max(i + lo_off + b, 0), ni - 1)
                    f = min(f, first[jj, ii])
                    g = max(g, last[jj, ii])
            if g < f:
                start[j, i] = 0
                stop[j, i] = 0
            else:
                start[j, i] = max(f - lo_off - n_taps + 1, 0)
                stop[j, i] = min(g - lo_off + 1, nk - 1)


def active_ranges(t: np.ndarray, background: float, lo_off: int, n_taps: int):
    """Per row (j, i) of cells, the k range [start, stop) of cells whose stencil (offsets
    ``lo_off .. lo_off + n_taps - 1`` on each axis) holds any value other than ``background``.

    Outside that range every stencil value equals ``background``, so the interval is exactly
    [background, background]. ``t`` is ray-major (j, i, k).
    """
    nj, ni, nk = t.shape
    first = np.empty((nj, ni), np.int64)
    last = np.empty((nj, ni), np.int64)
    run_rows(_row_extents, nj, t, t.dtype.type(background), first, last)
    start = np.empty((nj - 1, ni - 1), np.int64)
    stop = np.empty((nj - 1, ni - 1), np.int64)
    run_rows(_cell_ranges, nj - 1, first, last, lo_off, n_taps, nk, start, stop)
    return start, stop


def run_bounds(kernel, t: np.ndarray, start=None, stop=None, lo=None, hi=None, base=None):
    """Run a tracer's interval kernel ``kernel(a0, a1, t, start, stop, base, lo, hi)`` over the
    rows of cells of ``t``: cells ``[start, stop)`` along the last axis (default all), into
    ``lo`` and ``hi`` (float32, allocated full-size if None); returns ``(lo, hi)``.

    Cell c of row (a, b) is stored at ``[a, b, c - base[a, b]]`` (default base 0: the arrays
    have t's cell shape); :func:`prefix_bounds` stores a row from its first cell on.
    """
    shape = tuple(n - 1 for n in t.shape)
    if lo is None:
        lo = np.empty(shape, np.float32)
        hi = np.empty(shape, np.float32)
    if start is None:
        start, stop = full_ranges(shape)
    if base is None:
        base = np.zeros(shape[:2], np.int64)
    run_rows(kernel, t.shape[0] - 1, t, start, stop, base, lo, hi)
    return lo, hi


def full_ranges(shape) -> tuple[np.ndarray, np.ndarray]:
    """Ranges [0, n) along the last axis for every row of an array of ``shape``."""
    return (np.zeros(shape[:2], np.int64), np.full(shape[:2], shape[2], np.int64))


PREFIX_CHUNK = 24
PREFIX_TAIL = 24
#: cells of interval storage per row of cells (:func:`prefix_bounds`)
PREFIX_CAPACITY = 2 * PREFIX_CHUNK + PREFIX_TAIL


@nb.njit(cache=True, nogil=True)
def _prefix_start(j0, j1, cstart, cstop, walked, span, first, state, base, s, e, stop, live):
    # the first window of each walked row (the others: the empty range [0, 0), finished)
    # (a row's flag is written once: its neighbours' are other threads', on one cache line)
    for j in range(j0, j1):
        row_live = False
        for i in range(cstart.shape[1]):
            a = cstart[j, i] if walked[j, i] else 0
            b = cstop[j, i] if walked[j, i] else 0
            first[j, i] = -1
            base[j, i] = a
            s[j, i] = a
            e[j, i] = min(a + span, b)
            state[j, i] = 2 if e[j, i] <= a else 0
            stop[j, i] = a if state[j, i] == 2 else e[j, i]
            row_live |= state[j, i] != 2
        live[j] = row_live


@nb.njit(cache=True, nogil=True, inline="always")
def _advance_cell_row(j, i, cell_lo, cell_hi, iso, base, s, e, cstop, first, state, chunk,
                      tail, cap):
    if state[j, i] == 0:
        lo = cell_lo[j, i]
        hi = cell_hi[j, i]
        for k in range(s[j, i], e[j, i]):
            if lo[k - base[j, i]] <= iso and iso <= hi[k - base[j, i]]:
                first[j, i] = k
                # intervals up to the end of k's chunk (counted from the window's start) and
                # the tail after it
                need = s[j, i] + chunk * ((k - s[j, i]) // chunk + 1) + tail
                need = min(need, cstop[j, i], base[j, i] + cap)
                state[j, i] = 2 if e[j, i] >= need else 1
                if state[j, i] == 1:
                    s[j, i] = e[j, i]
                    e[j, i] = need
                return
    else:
        state[j, i] = 2                 # the tail is done
        return
    if e[j, i] >= cstop[j, i]:
        state[j, i] = 2
        return
    s[j, i] = e[j, i]
    e[j, i] = min(e[j, i] + chunk, cstop[j, i])
    if e[j, i] - base[j, i] > cap:
        base[j, i] = s[j, i]


@nb.njit(cache=True, nogil=True)
def _advance(j0, j1, cell_lo, cell_hi, iso, base, s, e, cstop, first, state, chunk, tail,
             stop, live):
    # After the cells [s, e) of each row got their intervals (cell k stored at k - base): look
    # for the row's first candidate there, and set the next window: ``chunk`` cells while
    # searching (sliding ``base`` up to the window when the storage would overflow: every
    # earlier cell excludes iso and is never read), the rest of the tail once found, within
    # the storage. state 0: searching; 1: found, the tail to go; 2: finished (e is then the
    # end of the computed prefix). Then the next pass's stop (a finished row's range is
    # empty: its stop was set to s when it finished) and whether the row goes on.
    cap = cell_lo.shape[2]
    for j in range(j0, j1):
        row_live = False
        for i in range(s.shape[1]):
            if state[j, i] == 2:
                continue
            _advance_cell_row(j, i, cell_lo, cell_hi, iso, base, s, e, cstop, first, state,
                              chunk, tail, cap)
            stop[j, i] = s[j, i] if state[j, i] == 2 else e[j, i]
            row_live |= state[j, i] != 2
        live[j] = row_live


def prefix_bounds(cell_bounds, t: np.ndarray, cstart: np.ndarray, cstop: np.ndarray,
                  cell_lo: np.ndarray, cell_hi: np.ndarray, iso: float,
                  chunk: int = PREFIX_CHUNK, tail: int = PREFIX_TAIL,
                  walked: np.ndarray | None = None):
    """Intervals only as far as rays need them: per row of cells, front to back in chunks of
    ``chunk`` cells, then ``tail`` cells past the chunk that holds the row's first candidate
    (or to ``cstop``). (A ray usually hits in its first candidate; the tail lets it skip on if
    not.) The first window is the first chunk and its tail, so most rows take one pass.

    The storage holds ``cell_lo.shape[2]`` cells per row (>= ``chunk``), a window that slides
    along the row while its first candidate is searched: cell k of row (j, i) is stored at
    ``cell_lo[j, i, k - base[j, i]]``, and the cells before ``base`` (all excluding iso) are
    not kept. So the storage is a few dozen cells per row whatever T's depth (fresh memory is
    costly to touch). Cells past the computed prefix ``done`` (exclusive) have no interval,
    and the caster tests them without skipping, so images are unchanged.
    ``cell_bounds(t, start, stop, lo, hi, base)`` is the tracer's. ``walked`` (per row, true
    for a row to bound; default all): another row takes the empty range ``[0, 0)``. Returns
    ``(first, done, base)``, per row: the first candidate (-1: none in [cstart, cstop)), the
    end of the computed prefix and the storage's first cell.
    """
    cap = cell_lo.shape[2]
    chunk = min(chunk, cap)
    shape = cstart.shape
    first, state, base, s, e, stop = (np.empty(shape, np.int64) for _ in range(6))
    live = np.empty(shape[0], np.bool_)
    if walked is None:
        walked = np.ones(shape, np.bool_)
    # the first window holds the first chunk and its tail: one pass for most rows
    run_rows(_prefix_start, shape[0], cstart, cstop, walked, min(chunk + tail, cap), first,
             state, base, s, e, stop, live)
    step = chunk
    while live.any():
        cell_bounds(t, s, stop, cell_lo, cell_hi, base)
        run_rows(_advance, shape[0], cell_lo, cell_hi, float(iso), base, s, e, cstop, first,
                 state, step, tail, stop, live)
        # a row still searching after this pass crosses empty space: its next chunks double,
        # within the storage, so that a long search takes few passes over the rows
        step = min(2 * step, cap)
    return first, e, base
