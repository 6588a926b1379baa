"""reports.html and reports.figures: a self-contained page from plain data."""

import re

from isobench.reports.figures import pareto_front, resampling_figure
from isobench.reports.html import fmt, render_report


def test_report_is_self_contained(tiny):
    html = (tiny["out"] / "index.html").read_text()
    assert "<script src" not in html and "<link" not in html
    assert not re.search(r'(src|href)="(https?:)?//', html)
    for src in re.findall(r'src="([^"]+)"', html):
        assert (tiny["out"] / src).is_file(), src
    assert "tiny-torus" in html and "LaMar" in html
    assert 'class="data sortable metrics"' in html and "pareto-tiny-torus.svg" in html
    for label in ("trilinear/trilinear", "catmull-rom/trilinear",
                  "marching-cubes/embree@factor=1"):
        assert label in html
    svg = (tiny["out"] / "figures" / "pareto-tiny-torus.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "Pareto front" in svg


def test_report_shows_the_resampling_error(tiny):
    html = (tiny["out"] / "index.html").read_text()
    assert "resampling-tiny-torus.svg" in html and "The resampling error" in html
    for key in ("resample_rms_rel_vs_truth", "resample_depth_shift_mean_vs_scheme"):
        assert key in html                          # table header titles and the glossary
    svg = (tiny["out"] / "figures" / "resampling-tiny-torus.svg").read_text()
    assert "T factor" in svg and "vs truth" in svg


def _rec(resample, trace, factor, value, kind="raycast"):
    m = {f"resample_{k}_vs_{ref}": (value if kind == "raycast" else None)
         for ref in ("scheme", "truth") for k in ("rms_rel", "hit_rms_rel", "depth_shift_mean")}
    return {"kind": kind, "resample": resample, "trace": trace, "metrics": m,
            "params": {"factor": factor, "r2": None}}


def test_resampling_figure_draws_a_factor_sweep_and_skips_scenes_without_it(tmp_path):
    recs = [_rec("catmull-rom", "tricubic", f, 0.01 / f) for f in (1.0, 2.0, 3.0)]
    recs.append(_rec("trilinear", "trilinear", 2.0, 0.03))
    path = resampling_figure(recs, tmp_path / "r.svg", title="sweep")
    svg = (tmp_path / "r.svg").read_text()
    assert path == str(tmp_path / "r.svg") and "sweep" in svg and "tracer: tricubic" in svg
    assert resampling_figure([_rec("marching-cubes", "embree", 1.0, 0, "mesh")],
                             tmp_path / "m.svg") is None
    assert not (tmp_path / "m.svg").exists()


def test_report_without_pictures(tiny, tmp_path):
    path = render_report(tiny["results"], {}, tmp_path)
    html = path.read_text()
    assert "tiny-torus" in html and "<img class=\"v-" not in html


def test_pareto_front():
    """Without spread (min = max) the front is the classical one."""
    pts = [(1, 1, 1, 5, "a"), (2, 2, 2, 3, "b"), (3, 3, 3, 4, "c"), (4, 4, 4, 1, "d"),
           (2, 2, 2, 3.5, "e"), (5, 5, 5, float("nan"), "f")]
    assert [p[4] for p in pareto_front(pts)] == ["a", "b", "d"]


def test_report_shows_the_spread_and_the_load(tiny):
    html = (tiny["out"] / "index.html").read_text()
    rec = tiny["results"]["records"][0]
    sp = rec["timings"]["spread"]["total_s"]
    assert re.search(r"\d \(\d[\d.]*–\d[\d.]*\)</td>", html)      # median (min–max)
    assert f"median of {len(sp['samples'])} samples" in html
    assert ">undominated</th>" in html and "undominated on: " in html
    assert "load average at the start" in html and "CPU time / wall time" in html
    svg = (tiny["out"] / "figures" / "pareto-tiny-torus.svg").read_text()
    assert "beyond the timing spread" in svg


def test_fmt():
    assert fmt(None) == "–" and fmt(3) == "3" and fmt(0.000123456) == "0.0001235"
    assert fmt(float("nan")) == "–" and fmt(True) == "yes"
