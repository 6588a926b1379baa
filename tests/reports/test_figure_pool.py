"""The report's charts drawn in a helper process are the files the caller would draw."""

from __future__ import annotations

import pytest

from isobench.reports.figure_pool import FigurePool
from isobench.reports.figures import pareto_figure, prime_styles
from isobench.reports.html import render_report


def _fail(path):
    raise ValueError(f"cannot draw {path}")


def test_helper_draws_the_same_bytes(tiny, tmp_path):
    """A speed / accuracy chart written by the forked helper is byte for byte the one the
    caller writes itself (deterministic SVG, the same styles)."""
    records = tiny["results"]["records"]
    prime_styles(records)
    with FigurePool(helper=True) as pool:
        job = pool.submit(pareto_figure, records, tmp_path / "helper.svg", title="t")
        assert job.result() == str(tmp_path / "helper.svg")
    with FigurePool(helper=False) as pool:
        pool.submit(pareto_figure, records, tmp_path / "here.svg", title="t").result()
    here = (tmp_path / "here.svg").read_bytes()
    assert here.startswith(b"<?xml") and len(here) > 10_000
    assert (tmp_path / "helper.svg").read_bytes() == here


def test_helper_errors_reach_the_caller(tmp_path):
    with FigurePool(helper=True) as pool:
        job = pool.submit(_fail, str(tmp_path / "x.svg"))
        with pytest.raises(ValueError, match="cannot draw"):
            job.result()


def test_report_is_the_same_with_and_without_the_helper(tiny, tmp_path, monkeypatch):
    """The whole report (page and charts) is the same files whether the helper draws the
    fronts or this process draws everything."""
    import isobench.reports.html as html
    res = tiny["results"]
    render_report(res, {}, tmp_path / "a")
    monkeypatch.setattr(html, "FigurePool", lambda: FigurePool(helper=False))
    render_report(res, {}, tmp_path / "b")
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*")
                   if p.is_file())
    assert any(p.name.startswith("pareto-") for p in files)
    assert files == sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*")
                           if p.is_file())
    for p in files:
        assert (tmp_path / "a" / p).read_bytes() == (tmp_path / "b" / p).read_bytes(), p
