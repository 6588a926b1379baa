"""reports.perf: the performance section of the report, from the JSON of ``python -m
bench.perf``
(a real ``--quick`` output in ``data/perf-quick.json``), its floors and its failure modes."""

import copy
import html as htmllib
import json
import re
from pathlib import Path

import pytest

from isobench.reports.html import render_report
from isobench.reports.perf import (
    FLOOR_CUBIC,
    FLOOR_LINEAR,
    MESH_METHOD,
    check_perf,
    floors,
    load_perf,
    perf_section,
)

FIGURES = ("perf-resampling.svg", "perf-frames.svg", "perf-scaling.svg", "perf-sparse.svg")


def _text(path):
    """The page as text: tags dropped, entities decoded, runs of white space made one."""
    page = re.sub(r"<[^>]+>", " ", path.read_text())
    return re.sub(r"\s+", " ", htmllib.unescape(page))


def _table_rows(page, table_id):
    m = re.search(rf'<table class="data sortable perf" id="{table_id}">(.*?)</table>', page,
                  re.S)
    assert m, table_id
    return re.findall(r"<tr>", m.group(1).split("<tbody>")[1])


def test_section_from_the_quick_benchmark(perf_report):
    out, perf = perf_report["out"], perf_report["perf"]
    page = (out / "index.html").read_text()
    assert 'id="performance"' in page and 'href="#performance"' in page
    # the charts: SVG files next to index.html, referenced relatively
    for name in FIGURES:
        assert f'src="figures/{name}"' in page, name
        svg = (out / "figures" / name).read_text()
        assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert not re.search(r'(src|href)="(https?:)?//', page)
    # the tables, one row per benchmark row (the ratios in a table of their own)
    res = [r for r in perf["resampling"] if not r["method"].startswith("ratio ")]
    assert len(_table_rows(page, "perf-resampling")) == len(res)
    assert len(_table_rows(page, "perf-ratios")) == len(perf["resampling"]) - len(res)
    for key in ("frames", "scaling", "sparse", "limits"):
        assert len(_table_rows(page, f"perf-{key}")) == len(perf[key]) > 0
    text = _text(out / "index.html")
    # the machine, from the benchmark's environment
    env = perf["environment"]
    assert env["processor"] in text and f"{env['cpus']} CPUs" in text
    assert f"VTK {env['vtk']}" in text
    # the floors, stated per S size, computed from the ratio rows
    for r in perf["resampling"]:
        for mine, peer, target, name in (("catmull-rom", "vtk cubic", FLOOR_CUBIC, "VTK cubic"),
                                         ("trilinear", "vtk linear", FLOOR_LINEAR,
                                          "VTK linear")):
            if r["method"] == f"ratio {mine} / {peer}":
                n = r["S"].split("^")[0]
                status = "met" if r["mvox_s"] >= target else "not met"
                line = (f"{mine} resampling at {n}³: {r['mvox_s']:.2f}× {name} "
                        f"(floor {target:g}×: {status})")
                assert line in text, line
    # a quick run has no 1024² frame: that floor is not measured, and says so
    assert not any(r["size"] == 1024 for r in perf["frames"])
    assert "catmull-rom/tricubic frame at 1024²: no frame measured at 1024²" in text
    assert "(floor: faster than the mesh: not measured)" in text
    # how to get the section, in the section's own words
    assert "python -m isobench.bench.perf -o perf.json" in text


def test_no_perf_json_no_section(tiny):
    page = (tiny["out"] / "index.html").read_text()
    assert not (tiny["out"] / "perf.json").exists()
    assert 'id="performance"' not in page and "#performance" not in page


@pytest.fixture(scope="module")
def quick():
    return load_perf(Path(__file__).parent / "data" / "perf-quick.json")


def _ratio(doc, method, s, value):
    for r in doc["resampling"]:
        if r["method"] == method and r["S"] == s:
            r["mvox_s"] = value
            return
    raise AssertionError((method, s))


def _status(fl, start):
    hits = [f for f in fl if f["text"].startswith(start)]
    assert len(hits) == 1, (start, [f["text"] for f in fl])
    return hits[0]["status"], hits[0]["text"]


