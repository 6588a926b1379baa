"""External methods (bench.study.external): the camera file's worked example, a program that
renders through isobench's API in another process matching the built-in method to the last bit,
a plain marching-cubes + Embree program scored against the reference, and every way a program
can fail, each one line naming the program and the frame."""

import json
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest

from isobench.bench.study.animation import camera_path
from isobench.bench.study.external import (
    camera_entry,
    parse_external,
    read_frame,
    render_external,
)
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.render import render
from isobench.methods.view import View
from isobench.methods.volume import make_volume
from isobench.metrics.groundtruth import GroundTruth
from isobench.metrics.image import depth_error, normal_error

HERE = Path(__file__).resolve().parents[1] / "external"
PY = sys.executable


def test_camera_worked_example():
    """The module docstring's example: 3^3 unit volume, view 0, 2 x 2 pixels."""
    vol = make_volume(np.zeros((3, 3, 3), np.float32))
    e = camera_entry(vol, View(0, 0, 0, width=2, height=2))
    r3 = np.sqrt(3.0)
    assert e["pixel_size"] == pytest.approx(r3)
    assert np.allclose(e["origin"], [1 - r3, 1 - r3 / 2, 1 - r3 / 2])
    assert np.allclose(e["direction"], [1, 0, 0]) and np.allclose(e["row_step"], [0, r3, 0])
    assert np.allclose(e["col_step"], [0, 0, r3])


def test_camera_rays_are_the_casters():
    """origin + r row_step + c col_step = the caster's ray origins (anisotropic volume)."""
    from isobench.methods.view import ImagePlane
    vol = make_volume(np.zeros((5, 7, 9), np.float32), spacing=(2.0, 1.0, 0.5))
    view = View(25, -40, 10, width=6, height=4, zoom=1.3)
    e = camera_entry(vol, view)
    o, d = ImagePlane.of(vol, view).rays_world()
    r, c = np.mgrid[0:4, 0:6]
    mine = (np.asarray(e["origin"]) + r[..., None] * np.asarray(e["row_step"])
            + c[..., None] * np.asarray(e["col_step"]))
    assert np.allclose(mine, o, atol=1e-12) and np.allclose(e["direction"], d)
    assert np.allclose(np.asarray(e["origin_index"]) * vol.world_scale, e["origin"])


@pytest.fixture(scope="module")
def sphere():
    ph = get_phantom("sphere")
    vol = ph.volume((20, 20, 20))
    views = camera_path(View(30, 20, 0, width=48, height=40), 2, 2.0, "yaw")
    return ph, vol, views


def test_api_program_matches_the_builtin_to_the_last_bit(sphere, tmp_path):
    ph, vol, views = sphere
    prog = parse_external(f"{PY} {HERE / 'api_renderer.py'} {{volume_npy}} {{iso}} {{cameras}} "
                          f"{{out}} catmull-rom tricubic")
    assert prog.name == "api_renderer" and prog.label == "external:api_renderer"
    run = render_external(prog, vol, ph.default_iso, views, tmp_path)
    assert run.has_normals and run.has_rgb and len(run.frame_s) == 2 and run.wall_s > 0
    for hits, rgb, v in zip(run.hits, run.rgb, views):
        r = render(vol, ph.default_iso, v, "catmull-rom", "tricubic")
        assert np.array_equal(hits.mask, r.hits.mask)
        assert np.array_equal(hits.depth[hits.mask].astype(np.float32),
                              r.hits.depth[r.hits.mask].astype(np.float32))
        assert np.array_equal(hits.normal, r.hits.normal)
        assert np.array_equal(rgb.astype(np.float32), r.rgb.astype(np.float32))


def test_plain_mesh_program_is_scored_against_the_truth(sphere, tmp_path):
    ph, vol, views = sphere
    prog = parse_external(f"{PY} {HERE / 'mesh_renderer.py'} {{volume_npy}} {{iso}} "
                          f"{{cameras}} {{out}}", name="skimage-embree")
    run = render_external(prog, vol, ph.default_iso, views, tmp_path)
    assert run.has_normals and not run.has_rgb and run.frame_s is None
    truth = GroundTruth(ph.field((20, 20, 20)), vol, ph.default_iso)
    for hits, v in zip(run.hits, views):
        ref = truth.trace(v)
        common = hits.mask & ref.mask
        assert common.sum() > 0.9 * ref.mask.sum()
        de = depth_error(hits.depth, ref.depth, common)
        ne = normal_error(hits.normal, ref.normal, common)
        # marching cubes of a 20^3 sphere: chord error well under a voxel, normals a few degrees
        assert 0 < de["mean"] < 0.1 and 0 < ne["mean"] < 3.0


