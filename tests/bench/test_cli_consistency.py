"""One set of options and defaults (issue 16, item 8): ``score`` reuses its cached reference and
says so, ``score`` and ``run`` score a scene alike, ``--spacing`` reaches every command that
reads a volume, ``--invert`` renders a distance field's inside (its coverage is the disk's)."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from isobench.bench.cli.main import build_parser
from isobench.bench.imageio import read_image
from isobench.methods.defaults import DEFAULT_SIZE
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import make_volume


def _isobench(*argv, env=None, cwd=None):
    p = subprocess.run([sys.executable, "-m", "isobench.bench.cli", *map(str, argv)],
                       capture_output=True, text=True, env=env, cwd=cwd, timeout=900)
    assert p.returncode == 0, p.stderr
    return p


def _env(tmp_path):
    return dict(os.environ, ISOBENCH_CACHE=str(tmp_path / "user-cache"))


def test_one_default_size_and_the_shared_options():
    parser = build_parser()
    sub = {a.dest: a for a in parser._subparsers._group_actions}["command"].choices
    for cmd in ("render", "score", "animate", "run"):
        flags = set(sub[cmd]._option_string_actions)
        assert {"--rotate", "--zoom", "--size", "--spacing"} <= flags, cmd
        if cmd != "render":
            assert {"--frames", "--step", "--axis"} <= flags, cmd
        assert "--invert" in flags, cmd
    argv = {"render": ["render", "sphere", "-o", "x.png"], "score": ["score", "sphere"],
            "animate": ["animate", "sphere", "-o", "d"]}
    for cmd, a in argv.items():
        assert parser.parse_args(a).size == str(DEFAULT_SIZE) == "256", cmd
    from isobench.bench.study.scene_files import resolve
    assert resolve(["sphere", "marschner-lobb", "skull"])[0].size == (256, 256)
    assert all(s.size == (256, 256) for s in resolve(["marschner-lobb", "skull"]))


def test_score_builds_then_reuses_the_reference(tmp_path):
    argv = ["score", "sphere", "--resample", "trilinear", "--trace", "trilinear", "--size", "48",
            "--repeats", "1", "--cache-dir", tmp_path / "cache", "--json"]
    first = _isobench(*argv, env=_env(tmp_path))
    assert "isobench score: building the reference of sphere (analytic" in first.stderr
    assert "~" in first.stderr.split("building the reference")[1].splitlines()[0]
    from isobench.bench.study.progress import REFERENCE_S_PER_VOXEL
    # nothing remembered yet: the prior rate
    assert f"estimated at {REFERENCE_S_PER_VOXEL * 1e6:g} us per voxel" in first.stderr
    assert list((tmp_path / "cache" / "reference").glob("*.npz"))
    second = _isobench(*argv, env=_env(tmp_path))
    assert "building the reference" not in second.stderr
    assert "reused the cached reference of sphere" in second.stderr
    a, b = json.loads(first.stdout), json.loads(second.stdout)
    assert a["metrics"] == b["metrics"]
    # the estimate of the next build is this build's rate (remembered per machine)
    costs = json.loads((tmp_path / "user-cache" / "task_costs.json").read_text())
    assert costs["reference|rate|sphere|analytic"] > 0
    again = _isobench(*argv[:-3], "--no-cache", "--json", env=_env(tmp_path))
    assert "at the rate of its last build on this machine" in again.stderr
    quiet = _isobench(*argv, "-q", env=_env(tmp_path))
    assert quiet.stderr == ""


def test_score_and_run_agree_at_the_same_settings(tmp_path):
    """The same scene (marschner-lobb: its camera, analytic truth, ref factor 4) scored by
    ``score`` and as a row of ``run``: the same Sobel energy up to float noise."""
    common = ["--size", "64", "--frames", "2", "--repeats", "1"]
    s = _isobench("score", "marschner-lobb", "--resample", "catmull-rom", "--trace",
                  "tricubic", *common, "--json", "-q", env=_env(tmp_path))
    score = json.loads(s.stdout)
    _isobench("run", "marschner-lobb", "--methods", "catmull-rom/tricubic", *common, "-q",
              "-o", tmp_path / "out", env=_env(tmp_path))
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    rec = next(r for r in res["records"] if r["label"] == "catmull-rom/tricubic")
    assert score["params"]["rotate"] == res["scenes"][0]["camera"]["rotate"]
    assert score["params"]["zoom"] == res["scenes"][0]["camera"]["zoom"]
    assert rec["metrics"]["sobel_energy"] == pytest.approx(score["metrics"]["sobel_energy"],
                                                           rel=1e-6)
    assert rec["metrics"]["depth_err_mean"] == pytest.approx(
        score["metrics"]["depth_err_mean"], rel=1e-6)


def _sphere_sdf(path, n=33, r=10.0):
    c = (n - 1) / 2.0
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    np.save(path, (np.sqrt((z - c) ** 2 + (y - c) ** 2 + (x - c) ** 2) - r).astype(np.float32))
    return n, r


def test_invert_renders_the_inside_of_a_distance_field(tmp_path):
    """f = |x - c| - r is negative inside: {f > 0} is the box less the ball, {f < 0}
    (``--invert``) the ball, whose picture covers the disk pi r^2 / pixel_size^2."""
    n, r = _sphere_sdf(tmp_path / "sdf.npy")
    size = 96
    _isobench("render", tmp_path / "sdf.npy", "--iso", "0", "--invert", "--size", size,
              "--resample", "catmull-rom", "--trace", "tricubic", "-o", tmp_path / "in.png")
    _isobench("render", tmp_path / "sdf.npy", "--iso", "0", "--size", size,
              "--resample", "catmull-rom", "--trace", "tricubic", "-o", tmp_path / "out.png")
    px = ImagePlane.of(make_volume(np.zeros((n, n, n))), View(30, 20, 0, size, size)).pixel_size
    disk = math.pi * r ** 2 / px ** 2
    pixels, names = read_image(tmp_path / "in.exr")
    hits = float(pixels[..., names.index("A")].sum())
    assert hits == pytest.approx(disk, rel=0.03)
    outside, _ = read_image(tmp_path / "out.exr")
    assert outside[..., names.index("A")].sum() > 2 * disk       # the box's faces, not a ball


def test_spacing_reaches_run_and_score(tmp_path):
    _sphere_sdf(tmp_path / "sdf.npy", n=17, r=5.0)
    _isobench("run", tmp_path / "sdf.npy", "--iso", "0", "--spacing", "2,1,1", "--methods",
              "trilinear/trilinear", "--size", "32", "--frames", "1", "--repeats", "1",
              "--decimate", "1", "-q", "-o", tmp_path / "out", env=_env(tmp_path))
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert res["scenes"][0]["spacing"] == [2.0, 1.0, 1.0]
    s = _isobench("score", tmp_path / "sdf.npy", "--iso", "0", "--invert", "--spacing",
                  "2,1,1", "--decimate", "1", "--size", "32", "--repeats", "1", "--json",
                  "--no-cache", "-q", env=_env(tmp_path))
    p = json.loads(s.stdout)["params"]
    assert p["spacing"] == [2.0, 1.0, 1.0] and p["invert"] is True and p["iso"] == 0.0


def test_invert_scene_key_in_run(tmp_path):
    """The scene key ``invert`` (and ``run --invert``): a sphere distance field judged inside
    out, its reference covers the disk; the scene records it, the iso stays in the volume's
    units in the command that reproduces a row, and the scene round-trips."""
    from isobench.bench.study.scenes import scene_from_dict, scene_to_dict
    n, r = _sphere_sdf(tmp_path / "sdf.npy")
    scene = tmp_path / "sdf.toml"
    scene.write_text(f'name = "sdf"\nvolume = "{tmp_path / "sdf.npy"}"\niso = 0.0\n'
                     'invert = true\ndecimate = 1\nsize = [64, 64]\nrepeats = 1\n'
                     'methods = ["catmull-rom/tricubic"]\nsweeps = false\n'
                     '[camera]\nrotate = [30, 20, 0]\nframes = 2\n')
    _isobench("run", scene, "-q", "--no-history", "-o", tmp_path / "out", env=_env(tmp_path))
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    sc, rec = res["scenes"][0], res["records"][0]
    assert sc["invert"] is True and sc["iso"] == 0.0
    px = ImagePlane.of(make_volume(np.zeros((n, n, n))), View(30, 20, 0, 64, 64)).pixel_size
    disk = math.pi * r ** 2 / px ** 2
    # pooled over the two frames
    assert rec["details"]["pixels_reference"] / 2 == pytest.approx(disk, rel=0.05)
    assert rec["metrics"]["coverage_fn"] < 0.01 and rec["metrics"]["coverage_fp"] < 0.01
    assert "--invert" in sc["commands"]["catmull-rom/tricubic"]
    d = {"volume": str(tmp_path / "sdf.npy"), "iso": 0.25, "invert": True, "decimate": 1}
    s = scene_from_dict(d)
    assert s.iso == -0.25 and s.invert
    again = scene_from_dict(scene_to_dict(s))
    assert again.iso == -0.25 and again.invert
    with pytest.raises(Exception, match="invert"):
        scene_from_dict({**d, "invert": "yes"})
