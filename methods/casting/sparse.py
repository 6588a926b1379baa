"""Model only what a scene requires: resample only the parts of T that can hold the surface.

The paper computes every vertex of T and then skips empty cells (Sections 5-6). isobench can
decide *before* resampling which T cells can hold the isosurface, from intervals of S itself,
and then resample, bound and trace only those (cost grows with the surface, not the volume).

Exactness. Let a resampler's value at a point of S cell c lie within c's interval
[lo_c, hi_c], the resampler's declared *S-side bound*
(:attr:`methods.registry.ResamplerSpec.s_bound`; for Catmull-Rom the hull of c's 64
Bernstein-Bezier coefficients, in float32 with its rounding bound,
:mod:`methods.resamplers.catmull_rom_bound`, for trilinear c's 8 vertex values, for Hardy's
multiquadric ``c [s_lo, s_hi] +- r Lambda`` of c's 64 stencil values,
:mod:`methods.resamplers.hardy_bound`).
A T cell's tracer stencil (offsets ``LO .. LO + N_TAPS - 1``)
spans at most ``h sqrt(3) / factor`` world units, h = (N_TAPS-1)/2, from the cell's centre,
hence only S cells within Chebyshev distance r = ceil(that) of the S cell holding the centre
(S index units never exceed world units; a point on S's upper face, which the resamplers clamp
into the last cell, lies in the padding cell past it, whose interval holds that cell's).
Over those, the union U of the
intervals (with T's background for S cells outside S) holds all 64 (or 8) T values, so the T
cell's interpolant lies within ``[mid(U) - W half(U), mid(U) + W half(U)]``, W the sum of the
absolute Bernstein weights of the tracer, its declared overshoot factor
(:attr:`methods.registry.TracerSpec.overshoot`: (4/3)^3 for tricubic, 1 for trilinear). A T cell
whose range excludes the isovalue cannot hold a root, with or without skipping, so leaving it out
changes no image (tested against dense resampling). S cells outside S (the padding) take the
union of the nearest edge cell's interval and the background, as T there holds the clamped
extension or the background; and cells within r of S's faces whose range reaches above the
isovalue stay, since the caster closes the solid there with a cap.

The plan gives, per ray-major row of T cells, the k range [start, stop) of cells that may hold
the surface (one interval per row: the first to the last such cell), and per row of T vertices
the k range the stencils of those cells read. T, the intervals and the caster touch nothing
else; T's other entries are left unwritten (``np.empty``: the memory is never touched).

No guessing: a resampler without an S-side bound, or a tracer without an overshoot factor,
gets no plan (:func:`why_dense` says why, once per pair, as a :class:`PluginWarning`). Lazy T
(:mod:`methods.casting.lazy`) then uses the *box plan* (:func:`box_plan`, where the resampler
declares ``bands``, :func:`box_applies`): every S cell of the
padded grid counts as active, so the plan is the T cells that can meet S's box, and lazy T
computes them front to back only as far as the rays reach. That needs no bound: it skips no
empty space in front of a ray's first hit, only what lies behind it and outside the box.
"""

from __future__ import annotations

import importlib
import inspect
import math
import warnings
from dataclasses import dataclass

import numba as nb
import numpy as np

from isobench.methods.casting.caps import FaceShells, face_shells
from isobench.methods.parallel import run_rows, threads
from isobench.methods.per_volume import PerVolume
from isobench.methods.registry import PluginWarning, ResamplerSpec, TracerSpec, resolve

_WARNED: set = set()


