"""``isobench animate``'s PNG frames are the pictures it animates, pixel for pixel, for square
and non-square images (issue 15, item 5: the Sobel frames were transposed or scrambled)."""

import numpy as np
import OpenImageIO as oiio
import pytest
from PIL import Image

from isobench.bench.cli.main import main


def _png(path):
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    px = np.asarray(inp.read_image(oiio.UINT8)).reshape(spec.height, spec.width,
                                                        spec.nchannels)
    inp.close()
    return px


@pytest.mark.parametrize("size, hw", [("24", (24, 24)), ("36x20", (20, 36))])
def test_animate_png_frames_match_the_lossless_animation(tmp_path, capsys, size, hw):
    out = tmp_path / "anim"
    assert main(["animate", "torus", "--size", size, "--frames", "2", "--ref-factor", "2",
                 "--rotate", "20,30,0", "--resample", "trilinear", "--trace", "trilinear",
                 "-o", str(out)]) == 0, capsys.readouterr().err
    for kind in ("method", "reference", "error", "sobel"):
        with Image.open(out / f"{kind}.webp") as webp:          # decoded by Pillow, not OIIO
            for t in range(2):
                webp.seek(t)
                want = np.asarray(webp.convert("RGB"))
                got = _png(out / f"{kind}_{t:03d}.png")
                assert got.shape == (*hw, 3), kind
                np.testing.assert_array_equal(got, want, err_msg=f"{kind}_{t:03d}.png")
    sob = _png(out / "sobel_000.png")
    assert sob.std() > 0 and np.all(sob[..., 0] == sob[..., 1])     # a grey map, not blank
