"""``isobench render / resample / methods / phantoms`` end to end, with real files."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.imageio import read_image

ROOT = Path(__file__).resolve().parents[2]


def test_render_writes_png_and_exr(tmp_path, capsys):
    out = tmp_path / "sphere.png"
    rc = main(["render", "sphere", "--iso", "0", "--resample", "catmull-rom", "--trace",
               "tricubic", "--rotate", "10,20,0", "--size", "64x48", "-o", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "resample" in text and "cells tested" in text
    png, _ = read_image(out)
    assert png.shape == (48, 64, 3) and png.max() > 0.5
    exr, names = read_image(out.with_suffix(".exr"))
    assert names == ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z"]
    hit = exr[..., 3] > 0
    assert hit.sum() > 100
    assert np.all(np.isfinite(exr[..., 4][hit])) and np.all(np.isinf(exr[..., 4][~hit]))
    np.testing.assert_allclose(np.linalg.norm(exr[..., 5:8][hit], axis=-1), 1, atol=1e-5)


def test_resample_writes_npz(tmp_path):
    out = tmp_path / "t.npz"
    assert main(["resample", "torus", "--method", "trilinear", "--rotate", "0,0,0",
                 "--factor", "1", "-o", str(out)]) == 0
    with np.load(out) as z:
        assert z["values"].shape == (41, 41, 41)
        np.testing.assert_allclose(z["t_to_s"], np.eye(4), atol=1e-12)


def test_methods_and_phantoms_list(capsys):
    assert main(["methods"]) == 0
    text = capsys.readouterr().out
    for name in ("trilinear", "catmull-rom", "hardy", "tricubic", "cardano"):
        assert name in text
    assert main(["phantoms"]) == 0
    text = capsys.readouterr().out
    for name in ("sphere", "torus", "marschner-lobb", "skull"):
        assert name in text


@pytest.mark.parametrize("args,needle", [
    (["render", "nonexistent.npy", "--iso", "1"], "nonexistent.npy"),
    (["render", "sphere", "--iso", "5"], "--iso"),
    (["render", "sphere", "--iso", "0", "--resample", "bogus"], "bogus"),
    (["render", "sphere", "--iso", "0", "--trace", "bogus"], "bogus"),
    (["render", "sphere", "--iso", "0", "--size", "0"], "--size"),
    (["render", "sphere", "--iso", "0", "--size", "abc"], "--size"),
    (["render", "sphere", "--iso", "0", "--rotate", "1,2"], "--rotate"),
    (["render", "sphere", "--iso", "nan"], "--iso"),
    (["render", "sphere", "--iso", "0", "--factor", "-1"], "--factor"),
])
def test_render_bad_input_one_line_exit_2(tmp_path, capsys, args, needle):
    out = tmp_path / "x.png"
    rc = main(args + ["-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content,needle", [
    (np.zeros((4, 4)), "3-D"),
    (np.full((4, 4, 4), np.nan), "NaN"),
])
def test_bad_volume_files(tmp_path, capsys, content, needle):
    src = tmp_path / "bad.npy"
    np.save(src, content)
    rc = main(["render", str(src), "--iso", "0", "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err
    assert not (tmp_path / "x.png").exists()


def test_console_script_subprocess(tmp_path):
    # The real process: exit code and a one-line message, no traceback.
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "isobench.bench.cli", "render", "sphere",
                        "--iso", "99", "-o", str(tmp_path / "a.png")],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    json.dumps(p.stderr)