def test_floors_on_a_doctored_document(quick):
    doc = copy.deepcopy(quick)
    _ratio(doc, "ratio catmull-rom / vtk cubic", "32^3", 0.6)
    _ratio(doc, "ratio catmull-rom / vtk cubic", "64^3", 2.5)
    _ratio(doc, "ratio trilinear / vtk linear", "32^3", 1.5)     # the floor itself holds
    _ratio(doc, "ratio trilinear / vtk linear", "64^3", 1.49)
    base = {"per_frame_ms": 1.0, "build_ms": 0.0, "peak_mb": 1.0}
    doc["frames"] += [
        {"S": "64^3", "size": 1024, "method": "catmull-rom/tricubic", "single_ms": 9999.0, **base},
        {"S": "64^3", "size": 1024, "method": MESH_METHOD, "single_ms": 1.0,
         **base},
        {"S": "128^3", "size": 1024, "method": "catmull-rom/tricubic", "single_ms": 800.0,
         **base},
        {"S": "128^3", "size": 1024, "method": MESH_METHOD, "single_ms": 1000.0,
         **base},
        {"S": "128^3", "size": 512, "method": MESH_METHOD, "single_ms": 1.0,
         **base}]
    doc = check_perf(doc)
    fl = floors(doc)
    assert [f["status"] for f in fl].count("met") == 3
    s, text = _status(fl, "catmull-rom resampling at 32³")
    assert (s, text) == ("not met", "catmull-rom resampling at 32³: 0.60× VTK cubic "
                                    "(floor 2×: not met)")
    assert _status(fl, "catmull-rom resampling at 64³") == (
        "met", "catmull-rom resampling at 64³: 2.50× VTK cubic (floor 2×: met)")
    assert _status(fl, "trilinear resampling at 32³")[0] == "met"
    assert _status(fl, "trilinear resampling at 64³") == (
        "not met", "trilinear resampling at 64³: 1.49× VTK linear (floor 1.5×: not met)")
    # the frame floor: the largest S at 1024² (128³), not the 64³ row, nor the 512² one
    s, text = _status(fl, "catmull-rom/tricubic frame")
    assert s == "met" and "128³, 1024²: 800 ms" in text and "1000 ms" in text
    assert "1.25× faster" in text
    doc["frames"][-3]["single_ms"] = 1200.0                      # now slower than the mesh
    s, text = _status(floors(doc), "catmull-rom/tricubic frame")
    assert s == "not met" and "1.20× slower" in text
    doc["frames"] = [r for r in doc["frames"]
                     if not (r["S"] == "128^3" and r["method"].startswith("mesh")
                             and r["size"] == 1024)]
    assert _status(floors(doc), "catmull-rom/tricubic frame")[0] == "not measured"


def test_floors_without_vtk(quick):
    doc = copy.deepcopy(quick)
    doc["resampling"] = [r for r in doc["resampling"] if not r["method"].startswith("ratio ")]
    fl = floors(doc)
    assert [f["status"] for f in fl] == ["not measured"] * 3
    assert "no ratio to VTK cubic" in fl[0]["text"]
    doc = copy.deepcopy(quick)
    _ratio(doc, "ratio trilinear / vtk linear", "64^3", None)
    assert _status(floors(check_perf(doc)), "trilinear resampling at 64³")[0] == "not measured"


@pytest.mark.parametrize("text, message", [
    ("{not json", "not JSON"),
    ("[1, 2]", "expected a JSON object"),
    ('{"environment": {}, "resampling": [], "scaling": [], "sparse": []}', "missing frames"),
    ('{"environment": {}, "resampling": {}, "frames": [], "scaling": [], "sparse": []}',
     "resampling: expected a list of rows"),
])
def test_malformed_documents(tmp_path, text, message):
    path = tmp_path / "perf.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(message)) as exc:
        load_perf(path)
    assert str(path) in str(exc.value)


@pytest.mark.parametrize("section, index, key, value, message", [
    ("resampling", 1, "mvox_s", "fast", "resampling[1].mvox_s: expected a number or null, "
                                        "got 'fast'"),
    ("frames", 0, "size", 12.5, "frames[0].size: expected an integer, got 12.5"),
    ("sparse", 2, "mode", "thin", "sparse[2].mode: expected 'dense' or 'sparse'"),
    ("scaling", 0, "S", "big", "scaling[0].S: expected a size like '64^3'"),
    ("frames", 3, "method", None, "frames[3].method: expected a string, got None"),
])
def test_malformed_rows(quick, section, index, key, value, message):
    doc = copy.deepcopy(quick)
    doc[section][index][key] = value
    with pytest.raises(ValueError, match=re.escape(message)):
        check_perf(doc)
    del doc[section][index][key]
    with pytest.raises(ValueError, match=re.escape(f"{section}[{index}]: missing {key!r}")):
        check_perf(doc)


def test_malformed_perf_json_leaves_a_note(tiny, tmp_path):
    (tmp_path / "perf.json").write_text('{"environment": {}, "resampling": []}')
    assert perf_section(tmp_path)["error"].startswith("perf.json: missing frames")
    page = render_report(tiny["results"], {}, tmp_path)
    text = _text(page)
    assert "The performance section is left out: perf.json: missing frames, scaling, sparse" \
        in text
    assert "tiny-torus" in text and "Environment" in text   # the rest of the report is there
    assert not list((tmp_path / "figures").glob("perf-*.svg"))


def test_nan_is_read_as_null(tmp_path, quick):
    doc = copy.deepcopy(quick)
    doc["frames"][0]["peak_mb"] = float("nan")
    (tmp_path / "perf.json").write_text(json.dumps(doc))      # NaN, as bench.perf writes it
    got = load_perf(tmp_path / "perf.json")
    assert got["frames"][0]["peak_mb"] is None
    assert all(r["seconds"] is None for r in got["resampling"]
               if r["method"].startswith("ratio "))
