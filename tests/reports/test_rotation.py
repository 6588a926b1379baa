"""The report's section "rotation step: resampled against direct" (reports.rotation): present
with direct records, absent without; the run's direct records have no resampling error."""

import json
import re

import pytest

from isobench.bench.cli.main import main
from isobench.reports.rotation import comparisons, rotation_section

SCENE = """
name = "tiny-direct"
volume = "torus"
shape = [24, 24, 24]
size = [40, 40]
methods = ["direct/tricubic", "catmull-rom/tricubic", "catmull-rom/tricubic@factor=1",
           "direct/trilinear", "trilinear/trilinear"]
ref_factor = 2
sweeps = false
repeats = 1
[camera]
rotate = [20, 30, 0]
frames = 2
step = 1.5
"""


@pytest.fixture(scope="module")
def direct_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("rotation")
    scene = root / "tiny.toml"
    scene.write_text(SCENE)
    out = root / "out"
    assert main(["run", str(scene), "--cache-dir", str(root / "cache"), "-q", "-o", str(out),
                 "--no-history"]) == 0
    return out, json.loads((out / "results.json").read_text())


def test_run_has_direct_rows_without_resampling_error(direct_run):
    out, res = direct_run
    recs = {r["label"]: r for r in res["records"]}
    assert {"direct/tricubic", "direct/trilinear", "catmull-rom/tricubic@factor=1"} <= set(recs)
    for label in ("direct/tricubic", "direct/trilinear"):
        m = recs[label]["metrics"]
        assert all(v is None for k, v in m.items() if k.startswith("resample_")), label
        assert m["sobel_energy"] is not None and m["depth_err_mean"] is not None
        assert recs[label]["timings"]["resample_s"] == 0.0
    # the rotated paths do have one
    assert recs["catmull-rom/tricubic"]["metrics"]["resample_rms_rel_vs_truth"] is not None


def test_section_present_with_direct_records(direct_run):
    out, res = direct_run
    html = (out / "index.html").read_text()
    assert 'id="rotation"' in html and "Rotation step: resampled against direct" in html
    assert 'href="#rotation"' in html
    assert (out / "figures" / "rotation.svg").is_file()
    table = html[html.index('id="rotation-table"'):]
    table = table[:table.index("</table>")]
    rows = re.findall(r"<tr class=\"(direct|rotated)\">", table)
    # per interpolant one direct row; tricubic at factors 1 and 2, trilinear at 2
    assert rows.count("direct") == 2 and rows.count("rotated") == 3


def test_comparisons_pair_the_interpolants(direct_run):
    _, res = direct_run
    cmp = {c["trace"]: c for c in comparisons(res["records"])}
    assert cmp["tricubic"]["direct"]["label"] == "direct/tricubic"
    assert [f for f, _ in cmp["tricubic"]["rotated"]] == [1.0, 2.0]
    assert [r["resample"] for _, r in cmp["trilinear"]["rotated"]] == ["trilinear"]
    # the speed gain is the direct path's time over the rotated one's
    sec = rotation_section([("tiny-direct", res["records"])], direct_run[0])
    row = next(r for r in sec["rows"] if r["label"] == "trilinear/trilinear")
    direct = cmp["trilinear"]["direct"]["timings"]["total_s"]
    rotated = cmp["trilinear"]["rotated"][0][1]["timings"]["total_s"]
    assert row["gain"]["v"] == pytest.approx(direct / rotated)


def test_section_absent_without_direct_records(tiny, tmp_path):
    html = (tiny["out"] / "index.html").read_text()
    assert 'id="rotation"' not in html and 'href="#rotation"' not in html
    assert rotation_section([("tiny-torus", tiny["results"]["records"])], tmp_path) is None
    assert not (tmp_path / "figures" / "rotation.svg").exists()
