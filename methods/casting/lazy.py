"""Lazy T: resample only the cells a ray reaches up to its first hit.

The sparse plan (:mod:`methods.casting.sparse`) bounds, per ray-major row of T cells (a
*column*), the k range ``[cell_start, cell_stop)`` of the cells that can hold the surface
anywhere along the ray. A ray stops at its first hit, usually a few cells past
``cell_start``, so most of that range is never read (LaMar, Hamann & Joy 1999, Section 5: the
nearest hit ends the ray). Lazy T computes T front to back in *windows* of cells per column:

1. each column that some pixel's ray runs through gets the window ``[start, end)``,
   ``end = min(start + initial, cell_stop)``, or, where its rays likely end at a cap (S above
   the isovalue where they enter S's box), only as far as their entry cells; ``start`` is
   ``cell_start``, or just before the column's rays enter S's box where that is later
   (:func:`first_windows`); the columns no pixel reads get none, nor those whose every ray
   ends at a cap that S's intervals prove (:mod:`methods.casting.caps`: the caster records
   those caps without T);
2. the T vertices the windows' stencils read are resampled: per row of vertices the union of
   its stencil neighbours' windows, ``[vert_start, vert_end)`` (:func:`sparse._vertex_ranges`).
   The start is fixed after the first pass and the end only grows, so each row's computed range
   stays contiguous and only the new part ``[done, vert_end)`` is resampled;
3. the rays are cast with the cell ranges restricted to the windows (the caster's kernel
   unchanged). A hit in the window is the ray's hit in the whole plan range: the caster walks
   the same cells in the same order, with the same T values, up to the window's end, and the
   first root there is the first root of the ray. Caps (the solid closed at S's faces) are found
   as soon as the window holds the ray's entry cell;
4. the columns that hold a pixel without a hit whose window ends before ``cell_stop`` grow
   their window :data:`GROWTH` times (a cap's short window as if it had been a first
   window), and steps 2-4 repeat for them alone (the other columns get an empty range).
   A ray without a hit walked every cell of its window (the walk ends only at a hit, the
   window's end or S's box), so the next pass *resumes* it: its column's cells
   ``[end_before, end)`` only, its counters added to the earlier passes'. Its cap, if any,
   lies at its entry cell, which the pass whose window first held it tested (the caster tests
   a cap only inside the range). Only the pixels still without a hit take the pass's result
   (another pixel of the same column keeps its hit).

The plan defers its stops (:class:`methods.casting.sparse.SparsePlan`, ``defer_stops``):
finding a column's stop is a scan from the far end of its cells, most of a plan's cost, and a
stop matters only to a column that grows. So a first window ends at ``initial`` cells or at
an upper bound of the stop, and :meth:`Windows.grow` first settles the exact stops of the
columns it may grow (Marschner-Lobb 256^3 at 1024^2: 8 k of 336 k columns trilinear, 51 k of
382 k catmull-rom). Cells between a stop and its bound cannot hold the surface (the plan
proved it), so a first window that reaches into them finds the same hits.

So the image is the dense one bit for bit (tested: :mod:`tests.methods.test_lazy`), every
cell a ray walks is walked and bounded once, and T holds only the vertices some ray's walk
reads, plus at most GROWTH - 1 times as many again from the last growth.

*Bands.* A page holds 1024 float32 along one row of T, so a row with any vertex costs at
least a page, and the pages touched grow with T (1.7 GB for Marschner-Lobb 256^3 at 1024^2).
So the steps above run band by band: T's cell rows along j are cut into bands whose vertex
rows (the cells' and their stencils') fit :data:`methods.tgrid.BAND_BYTES` (:func:`bands`; but a
band has at least :data:`methods.tgrid.MIN_BAND_ROWS` cell rows), and
every band's rows go into the same buffer (:func:`methods.workspace.empty`, kept from frame to
frame): a band casts the image rows whose rays lie in its cells, then the next band overwrites
it, recomputing the few vertex rows two bands share. A resampler computes a band's values
from T's own row indices (:attr:`methods.registry.ResamplerSpec.bands`), and the caster reads
the band with T's rows offset by the band's first (its ``jb``), so the values, and the image,
are the same whatever the bands (tested). A band's cell intervals are computed on its rows
(their stencils lie inside it). So the memory of a frame is a band of T, not T.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from isobench.methods import tgrid
from isobench.methods.casting.box import box_interval
from isobench.methods.casting.sparse import SparsePlan, _vertex_range_row, stencil_cells
from isobench.methods.hits import HitBuffer, counters
from isobench.methods.parallel import run_rows
from isobench.methods.resamplers.shared import cell_and_fraction

#: cells in a column's first window
INITIAL_WINDOW = 32
#: how many times longer a column's next window is: a pass has costs over all the band's
#: columns whatever it casts, and the vertices of longer windows add little (Marschner-Lobb
#: 256^3 at 1024^2, catmull-rom/tricubic: 17.8 M vertices in 9 passes doubling, 18.3 M in 5
#: growing 8 times, 0.87 -> 0.72 s a frame, before bands; with bands, first windows of 8-32
#: cells growing 4-16 times all take 8.0-8.5 M vertices and the same time within the spread)
GROWTH = 8


def pixel_columns(index: np.ndarray, n_vertices: int) -> np.ndarray:
    """The cell index along one of T's image axes of each pixel's ray at fractional T
    coordinate ``index`` (as the caster computes it: ``min(floor(x), n - 2)``), -1 where the ray
    lies outside T (``n_vertices`` vertices on that axis)."""
    index = np.asarray(index, np.float64)
    inside = (index >= 0.0) & (index <= n_vertices - 1.0)
    cell = np.minimum(np.floor(np.where(inside, index, 0.0)), n_vertices - 2).astype(np.int64)
    return np.where(inside, cell, -1)


def seen_columns(grid) -> np.ndarray:
    """Per column of T's cells (``(nj - 1, ni - 1)``), whether some pixel's ray runs through
    it (:func:`pixel_columns`)."""
    nk, nj, ni = grid.shape
    jrow, icol = grid.pixel_t_coords()
    pj, pi = pixel_columns(jrow, nj), pixel_columns(icol, ni)
    rows = np.zeros(nj - 1, np.bool_)
    cols = np.zeros(ni - 1, np.bool_)
    rows[pj[pj >= 0]] = True
    cols[pi[pi >= 0]] = True
    return rows[:, None] & cols[None, :]         # every pixel row's cells with every column's


class Windows:
    """Per column of T cells the window ``[start, end)`` of cells computed so far, of which the
    rays have walked ``[start, walked)`` (module doc, step 4), and per row of T vertices the
    range ``[vert_start, done)`` of vertices resampled so far; ``vertices``: their count;
    ``cast_start``, ``cast_stop``: the cells the next pass casts per column (``[walked, end)``
    of the windows that grew, all windows at first; an empty range elsewhere); ``cast_rows``:
    per row of columns, whether the next pass may cast any of its columns (False: none)."""

    def __init__(self, plan: SparsePlan, lo_off: int, n_taps: int, nk: int,
                 seen: np.ndarray, initial: int = INITIAL_WINDOW, growth: int = GROWTH,
                 first: tuple[np.ndarray, np.ndarray] | None = None):
        # first: each column's first window (first_windows); default [cell_start, + initial)
        self.start = plan.cell_start if first is None else first[0]
        # the plan's stops, exact where settled (SparsePlan.settle_stops: grow settles those
        # of the columns it may grow; a bound of a stop only lengthens a first window)
        self.plan = plan
        self.stop = plan.stops
        self.lo_off, self.n_taps, self.nk = int(lo_off), int(n_taps), int(nk)
        live = seen & (self.stop > self.start)
        self.initial = int(initial)
        end = (np.minimum(self.start + self.initial, self.stop) if first is None
               else first[1])
        self.end = np.where(live, end, self.start)
        self.walked = self.start.copy()
        self.cast_start, self.cast_stop = self.start.copy(), self.end.copy()
        self.cast_rows = np.ones(self.start.shape[0], np.bool_)
        self.growth = max(int(growth), 2)
        nj, ni = self.start.shape[0] + 1, self.start.shape[1] + 1
        self.done = np.empty((nj, ni), np.int64)
        self.passes = 0
        #: the vertices handed out so far (:meth:`new_vertices`)
        self.vertices = 0

    def new_vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """The ranges ``[from, to)`` per vertex row not yet resampled (the windows' stencils'
        less ``[vert_start, done)``, module doc, step 2); marks them resampled."""
        vfrom, vto = np.empty_like(self.done), np.empty_like(self.done)
        counts = np.empty(self.done.shape[0], np.int64)
        run_rows(_new_vertices, self.done.shape[0], self.start, self.end, self.lo_off,
                 self.n_taps, self.nk, self.passes == 0, self.cast_rows, self.done, vfrom, vto,
                 counts)
        self.vertices += int(counts.sum())
        return vfrom, vto

    def grow(self, columns: np.ndarray) -> bool:
        """Grow the windows of ``columns`` (bool, cell-column shape) that end before
        ``stop`` (the next pass casts their new cells, :attr:`cast_start`); whether any grew."""
        self.plan.settle_stops(columns & (self.end < self.stop))
        grew = self.cast_rows
        run_rows(_grow, self.start.shape[0], columns, self.start, self.stop, self.end,
                 self.walked, self.growth, self.initial, self.cast_start, self.cast_stop, grew)
        return bool(grew.any())

    @property
    def cells(self) -> int:
        """Cells in the windows."""
        return int((self.end - self.start).sum())


@nb.njit(cache=True, nogil=True)
def _new_vertices(j0, j1, start, end, lo_off, n_taps, nk, first, grew, done, vfrom, vto,
                  counts):
    # per vertex row the stencils' range [vs, ve) of the windows (sparse._vertex_ranges), and
    # its part not yet resampled; a row's start is fixed after the first pass (module doc,
    # step 2). After the first pass, a vertex row none of whose stencil cell rows grew
    # (``grew``, per row of cells) keeps its range: nothing new, the empty range [0, 0)
    ncj = start.shape[0]
    s_col = np.empty(start.shape[1], np.int64)
    e_col = np.empty(start.shape[1], np.int64)
    for j in range(j0, j1):
        if not first:
            changed = False
            cj0, cj1 = stencil_cells(j, lo_off, n_taps, ncj)
            for cj in range(cj0, cj1):
                changed |= grew[cj]
            if not changed:
                vfrom[j] = 0
                vto[j] = 0
                counts[j] = 0
                continue
        _vertex_range_row(j, start, end, lo_off, n_taps, nk, vfrom[j], vto[j], s_col, e_col)
        n = 0
        for i in range(vfrom.shape[1]):
            vs, ve = vfrom[j, i], vto[j, i]
            if first:
                done[j, i] = vs
            lo = min(done[j, i], ve)
            lo = max(lo, vs) if ve > vs else ve
            done[j, i] = max(done[j, i], ve)
            vfrom[j, i] = lo
            n += ve - lo
        counts[j] = n


@nb.njit(cache=True, nogil=True)
def _grow(j0, j1, columns, start, stop, end, walked, growth, initial, cast_start, cast_stop,
          grew):
    # a window shorter than the first (a cap's, first_windows) grows as the first; the
    # row's flag is written once (its neighbours' are other threads', on the same cache line)
    for j in range(j0, j1):
        any_grew = False
        for i in range(start.shape[1]):
            if columns[j, i] and end[j, i] < stop[j, i]:
                walked[j, i] = end[j, i]
                length = growth * max(end[j, i] - start[j, i], initial)
                end[j, i] = min(start[j, i] + length, stop[j, i])
                cast_start[j, i] = walked[j, i]
                cast_stop[j, i] = end[j, i]
                any_grew = True
            else:
                cast_start[j, i] = start[j, i]
                cast_stop[j, i] = start[j, i]
        grew[j] = any_grew


@nb.njit(cache=True, nogil=True)
def _todo(r0, r1, cast_start, cast_stop, cast_rows, pj, pi, hit, resume, todo, rows):
    # the pixels this pass casts: inside T, in a column cast this pass, without a hit yet;
    # the row's flag is written once (as _grow's)
    for r in range(r0, r1):
        j = pj[r]
        if j < 0 or not cast_rows[j]:
            todo[r] = False
            rows[r] = False
            continue
        any_t = False
        for c in range(pi.shape[0]):
            i = pi[c]
            t = (i >= 0 and cast_stop[j, i] > cast_start[j, i]
                 and not (resume and hit[r, c]))
            todo[r, c] = t
            any_t |= t
        rows[r] = any_t


@nb.njit(cache=True, nogil=True)
def _merge(todo, at_r, at_c, pj, pi, resume, mask, depth, normal, tested, skipped, n_mask,
           n_depth, n_normal, n_tested, n_skipped, pending):
    # the pass cast the pixels (at_r[a], at_c[b]) into its buffers' (a, b): those of them to
    # do take the pass's hit, their counters add the pass's (module doc, step 4); the columns
    # of those still without a hit are pending
    for a in range(at_r.shape[0]):
        r = at_r[a]
        for b in range(at_c.shape[0]):
            c = at_c[b]
            if not todo[r, c]:
                continue
            if resume:
                mask[r, c] = n_mask[a, b]
                depth[r, c] = n_depth[a, b]
                for q in range(3):
                    normal[r, c, q] = n_normal[a, b, q]
                tested[r, c] += n_tested[a, b]
                skipped[r, c] += n_skipped[a, b]
            if not n_mask[a, b]:
                pending[pj[r], pi[c]] = True


@nb.njit(cache=True, inline="always")
def _trilinear(values, z, y, x):
    # S's trilinear value at (z, y, x), clamped to S's box (methods.resamplers.shared)
    nz, ny, nx = values.shape
    z0, fz = cell_and_fraction(z, nz)
    y0, fy = cell_and_fraction(y, ny)
    x0, fx = cell_and_fraction(x, nx)
    out = 0.0
    for dz in range(2):
        for dy in range(2):
            for dx in range(2):
                w = ((fz if dz else 1.0 - fz) * (fy if dy else 1.0 - fy)
                     * (fx if dx else 1.0 - fx))
                out += w * values[z0 + dz, y0 + dy, x0 + dx]
    return out


@nb.njit(cache=True, nogil=True)
def _first_windows(j0, j1, a, s_shape, values, iso, cstart, cstop, initial, jb, reach, caps,
                   sure, start, end):
    for j in range(j0, j1):
        for i in range(cstart.shape[1]):
            s = cstart[j, i]
            e = min(s + initial, cstop[j, i])
            if sure.shape[0] > 0 and sure[j, i]:
                e = s                           # every ray's cap is sure: no window
            start[j, i] = s
            end[j, i] = e
            if e <= s:
                continue
            jc = j + jb + 0.5
            ic = i + 0.5
            k_in, k_out, _ = box_interval(a, s_shape, jc, ic)
            if k_out < k_in:
                continue
            k_in = max(k_in, 0.0)
            # in float: reach may be huge
            first = np.floor(k_in - reach - 1e-9) - 1.0
            if first > s:
                s = int(min(first, cstop[j, i]))
                e = min(s + initial, cstop[j, i])
                start[j, i] = s
                end[j, i] = e
            if not caps or e <= s:
                continue
            z = a[0, 0] * k_in + a[0, 1] * jc + a[0, 2] * ic + a[0, 3]
            y = a[1, 0] * k_in + a[1, 1] * jc + a[1, 2] * ic + a[1, 3]
            x = a[2, 0] * k_in + a[2, 1] * jc + a[2, 2] * ic + a[2, 3]
            last = np.floor(k_in + reach) + 2.0
            if _trilinear(values, z, y, x) > iso and last < e:
                end[j, i] = max(int(last), s + 1)


def first_windows(plan: SparsePlan, a: np.ndarray, values: np.ndarray, iso: float,
                  initial: int = INITIAL_WINDOW, jb: int = 0, caps: bool = True,
                  sure: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``plan`` (T's cell rows from ``jb`` on) its first window
    ``[start, end)``:

    * ``start``: the plan's ``cell_start``, or, where the column's centre ray meets S's box,
      the larger of that and one cell before the first cell where any of the column's rays
      can enter the box (no ray of the column walks a cell before its entry cell, so none
      reads the cells, or the T vertices, in front);
    * ``end``: ``start + initial``; or, with ``caps`` and where S's trilinear value at the
      centre ray's entry exceeds ``iso`` (the rays likely end at a cap there, the solid
      closed by S's box), just past the last cell where the column's rays can enter (one
      cell more for rounding), at least one cell; within ``cell_stop``.

    The rays' entry k is the largest of three linear functions of (j, i), one per S axis with
    slopes ``-a[d, 1:3] / a[d, 0]``, so over the column's cell (half a cell from its centre)
    it differs from the centre's by at most ``reach``, the largest of
    ``(|a[d, 1]| + |a[d, 2]|) / (2 |a[d, 0]|)``. The cap is a guess: a column whose rays find
    no cap grows as from a first window (:meth:`Windows.grow`), so the image does not depend
    on it; it spares resampling ``initial`` cells for rays that need their entry cell only.
    ``sure`` (bool per column, or None): the columns whose every ray has a sure cap
    (:func:`methods.casting.caps.sure_columns`: the caster records those without T), which get
    the empty window ``[cell_start, cell_start)``."""
    a = np.ascontiguousarray(a, np.float64)
    with np.errstate(over="ignore"):        # a k step of ~1e-300 along an axis: reach inf
        reach = max((abs(a[d, 1]) + abs(a[d, 2])) / (2.0 * abs(a[d, 0]))
                    for d in range(3) if a[d, 0] != 0.0) if np.any(a[:, 0] != 0.0) else 0.0
    start, end = np.empty_like(plan.cell_start), np.empty_like(plan.cell_start)
    values = np.ascontiguousarray(values)
    run_rows(_first_windows, start.shape[0], a, np.asarray(values.shape, np.float64), values,
             float(iso), plan.cell_start, plan.stops, int(initial), int(jb), float(reach),
             bool(caps), np.zeros((0, 0), np.bool_) if sure is None else sure, start, end)
    return start, end


