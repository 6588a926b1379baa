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

import numpy as np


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
