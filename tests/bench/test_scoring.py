"""bench.study.animation, bench.study.scoring and the ``score`` / ``animate`` commands,
end to end (the real
caster and the real Embree reference), and the paper's central claim (LaMar, Hamann & Joy 1999,
Section 7 and Figs. 6-12): tricubic Catmull-Rom resampling and tracing leave less stripe artifact
energy and less flicker than trilinear resampling and tracing.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from isobench.bench.cli import score as cli_score
from isobench.bench.cli.main import main
from isobench.bench.study.animation import camera_path
from isobench.bench.study.scoring import (
    METRIC_KEYS,
    build_reference,
    compare,
    render_path,
    score,
    trace_path,
)
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.errors import InputError
from isobench.methods.view import View

# --- camera path ----------------------------------------------------------------------------


def test_camera_path_turns_the_yaw():
    base = View(10.0, 20.0, 30.0, 32, 24, 1.5)
    path = camera_path(base, 4, 2.5)
    assert [v.yaw for v in path] == [10.0, 12.5, 15.0, 17.5]
    assert all((v.pitch, v.roll, v.width, v.height, v.zoom) == (20.0, 30.0, 32, 24, 1.5)
               for v in path)
    assert [v.roll for v in camera_path(base, 3, 1.0, "roll")] == [30.0, 31.0, 32.0]
    for bad in (0, -1, 2.5, "x"):
        with pytest.raises(InputError, match="frames"):
            camera_path(base, bad)
    with pytest.raises(InputError, match="step"):
        camera_path(base, 2, float("nan"))
    with pytest.raises(InputError, match="axis"):
        camera_path(base, 2, 1.0, "spin")


# --- score() --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sphere():
    ph = get_phantom("sphere")
    vol = ph.volume()
    return vol, ph.field(), build_reference(vol, ph.field(), 0.0, 4)


def test_score_keys_and_an_exact_method_on_the_sphere(sphere):
    vol, fld, ref = sphere
    s = score(vol, fld, 0.0, "catmull-rom", "tricubic", View(20, 10, 0), frames=2, step=1.0,
              size=(64, 64), reference=ref)
    assert tuple(s.metrics) == METRIC_KEYS
    m = s.metrics
    # Catmull-Rom reproduces the sphere's quadratic exactly: only silhouette pixels differ
    assert m["depth_err_p95"] < 1e-4 and m["normal_err_deg_mean"] < 0.1
    assert m["delta_e_mean"] < 0.1 and m["coverage_fp"] < 1e-3 and m["coverage_fn"] < 1e-3
    assert m["pinholes"] == 0 and m["flicker"] < 0.1
    # the reference-free flicker of an exactly representable field is ~0 (measured 0.029 deg:
    # the bilinear reprojection of the normals, metrics.temporal.DEPTH_SPAN_PX)
    assert m["flicker_free"] < 0.05
    assert s.details["flicker_free_reference"] < 0.05
    # ... and so is its resampling error (float32 storage of T; measured ~1e-8 relative)
    for ref in ("scheme", "truth"):
        assert m[f"resample_rms_rel_vs_{ref}"] < 1e-6 and m[f"resample_max_rel_vs_{ref}"] < 1e-6
        assert m[f"resample_hit_rms_rel_vs_{ref}"] < 1e-6
        assert m[f"resample_depth_shift_mean_vs_{ref}"] < 1e-5
    assert s.details["resample_hit_residual_max"] < 1e-6
    assert len(s.frames) == 2 and s.frames[1].view.yaw == 21.0
    assert s.params["reference"] == "analytic field" and s.params["frames"] == 2
    assert s.timings["reference_build_s"] == 0.0        # the mesh was passed in


def _same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and np.isnan(a)
                      and np.isnan(b))


def test_known_values_give_the_same_scores(sphere):
    """score_frames given what the study computes once (the reference's flicker_free per
    scene, the CIEDE2000 map it also draws) returns exactly the metrics and details it
    computes itself; an unknown key is refused."""
    from isobench.bench.study.scoring import score_frames
    from isobench.metrics.image import delta_e_map, rgb_to_lab
    from isobench.metrics.temporal import flicker_free
    vol, fld, ref = sphere
    res = score(vol, fld, 0.0, "trilinear", "trilinear", View(20, 30, 0, 40, 40), frames=3,
                reference=ref)
    fr = res.frames
    rgb, rgb_r = np.stack([f.rgb for f in fr]), np.stack([f.ref_rgb for f in fr])
    known = {"flicker_free_reference": flicker_free(
                 np.stack([f.ref_hits.mask for f in fr]),
                 np.stack([f.ref_hits.depth for f in fr]),
                 np.stack([f.ref_hits.normal for f in fr]), [f.plane for f in fr]),
             "delta_e_map": delta_e_map(rgb, rgb_r, rgb_to_lab(rgb), rgb_to_lab(rgb_r))}
    m0, d0 = score_frames(fr)
    m1, d1 = score_frames(fr, known=known)
    assert m0.keys() == m1.keys() and d0.keys() == d1.keys()
    assert all(_same(m0[k], m1[k]) for k in m0), [k for k in m0 if not _same(m0[k], m1[k])]
    assert all(_same(d0[k], d1[k]) for k in d0)
    assert d1["flicker_free_reference"] == known["flicker_free_reference"] is not None
    with pytest.raises(InputError, match="known"):
        score_frames(fr, known={"sobel": 1.0})


def test_score_trilinear_is_worse_than_catmull_rom_on_the_sphere(sphere):
    vol, fld, ref = sphere
    kw = dict(view=View(20, 10, 0), frames=1, size=(64, 64), reference=ref)
    cr = score(vol, fld, 0.0, "catmull-rom", "tricubic", **kw).metrics
    tl = score(vol, fld, 0.0, "trilinear", "trilinear", **kw).metrics
    assert cr["flicker"] is None and tl["flicker"] is None
    for key in ("depth_err_mean", "normal_err_deg_mean", "delta_e_mean", "sobel_energy",
                "resample_rms_vs_truth", "resample_depth_shift_mean_vs_truth"):
        assert tl[key] > 5 * cr[key]


# --- the CLI --------------------------------------------------------------------------------


def test_cli_score_json(capsys):
    rc = main(["score", "sphere", "--size", "48", "--frames", "3", "--rotate", "20,10,0",
               "--resample", "trilinear", "--trace", "trilinear", "--ref-factor", "2",
               "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    doc = json.loads(out)
    assert set(doc) == {"params", "reference", "metrics", "details", "timings"}
    assert doc["reference"]["kind"] == "analytic" and doc["reference"]["shape"] == [41, 41, 41]
    assert list(doc["metrics"]) == list(METRIC_KEYS)
    assert all(isinstance(doc["metrics"][k], (int, float)) for k in METRIC_KEYS)
    p = doc["params"]
    assert (p["volume"], p["iso"], p["resample"], p["trace"], p["frames"], p["size"]) == \
        ("sphere", 0.0, "trilinear", "trilinear", 3, [48, 48])


def test_cli_score_text_and_null_flicker(capsys):
    assert main(["score", "torus", "--size", "40", "--ref-factor", "2"]) == 0
    out = capsys.readouterr().out
    for key in METRIC_KEYS:
        assert key in out
    assert main(["score", "torus", "--size", "40", "--ref-factor", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["metrics"]["flicker"] is None and doc["metrics"]["flicker_free"] is None


def test_cli_score_a_file_is_judged_by_its_full_resolution(tmp_path, capsys):
    path = tmp_path / "ball.npy"
    np.save(path, get_phantom("sphere").volume().values)
    assert main(["score", str(path), "--size", "40", "--ref-factor", "2"]) == 2
    assert "--iso" in capsys.readouterr().err
    common = ["score", str(path), "--iso", "0", "--size", "40", "--json"]
    assert main(common) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reference"]["kind"] == "decimated" and doc["reference"]["shape"] == [41, 41, 41]
    assert doc["params"]["shape"] == [21, 21, 21] and doc["params"]["ref_factor"] == 2
    assert doc["params"]["rotate"] == [30.0, 20.0, 0.0]          # a file's oblique default
    assert main(common + ["--decimate", "1", "--ref-factor", "2"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reference"]["kind"] == "neutral" and doc["reference"]["shape"] == [41, 41, 41]
    neutral = doc["metrics"]["depth_err_p95"]
    # the Catmull-Rom reference only on request; it reproduces the quadratic sphere exactly
    assert main(common + ["--decimate", "1", "--ref-factor", "2", "--reference",
                          "catmull-rom"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["params"]["reference"].startswith("catmull-rom: S itself")
    assert doc["metrics"]["depth_err_p95"] < 1e-3
    assert neutral < 2e-2


@pytest.mark.parametrize("args, what", [
    (["--size", "0"], "--size"),
    (["--frames", "0"], "--frames"),
    (["--frames", "two"], "--frames"),
    (["--resample", "nearest"], "resampler"),
    (["--trace", "nearest"], "tracer"),
    (["--rotate", "1,2"], "--rotate"),
    (["--iso", "7"], "--iso"),
    (["--ref-factor", "0"], "--ref-factor"),
    (["--step", "nan"], "--step"),
])
def test_cli_score_bad_input_is_one_line_exit_2(args, what, capsys):
    assert main(["score", "sphere", "--size", "32", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and what in err and "Traceback" not in err


def test_cli_animate_writes_frames_gifs_and_score(tmp_path, capsys):
    out = tmp_path / "anim"
    rc = main(["animate", "torus", "--size", "40", "--frames", "3", "--step", "2",
               "--rotate", "20,30,0", "--ref-factor", "2", "--resample", "trilinear",
               "--trace", "trilinear", "-o", str(out)])
    assert rc == 0, capsys.readouterr().err
    names = {p.name for p in out.iterdir()}
    for kind in ("method", "reference", "error", "sobel"):
        assert {f"{kind}_{t:03d}.png" for t in range(3)} <= names
        assert f"{kind}.gif" in names and f"{kind}.webp" in names
    from PIL import Image

    with Image.open(out / "error.gif") as gif:
        assert gif.n_frames == 3 and gif.size == (40, 40)
    with Image.open(out / "sobel_001.png") as png:
        assert png.size == (40, 40)
    doc = json.loads((out / "score.json").read_text())
    assert list(doc["metrics"]) == list(METRIC_KEYS) and doc["params"]["frames"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim"]     # no temporary left


def test_cli_animate_refuses_a_non_empty_folder(tmp_path, capsys):
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["animate", "sphere", "--size", "32", "--frames", "2", "-o", str(out)]) == 2
    assert "empty" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert main(["animate", "sphere", "--size", "32", "-o", str(tmp_path / "no" / "x")]) == 2


def test_cli_animate_failure_leaves_no_partial_output(tmp_path, monkeypatch, capsys):
    def broken(path, frames):
        raise OSError("disk full")

    monkeypatch.setattr(cli_score, "write_animation", broken)
    out = tmp_path / "anim"
    rc = main(["animate", "sphere", "--size", "32", "--frames", "2", "--ref-factor", "2",
               "-q", "-o", str(out)])
    err = capsys.readouterr().err         # an OS error on the output: one line, exit 2 (-q: no
    #                                       progress lines before it)
    assert rc == 2 and "disk full" in err and str(out) in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


# --- the paper's claim ----------------------------------------------------------------------
#
# Trilinear/trilinear (tl) against Catmull-Rom/tricubic (cr), 128 x 128, 4 frames 1 degree
# apart, Sobel artifact energy and flicker pooled over the frames. Measured ratios tl / cr:
#
# scene                                          reference          sobel   flicker  flicker_free
# Marschner-Lobb 41^3, from above (0,180,25),    analytic, rf 4     1.70    1.92     4.36
#   zoom 2.5, turning about the view axis (roll)
# skull 68x64x64 (30,-70,0), zoom 3, yaw         Catmull-Rom of S   2.60    1.25     0.97
# skull 68x64x64 (30,-70,0), zoom 3, yaw         analytic, rf 2     0.62    0.97     0.97
# skull with edge width 1.3 voxels, zoom 1, yaw  analytic, rf 2     2.14    1.43     1.60
#
# (flicker_free is reference-free: the same on both skull references. The last column is the
# motion-compensated normal flicker of metrics.temporal; the L* second difference it replaced
# measured 2.35 and 1.30.)
#
# Marschner-Lobb is viewed straight down the z axis so that S's side faces, where the caster's
# background closure leaves staircase caps, are edge-on; the path turns about the view axis to
# keep them so. On the default skull the claim holds against the Catmull-Rom interpolant of S
# but not against the analytic field: its bone edge (w = 0.65 voxels) aliases at 68x64x64, so
# every reconstruction from the samples shows contour ripples of the samples themselves, and
# Catmull-Rom's sharper reconstruction shows them with more contrast than trilinear. With a
# band-limited edge (w = 1.3 voxels) the claim holds against the analytic field too.

TL = ("trilinear", "trilinear")
CR = ("catmull-rom", "tricubic")


def _ratios(vol, iso, views, refs):
    renders = {m: render_path(vol, iso, views, *m) for m in (TL, CR)}
    out = {}
    for label, ref in refs.items():
        ref_frames = trace_path(ref, views)
        s = {m: compare(r, ref_frames, views).metrics for m, r in renders.items()}
        out[label] = {k: s[TL][k] / s[CR][k] for k in ("sobel_energy", "flicker",
                                                         "flicker_free")}
    return out


@pytest.fixture(scope="module")
def skull_ratios():
    ph = get_phantom("skull")
    vol = ph.volume()
    views = camera_path(View(30.0, -70.0, 0.0, 128, 128, 1.0), 4, 1.0)
    return _ratios(vol, ph.default_iso, views, {
        "catmull-rom": build_reference(vol, None, ph.default_iso, 2),
        "analytic": build_reference(vol, ph.field(), ph.default_iso, 2)})


def test_claim_on_marschner_lobb():
    ph = get_phantom("marschner-lobb")
    vol = ph.volume()
    views = camera_path(View(0.0, 180.0, 25.0, 128, 128, 2.5), 4, 1.0, "roll")
    r = _ratios(vol, ph.default_iso, views,
                {"analytic": build_reference(vol, ph.field(), ph.default_iso, 4)})["analytic"]
    assert r["sobel_energy"] >= 1.5          # measured 1.70
    assert r["flicker"] >= 1.6               # measured 1.92
    assert r["flicker_free"] >= 3.5          # measured 4.36


def test_claim_on_the_skull_against_the_catmull_rom_reference(skull_ratios):
    r = skull_ratios["catmull-rom"]
    assert r["sobel_energy"] >= 2.3          # measured 2.84
    assert r["flicker"] >= 1.4               # measured 1.63


def test_claim_on_the_skull_against_the_analytic_field(skull_ratios):
    # The skull's edge width (1.3 voxels) is resolved by its 68x64x64 samples; at 0.65 voxels
    # the phantom aliased and every reconstruction, the reference included, rippled.
    r = skull_ratios["analytic"]
    assert r["sobel_energy"] >= 1.8          # measured 2.14
    assert r["flicker"] >= 1.25              # measured 1.43
    assert r["flicker_free"] >= 1.4          # measured 1.60


RAYCAST = [(r, t) for r in ("trilinear", "catmull-rom", "hardy") for t in ("trilinear",
                                                                          "tricubic")]


@pytest.mark.parametrize("name, view, axis", [
    ("marschner-lobb", View(0.0, 180.0, 25.0, 96, 96, 2.5), "roll"),
    ("skull", View(30.0, -70.0, 0.0, 96, 96, 1.0), "yaw")])
def test_reference_free_flicker_ranks_the_reference_below_every_method(name, view, axis):
    """The motion-compensated flicker_free sees artifacts, not the moving camera and light:
    the Embree reference (analytic field) scores below every ray-cast method. Measured at
    128 x 128, 4 frames: ML reference 1.32 deg, methods 5.2 (hardy/tricubic) .. 23.4
    (trilinear/trilinear); skull reference 0.10, methods 0.75 .. 1.95."""
    ph = get_phantom(name)
    vol = ph.volume()
    views = camera_path(view, 3, 1.0, axis)
    ref_frames = trace_path(build_reference(vol, ph.field(), ph.default_iso, 2), views)
    scores = {m: compare(render_path(vol, ph.default_iso, views, *m), ref_frames, views)
              for m in RAYCAST}
    ref_score = scores[RAYCAST[0]].details["flicker_free_reference"]
    for m, s in scores.items():
        assert ref_score < s.metrics["flicker_free"], m
        assert s.details["flicker_free_reference"] == ref_score
    assert scores[CR].metrics["flicker_free"] < scores[TL].metrics["flicker_free"]
