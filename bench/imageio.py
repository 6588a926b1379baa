"""Image files through OpenImageIO: sRGB PNG, multi-channel EXR, atomic writes.

Every writer writes to a temporary name in the target folder and renames it into place, so a
failure never leaves a half-written file (DESIGN.md, "Errors").
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

import colour
import numpy as np
import OpenImageIO as oiio

from isobench.methods.errors import InputError


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same suffix); rename it to ``path`` on success."""
    path = Path(path)
    if not path.parent.exists():
        raise InputError(f"output {path}: folder {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix="".join(path.suffixes) or ".tmp",
                               dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_dir(out):
    """Yield a temporary folder beside ``out`` (which must be new or empty); on success it is
    renamed to ``out`` with the usual permissions, on failure removed, so no half-written
    folder is left."""
    out = Path(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())   # mkdtemp's folder is private (0700)
        if out.exists():
            out.rmdir()
        os.rename(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def to_srgb8(rgb_linear: np.ndarray) -> np.ndarray:
    """Encode linear RGB in [0, 1] with the sRGB transfer function (IEC 61966-2-1), 8 bits."""
    enc = colour.cctf_encoding(np.clip(rgb_linear, 0.0, 1.0), function="sRGB")
    return np.round(np.asarray(enc) * 255.0).astype(np.uint8)


def _write(path: Path, pixels: np.ndarray, fmt, channelnames=None):
    h, w = pixels.shape[:2]
    nch = 1 if pixels.ndim == 2 else pixels.shape[2]
    spec = oiio.ImageSpec(w, h, nch, fmt)
    if channelnames:
        spec.channelnames = tuple(channelnames)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise InputError(f"output {path}: OpenImageIO cannot write this format "
                         f"({oiio.geterror()})")
    try:
        if not out.open(str(path), spec) or not out.write_image(np.ascontiguousarray(pixels)):
            raise InputError(f"output {path}: {out.geterror()}")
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


def write_exr(path, rgb_linear: np.ndarray, hits) -> Path:
    """Write RGB (linear), A (hit mask), Z (depth, S voxel units; +inf on misses) and
    N.X, N.Y, N.Z (eye-space normal) as one float32 OpenEXR file (atomically)."""
    depth = np.where(hits.mask, hits.depth, np.inf)
    planes = np.concatenate([rgb_linear.astype(np.float32),
                             hits.mask[..., None].astype(np.float32),
                             depth[..., None].astype(np.float32),
                             hits.normal.astype(np.float32)], axis=-1)
    with atomic_path(path) as tmp:
        _write(tmp, planes, oiio.FLOAT, ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z"])
    return Path(path)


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
    return np.asarray(pixels).reshape(spec.height, spec.width, spec.nchannels), \
        list(spec.channelnames)
