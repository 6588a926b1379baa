"""``isobench check`` and :mod:`reports.check`: exit codes 0 / 1 / 2 on doctored baselines, the
paper's orderings, bad baseline files."""

import copy
import json

import pytest

from isobench.bench.cli.main import main
from isobench.reports.check import (
    TOLERANCES,
    check_orderings,
    compare,
    compare_metric,
    format_table,
    validate_baseline,
)
from isobench.reports.schema import SchemaError

METRIC = "normal_err_deg_mean"


def _doctor(tiny, tmp_path, fn):
    base = json.loads(tiny["baseline"].read_text())
    fn(base)
    path = tmp_path / "doctored.json"
    path.write_text(json.dumps(base))
    return path


def _check(tiny, path, capsys):
    rc = main(["check", "--baseline", str(path), "--cache-dir", str(tiny["cache"]), "-q"])
    return rc, capsys.readouterr().out


def _scale(factor):
    def fn(base):
        v = base["records"][0]["metrics"][METRIC]
        assert v > 1.0                        # well above the absolute tolerances
        base["records"][0]["metrics"][METRIC] = v * factor
    return fn


def test_unchanged_baseline_passes(tiny, capsys):
    rc, out = _check(tiny, tiny["baseline"], capsys)
    assert rc == 0, out
    assert "-> PASS" in out


def test_small_drift_passes(tiny, tmp_path, capsys):
    rc, out = _check(tiny, _doctor(tiny, tmp_path, _scale(1.005)), capsys)
    assert rc == 0, out


def test_moderately_better_baseline_warns(tiny, tmp_path, capsys):
    rc, out = _check(tiny, _doctor(tiny, tmp_path, _scale(1 / 1.05)), capsys)
    assert rc == 1, out
    assert "WARN" in out and METRIC in out and "-> WARN" in out


def test_far_better_baseline_fails(tiny, tmp_path, capsys):
    """A baseline that claims results far better than the code gives must fail."""
    def all_better(base):
        for rec in base["records"]:
            for k, v in rec["metrics"].items():
                if v:
                    rec["metrics"][k] = v / 3
    rc, out = _check(tiny, _doctor(tiny, tmp_path, all_better), capsys)
    assert rc == 2, out
    assert "FAIL" in out and "worse" in out and "-> FAIL" in out


def test_far_worse_baseline_warns_as_improved(tiny, tmp_path, capsys):
    rc, out = _check(tiny, _doctor(tiny, tmp_path, _scale(3.0)), capsys)
    assert rc == 1, out
    assert "improved" in out


def test_missing_record_fails(tiny, tmp_path, capsys):
    def extra(base):
        rec = copy.deepcopy(base["records"][0])
        rec["label"] = "hardy/tricubic"
        base["records"].append(rec)
    rc, out = _check(tiny, _doctor(tiny, tmp_path, extra), capsys)
    assert rc == 2 and "missing from this run" in out


@pytest.mark.parametrize("text, needle", [("{", "not a JSON baseline"),
                                          ('{"schema": "x"}', "isobench.baseline"),
                                          (None, "no such file")])
def test_bad_baseline_is_exit_2(tmp_path, capsys, text, needle):
    path = tmp_path / "b.json"
    if text is not None:
        path.write_text(text)
    assert main(["check", "--baseline", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and err.count("\n") == 0


def test_compare_metric_levels():
    tol = TOLERANCES["sobel_energy"]
    assert compare_metric(1.0, 1.0, tol) == ("pass", "")
    assert compare_metric(1.0, 1.01, tol)[0] == "pass"        # 1 %: under warn
    assert compare_metric(1.0, 1.05, tol) == ("warn", "worse")
    assert compare_metric(1.0, 1.5, tol) == ("fail", "worse")
    assert compare_metric(1.0, 0.5, tol) == ("warn", "improved")
    assert compare_metric(0.001, 0.002, tol)[0] == "pass"     # under the absolute floor
    assert compare_metric(None, None, tol)[0] == "pass"
    assert compare_metric(None, 1.0, tol)[0] == "fail"
    assert compare_metric(1.0, None, tol)[0] == "fail"


def test_paper_orderings(tiny):
    res = copy.deepcopy(tiny["results"])
    a, b = res["records"][0], copy.deepcopy(res["records"][0])
    a["label"], b["label"] = "trilinear/trilinear", "catmull-rom/tricubic"
    b["metrics"]["sobel_energy"] = a["metrics"]["sobel_energy"] / 2
    b["metrics"]["flicker"] = a["metrics"]["flicker"] * 2          # violates the paper
    res["records"] = [a, b]
    res["scenes"][0]["methods"] = [a["label"], b["label"]]
    rows = check_orderings(res)
    assert {(r.metric, r.status) for r in rows} == {("sobel_energy", "pass"),
                                                     ("flicker", "fail")}
    base = {"schema": "isobench.baseline", "baseline_version": 1, "scenes": [{}],
            "records": [{"scene": r["scene"], "label": r["label"], "metrics": r["metrics"]}
                        for r in res["records"]]}
    chk = compare(res, base)
    text = format_table(chk)
    assert chk.exit_code == 2 and "violated" in text and "-> FAIL" in text


def test_validate_baseline_rejects_nan_and_unknown_metrics(tiny):
    base = json.loads(tiny["baseline"].read_text())
    validate_baseline(base)
    bad = copy.deepcopy(base)
    bad["records"][0]["metrics"]["sobel_energy"] = float("nan")
    with pytest.raises(SchemaError, match="sobel_energy"):
        validate_baseline(bad)
    bad = copy.deepcopy(base)
    bad["records"][0]["metrics"]["speed"] = 1.0
    with pytest.raises(SchemaError, match="speed"):
        validate_baseline(bad)