@dataclass
class SparsePlan:
    """Per-row ranges of the T cells and vertices to model (see module docstring). The vertex
    ranges are made from the cell ranges when first read (lazy T makes its own, from its
    windows, and reads only the cells').

    A plan for lazy T may *defer its stops* (:func:`plan`, ``defer_stops``): ``stops`` then
    holds, per column not yet *settled*, an upper bound of its stop (the end of the cells
    whose centre may lie on the padded grid), and :meth:`settle_stops` finds the exact ones
    of the columns asked for (the backward scan of :func:`_cell_ranges`, most of a plan's
    cost, which lazy T needs only for the columns whose rays do not hit in their first
    window). :attr:`cell_stop` settles them all."""

    cell_start: np.ndarray      # (nj-1, ni-1) int64
    #: per column its stop, or where deferred and not settled an upper bound of it
    stops: np.ndarray
    active_s_cells: int
    radius: int
    tracer_module: str
    #: False for the box plan (:func:`box_plan`): no S-side bound chose the cells
    bounded: bool = True
    #: T's vertices along k
    nk: int = 0
    #: (vert_start, vert_stop), (nj, ni) int64, once made (:meth:`vertex_ranges`)
    _vertices: tuple | None = None
    #: (plan, v0, v1): this is ``plan.rows(v0, v1)`` (:meth:`rows`)
    _rows_of: tuple | None = None
    #: deferred stops (:meth:`settle_stops`): (settled (nj-1, ni-1) bool, the scan's arguments)
    _deferred: tuple | None = None
    #: S's intervals next to its faces (:class:`methods.casting.caps.FaceShells`; None for the
    #: box plan): the rays' sure caps (:func:`methods.casting.caps.sure_columns`)
    shells: FaceShells | None = None

    @property
    def cell_stop(self) -> np.ndarray:
        """Per column the end of its range: one past the last cell that may hold the surface
        (every stop settled, :meth:`settle_stops`)."""
        self.settle_stops()
        return self.stops

    def settle_stops(self, columns: np.ndarray | None = None, _row0: int = 0) -> None:
        """Make the deferred stops of ``columns`` (bool, this plan's column shape; default
        all) exact in :attr:`stops` (:func:`_settle_stops`)."""
        if self._rows_of is not None:
            plan, v0, _ = self._rows_of
            if columns is None:
                columns = np.ones(self.cell_start.shape, np.bool_)
            plan.settle_stops(columns, v0)
            return
        if self._deferred is None:
            return
        settled, scan = self._deferred
        every = columns is None
        rows = self.cell_start.shape[0] if every else columns.shape[0]
        run_rows(_settle_stops, rows, _row0, every,
                 np.ones((1, 1), np.bool_) if every else columns, *scan, self.cell_start,
                 self.stops, settled)
        if every:
            self._deferred = None

    def vertex_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """Per row of T vertices the k range ``[start, stop)`` the stencils of the plan's
        cells read (:func:`_vertex_ranges`)."""
        if self._vertices is None:
            if self._rows_of is not None:
                plan, v0, v1 = self._rows_of
                vstart, vstop = plan.vertex_ranges()
                self._vertices = vstart[v0:v1], vstop[v0:v1]
            else:
                tracer = importlib.import_module(self.tracer_module)
                nj, ni = self.cell_start.shape[0] + 1, self.cell_start.shape[1] + 1
                vstart = np.empty((nj, ni), np.int64)
                vstop = np.empty_like(vstart)
                run_rows(_vertex_ranges, nj, self.cell_start, self.cell_stop, tracer.LO,
                         tracer.N_TAPS, self.nk, vstart, vstop)
                self._vertices = vstart, vstop
        return self._vertices

    @property
    def vert_start(self) -> np.ndarray:
        return self.vertex_ranges()[0]

    @property
    def vert_stop(self) -> np.ndarray:
        return self.vertex_ranges()[1]

    @property
    def cells(self) -> int:
        return int((self.cell_stop - self.cell_start).sum())

    @property
    def vertices(self) -> int:
        return int((self.vert_stop - self.vert_start).sum())

    def rows(self, v0: int, v1: int) -> SparsePlan:
        """The plan of T's vertex rows ``v0 .. v1-1`` along j and their cell rows (views)."""
        return SparsePlan(self.cell_start[v0:v1 - 1], self.stops[v0:v1 - 1],
                          self.active_s_cells, self.radius, self.tracer_module, self.bounded,
                          self.nk, _rows_of=(self, v0, v1), shells=self.shells)


def box_applies(resampler: ResamplerSpec, tracer: TracerSpec) -> bool:
    """Whether lazy T can use the box plan (:func:`box_plan`) for this pair: the tracer traces
    T's own values (a prefilter reads whole rows of T) and the resampler declares ``bands``
    (:class:`~methods.registry.ResamplerSpec`: it computes vertex ranges and bands of T; a
    resampler without a bound that does not say so is resampled densely, as before)."""
    return tracer.prefilter is None and resampler.bands


def why_dense(resampler: ResamplerSpec, tracer: TracerSpec, lazy: bool = False) -> str | None:
    """Why this pair cannot resample sparsely (None: it can); warns once per pair. ``lazy``:
    for lazy T, which then takes the box plan where :func:`box_applies`."""
    reason = None
    if tracer.prefilter is not None:
        reason = f"tracer {tracer.name!r} prefilters all of T (each value depends on whole rows)"
    elif resampler.s_bound is None:
        reason = f"resampler {resampler.name!r} declares no S-side bound"
    elif tracer.overshoot is None:
        reason = f"tracer {tracer.name!r} declares no overshoot factor"
    if reason is not None:
        box = lazy and box_applies(resampler, tracer)
        then = ("lazy T computes S's box front to back, as far as the rays reach" if box
                else "T is resampled densely")
        reason = f"sparse T off: {reason}; {then}"
        if (resampler.name, tracer.name, box) not in _WARNED:
            _WARNED.add((resampler.name, tracer.name, box))
            warnings.warn(reason, PluginWarning, stacklevel=3)
    return reason


