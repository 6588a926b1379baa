"""The report's zoom window (:func:`bench.study.pictures.disagreement_window`, the scene key
``crop``) and the command of a cell (:func:`bench.study.commands.score_command`)."""

import shlex

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.bench.cli.main import build_parser
from isobench.bench.study.commands import score_command
from isobench.bench.study.pictures import disagreement_window, png_lightness, scene_crop
from isobench.bench.study.scenes import scene_from_dict, scene_to_dict
from isobench.methods.errors import InputError


def test_the_planted_disagreement_is_found():
    rng = np.random.default_rng(1)
    base = rng.uniform(40, 60, (96, 80))
    maps = np.stack([base + rng.normal(0, 0.1, base.shape) for _ in range(4)])
    maps[2, 50:82, 17:49] += 12.0              # one method differs in this 32x32 window
    assert disagreement_window(maps) == [50, 17, 32]


@settings(max_examples=30, deadline=None)
@given(h=st.integers(8, 40), w=st.integers(8, 40), side=st.integers(1, 8), data=st.data())
def test_the_window_is_the_brute_force_argmax(h, w, side, data):
    row = data.draw(st.integers(0, h - side))
    col = data.draw(st.integers(0, w - side))
    maps = np.zeros((3, h, w))
    maps[1, row:row + side, col:col + side] = 1.0
    maps[0] = np.random.default_rng(h * w).uniform(0, 0.01, (h, w))
    got = disagreement_window(maps, side)
    spread = maps.max(0) - maps.min(0)
    sums = [[spread[r:r + side, c:c + side].sum() for c in range(w - side + 1)]
            for r in range(h - side + 1)]
    assert np.isclose(spread[got[0]:got[0] + side, got[1]:got[1] + side].sum(), np.max(sums))
    assert got[2] == side


def test_a_small_image_gets_a_window_of_its_size():
    assert disagreement_window(np.zeros((2, 10, 20))) == [0, 0, 10]


def test_png_lightness_known_values(tmp_path):
    from PIL import Image
    px = np.array([[[0, 0, 0], [255, 255, 255], [119, 119, 119]]], np.uint8)
    Image.fromarray(px).save(tmp_path / "g.png")
    lstar = png_lightness(tmp_path / "g.png")
    # sRGB 119 -> linear 0.1845 -> L* = 116 * 0.1845^(1/3) - 16 = 50.0 (CIE 15:2004)
    assert lstar.shape == (1, 3)
    assert list(lstar[0]) == pytest.approx([0.0, 100.0, 50.03], abs=0.05)


def test_scene_crop_is_the_scenes_own_moved_inside(tmp_path):
    from PIL import Image
    for name in ("a", "b"):
        Image.fromarray(np.zeros((40, 50, 3), np.uint8)).save(tmp_path / f"{name}.png")
    pngs = [tmp_path / "a.png", tmp_path / "b.png"]
    assert scene_crop((30, 45, 16), pngs) == [24, 34, 16]
    assert scene_crop((0, 0, 64), pngs) == [0, 0, 40]


def test_the_crop_key_is_validated():
    s = scene_from_dict({"volume": "sphere", "size": [64, 48], "crop": [8, 16, 32],
                         "methods": ["trilinear/trilinear"]})
    assert s.crop == (8, 16, 32)
    assert scene_from_dict(scene_to_dict(s)).crop == (8, 16, 32)
    for bad in ([20, 0, 32], [0, 40, 32], [0, 0], [0, 0, 0], [-1, 0, 4], "x"):
        with pytest.raises(InputError, match="crop"):
            scene_from_dict({"volume": "sphere", "size": [64, 48], "crop": bad,
                             "methods": ["trilinear/trilinear"]})


def test_the_command_parses_back_to_the_scene():
    s = scene_from_dict({"volume": "marschner-lobb", "size": [96, 64], "factor": 3,
                         "methods": ["hardy/tricubic@r2=2.5"],
                         "camera": {"rotate": [10, 20, 5], "frames": 4, "step": 0.5,
                                    "zoom": 1.25}})
    m = s.methods[0]
    argv = shlex.split(score_command(s, m))
    assert argv[:2] == ["isobench", "score"]
    args = build_parser().parse_args(argv[1:])
    assert (args.volume, args.rotate, args.zoom, args.size, args.frames, args.step) == \
        ("marschner-lobb", "10,20,5", 1.25, "96x64", 4, 0.5)
    assert (args.resample, args.trace, args.factor, args.param_r2) == \
        ("hardy", "tricubic", 3.0, "2.5")
    assert args.reference == "analytic" and args.ref_factor == s.ref_factor


def test_scene_scales_are_the_p99_over_all_methods(tmp_path):
    from PIL import Image

    from isobench.bench.study.pictures import draw_difference_maps, map_arrays, scene_scales
    from isobench.metrics.image import eroded
    h, w, frames = 40, 50, 2
    full = np.ones((frames, h, w), bool)
    ring = ~eroded(full[0])                      # the silhouette band the Sobel metric drops
    methods = []
    for de, le in ((2.0, 3.0), (4.0, -3.0)):
        delta_e = np.full((h, w), de)
        delta_e.flat[:5] = 1000.0                # 5 of 4000 pixels: above the 99th percentile
        sd = np.where(ring, 50.0, 0.7)
        l_err = np.stack([np.full((h, w), le), np.full((h, w), le / 2)])   # frames differ
        methods.append(map_arrays(sd, delta_e, l_err, full, full))
    scales = scene_scales(methods)
    # ΔE: half the pixels 2, half 4 (and 10 outliers) -> p99 = 4 -> the bar ends at 5
    assert (scales["delta_e"]["vmin"], scales["delta_e"]["vmax"]) == (0.0, 5.0)
    # Sobel difference: 0.7 inside, the ring's 50 left out -> ±1
    assert (scales["sobel_diff"]["vmin"], scales["sobel_diff"]["vmax"]) == (-1.0, 1.0)
    # L* error: |±3| and |±1.5| -> p99 = 3 -> ±5
    assert (scales["l_error"]["vmin"], scales["l_error"]["vmax"]) == (-5.0, 5.0)
    assert "ΔE units" in scales["delta_e"]["label"]
    paths = draw_difference_maps(methods[0], scales, tmp_path)
    with Image.open(paths["delta_e.png"]) as im:
        assert im.size == (w, h)
    with Image.open(paths["error.gif"]) as im:
        assert im.n_frames == frames            # ping-pong of 2 frames: 2
