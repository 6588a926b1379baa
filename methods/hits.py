"""The hit buffer: what a ray caster or the reference renderer returns, per pixel.

DESIGN.md, "The house": both the caster and the Embree reference produce it; shading and metrics
consume it.

* ``mask`` (H, W) bool: the ray hit the isosurface.
* ``depth`` (H, W) float64: distance from the image plane along the view direction, S voxel
  units (see :mod:`methods.view`); NaN where there is no hit.
* ``normal`` (H, W, 3) float32: unit normal in eye space (x right, y up, z toward the viewer),
  the normalised gradient of the interpolant flipped to face the viewer (z >= 0); 0 on misses.
* ``counters``: cell statistics of the caster (see :class:`methods.casting.caster.CastStats`), per
pixel
  arrays ``cells_tested`` and ``cells_skipped`` and totals in ``stats``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from isobench.methods.parallel import run_rows


@dataclass
class HitBuffer:
    mask: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    cells_tested: np.ndarray | None = None
    cells_skipped: np.ndarray | None = None
    stats: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape

    @classmethod
    def empty(cls, height: int, width: int) -> HitBuffer:
        return cls(np.zeros((height, width), bool), np.full((height, width), np.nan),
                   np.zeros((height, width, 3), np.float32))


@nb.njit(cache=True, nogil=True)
def _count_rows(r0, r1, mask, tested, skipped, out):
    # per image row: cells tested, cells skipped, pixels that skipped and tested none, hits
    for r in range(r0, r1):
        n_tested = 0
        n_skipped = 0
        only_skipped = 0
        hit = 0
        for c in range(mask.shape[1]):
            n_tested += tested[r, c]
            n_skipped += skipped[r, c]
            only_skipped += (tested[r, c] == 0) & (skipped[r, c] > 0)
            hit += mask[r, c]
        out[r, 0] = n_tested
        out[r, 1] = n_skipped
        out[r, 2] = only_skipped
        out[r, 3] = hit


def counters(mask: np.ndarray, tested: np.ndarray, skipped: np.ndarray) -> dict:
    """An image's caster counters from its per-pixel arrays: ``cells_tested``,
    ``cells_skipped``, ``columns_skipped`` (the pixels whose ray skipped cells and tested
    none) and ``pixels_hit``, counted per image row in parallel."""
    per_row = np.empty((mask.shape[0], 4), np.int64)
    run_rows(_count_rows, mask.shape[0], np.ascontiguousarray(mask), tested, skipped, per_row)
    n_tested, n_skipped, only_skipped, hit = (int(n) for n in per_row.sum(axis=0))
    return {"cells_tested": n_tested, "cells_skipped": n_skipped,
            "columns_skipped": only_skipped, "pixels_hit": hit}
