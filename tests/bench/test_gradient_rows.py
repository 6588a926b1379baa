"""Matrix rows per gradient estimator (issue 13, item 4): ``RESAMPLE/TRACE@gradient=central``
and the scene key ``gradient``; a tiny real run shows the normal error of both estimators, and
the bspline3 tracer's row (item 3)."""

import json

import pytest

from isobench.bench.cli.main import main
from isobench.bench.study.commands import score_command
from isobench.bench.study.scenes import parse_method, scene_from_dict, scene_to_dict
from isobench.methods.errors import InputError
from isobench.reports.html import _matrix
from isobench.reports.schema import validate


def test_label_option_and_scene_key():
    m = parse_method("catmull-rom/tricubic@gradient=central")
    assert (m.resample, m.trace, m.gradient, m.params) == ("catmull-rom", "tricubic",
                                                           "central", ())
    assert m.label == "catmull-rom/tricubic@gradient=central"
    plain = parse_method("catmull-rom/tricubic")
    assert plain.gradient == "analytic" and plain.label == "catmull-rom/tricubic"
    assert plain.identity() != m.identity()
    both = parse_method("hardy/tricubic@factor=3,gradient=central,r2=0.5")
    assert both.label == "hardy/tricubic@factor=3,gradient=central,r2=0.5"
    for bad, needle in [("catmull-rom/tricubic@gradient=sobel", "gradient"),
                        ("marching-cubes/embree@gradient=central", "only factor")]:
        with pytest.raises(InputError, match=needle):
            parse_method(bad)
    s = scene_from_dict({"volume": "torus", "gradient": "central", "sweeps": False,
                         "methods": ["trilinear/trilinear", "catmull-rom/tricubic@gradient="
                                     "analytic", "marching-cubes/embree@factor=1"]})
    assert [m.label for m in s.methods] == ["trilinear/trilinear@gradient=central",
                                            "catmull-rom/tricubic",
                                            "marching-cubes/embree@factor=1"]
    again = scene_from_dict(scene_to_dict(s))
    assert [m.identity() for m in again.methods] == [m.identity() for m in s.methods]
    assert "--gradient central" in score_command(s, s.methods[0])
    assert "--gradient" not in score_command(s, s.methods[1])
    with pytest.raises(InputError, match="gradient"):
        scene_from_dict({"volume": "torus", "gradient": "sobel"})


TINY = """
name = "tiny-torus"
volume = "torus"
shape = [24, 24, 24]
size = [48, 48]
methods = ["catmull-rom/tricubic", "catmull-rom/tricubic@gradient=central", "bspline3/bspline3"]
ref_factor = 2
repeats = 1
sweeps = false
[camera]
rotate = [20, 30, 0]
"""


def test_run_reports_the_normal_error_of_both_estimators(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "tiny.toml"), "-q", "-o", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    validate(results)
    recs = {r["label"]: r for r in results["records"]}
    analytic = recs["catmull-rom/tricubic"]
    central = recs["catmull-rom/tricubic@gradient=central"]
    assert (analytic["params"]["gradient"], central["params"]["gradient"]) == ("analytic",
                                                                               "central")
    # the estimator changes the normals only: the same surface, other normals
    for k in ("depth_err_mean", "coverage_fp", "coverage_fn"):
        if k in analytic["metrics"]:
            assert analytic["metrics"][k] == central["metrics"][k], k
    a, c = analytic["metrics"]["normal_err_deg_mean"], central["metrics"]["normal_err_deg_mean"]
    # (not on the sphere: there both are exact, as central differences are exact for quadratics
    # and the trilinear interpolant of a linear gradient is that gradient)
    assert a > 0 and c > 0 and abs(a - c) > 0.01
    html = (out / "index.html").read_text()
    assert "catmull-rom/tricubic@gradient=central" in html
    # the report's resampler x tracer grid holds the analytic row; the central one is listed
    # beside it, not written over it
    tracers, rows, extras = _matrix(results["records"])
    spline = recs["bspline3/bspline3"]
    assert rows == [("catmull-rom", [analytic, None]), ("bspline3", [None, spline])]
    assert extras == [central]
    # the B-spline pair in the matrix: its row, its pictures, every metric of a ray-cast row
    assert spline["kind"] == "raycast" and not spline["judged_by_own_interpolant"]
    for k in ("sobel_energy", "depth_err_mean", "normal_err_deg_mean", "resample_rms_vs_truth"):
        assert spline["metrics"][k] is not None and spline["metrics"][k] >= 0, k
    assert "bspline3/bspline3" in html
