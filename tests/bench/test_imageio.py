"""Every image writer round-trips pixel for pixel through OpenImageIO: (H, W), (H, W, 1) and
(H, W, 3), square and non-square, PNG and EXR; identical pixels give identical bytes; files
get the user's umask mode (issue 15, item 5)."""

import os
import time

import numpy as np
import OpenImageIO as oiio
import pytest

from isobench.bench.imageio import (
    to_srgb8,
    write_exr,
    write_float_exr,
    write_png,
    write_srgb8_png,
)
from isobench.bench.study import pictures
from isobench.methods.hits import HitBuffer
from isobench.reports.figures import _atomic_write
from isobench.reports.files import atomic_write

SHAPES = [(6, 6), (5, 9), (9, 5), (6, 6, 1), (5, 9, 1), (6, 6, 3), (5, 9, 3), (9, 5, 3)]


def _read(path, fmt):
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        spec = inp.spec()
        px = np.asarray(inp.read_image(fmt))
    finally:
        inp.close()
    return px.reshape(spec.height, spec.width, spec.nchannels)


def _as3(a):
    return a[..., None] if a.ndim == 2 else a


@pytest.mark.parametrize("shape", SHAPES)
def test_srgb8_png_round_trip(tmp_path, shape):
    rng = np.random.default_rng(len(shape) * 100 + shape[0] * 10 + shape[1])
    px = rng.integers(0, 256, size=shape, dtype=np.uint8)
    write_srgb8_png(tmp_path / "a.png", px)
    np.testing.assert_array_equal(_read(tmp_path / "a.png", oiio.UINT8), _as3(px))


@pytest.mark.parametrize("shape", SHAPES)
def test_linear_png_round_trip(tmp_path, shape):
    rng = np.random.default_rng(7)
    rgb = rng.random(shape)
    write_png(tmp_path / "a.png", rgb)
    np.testing.assert_array_equal(_read(tmp_path / "a.png", oiio.UINT8), _as3(to_srgb8(rgb)))


@pytest.mark.parametrize("shape", SHAPES)
def test_float_exr_round_trip(tmp_path, shape):
    rng = np.random.default_rng(11)
    px = rng.standard_normal(shape).astype(np.float32)
    write_float_exr(tmp_path / "a.exr", px)
    np.testing.assert_array_equal(_read(tmp_path / "a.exr", oiio.FLOAT), _as3(px))


@pytest.mark.parametrize("h, w", [(6, 6), (5, 9)])
def test_exr_planes_round_trip(tmp_path, h, w):
    rng = np.random.default_rng(3)
    mask = rng.random((h, w)) > 0.3
    depth = rng.random((h, w)) * 10
    normal = rng.standard_normal((h, w, 3))
    rgb = rng.random((h, w, 3))
    write_exr(tmp_path / "a.exr", rgb, HitBuffer(mask, depth, normal))
    got = _read(tmp_path / "a.exr", oiio.FLOAT)
    want = np.concatenate([rgb, mask[..., None], np.where(mask, depth, np.inf)[..., None],
                           normal], axis=-1).astype(np.float32)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("h, w", [(6, 6), (5, 9), (9, 5)])
def test_picture_maps_round_trip(tmp_path, h, w):
    rng = np.random.default_rng(5)
    values, mask = rng.random((h, w)) * 4, rng.random((h, w)) > 0.5
    scale = {"cmap": "magma", "vmin": 0.0, "vmax": 4.0, "label": ""}
    pictures.write_map(tmp_path / "m.png", values, scale, mask)
    np.testing.assert_array_equal(_read(tmp_path / "m.png", oiio.UINT8),
                                  pictures.colormap(values, scale, mask))
    rgb = rng.random((h, w, 3))
    pictures.write_image(tmp_path / "i.png", rgb)
    np.testing.assert_array_equal(_read(tmp_path / "i.png", oiio.UINT8), to_srgb8(rgb))


def test_identical_pixels_identical_bytes(tmp_path):
    """No DateTime (or other clock) in the files: caches and CI can compare bytes."""
    px = np.random.default_rng(1).random((7, 5, 3)).astype(np.float32)
    write_float_exr(tmp_path / "a.exr", px)
    write_png(tmp_path / "a.png", px)
    time.sleep(1.1)                        # the DateTime header has a resolution of 1 s
    write_float_exr(tmp_path / "b.exr", px)
    write_png(tmp_path / "b.png", px)
    assert (tmp_path / "a.exr").read_bytes() == (tmp_path / "b.exr").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    inp = oiio.ImageInput.open(str(tmp_path / "a.exr"))
    assert inp.spec().getattribute("DateTime") is None
    inp.close()


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_writers_use_the_umask_mode(tmp_path, mask):
    old = os.umask(mask)
    try:
        write_srgb8_png(tmp_path / "a.png", np.zeros((2, 3), np.uint8))
        atomic_write(tmp_path / "b.txt", "x")
        _atomic_write(tmp_path / "sub" / "c.svg", b"<svg/>")
    finally:
        os.umask(old)
    for name in ("a.png", "b.txt", "sub/c.svg"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o666 & ~mask, name
    assert sorted(p.name for p in tmp_path.rglob(".*")) == []     # no temporary left
