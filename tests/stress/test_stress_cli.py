"""``isobench stress -o DIR`` end to end, and the stability section of the report
(reports/stability.py) from plain data."""

from __future__ import annotations

import json
import re

import pytest

from isobench.bench.cli.main import main
from isobench.reports.stability import render_stability


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("stress") / "out"
    rc = main(["stress", "--quick", "-o", str(out)])
    return rc, out


def test_stress_writes_json_and_html(quick_run, capsys):
    rc, out = quick_run
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["stability.html", "stability.json"]
    doc = json.loads((out / "stability.json").read_text())
    assert doc["schema"] == "isobench.stability" and doc["schema_version"] == 1
    assert doc["quick"] is True and doc["sections"] == ["roots", "scenes", "precision", "hardy"]
    assert set(doc["roots"]["solvers"]) == {"robust", "cardano", "robust32", "cardano32"}
    assert len(doc["scenes"]["scenes"]) == 8
    assert all(len(s["methods"]) == 9 for s in doc["scenes"]["scenes"])
    assert doc["precision"]["phantoms"][0]["phantom"] == "sphere"
    assert any(r.get("error") for r in doc["hardy"]["rows"])        # R^2 = 1e20: singular
    items = {(x["section"], x["item"]) for x in doc["summary"]["lines"]}
    assert ("roots", "robust") in items and ("scenes", "catmull-rom/tricubic+robust") in items
    assert ("hardy", "hardy") in items


def test_stress_json_is_strict_json(quick_run):
    _, out = quick_run
    text = (out / "stability.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))


def test_stress_html_is_self_contained(quick_run):
    _, out = quick_run
    html = (out / "stability.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
    assert "<script" not in html and not re.search(r"\b(src|href)\s*=", html)
    assert "http://" not in html and "https://" not in html
    for heading in ("Summary", "Root solvers", "Corner-case scenes", "Precision",
                    "Hardy's multiquadric", "tangent-point", "robust32"):
        assert heading in html, heading


def test_stress_prints_the_summary(tmp_path, capsys):
    rc = main(["stress", "--quick", "--sections", "roots", "-o", str(tmp_path / "r")])
    text = capsys.readouterr().out
    assert rc == 0 and "robust" in text and "cardano32" in text
    doc = json.loads((tmp_path / "r" / "stability.json").read_text())
    assert doc["scenes"] is None and doc["hardy"] is None and doc["roots"] is not None
    assert "Corner-case scenes" not in (tmp_path / "r" / "stability.html").read_text()


def test_stress_into_an_empty_existing_folder(tmp_path):
    (tmp_path / "e").mkdir()
    assert main(["stress", "--quick", "--sections", "hardy", "-o", str(tmp_path / "e")]) == 0
    assert (tmp_path / "e" / "stability.json").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["e"]          # no temporary folder left


def test_stress_failure_leaves_nothing(tmp_path, monkeypatch, capsys):
    import isobench.bench.cli.stress as cs

    def broken(doc, standalone=True):
        raise RuntimeError("template exploded")

    monkeypatch.setattr("isobench.reports.stability.render_stability", broken)
    rc = main(["stress", "--quick", "--sections", "hardy", "-o", str(tmp_path / "x")])
    assert rc == 1 and "template exploded" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    assert cs.COMMANDS[0][0] == "stress"


# --- the report section from plain data ------------------------------------------------------

def _minimal(**over):
    doc = {"schema": "isobench.stability", "schema_version": 1,
           "generated": "2024-01-01T00:00:00Z", "quick": False, "sections": [],
           "summary": {"lines": [], "ok": True}, "roots": None, "scenes": None,
           "precision": None, "hardy": None, "timings": {"total_s": 0.0}}
    doc.update(over)
    return doc


def test_report_renders_with_no_sections():
    html = render_stability(_minimal())
    assert "Numerical stability" in html and "Root solvers" not in html


def test_report_section_is_embeddable():
    html = render_stability(_minimal(), standalone=False)
    assert html.lstrip().startswith("<section") and "<html" not in html


def test_report_escapes_text_and_shows_null_as_dash():
    line = {"section": "scenes", "item": "<b>x</b>", "ok": False, "text": "a < b & c"}
    html = render_stability(_minimal(summary={"lines": [line], "ok": False},
                                     timings={"total_s": float("nan")}))
    assert "<b>x</b>" not in html and "&lt;b&gt;x&lt;/b&gt;" in html
    assert "a &lt; b &amp; c" in html and "total –" in html


def test_report_rejects_other_documents():
    with pytest.raises(ValueError, match="isobench.stability"):
        render_stability({"schema": "isobench.results"})
