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
    independent_truth,
    validate_baseline,
)
from isobench.reports.schema import METRIC_KEYS, SchemaError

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
    n = 4 * len(METRIC_KEYS)
    assert f"check: {n} of {n} baseline values compared, 2 ordering tests" in out
    assert out.startswith("baseline: generated ") and "(same)" in out.splitlines()[0]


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


def _base_of(res):
    return {"schema": "isobench.baseline", "baseline_version": 1,
            "scenes": [{"name": sc["name"], "methods": list(sc["methods"])}
                       for sc in res["scenes"]],
            "records": [{"scene": r["scene"], "label": r["label"], "metrics": r["metrics"]}
                        for r in res["records"]]}


def _drop_record(res, label):
    res["records"] = [r for r in res["records"] if r["label"] != label]
    for sc in res["scenes"]:
        sc["methods"] = [m for m in sc["methods"] if m != label]


def test_missing_record_fails(tiny):
    """A baseline record the run does not have fails, and so does comparing fewer values than
    the baseline holds."""
    base = _base_of(tiny["results"])
    res = copy.deepcopy(tiny["results"])
    _drop_record(res, "catmull-rom/trilinear")
    chk = compare(res, base)
    notes = {r.note for r in chk.rows if r.status == "fail"}
    assert chk.exit_code == 2
    assert "missing from this run" in notes
    n = len(base["records"]) * len(METRIC_KEYS)
    assert chk.expected == n and chk.compared == n - len(METRIC_KEYS)
    assert f"compared {n - len(METRIC_KEYS)} of the baseline's {n} values" in notes


def test_record_new_to_the_baseline_fails(tiny):
    base = _base_of(tiny["results"])
    _drop_record(base, "catmull-rom/trilinear")
    chk = compare(tiny["results"], base)
    assert chk.exit_code == 2
    assert [(r.label, r.note) for r in chk.rows if r.status == "fail"] == \
        [("catmull-rom/trilinear", "not in the baseline")]


def test_baseline_records_must_match_its_scenes(tiny, tmp_path, capsys):
    def extra(base):
        rec = copy.deepcopy(base["records"][0])
        rec["label"] = "hardy/tricubic"
        base["records"].append(rec)
    assert main(["check", "--baseline", str(_doctor(tiny, tmp_path, extra)), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'hardy/tricubic': not a method of scene of baseline.scenes" in err, err
    assert err.count("\n") == 0


@pytest.mark.parametrize("doctor, needle", [
    (lambda b: [r.update(metrics={}) for r in b["records"]], "metrics: missing sobel_energy"),
    (lambda b: b["records"][1]["metrics"].pop("flicker"), "records[1].metrics: missing flicker"),
    (lambda b: b.update(tolerances={"flicker": {"fail": [9, 9]}}),
     "baseline.tolerances: not a baseline field"),
    (lambda b: b.update(orderings=[]), "baseline.orderings: not a baseline field"),
    (lambda b: b["records"][0].update(note="x"), "records[0].note: not a record field"),
    (lambda b: b["records"].append(copy.deepcopy(b["records"][0])), "a second record"),
    (lambda b: b["records"].pop(), "no record of scene 'tiny-torus'"),
])
def test_emptied_or_loosened_baseline_is_rejected(tiny, tmp_path, capsys, doctor, needle):
    """The gate cannot be emptied (no metrics, a metric dropped, a record dropped) nor loosened
    (a ``tolerances`` field): one line, exit 2 (check's fail code), before any work."""
    path = _doctor(tiny, tmp_path, doctor)
    assert main(["check", "--baseline", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and err.count("\n") == 0, err


def test_baseline_without_an_ordered_method_fails(tiny, tmp_path, capsys):
    """A baseline whose scenes lack trilinear cannot test the paper's ordering: it fails."""
    def no_trilinear(base):
        for sc in base["scenes"]:
            sc["methods"].remove("trilinear/trilinear")
        base["records"] = [r for r in base["records"] if r["label"] != "trilinear/trilinear"]
    rc, out = _check(tiny, _doctor(tiny, tmp_path, no_trilinear), capsys)
    assert rc == 2, out
    assert "cannot be tested: the scene lacks trilinear/trilinear" in out and "-> FAIL" in out


@pytest.mark.parametrize("reference, asserted", [("analytic", True), ("decimated", True),
                                                 ("catmull-rom", False), ("neutral", False)])
def test_orderings_only_on_independent_truth(tiny, reference, asserted):
    res = copy.deepcopy(tiny["results"])
    res["scenes"][0]["reference"] = reference
    rows = check_orderings(res)
    assert independent_truth(reference) is asserted
    if asserted:
        assert {r.metric for r in rows} == {"sobel_energy", "flicker"}
        assert all(r.scene == "tiny-torus" for r in rows)
    else:       # never against a reference built from a method being ordered
        assert [(r.scene, r.status) for r in rows] == [("*", "fail")]
        assert "no scene with independent truth" in rows[0].note


def test_null_ordered_metric_cannot_be_tested(tiny):
    res = copy.deepcopy(tiny["results"])
    for r in res["records"]:
        if r["label"] == "trilinear/trilinear":
            r["metrics"]["flicker"] = None
    rows = {r.metric: r for r in check_orderings(res)}
    assert rows["flicker"].status == "fail" and "null" in rows["flicker"].note
    assert rows["sobel_energy"].status == "pass"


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
    chk = compare(res, _base_of(res))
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
