"""reports.html and reports.figures: a self-contained page from plain data."""

import re

from isobench.reports.figures import pareto_front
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