def _program(tmp_path, body: str) -> str:
    script = tmp_path / "bad.py"
    script.write_text("import sys, json, pathlib, numpy as np, OpenImageIO as oiio\n"
                      "cams = json.loads(pathlib.Path(sys.argv[1]).read_text())\n"
                      "out = pathlib.Path(sys.argv[2])\n"
                      "def exr(i, planes, names):\n"
                      "    h, w, n = planes.shape\n"
                      "    spec = oiio.ImageSpec(w, h, n, oiio.FLOAT)\n"
                      "    spec.channelnames = names\n"
                      "    o = oiio.ImageOutput.create(str(out / f'frame_{i:04d}.exr'))\n"
                      "    o.open(str(out / f'frame_{i:04d}.exr'), spec)\n"
                      "    o.write_image(planes.astype(np.float32)); o.close()\n" + body)
    return f"{PY} {script} {{cameras}} {{out}}"


BAD = {
    "exit": ("sys.stderr.write('no GPU here\\n'); sys.exit(3)\n", "exited with status 3 (no GPU"),
    "missing": ("exr(0, np.full((40, 48, 1), np.inf), ('Z',))\n",
                "frame 1 (frame_0001.exr): missing"),
    "size": ("[exr(i, np.full((40, 40, 1), 5.0), ('Z',)) for i in range(2)]\n",
             "frame 0 (frame_0000.exr): 40x40 pixels, expected 48x40"),
    "malformed": ("[(out / f'frame_{i:04d}.exr').write_bytes(b'not an exr') for i in range(2)]\n",
                  "frame 0 (frame_0000.exr): not a readable image"),
    "no-z": ("[exr(i, np.zeros((40, 48, 3)), ('R', 'G', 'B')) for i in range(2)]\n",
             "frame 0 (frame_0000.exr): no Z channel"),
    "nan": ("[exr(i, np.full((40, 48, 1), np.nan), ('Z',)) for i in range(2)]\n",
            "frame 0 (frame_0000.exr): Z is NaN at 1920 pixels"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_failing_program_is_one_line_naming_program_and_frame(sphere, tmp_path, case):
    ph, vol, views = sphere
    body, message = BAD[case]
    prog = parse_external(_program(tmp_path, body), name="bad")
    with pytest.raises(InputError) as e:
        render_external(prog, vol, ph.default_iso, views, tmp_path / "work")
    text = str(e.value)
    assert text.startswith("external program bad") and message in text and "\n" not in text


@pytest.mark.parametrize("template, message", [
    ("", "expected a command"),
    ("prog {outt}", "unknown placeholder {outt}"),
    (f"{PY} x.py {{volume}}", "has no {out}"),
    ("no-such-program-here {out}", "program 'no-such-program-here' not found"),
    ("prog 'unclosed {out}", "No closing quotation"),
])
def test_bad_templates(template, message):
    with pytest.raises(InputError, match=message.replace("{", r"\{").replace("}", r"\}")):
        parse_external(template)


def test_the_volume_files_round_trip(sphere, tmp_path):
    from isobench.bench.study.external import write_inputs
    from isobench.bench.volumes.sources import load_volume
    vol = make_volume(np.arange(60, dtype=np.float32).reshape(3, 4, 5), spacing=(2.0, 1.0, 0.5))
    paths = write_inputs(tmp_path, vol, 7.5, [View(width=4, height=4)])
    back = load_volume(paths["volume"])
    assert np.array_equal(back.values, vol.values) and back.spacing == vol.spacing
    assert np.array_equal(np.load(paths["volume_npy"]), vol.values)
    cams = json.loads(Path(paths["cameras"]).read_text())
    assert cams["iso"] == 7.5 and cams["volume"]["spacing"] == [2.0, 1.0, 0.5]


def test_read_frame_accepts_inf_and_large_as_miss(tmp_path):
    import OpenImageIO as oiio
    z = np.array([[1.5, np.inf], [1e31, 2.0]], np.float32)[..., None]
    spec = oiio.ImageSpec(2, 2, 1, oiio.FLOAT)
    spec.channelnames = ("Z",)
    o = oiio.ImageOutput.create(str(tmp_path / "f.exr"))
    o.open(str(tmp_path / "f.exr"), spec)
    o.write_image(z)
    o.close()
    hits, rgb, names = read_frame(tmp_path / "f.exr", View(width=2, height=2), "p", 0)
    assert hits.mask.tolist() == [[True, False], [False, True]] and rgb is None
    assert hits.depth[0, 0] == 1.5 and np.isnan(hits.depth[0, 1])


# -- in score, run, the report and check -------------------------------------------------------

def _api(name="api"):
    return (f"{PY} {HERE / 'api_renderer.py'} {{volume_npy}} {{iso}} {{cameras}} {{out}} "
            f"catmull-rom tricubic")


def _mesh():
    return f"{PY} {HERE / 'mesh_renderer.py'} {{volume_npy}} {{iso}} {{cameras}} {{out}}"


def _score_json(capsys, argv):
    from isobench.bench.cli.main import main
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


SCORE = ["score", "sphere", "--size", "48x40", "--frames", "2", "--repeats", "1", "--json"]


def test_score_judges_an_external_program_like_the_builtin(capsys):
    builtin = _score_json(capsys, SCORE + ["--resample", "catmull-rom", "--trace", "tricubic"])
    ext = _score_json(capsys, SCORE + ["--external", _api(), "--external-name", "api"])
    assert ext["params"]["method"] == "external:api"
    assert ext["reference"] == builtin["reference"]
    assert sorted(ext["details"]["not_measured"]) == sorted(
        k for k in builtin["metrics"] if k.startswith("resample_"))
    for k, v in builtin["metrics"].items():
        if k.startswith("resample_"):
            assert ext["metrics"][k] is None
        elif v is None:
            assert ext["metrics"][k] is None
        else:              # the same frames, through EXR's float32 depth and colour
            assert ext["metrics"][k] == pytest.approx(v, rel=1e-4, abs=1e-6), k


def test_what_a_program_does_not_write_is_not_measured(capsys, tmp_path):
    script = tmp_path / "zonly.py"
    script.write_text(
        "import sys, json, pathlib, numpy as np, OpenImageIO as oiio\n"
        f"sys.path.insert(0, {str(HERE)!r})\n"
        "import mesh_renderer\n"
        "npy, iso, cams, out = sys.argv[1:5]\n"
        "mesh_renderer.main(npy, iso, cams, out)\n"
        "for f in pathlib.Path(out).glob('frame_*.exr'):\n"
        "    inp = oiio.ImageInput.open(str(f)); px = inp.read_image(oiio.FLOAT); inp.close()\n"
        "    z = np.ascontiguousarray(px[..., :1])\n"
        "    spec = oiio.ImageSpec(z.shape[1], z.shape[0], 1, oiio.FLOAT)\n"
        "    spec.channelnames = ('Z',)\n"
        "    o = oiio.ImageOutput.create(str(f)); o.open(str(f), spec); o.write_image(z)\n"
        "    o.close()\n")
    ext = _score_json(capsys, SCORE + ["--external",
                                       f"{PY} {script} {{volume_npy}} {{iso}} {{cameras}} {{out}}"])
    for k in ("normal_err_deg_mean", "sobel_energy", "delta_e_mean", "flicker_free", "flicker"):
        assert ext["metrics"][k] is None and k in ext["details"]["not_measured"]
    assert ext["metrics"]["depth_err_mean"] is not None and ext["metrics"]["coverage_fn"] < 0.05


TINY = """
name = "ext-torus"
volume = "torus"
shape = [20, 20, 20]
size = [40, 40]
methods = ["trilinear/trilinear", "catmull-rom/tricubic"]
ref_factor = 2
sweeps = false
repeats = 1
[camera]
rotate = [20, 30, 0]
frames = 2
"""


def test_run_report_and_check_with_external_programs(tmp_path, capsys):
    from isobench.bench.cli.main import main
    from isobench.bench.study.scene_files import load_scenes
    from isobench.bench.study.scenes import scene_to_dict
    scene = tmp_path / "s.toml"
    scene.write_text(TINY + f'[external]\nskimage-embree = "{_mesh()}"\n')
    out = tmp_path / "out"
    assert main(["run", str(scene), "-q", "-o", str(out), "--no-history",
                 "--external", _api(), "--external-name", "api"]) == 0
    res = json.loads((out / "results.json").read_text())
    recs = {r["label"]: r for r in res["records"]}
    assert {"external:api", "external:skimage-embree"} <= set(recs)
    api, cr = recs["external:api"], recs["catmull-rom/tricubic"]
    assert api["kind"] == "external" and not api["judged_by_own_interpolant"]
    assert api["metrics"]["depth_err_mean"] == pytest.approx(cr["metrics"]["depth_err_mean"],
                                                             rel=1e-4)
    mesh = recs["external:skimage-embree"]
    assert mesh["metrics"]["normal_err_deg_mean"] is not None
    assert mesh["metrics"]["resample_rms_vs_truth"] is None
    assert "external:skimage-embree" in (out / "index.html").read_text()
    # the scene (with its programs) round-trips, and check gates the programs too
    sc = load_scenes(scene)[0]
    stored = scene_to_dict(sc)["external"]
    assert list(stored) == ["skimage-embree"]
    assert shlex.split(stored["skimage-embree"]) == shlex.split(_mesh())      # the same argv
    base = tmp_path / "base.json"
    assert main(["check", "--baseline", str(base), "--update", "--scenes", str(scene), "-q",
                 "--no-history"]) == 0
    capsys.readouterr()
    assert main(["check", "--baseline", str(base), "-q", "--all", "--no-history"]) == 0
    assert "external:skimage-embree" in capsys.readouterr().out


def test_a_failing_program_in_run_is_one_line_and_no_results(tmp_path, capsys):
    from isobench.bench.cli.main import main
    scene = tmp_path / "s.toml"
    scene.write_text(TINY)
    out = tmp_path / "out"
    bad = _program(tmp_path, "sys.exit(4)\n")
    assert main(["run", str(scene), "-q", "-o", str(out), "--no-history",
                 "--external", bad, "--external-name", "bad"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "external program bad" in err[0] and "status 4" in err[0]
    assert not (out / "results.json").exists()