#: the per-pixel arrays of a hit buffer
HIT_FIELDS = ("mask", "depth", "normal", "cells_tested", "cells_skipped")


@nb.njit(cache=True, nogil=True)
def _copy_rows_of(r0, r1, mask, depth, normal, tested, skipped, to_mask, to_depth, to_normal,
                  to_tested, to_skipped):
    for r in range(r0, r1):
        to_mask[r] = mask[r]
        to_depth[r] = depth[r]
        to_normal[r] = normal[r]
        to_tested[r] = tested[r]
        to_skipped[r] = skipped[r]


def copy_hits(into: HitBuffer, at, new: HitBuffer, take=slice(None)) -> None:
    """``into[at] = new[take]`` for every per-pixel array (:data:`HIT_FIELDS`): ``at`` and
    ``take`` index the image (a bool mask of pixels, or a slice of rows). Whole buffers into
    a slice of rows, C-ordered (a band's hits into the image's) are copied in parallel over
    the rows."""
    if isinstance(at, slice) and take == slice(None):
        # views, not copies: a slice of rows and the whole of the new buffer
        dst = [getattr(into, name)[at] for name in HIT_FIELDS]
        src = [getattr(new, name) for name in HIT_FIELDS]
        if all(d.shape == s.shape and d.dtype == s.dtype and d.flags.c_contiguous
               and s.flags.c_contiguous for d, s in zip(dst, src)):
            run_rows(_copy_rows_of, len(src[0]), *src, *dst)
            return
    for name in HIT_FIELDS:
        getattr(into, name)[at] = getattr(new, name)[take]