@nb.njit(cache=True, nogil=True)
def _padded_tile(s_lo, s_hi, pad, bg, grid, zg, ya, xa, lo, hi):
    # the entries (zg, ya + y, xa + x) of the padded grid of ``grid``'s shape, each index
    # clamped to it (so the window's edges padded), into the 2-D lo / hi; cell (z, y, x) of
    # the padded grid is S cell (z, y, x) - pad: S's interval, or for the padding the nearest
    # edge cell's united with the background
    sz, sy, sx = s_lo.shape
    z = min(max(zg, 0), grid[0] - 1)
    zz = min(max(z - pad, 0), sz - 1)
    for y in range(lo.shape[0]):
        yg = min(max(ya + y, 0), grid[1] - 1)
        yy = min(max(yg - pad, 0), sy - 1)
        edge = zz != z - pad or yy != yg - pad
        for x in range(lo.shape[1]):
            xg = min(max(xa + x, 0), grid[2] - 1)
            xx = min(max(xg - pad, 0), sx - 1)
            a = s_lo[zz, yy, xx]
            b = s_hi[zz, yy, xx]
            if edge or xx != xg - pad:
                a = min(a, bg)
                b = max(b, bg)
            lo[y, x] = a
            hi[y, x] = b


@nb.njit(cache=True, nogil=True, inline="always")
def _ext4(s_lo, s_hi, a_lo, a_hi, b_lo, b_hi, c_lo, c_hi, d_lo, d_hi, o_lo, o_hi, n):
    # o = the extremes of s, a, b, c, d entry by entry, o none of them (four taps a loop,
    # held in registers: LLVM vectorises that, where it does not an update in place)
    for x in range(n):
        lo = s_lo[x]
        hi = s_hi[x]
        u = a_lo[x]
        lo = lo if lo < u else u
        u = b_lo[x]
        lo = lo if lo < u else u
        u = c_lo[x]
        lo = lo if lo < u else u
        u = d_lo[x]
        lo = lo if lo < u else u
        v = a_hi[x]
        hi = hi if hi > v else v
        v = b_hi[x]
        hi = hi if hi > v else v
        v = c_hi[x]
        hi = hi if hi > v else v
        v = d_hi[x]
        hi = hi if hi > v else v
        o_lo[x] = lo
        o_hi[x] = hi


