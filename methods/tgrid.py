"""The ray-aligned grid T (LaMar, Hamann & Joy 1999, Section 4, Fig. 4).

T is a rectilinear grid in camera axes (depth k, down j, right i): one family of its grid planes
(constant k) is parallel to the image plane, so every pixel ray runs along T's k axis. T covers
the rotated S (the camera-frame bounding box of S's eight corners, centred on it) with spacing
``1 / factor`` world units on all three axes.

Design note: for isotropic S this is "S's spacing divided by factor" (DESIGN.md, step 3). For
anisotropic S, isobench uses the *finest* S spacing divided by factor on every T axis, so T meets
the paper's Nyquist factor (Section 6) in every direction at every rotation.

Pixel -> T: a pixel with camera coordinates (down, right) (see :class:`methods.view.ImagePlane`)
is the ray ``j = (down - origin[1]) factor``, ``i = (right - origin[2]) factor``, at fractional
(j, i); T index k maps to camera depth ``origin[0] + k / factor`` and to image depth
``origin[0] + k / factor + radius``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numba as nb
import numpy as np

from isobench.methods.defaults import DEFAULT_FACTOR  # noqa: F401 - re-exported
from isobench.methods.errors import InputError
from isobench.methods.parallel import run_rows
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume

MAX_T_BYTES = int(float(os.environ.get("ISOBENCH_MAX_T_BYTES", 8 * 2**30)))
#: The most memory one render may plan to use, whatever the machine has (ISOBENCH_MAX_BYTES).
MAX_BYTES = int(float(os.environ.get("ISOBENCH_MAX_BYTES", 32 * 2**30)))
#: The bytes of T's values that lazy T holds at once: it computes and frees T in bands of
#: rows within this (ISOBENCH_BAND_BYTES; :func:`methods.casting.lazy.bands`), but of at least
#: :data:`MIN_BAND_ROWS` cell rows. A band's buffer is touched whole (a page holds less than a
#: row of T), so its first frame in a process pays a fault per page of it; a smaller band costs
#: more bands, each with its passes and its stencils' shared rows. Measured (Marschner-Lobb
#: 256^3 at 1024^2, catmull-rom/tricubic; first frame, then the mean frame of a 12-frame
#: animation): 1 GiB (2 bands) 1.00-1.10 s, 0.51 s; 256 MiB 0.88-0.92 s, 0.53 s; 192 MiB
#: (9 bands) 0.85-0.86 s, 0.53 s; 96 MiB (18 bands) 0.80-0.85 s, 0.56 s.
BAND_BYTES = int(float(os.environ.get("ISOBENCH_BAND_BYTES", 192 * 2**20)))
#: The fewest cell rows of a band where T has that many (bands of fewer rows recompute more
#: shared stencil rows and pay more per-band work: Marschner-Lobb 512^3 at 1024^2 takes
#: 1.66 s a frame in bands of 7 rows, 1.44-1.50 s in bands of 32 or more)
MIN_BAND_ROWS = 32
#: Bytes per T vertex besides T's own values while casting: the float32 cell intervals lo, hi.
BOUNDS_BYTES_PER_VERTEX = 8
#: Bytes per image pixel of the hit buffer (mask, depth, gradient, normal, counters), shading
#: and image writing, with their temporaries: an upper estimate.
BYTES_PER_PIXEL = 320


def available_memory() -> int | None:
    """Physical memory available to a new allocation, in bytes: ``MemAvailable`` of
    ``/proc/meminfo`` (Linux), else ``SC_AVPHYS_PAGES * SC_PAGE_SIZE``, else None (unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


#: Bytes per column of T (one (j, i)) of lazy T's per-column arrays (the plan's and the
#: windows' ranges, int64): an upper estimate.
COLUMN_BYTES = 160


def held_vertices(shape, itemsize: int, banded: bool = False) -> float:
    """The T vertices one render holds at once: all of T, or with ``banded`` (lazy T) a band of
    :data:`BAND_BYTES`, but at least the :data:`MIN_BAND_ROWS` cell rows and the 3 more rows
    their stencils read."""
    nk, nj, ni = (float(n) for n in shape)
    whole = nk * nj * ni
    return min(whole, max(BAND_BYTES / itemsize, (MIN_BAND_ROWS + 3.0) * nk * ni)) if banded \
        else whole


def render_bytes(shape, itemsize: int, width: int, height: int, banded: bool = False) -> int:
    """Estimated peak memory of one render: T's vertices held (:func:`held_vertices`, ``itemsize``
    bytes each), their cell intervals (:data:`BOUNDS_BYTES_PER_VERTEX`), with ``banded`` the
    per-column arrays (:data:`COLUMN_BYTES`), and the image (:data:`BYTES_PER_PIXEL`)."""
    columns = float(shape[1]) * float(shape[2]) * COLUMN_BYTES if banded else 0.0
    return int(held_vertices(shape, itemsize, banded) * (itemsize + BOUNDS_BYTES_PER_VERTEX)
               + columns + width * height * BYTES_PER_PIXEL)


@dataclass(frozen=True)
class TGrid:
    """Geometry of T for one volume and view; holds no values."""

    shape: tuple[int, int, int]
    origin: np.ndarray          # camera (depth, down, right) of T index (0, 0, 0)
    factor: float
    plane: ImagePlane
    t_to_s: np.ndarray          # 4x4 affine, T index (k, j, i, 1) -> S index (z, y, x, 1)

    @property
    def spacing(self) -> float:
        return 1.0 / self.factor

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def pixel_t_coords(self) -> tuple[np.ndarray, np.ndarray]:
        """Fractional T coordinates of the pixel rays: j per image row (H,), i per column (W,)."""
        down, right = self.plane.pixel_camera()
        return (down - self.origin[1]) * self.factor, (right - self.origin[2]) * self.factor

    def depth_of_k(self, k):
        """Image depth (S voxel units from the image plane) of fractional T index ``k``."""
        return self.origin[0] + np.asarray(k) / self.factor + self.plane.radius

    def depth_of_hits(self, kpos: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """:meth:`depth_of_k` of ``kpos`` (float64, per pixel) where ``mask``, NaN elsewhere
        (where ``kpos`` is not read: it may be left unset there), per image row in parallel."""
        depth = np.empty(mask.shape)
        run_rows(_depth_rows, mask.shape[0], np.ascontiguousarray(kpos, np.float64),
                 np.ascontiguousarray(mask, np.bool_), float(self.origin[0]),
                 float(self.factor), float(self.plane.radius), depth)
        return depth


@nb.njit(cache=True, nogil=True)
def _depth_rows(r0, r1, kpos, mask, origin, factor, radius, depth):
    for r in range(r0, r1):
        for c in range(mask.shape[1]):
            depth[r, c] = origin + kpos[r, c] / factor + radius if mask[r, c] else np.nan


def make_tgrid(volume: Volume, view: View, factor: float = DEFAULT_FACTOR,
               itemsize: int = 4, banded: bool = False) -> TGrid:
    """Build T's geometry; checks *before* anything is allocated that T has at least one cell
    per axis and that T and a render of ``view`` fit in memory (:func:`render_bytes` against
    :data:`MAX_T_BYTES` for T and the smaller of :data:`MAX_BYTES` and
    :func:`available_memory` for the whole render). ``banded``: T is computed and freed in
    bands (lazy T), so only a band's bytes count."""
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise InputError(f"factor: expected a positive number, got {factor!r}")
    plane = ImagePlane.of(volume, view)
    m = plane.camera_to_world
    sw = volume.world_scale
    corners = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)], float)
    corners_world = corners * ((np.asarray(volume.shape) - 1.0) * sw)
    cam = (corners_world - plane.center) @ m       # rows: camera coords of each corner
    lo, hi = cam.min(axis=0), cam.max(axis=0)
    ext = (hi - lo) * factor
    n = np.ceil(ext - 1e-6).astype(np.int64) + 1
    if n.min() < 2:
        raise InputError(f"factor: T would have shape {tuple(int(x) for x in n)} for factor "
                         f"{factor!r}; every axis needs at least 2 samples (one cell), so use a "
                         f"larger factor")
    nbytes = held_vertices(n, itemsize, banded) * itemsize
    if nbytes > MAX_T_BYTES:
        raise InputError(f"factor: T would have shape {tuple(int(x) for x in n)} "
                         f"({nbytes / 2**30:.1f} GiB), over the limit of "
                         f"{MAX_T_BYTES / 2**30:.1f} GiB (ISOBENCH_MAX_T_BYTES); "
                         f"use a smaller factor or volume")
    # the whole render, checked before anything is allocated (DESIGN.md, "Errors")
    need = render_bytes(n, itemsize, view.width, view.height, banded)
    avail = available_memory()
    budget = MAX_BYTES if avail is None else min(MAX_BYTES, avail)
    if need > budget:
        raise InputError(f"factor, size: rendering {view.width}x{view.height} pixels from T of "
                         f"shape {tuple(int(x) for x in n)} needs about {need / 2**30:.1f} GiB, "
                         f"over the {budget / 2**30:.1f} GiB available (ISOBENCH_MAX_BYTES, free "
                         f"memory); use a smaller size or factor")
    origin = 0.5 * (lo + hi) - 0.5 * (n - 1) / factor
    a = np.eye(4)
    lin = (m / factor) / sw[:, None]
    a[:3, :3] = lin
    a[:3, 3] = (plane.center + m @ origin) / sw
    return TGrid(tuple(int(x) for x in n), origin, float(factor), plane, a)
