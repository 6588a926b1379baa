"""Adaptive degree through the house: method strings, sweeps, records, the command line and
the report's section (reports.adaptive)."""

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.imageio import read_image
from isobench.bench.study.scenes import default_sweeps, parse_method, scene_from_dict
from isobench.methods.errors import InputError
from isobench.reports.adaptive import MEASURABLE, adaptive_section, first_measurable


def test_method_strings_take_the_tracers_tol():
    m = parse_method("catmull-rom/adaptive@tol=3%")
    assert m.params == (("tol", 0.03),) and m.label == "catmull-rom/adaptive@tol=0.03"
    assert m.split_params() == ({}, {"tol": 0.03})
    h = parse_method("hardy/adaptive@r2=0.5,tol=0")
    assert h.split_params() == ({"r2": 0.5}, {"tol": 0.0})
    with pytest.raises(InputError, match="tol"):
        parse_method("catmull-rom/adaptive@tol=-2")
    with pytest.raises(InputError, match="tol"):
        parse_method("catmull-rom/tricubic@tol=0.1")            # not tricubic's parameter


def test_the_tol_sweep_is_a_series_of_catmull_rom_adaptive():
    sw = default_sweeps()
    assert sw["tol"] == [] and sw["tol_method"] == "catmull-rom/adaptive"   # only where named
    plain = scene_from_dict({"volume": "sphere", "methods": ["catmull-rom/tricubic"],
                             "sweeps": {"factor": []}})
    assert not any("tol" in m.series for m in plain.methods)
    sc = scene_from_dict({"volume": "sphere", "methods": ["catmull-rom/tricubic"],
                          "sweeps": {"factor": [], "tol": [0, 0.1]}})
    tols = sorted(dict(m.params)["tol"] for m in sc.methods if "tol" in m.series and m.params)
    assert tols == [0.0, 0.1]
    assert any(m.label == "catmull-rom/adaptive" and "tol" in m.series for m in sc.methods)


def test_render_with_adaptive(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert main(["render", "sphere", "--iso", "0", "--adaptive", "1%", "--size", "48",
                 "-o", str(out)]) == 0
    assert "catmull-rom/adaptive" in capsys.readouterr().out
    png, _ = read_image(out)
    assert png.shape == (48, 48, 3) and png.max() > 0.5


@pytest.mark.parametrize("argv,word", [
    (["--adaptive", "lots"], "--adaptive"),
    (["--adaptive", "1%", "--trace", "trilinear"], "--adaptive"),
])
def test_bad_adaptive_is_one_line_and_exit_2(tmp_path, capsys, argv, word):
    rc = main(["render", "sphere", "--iso", "0", *argv, "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and word in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def _record(tol, sobel, flicker, total, low=None, high=None, trace="adaptive"):
    params = {"factor": 2.0} if tol is None else {"factor": 2.0, "tol": tol}
    details = {} if low is None else {"cells_trilinear": low, "cells_tricubic": high}
    return {"scene": "s", "label": f"x{tol}{trace}", "resample": "catmull-rom", "trace": trace,
            "kind": "raycast", "series": ["tol"] if trace == "adaptive" else ["matrix"],
            "params": params, "metrics": {"sobel_energy": sobel, "flicker": flicker,
                                          "depth_err_mean": 0.1, "pinholes": 0},
            "timings": {"total_s": total, "trace_s": total / 2, "bounds_s": total / 4},
            "details": details}


def test_report_section_numbers():
    rows = [_record(0.0, 10.0, 1.0, 0.2, 0, 100), _record(0.01, 10.05, 1.0, 0.1, 25, 75),
            _record(0.1, 10.5, 1.02, 0.1, 90, 10), _record(None, 10.0, 1.0, 0.4, trace="tricubic")]
    results = {"scenes": [{"name": "s"}, {"name": "none"}], "records": rows}
    sec = adaptive_section(results)
    (sc,) = sec["scenes"]
    assert [r["tol"] for r in sc["rows"]] == [0.0, 0.01, 0.1]
    assert [r["share_trilinear"] for r in sc["rows"]] == [0.0, 0.25, 0.9]
    assert sc["rows"][1]["saved"] == pytest.approx(0.75) and sc["baseline_ms"] == 400.0
    assert sc["rows"][2]["added"]["sobel_energy"] == pytest.approx(0.5)
    # Sobel +0.5 % at TOL 0.01 is within MEASURABLE (1 %); +5 % at 0.1 is not; flicker +2 %
    assert MEASURABLE == 0.01 and sc["first"] == {"sobel_energy": 0.1, "flicker": 0.1}
    assert first_measurable(sc["rows"][1:], "flicker") is None          # no TOL = 0 row
    assert adaptive_section({"scenes": [{"name": "s"}], "records": rows[3:]}) is None


TINY = """
name = "tiny-torus"
volume = "torus"
shape = [24, 24, 24]
size = [48, 48]
methods = ["catmull-rom/tricubic"]
ref_factor = 2
repeats = 1
[camera]
rotate = [20, 30, 0]
frames = 2
[sweeps]
factor = []
mesh = []
tol = [0, 0.1]
"""


def test_a_run_with_the_sweep_reports_it(tmp_path):
    """A real ``isobench run`` with the TOL sweep: its records carry the degree shares, TOL 0
    has the tricubic image's metrics, and the page has the section."""
    import json
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY.replace("tol = [", "r2 = []\ntol = ["))
    out = tmp_path / "out"
    assert main(["run", str(scene), "-q", "--no-history", "-o", str(out)]) == 0
    records = json.loads((out / "results.json").read_text())["records"]
    ada = {r["params"]["tol"]: r for r in records if r["trace"] == "adaptive"}
    assert sorted(ada) == [0.0, 0.01, 0.1]
    assert ada[0.0]["details"]["cells_trilinear"] == 0
    assert ada[0.1]["details"]["cells_trilinear"] > 0
    cubic = next(r for r in records if r["label"] == "catmull-rom/tricubic")
    # the image metrics are the tricubic image's; at the hits T's interpolant is the tracer's,
    # which declares no points function: not measured (null), never a made-up number
    image = {k: v for k, v in cubic["metrics"].items() if not k.startswith("resample_hit")
             and not k.startswith("resample_depth")}
    assert {k: ada[0.0]["metrics"][k] for k in image} == image
    assert ada[0.0]["metrics"]["resample_hit_rms_rel_vs_truth"] is None
    page = (out / "index.html").read_text()
    assert 'id="adaptive"' in page and "Adaptive degree" in page
    assert np.isfinite(ada[0.1]["metrics"]["sobel_energy"])