@nb.njit(cache=True, nogil=True)
def _fold(rows_lo, rows_hi, w, out_lo, out_hi, t_lo, t_hi, shifts):
    # out = the extremes of w rows entry by entry: rows_lo[0 .. w-1] / rows_hi (2-D, C order),
    # or with ``shifts`` the rows p[m .. m + n - 1] of the 1-D rows_lo[0] / rows_hi[0] (p
    # holding at least n + w - 1 entries), in blocks of four taps; a block past the last
    # tap repeats it (an extreme taken twice is the same), and the blocks alternate between
    # out and the scratch t so that the last writes out
    n = out_lo.shape[0]
    last = w - 1
    blocks = max(-(-last // 4), 1)
    for blk in range(blocks):
        into_out = (blocks - 1 - blk) % 2 == 0
        d_lo, d_hi = (out_lo, out_hi) if into_out else (t_lo, t_hi)
        if blk == 0:
            s_lo, s_hi = rows_lo[0, :n], rows_hi[0, :n]
        else:
            s_lo, s_hi = (t_lo, t_hi) if into_out else (out_lo, out_hi)
        q0 = min(4 * blk + 1, last)
        q1 = min(4 * blk + 2, last)
        q2 = min(4 * blk + 3, last)
        q3 = min(4 * blk + 4, last)
        if shifts:
            _ext4(s_lo, s_hi, rows_lo[0, q0:q0 + n], rows_hi[0, q0:q0 + n],
                  rows_lo[0, q1:q1 + n], rows_hi[0, q1:q1 + n], rows_lo[0, q2:q2 + n],
                  rows_hi[0, q2:q2 + n], rows_lo[0, q3:q3 + n], rows_hi[0, q3:q3 + n], d_lo,
                  d_hi, n)
        else:
            _ext4(s_lo, s_hi, rows_lo[q0], rows_hi[q0], rows_lo[q1], rows_hi[q1], rows_lo[q2],
                  rows_hi[q2], rows_lo[q3], rows_hi[q3], d_lo, d_hi, n)


@nb.njit(cache=True, nogil=True)
def _active_tiles(t0, t1, s_lo, s_hi, pad, bg, r, iso, weight, active, tile_y, tile_x):
    # tiles t0 .. t1-1 of (tile_y, tile_x) entries in (y, x) of the padded grid ``active``
    # (_active_s_cells), each through every plane z: a plane of the tile and its r entries
    # of halo windowed in y, then x, goes into a ring of the 2r + 1 planes the window along
    # z reads, and the ring gives the tile's plane z - r; what a tile holds fits in L2
    nz, ny, nx = active.shape
    sz, sy, sx = s_lo.shape
    grid = (nz, ny, nx)
    w = 2 * r + 1
    n_tx = -(-nx // tile_x)
    dt = s_lo.dtype
    lo = np.empty((tile_y + 2 * r, tile_x + 2 * r), dt)
    hi = np.empty((tile_y + 2 * r, tile_x + 2 * r), dt)
    # per row of the tile, its w planes (so that a row's window along z reads one array)
    ring_lo = np.empty((tile_y, w, tile_x), dt)
    ring_hi = np.empty((tile_y, w, tile_x), dt)
    yw_lo = np.empty(tile_x + 2 * r, dt)
    yw_hi = np.empty(tile_x + 2 * r, dt)
    t_lo = np.empty(tile_x + 2 * r, dt)
    t_hi = np.empty(tile_x + 2 * r, dt)
    u_lo = np.empty(tile_x, dt)
    u_hi = np.empty(tile_x, dt)
    for t in range(t0, t1):
        y0 = (t // n_tx) * tile_y
        x0 = (t % n_tx) * tile_x
        th = min(tile_y, ny - y0)
        tw = min(tile_x, nx - x0)
        for q in range(-r, nz + r):
            slot = (q + r) % w
            _padded_tile(s_lo, s_hi, pad, bg, grid, q, y0 - r, x0 - r,
                         lo[:th + 2 * r, :tw + 2 * r], hi[:th + 2 * r, :tw + 2 * r])
            for y in range(th):
                _fold(lo[y:y + w], hi[y:y + w], w, yw_lo[:tw + 2 * r], yw_hi[:tw + 2 * r],
                      t_lo[:tw + 2 * r], t_hi[:tw + 2 * r], False)
                _fold(yw_lo.reshape(1, -1), yw_hi.reshape(1, -1), w, ring_lo[y, slot, :tw],
                      ring_hi[y, slot, :tw], t_lo[:tw], t_hi[:tw], True)
            z = q - r
            if z < 0:
                continue
            # the ring holds planes z - r .. z + r (clamped): the test of the module docstring
            near_z = z - pad < r or z - pad > sz - 1 - r
            for y in range(th):
                _fold(ring_lo[y], ring_hi[y], w, u_lo[:tw], u_hi[:tw], t_lo[:tw], t_hi[:tw],
                      False)
                yg = y0 + y
                near_y = near_z or yg - pad < r or yg - pad > sy - 1 - r
                out = active[z, yg]
                for x in range(tw):
                    a = np.float64(u_lo[x])
                    b = np.float64(u_hi[x])
                    mid = 0.5 * (a + b)
                    half = 0.5 * (b - a) * weight
                    margin = 1e-6 * max(abs(a), abs(b))
                    top = mid + half + margin
                    act = (iso >= mid - half - margin) & (iso <= top)
                    xg = x0 + x
                    near = near_y | (xg - pad < r) | (xg - pad > sx - 1 - r)
                    out[xg] = act | (near & (top >= iso))


def s_intervals(s_bound, values, world_scale=(1.0, 1.0, 1.0), params=None):
    """The resampler's S-side bound (:attr:`methods.registry.ResamplerSpec.s_bound`) of S:
    ``s_bound(values)``, or where its signature names ``world_scale``
    ``s_bound(values, world_scale=..., **params)`` with the resampler's parameters (a bound
    that depends on the spacing or a parameter, e.g. Hardy's R^2)."""
    fn = resolve(s_bound)
    try:
        takes = "world_scale" in inspect.signature(fn).parameters
    except (TypeError, ValueError):         # a builtin or C function: values only
        takes = False
    if not takes:
        return fn(values)
    return fn(values, world_scale=tuple(float(x) for x in world_scale), **dict(params or {}))


#: the S side of the last plans (:func:`_active_for`): a byte per padded S cell, so many fit
#: (the default run's three scenes x methods x R^2 sweeps need about 20)
_ACTIVE = PerVolume(entries=32, max_bytes=2**30)


def _active_for(values, s_bound, pad, r, bg, iso, weight, world_scale=(1.0, 1.0, 1.0),
                params=None):
    """:func:`_active_s_cells` of S's intervals (the resampler's ``s_bound``,
    :func:`s_intervals`), its blocks (:func:`coarse_active`), its count of active cells and
    the intervals next to S's faces (:func:`methods.casting.caps.face_shells`),
    kept per S, isovalue, stencil reach, spacing and parameters
    (:class:`methods.per_volume.PerVolume`): they do not depend on the view, so the frames of
    an animation share them."""
    values = np.ascontiguousarray(values)
    params = dict(params or {})
    key = (s_bound, pad, r, float(bg), iso, weight, tuple(float(x) for x in world_scale),
           tuple(sorted(params.items())))

    def compute():
        s_lo, s_hi = s_intervals(s_bound, values, world_scale, params)
        # cells outside S hold T vertices of the clamped extension (the edge cells' values)
        # or, farther out, the background (methods.resamplers.shared): their interval is the
        # union of both
        active = _active_s_cells(s_lo, s_hi, pad, r, bg, iso, weight)
        return (active, coarse_active(active), int(np.count_nonzero(active)),
                face_shells(s_lo, s_hi))

    return _ACTIVE.get(values, key, compute)


def _active_s_cells(s_lo, s_hi, pad, r, bg, iso, weight, tile=(32, None)):
    """The padded grid of S cells whose neighbourhood may hold the surface (module docstring).

    Cell (z, y, x) of the grid is S cell (z, y, x) - pad. Its interval is S's (the nearest edge
    cell's for the padding, united with the background ``bg`` there); U is the union over the
    cells within Chebyshev distance r (scipy.ndimage's minimum / maximum filter of size 2r + 1,
    mode "nearest", as separable passes); the cell is active where ``iso`` lies in
    ``[mid(U) - weight half(U), mid(U) + weight half(U)]`` widened by 1e-6 of U's magnitude, or,
    within r of S's faces, where that range reaches above ``iso`` (a cap). Computed in tiles of
    ``tile`` (y, x) cells (None: whole rows, the fastest: long rows vectorise) through all
    planes (:func:`_active_tiles`; the result does not depend on the tiles).
    """
    shape = tuple(n + 2 * pad for n in s_lo.shape)
    active = np.empty(shape, np.bool_)
    # tiles of even sizes, at most ``tile``; along y as many as a multiple of the threads
    # where x is whole (9 tiles on 2 threads take 5 tiles' time, 10 take 5 smaller ones')
    parts = [1 if size is None else -(-shape[axis] // int(size))
             for axis, size in ((1, tile[0]), (2, tile[1]))]
    if parts[0] > 1 and parts[1] == 1:
        parts[0] = min(-(-parts[0] // threads()) * threads(), shape[1])
    ty, tx = (-(-shape[axis] // n) for axis, n in ((1, parts[0]), (2, parts[1])))
    n_tiles = -(-shape[1] // ty) * -(-shape[2] // tx)
    run_rows(_active_tiles, n_tiles, np.ascontiguousarray(s_lo, np.float32),
             np.ascontiguousarray(s_hi, np.float32), pad, np.float32(bg), r, float(iso),
             float(weight), active, ty, tx, chunk=1)
    return active


#: blocks of 2**BLOCK_SHIFT S cells a side (:func:`coarse_active`): the plan's scan crosses an
#: inactive block in one step (32 cells: the fastest of 8-64 on Marschner-Lobb 256^3 at
#: 1024^2, one thread: 117-125 ms against 131-132 for 16 with catmull-rom, 112-116 against
#: 153-155 with trilinear)
BLOCK_SHIFT = 5


@nb.njit(cache=True, nogil=True)
def _coarse_rows(z0, z1, active, coarse):
    # per row of a block, the OR of its bytes (a reduction LLVM vectorises), skipped for a
    # block already known active
    nz, ny, nx = active.shape
    bytes_ = active.view(np.uint8)
    size = 1 << BLOCK_SHIFT
    for bz in range(z0, z1):
        for z in range(bz << BLOCK_SHIFT, min((bz + 1) << BLOCK_SHIFT, nz)):
            for y in range(ny):
                row = bytes_[z, y]
                by = y >> BLOCK_SHIFT
                for bx in range(coarse.shape[2]):
                    if coarse[bz, by, bx]:
                        continue
                    any_ = np.uint8(0)
                    for x in range(bx * size, min((bx + 1) * size, nx)):
                        any_ |= row[x]
                    if any_:
                        coarse[bz, by, bx] = True


def coarse_active(active: np.ndarray) -> np.ndarray:
    """Per block of (2**:data:`BLOCK_SHIFT`)^3 cells of the padded grid ``active`` (the last
    ones along an axis may be partial): whether any of its cells is active."""
    size = 1 << BLOCK_SHIFT
    coarse = np.zeros(tuple(-(-n // size) for n in active.shape), np.bool_)
    run_rows(_coarse_rows, coarse.shape[0], active, coarse)
    return coarse


#: k steps left between a centre and its block's faces when the scan skips the block (the
#: centres' float64 rounding is ~1e-13 of a step)
SKIP_MARGIN = 1e-3


@nb.njit(cache=True, inline="always")
def _block_steps(p, d, c, r):
    # how many steps of d (the scan's direction) from p, whose padded cell index is c, stay in
    # c's block (the centres' [lo, lo + size) along this axis), as a real number
    lo = ((c >> BLOCK_SHIFT) << BLOCK_SHIFT) - r
    if d > 0.0:
        return (lo + (1 << BLOCK_SHIFT) - p) / d
    if d < 0.0:
        return (p - lo) / -d
    return 1e18


@nb.njit(cache=True, nogil=True)
def _k_window_rows(j0, j1, shape, r, a, nk, k0_out, k1_out):
    for jj in range(j0, j1):
        j = jj + 0.5
        for ii in range(k0_out.shape[1]):
            i = ii + 0.5
            k0 = 0.0
            k1 = nk - 1.0
            for ax in range(3):
                base = a[ax, 0] * 0.5 + a[ax, 1] * j + a[ax, 2] * i + a[ax, 3]
                lo = -r - base
                hi = (shape[ax] - r) - base
                d = a[ax, 0]
                if d == 0.0:
                    if lo > 0.0 or hi <= 0.0:
                        k1 = 0.0
                    continue
                t0, t1 = (lo / d, hi / d) if d > 0.0 else (hi / d, lo / d)
                k0 = max(k0, np.floor(t0) - 1.0)
                k1 = min(k1, np.ceil(t1) + 1.0)
            k0 = min(max(k0, 0.0), nk - 1.0)
            k1 = min(max(k1, k0), nk - 1.0)
            k0_out[jj, ii] = int(k0)
            k1_out[jj, ii] = int(k1)


def _k_windows(shape, r, a, nk, nj, ni):
    """Per row (j, i) of T cells, the k range [k0, k1) of cells whose centre may lie on the
    padded grid of ``shape`` (S cell index + r in [0, shape)), one cell of slack each way:
    cells outside it are not active, so :func:`_cell_ranges` need not test them."""
    k0 = np.empty((nj - 1, ni - 1), np.int64)
    k1 = np.empty((nj - 1, ni - 1), np.int64)
    run_rows(_k_window_rows, nj - 1, tuple(int(n) for n in shape), int(r),
             np.ascontiguousarray(a, np.float64), int(nk), k0, k1)
    return k0, k1


@nb.njit(cache=True, nogil=True)
def _first_active(active, coarse, r, a, j, i, k_from, k_to, step):
    # the first k from k_from toward k_to (exclusive; step +1 or -1) of a T cell that may
    # hold the surface: the padded S cell (floor of the S index + r) of its centre is active
    # (a centre off the grid is not), or -1; an inactive block of ``coarse`` is crossed in
    # one step, less SKIP_MARGIN
    nz, ny, nx = active.shape
    zj = a[0, 1] * (j + 0.5)
    yj = a[1, 1] * (j + 0.5)
    xj = a[2, 1] * (j + 0.5)
    zi = a[0, 2] * (i + 0.5)
    yi = a[1, 2] * (i + 0.5)
    xi = a[2, 2] * (i + 0.5)
    dz = step * a[0, 0]
    dy = step * a[1, 0]
    dx = step * a[2, 0]
    k = k_from
    while (k < k_to) if step > 0 else (k > k_to):
        z = a[0, 0] * (k + 0.5) + zj + zi + a[0, 3]
        y = a[1, 0] * (k + 0.5) + yj + yi + a[1, 3]
        x = a[2, 0] * (k + 0.5) + xj + xi + a[2, 3]
        cz = int(np.floor(z)) + r
        cy = int(np.floor(y)) + r
        cx = int(np.floor(x)) + r
        if cz < 0 or cy < 0 or cx < 0 or cz >= nz or cy >= ny or cx >= nx:
            k += step
        elif coarse[cz >> BLOCK_SHIFT, cy >> BLOCK_SHIFT, cx >> BLOCK_SHIFT]:
            if active[cz, cy, cx]:
                return k
            k += step
        else:
            m = min(_block_steps(z, dz, cz, r), _block_steps(y, dy, cy, r),
                    _block_steps(x, dx, cx, r))
            k += step * (1 + max(int(m - SKIP_MARGIN), 0))
    return -1


@nb.njit(cache=True, nogil=True, inline="always")
def _extended(start, stop, near, nk):
    # a range [start, stop) that reaches within ``near`` cells of T's ends (nk vertices)
    # extended to the end, so that the caster's background cells (methods.casting.caster)
    # read only computed cell intervals; near 0: unchanged
    if start < near:
        start = 0
        stop = max(stop, min(near, nk - 1))
    if stop > nk - 1 - near:
        stop = nk - 1
        start = min(start, max(nk - 1 - near, 0))
    return start, stop


@nb.njit(cache=True, nogil=True)
def _cell_ranges(j0, j1, active, coarse, r, a, window0, window1, seen, exact, near, nk, start,
                 stop):
    # per row the first and the last cell of its window that may hold the surface (none for
    # a row not seen), extended (_extended); without ``exact``, the window's end for the
    # stop (deferred)
    for j in range(j0, j1):
        for i in range(start.shape[1]):
            first = -1
            if seen[j, i]:
                first = _first_active(active, coarse, r, a, j, i, window0[j, i],
                                      window1[j, i], 1)
            if first < 0:
                start[j, i] = 0
                stop[j, i] = 0
                continue
            if exact:
                last = _first_active(active, coarse, r, a, j, i, window1[j, i] - 1, first, -1)
                end = max(last, first) + 1
            else:
                end = window1[j, i]
            start[j, i], stop[j, i] = _extended(first, end, near, nk)


@nb.njit(cache=True, nogil=True)
def _settle_stops(r0, r1, row0, every, columns, active, coarse, r, a, window1, near, nk,
                  start, stop, settled):
    # rows row0 + r0 .. row0 + r1 - 1 of the plan: the exact stops of the columns asked for
    # (columns[j - row0, i], or every column), as _cell_ranges makes them. The backward scan
    # may end at the extended start instead of the first active cell: the last active cell
    # lies at or after both, and where none lies after it, max(last, start) + 1 extends the
    # same way (the front rule takes it to ``near`` at least); a start the bound's extension
    # moved, the exact stop's moves too
    for jr in range(r0, r1):
        j = jr + row0
        for i in range(start.shape[1]):
            if settled[j, i] or not (every or columns[jr, i]):
                continue
            settled[j, i] = True
            s = start[j, i]
            if stop[j, i] <= s:
                continue
            last = _first_active(active, coarse, r, a, j, i, window1[j, i] - 1, s, -1)
            stop[j, i] = _extended(s, max(last, s) + 1, near, nk)[1]


@nb.njit(cache=True, nogil=True, inline="always")
def stencil_cells(v, lo_off, n_taps, n_cells):
    """The cells ``[c0, c1)`` of ``n_cells`` along an axis whose stencils (offsets ``lo_off ..
    lo_off + n_taps - 1``) hold vertex ``v``."""
    return max(v - lo_off - n_taps + 1, 0), min(v - lo_off, n_cells - 1) + 1


@nb.njit(cache=True, nogil=True, inline="always")
def _vertex_range_row(j, cstart, cstop, lo_off, n_taps, nk, vstart, vstop, s_col, e_col):
    # vertex row j's ranges (vstart, vstop: 1-D, its vertices): over the cells whose stencils
    # hold a vertex, the least start + lo_off and the greatest stop - 1 + lo_off + n_taps of
    # those with cells, taken over the stencil's cell rows per cell column (s_col, e_col),
    # then over its cell columns: the same extremes as over the n_taps^2 cells at once
    ncj, nci = cstart.shape
    for ci in range(nci):
        s_col[ci] = nk
        e_col[ci] = 0
    cj0, cj1 = stencil_cells(j, lo_off, n_taps, ncj)
    for cj in range(cj0, cj1):
        row_start = cstart[cj]
        row_stop = cstop[cj]
        for ci in range(nci):
            a = row_start[ci]
            b = row_stop[ci]
            s = s_col[ci]
            e = e_col[ci]
            s_col[ci] = min(s, a + lo_off) if b > a else s
            e_col[ci] = max(e, b - 1 + lo_off + n_taps) if b > a else e
    for i in range(vstart.shape[0]):
        s = nk
        e = 0
        ci0, ci1 = stencil_cells(i, lo_off, n_taps, nci)
        for ci in range(ci0, ci1):
            s = min(s, s_col[ci])
            e = max(e, e_col[ci])
        if e <= s:
            vstart[i] = 0
            vstop[i] = 0
        else:
            vstart[i] = max(s, 0)
            vstop[i] = min(e, nk)


@nb.njit(cache=True, nogil=True)
def _vertex_ranges(j0, j1, cstart, cstop, lo_off, n_taps, nk, vstart, vstop):
    s_col = np.empty(cstart.shape[1], np.int64)
    e_col = np.empty(cstart.shape[1], np.int64)
    for j in range(j0, j1):
        _vertex_range_row(j, cstart, cstop, lo_off, n_taps, nk, vstart[j], vstop[j], s_col,
                          e_col)


def _radius(tracer, grid) -> int:
    """r of the module docstring: the S cells a T cell's stencil can reach from its centre's."""
    h = (tracer.N_TAPS - 1) / 2.0
    # a stencil point on S's upper face is clamped into the last cell: the padding cell it
    # lies in holds that cell's interval (_padded_tile), so r needs no cell more for it
    return int(math.ceil(h * math.sqrt(3.0) / grid.factor - 1e-12))


def plan(volume, grid, resampler: ResamplerSpec, tracer_spec: TracerSpec, iso: float,
         background: float, params: dict | None = None,
         seen: np.ndarray | None = None, defer_stops: bool = False) -> SparsePlan | None:
    """The sparse plan for one view, or None where the pair declares no bound
    (:func:`why_dense`). ``params``: the resampler's given parameters (its S-side bound may
    depend on them, :func:`s_intervals`; the others take their defaults). ``seen`` (bool per
    row of T cells; default all): the rows to plan, the others get an empty range (lazy T
    plans the rows some pixel's ray runs through, :func:`methods.casting.lazy.seen_columns`:
    the caster walks no others, and their stencils read no other rows' vertices).
    ``defer_stops``: the stops are found when asked for (:class:`SparsePlan`; for lazy T)."""
    if why_dense(resampler, tracer_spec) is not None:
        return None
    tracer = importlib.import_module(tracer_spec.module)
    r = _radius(tracer, grid)
    resolved = resampler.resolve_params(dict(params or {}), volume.world_scale)
    active, coarse, count, shells = _active_for(volume.values, resampler.s_bound, r + 1, r,
                                                np.float32(background), float(iso),
                                                float(tracer_spec.overshoot),
                                                volume.world_scale, resolved)
    out = _plan_of(active, coarse, count, r, grid, tracer_spec.module, seen=seen,
                   defer_stops=defer_stops)
    out.shells = shells
    return out


def box_plan(volume, grid, tracer_spec: TracerSpec, seen: np.ndarray | None = None) -> SparsePlan:
    """The plan of a pair without an S-side bound, for lazy T (module docstring): every S cell
    of the padded grid active, so every T cell whose centre lies within ``r + 1`` S cells of
    S's, a superset of those that meet S's box (the caster tests no others); ``seen`` as for
    :func:`plan`."""
    tracer = importlib.import_module(tracer_spec.module)
    r = _radius(tracer, grid)
    active = np.ones(tuple(n - 1 + 2 * (r + 1) for n in volume.shape), np.bool_)
    return _plan_of(active, coarse_active(active), active.size, r, grid, tracer_spec.module,
                    bounded=False, seen=seen)


def _plan_of(active, coarse, count: int, r, grid, tracer_module: str, bounded: bool = True,
             seen: np.ndarray | None = None, defer_stops: bool = False) -> SparsePlan:
    """The plan's ranges from the padded grid ``active`` of S cells (pad ``r + 1``), its
    blocks ``coarse`` (:func:`coarse_active`) and ``count``, its active cells, for the rows
    ``seen`` (default all), each extended to T's end where it reaches within the tracer's
    stencil of it (:func:`_extended`); ``defer_stops``: see :class:`SparsePlan` (the
    extensions then apply to the upper bounds, and again to each exact stop)."""
    tracer = importlib.import_module(tracer_module)
    pad = r + 1
    nk, nj, ni = grid.shape
    cstart = np.empty((nj - 1, ni - 1), np.int64)
    cstop = np.empty_like(cstart)
    window0, window1 = _k_windows(active.shape, pad, grid.t_to_s, nk, nj, ni)
    if seen is None:
        seen = np.ones(cstart.shape, np.bool_)
    near = tracer.N_TAPS
    run_rows(_cell_ranges, nj - 1, active, coarse, pad, grid.t_to_s, window0, window1, seen,
             not defer_stops, near, nk, cstart, cstop)
    deferred = None
    if defer_stops:
        scan = (active, coarse, pad, np.ascontiguousarray(grid.t_to_s, np.float64), window1,
                near, nk)
        deferred = (np.zeros(cstart.shape, np.bool_), scan)
    return SparsePlan(cstart, cstop, count, r, tracer_module, bounded, nk, _deferred=deferred)