def bands(nj: int, row_bytes: int, lo_off: int, n_taps: int, budget: int | None = None,
          min_rows: int | None = None) -> list[tuple[int, int, int, int]]:
    """T in bands along j (module doc, "Bands"): ``(c0, c1, v0, v1)`` per band, its own cell
    rows ``c0 .. c1-1`` and the vertex rows ``v0 .. v1-1`` their stencils (offsets ``lo_off ..
    lo_off + n_taps - 1``) read, with ``(v1 - v0) row_bytes`` within ``budget`` (default
    :data:`methods.tgrid.BAND_BYTES`) where a band of ``min_rows`` cell rows (default
    :data:`methods.tgrid.MIN_BAND_ROWS`, at least 1) allows it. ``nj``: T's vertex rows;
    ``row_bytes``: the bytes of one (i, k) plane of T."""
    budget = tgrid.BAND_BYTES if budget is None else budget
    min_rows = tgrid.MIN_BAND_ROWS if min_rows is None else min_rows
    per_band = max(int(budget // max(int(row_bytes), 1)) - (n_taps - 1), int(min_rows), 1)
    out = []
    for c0 in range(0, nj - 1, per_band):
        c1 = min(c0 + per_band, nj - 1)
        out.append((c0, c1, max(c0 + lo_off, 0), min(c1 - 1 + lo_off + n_taps, nj)))
    return out


def band_rows(pj: np.ndarray, c0: int, c1: int) -> slice | None:
    """The image rows whose rays lie in T's cell rows ``c0 .. c1-1`` (``pj``: each image row's
    cell row, :func:`pixel_columns`; it grows with the row), or None."""
    inside = np.flatnonzero((pj >= c0) & (pj < c1))
    return None if inside.size == 0 else slice(int(inside[0]), int(inside[-1]) + 1)


def add_stats(totals: dict, stats: dict) -> None:
    """Add the numeric counters and seconds of ``stats`` to ``totals`` (others: the last)."""
    for key, value in stats.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            totals[key] = totals.get(key, 0) + value
        else:
            totals[key] = value


def final_stats(totals: dict, hits: HitBuffer, n_bands: int = 1) -> dict:
    """``totals`` with the image's counters taken from its hit buffer
    (:func:`methods.hits.counters`) and ``bands``."""
    return {**totals, **counters(hits.mask, hits.cells_tested, hits.cells_skipped),
            "bands": n_bands}


def trace_lazily(windows: Windows, pj: np.ndarray, pi: np.ndarray, resample, cast) -> HitBuffer:
    """Resample and cast window by window until every ray hit or reached its column's end
    (module doc). ``pj`` (H,), ``pi`` (W,): each pixel's cell column (:func:`pixel_columns`);
    ``resample(vfrom, vto)`` computes the T vertices ``[vfrom, vto)`` of each vertex row;
    ``cast(cstart, cstop, rays)`` casts the pixels of ``rays`` (image rows, columns: int
    indices; None: all) with those cell ranges and returns its hit buffer, of those pixels
    alone (``(len(rows), len(columns))``). Returns the merged hit
    buffer, with the counters of every pass summed in ``stats`` (``lazy_passes``,
    ``cells_windowed``, ``vertices_resampled``)."""
    pj, pi = np.ascontiguousarray(pj, np.int64), np.ascontiguousarray(pi, np.int64)
    todo = np.empty((len(pj), len(pi)), np.bool_)
    rows = np.empty(len(pj), np.bool_)
    hits = None
    totals: dict = {}
    while True:
        resample(*windows.new_vertices())
        windows.passes += 1
        resume = hits is not None
        run_rows(_todo, len(pj), windows.cast_start, windows.cast_stop, windows.cast_rows, pj,
                 pi, hits.mask if resume else todo, resume, todo, rows)
        # after the first pass only the image rows and columns with a pixel to resume, into
        # a buffer of theirs alone (a pass then costs what it casts)
        if resume:
            at_r = np.flatnonzero(rows)
            at_c = np.flatnonzero(todo[at_r].any(axis=0))
        else:
            at_r, at_c = np.arange(len(pj)), np.arange(len(pi))
        new = cast(windows.cast_start, windows.cast_stop, (at_r, at_c) if resume else None)
        add_stats(totals, new.stats)
        if hits is None:
            hits = new
        pending = np.zeros(windows.start.shape, np.bool_)
        _merge(todo, at_r, at_c, pj, pi, resume, hits.mask, hits.depth, hits.normal,
               hits.cells_tested, hits.cells_skipped, new.mask, new.depth, new.normal,
               new.cells_tested, new.cells_skipped, pending)
        if not windows.grow(pending):
            break
    totals.update(lazy_passes=windows.passes, cells_windowed=windows.cells,
                  vertices_resampled=windows.vertices)
    hits.stats = final_stats(totals, hits)
    return hits


@nb.njit(cache=True, nogil=True)
def _copy_rows(j0, j1, src, dst, vfrom, vto):
    for j in range(j0, j1):
        for i in range(src.shape[1]):
            for k in range(vfrom[j, i], vto[j, i]):
                dst[j, i, k] = src[j, i, k]


def copy_ranges(src: np.ndarray, dst: np.ndarray, vfrom: np.ndarray, vto: np.ndarray) -> None:
    """Copy the vertices ``[vfrom, vto)`` of each ray-major row of ``src`` into ``dst``."""
    run_rows(_copy_rows, src.shape[0], src, dst, vfrom, vto)
