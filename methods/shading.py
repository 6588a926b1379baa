"""Shading of a hit buffer: a headlight with Lambert diffuse and Blinn-Phong specular terms.

LaMar, Hamann & Joy (1999), Section 6: the nearest hit is shaded with the gradient of the
interpolant. With the light at the eye (a headlight), L = V = H = (0, 0, 1) in eye space, so for
a viewer-facing unit normal n the colour is
``albedo (ambient + diffuse n_z) + specular n_z^shininess`` (Blinn 1977), in linear RGB.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from isobench.methods.hits import HitBuffer
from isobench.methods.parallel import run_rows


@dataclass(frozen=True)
class Material:
    albedo: tuple[float, float, float] = (0.93, 0.86, 0.72)
    ambient: float = 0.10
    diffuse: float = 0.80
    specular: float = 0.25
    shininess: float = 40.0
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)


def shade(hits: HitBuffer, material: Material = Material()) -> np.ndarray:
    """Linear RGB image (H, W, 3) float32 of a hit buffer (module docstring)."""
    rgb = np.empty(hits.mask.shape + (3,), np.float32)
    run_rows(_shade, rgb.shape[0], np.ascontiguousarray(hits.mask), hits.normal,
             np.asarray(material.albedo, np.float64), float(material.ambient),
             float(material.diffuse), float(material.specular), float(material.shininess),
             np.clip(np.asarray(material.background, np.float64), 0.0, 1.0), rgb)
    return rgb


@nb.njit(cache=True, nogil=True)
def _shade(r0, r1, mask, normal, albedo, ambient, diffuse, specular, shininess, background,
           rgb):
    h, w = mask.shape
    for r in range(r0, r1):
        for c in range(w):
            if not mask[r, c]:
                for ch in range(3):
                    rgb[r, c, ch] = background[ch]
                continue
            n = min(max(np.float64(normal[r, c, 2]), 0.0), 1.0)
            spec = specular * n ** shininess
            for ch in range(3):
                rgb[r, c, ch] = min(max(albedo[ch] * (ambient + diffuse * n) + spec, 0.0), 1.0)
