"""Image files through OpenImageIO: sRGB PNG, multi-channel EXR, atomic writes.

Every writer writes to a temporary name in the target folder and renames it into place, so a
failure never leaves a half-written file (DESIGN.md, "Errors"); the one atomic writer is
:mod:`reports.files` (re-exported here as :func:`atomic_path` and :func:`atomic_dir`).

Pixels are (H, W) (one channel), (H, W, 1) or (H, W, C), row 0 at the top. Files are
reproducible: identical pixels give identical bytes (no ``DateTime`` header in EXR or PNG).
"""

from __future__ import annotations

from pathlib import Path

import colour
import numpy as np
import OpenImageIO as oiio

from isobench.methods.errors import InputError
from isobench.reports.files import OutputError, atomic_dir, atomic_path

__all__ = ["atomic_dir", "atomic_path", "read_image", "to_srgb8", "write_exr", "write_png",
           "write_float_exr", "write_srgb8_png"]


def to_srgb8(rgb_linear: np.ndarray) -> np.ndarray:
    """Encode linear RGB in [0, 1] with the sRGB transfer function (IEC 61966-2-1), 8 bits."""
    enc = colour.cctf_encoding(np.clip(rgb_linear, 0.0, 1.0), function="sRGB")
    return np.round(np.asarray(enc) * 255.0).astype(np.uint8)


def _write(path: Path, pixels: np.ndarray, fmt, channelnames=None):
    if pixels.ndim == 2:        # OpenImageIO reads a 2-D array as (H, W * C): give it C = 1
        pixels = pixels[..., None]
    if pixels.ndim != 3:
        raise ValueError(f"image {path}: expected (H, W) or (H, W, C) pixels, got shape "
                         f"{pixels.shape}")
    h, w, nch = pixels.shape
    spec = oiio.ImageSpec(w, h, nch, fmt)
    spec.attribute("DateTime", "")     # an empty DateTime is omitted: same pixels, same bytes
    if channelnames:
        spec.channelnames = tuple(channelnames)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise InputError(f"output {path}: OpenImageIO cannot write this format "
                         f"({oiio.geterror()})")
    try:
        if not out.open(str(path), spec) or not out.write_image(np.ascontiguousarray(pixels)):
            raise OutputError(path, out.geterror() or "OpenImageIO could not write it")
    finally:
        out.close()


def write_png(path, rgb_linear: np.ndarray) -> Path:
    """Write a linear RGB image as an 8-bit sRGB PNG (atomically)."""
    with atomic_path(path) as tmp:
        _write(tmp, to_srgb8(rgb_linear), oiio.UINT8)
    return Path(path)


def write_srgb8_png(path, srgb8: np.ndarray) -> Path:
    """Write an already-encoded 8-bit image (grey or RGB) as PNG (atomically)."""
    with atomic_path(path) as tmp:
        _write(tmp, np.ascontiguousarray(srgb8, dtype=np.uint8), oiio.UINT8)
    return Path(path)


def write_float_exr(path, pixels: np.ndarray, channelnames=None) -> Path:
    """Write float pixels ((H, W) or (H, W, C)) as one float32 OpenEXR file (atomically)."""
    with atomic_path(path) as tmp:
        _write(tmp, np.asarray(pixels, np.float32), oiio.FLOAT, channelnames)
    return Path(path)


def write_exr(path, rgb_linear: np.ndarray, hits) -> Path:
    """Write RGB (linear), A (hit mask), Z (depth, S voxel units; +inf on misses) and
    N.X, N.Y, N.Z (eye-space normal) as one float32 OpenEXR file (atomically)."""
    depth = np.where(hits.mask, hits.depth, np.inf)
    planes = np.concatenate([rgb_linear.astype(np.float32),
                             hits.mask[..., None].astype(np.float32),
                             depth[..., None].astype(np.float32),
                             hits.normal.astype(np.float32)], axis=-1)
    return write_float_exr(path, planes, ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z"])


def read_image(path) -> tuple[np.ndarray, list[str]]:
    """Read an image file as float32 (H, W, C) and its channel names."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"image {path}: cannot read ({oiio.geterror()})")
    try:
        spec = inp.spec()
        pixels = inp.read_image(oiio.FLOAT)
    finally:
        inp.close()
    if pixels is None:
        raise InputError(f"image {path}: malformed pixel data ({oiio.geterror()})")
    return np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels), \
        list(spec.channelnames)
