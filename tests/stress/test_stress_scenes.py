"""The corner-case scenes of the stability suite (bench/stress.py, section 2): every method on
every scene against the reference, 32 x 32 pixels.

Measured at 48 x 48 (isobench stress): every robust-solver method is clean on all 23 scenes
(no NaN pixel, pinhole, false hit, crack or double hit; no hit where none is expected) except
Hardy on the constant volume (its multiquadric does not reproduce constants: T overshoots the
constant by up to 0.35 % between the sites, so iso = the constant is crossed). The paper's
Cardano solver disagrees with the robust one on the same Catmull-Rom T in 11 scenes (the
Catmull-Rom segments of the quadratic sphere have c3 ~ float32 rounding, DESIGN.md "Errata").
"""

from __future__ import annotations

import numpy as np
import pytest

from isobench.bench.stress.crossings import ray_crossings
from isobench.bench.stress.scenes import (
    SCENE_METHODS,
    method_label,
    run_scene,
    scene_suite,
    stress_scenes,
)

SIZE = 32
SCENES = {s.name: s for s in stress_scenes()}
LABELS = [method_label(*m) for m in SCENE_METHODS]
KNOWN = {("constant", "hardy/trilinear"), ("constant", "hardy/tricubic+robust"),
         ("constant", "hardy/tricubic+cardano")}


@pytest.fixture(scope="module")
def results():
    out = scene_suite(list(SCENES.values()), SIZE, ref_factor=4)
    return {s["name"]: s for s in out["scenes"]}


def test_the_scenes_cover_the_corner_cases():
    tags = {t for s in SCENES.values() for t in s.tags}
    assert {"iso on grid", "constant", "binary", "thin", "anisotropy", "value scale",
            "rotation", "closure", "grazing"} <= tags
    rot = {tuple(s.rotate) for s in SCENES.values()}
    assert {(0, 0, 0), (45, 0, 0), (90, 0, 0), (1e-7, 1e-7, 1e-7)} <= rot
    assert {s.build()[0].shape[0] for s in SCENES.values() if "thin" in s.tags} == {2, 3, 4}
    assert len(SCENE_METHODS) == 9 and len(set(LABELS)) == 9


def _case(scene, label):
    if (scene, label) in KNOWN:
        return pytest.param(scene, label, marks=pytest.mark.xfail(
            strict=True, reason="Hardy's multiquadric does not reproduce constants (T overshoots "
                                "the constant between sites), so iso = the constant is crossed"))
    return (scene, label)


@pytest.mark.parametrize("scene,label", [_case(s, m) for s in SCENES for m in LABELS])
def test_scene_method(results, scene, label):
    row = results[scene]["methods"][label]
    assert "error" not in row, row.get("error")
    assert row["nan"] == 0
    assert row["pinholes"] == 0
    assert row["false_hits"] == 0
    if SCENES[scene].expect == "none":
        assert row["hits"] == 0
    if SCENES[scene].crossings:
        if scene == "iso-grid-ramp" and row["resample"] != "hardy":
            # every pixel's crossing lies on a T plane (Hardy's T is not linear: none do)
            assert row["boundary_crossings"] == row["hits"] > 0
        assert row["cracks"] == 0 and row["double_hits"] == 0
        assert row["first_crossing_mismatch"] == 0
    if row["solver"] == "robust":
        assert row["ok"]


@pytest.mark.parametrize("scene", [s for s in SCENES if SCENES[s].expect == "none"])
def test_expected_no_hits_holds_for_the_reference_too(results, scene):
    assert results[scene]["reference_hits"] == 0
    assert results[scene]["reference_ok"]


def test_catmull_rom_tricubic_is_exact_on_the_quadratic_sphere(results):
    # Catmull-Rom reproduces quadratics: depth error only from float32 T (interior pixels)
    for scene in ("rot-0", "rot-45", "rot-90", "rot-1e-7", "scale-1e+20", "iso-grid-sphere"):
        assert results[scene]["methods"]["catmull-rom/tricubic+robust"]["depth_err_p95"] < 1e-5


def test_axis_aligned_and_near_axis_views_agree(results):
    # rotation 0 and 1e-7 degrees see the same sphere: the same pixels, the same depths
    a = results["rot-0"]["methods"]
    b = results["rot-1e-7"]["methods"]
    for label in LABELS:
        assert a[label]["hits"] == b[label]["hits"]


def test_cardano_disagreements_are_recorded(results):
    rows = [results[s]["methods"]["catmull-rom/tricubic+cardano"] for s in SCENES]
    assert all("solver_disagreements" in r for r in rows)
    assert sum(r["solver_disagreements"] for r in rows) >= 0


def test_ray_crossings_agree_with_the_caster_on_a_ramp():
    from isobench.methods.render import cast, resample
    from isobench.methods.view import View

    vol, _ = SCENES["iso-grid-ramp"].build()
    res = resample(vol, View(0, 0, 0, 16, 16), "catmull-rom", 2.0)
    hits = cast(res, 8.0, "tricubic", "robust")
    cr = ray_crossings(res, 8.0, "tricubic", "robust")
    assert cr["boundary"] == hits.mask.sum() > 0          # one crossing on a T plane per ray
    assert cr["cracks"] == 0 and cr["double_hits"] == 0
    for (r, c), pos in cr["crossings"].items():
        if hits.mask[r, c]:
            assert res.grid.depth_of_k(pos[0]) == pytest.approx(hits.depth[r, c], abs=1e-9)


def test_run_scene_reports_a_crash_as_a_finding(monkeypatch):
    import isobench.methods.render as render_mod

    def boom(*a, **k):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(render_mod, "cast", boom)
    out = run_scene(SCENES["constant"], 8, SCENE_METHODS[:1], ref_factor=2)
    row = out["methods"]["trilinear/trilinear"]
    assert row["error"] == "RuntimeError: kaboom" and row["ok"] is False


def test_scaled_scene_reference_is_built_unscaled(results):
    # skimage's marching cubes loses accuracy at value scale 1e-20; the reference is built on
    # the unscaled sphere and the at-scale one is compared (recorded, not asserted equal)
    r = results["scale-1e-20"]
    assert r["reference_at_scale_diff"] is not None
    assert r["reference_hits"] == results["scale-1e+20"]["reference_hits"]
    assert np.isfinite(r["reference_s"])
