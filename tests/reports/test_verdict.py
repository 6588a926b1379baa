"""The verdict logic (:mod:`reports.verdict`) on records whose answers are worked out by hand."""

import math

import pytest

from isobench.reports.verdict import (
    COVERAGE_FAIL,
    VALUE_METRICS,
    accuracy,
    best_value,
    failures,
    fastest,
    most_accurate,
    scene_verdict,
)


def rec(label, ms=10.0, lo=None, hi=None, own=False, **metrics):
    """A record with the fields the verdict reads: time per frame in ms with its min-max."""
    lo = ms if lo is None else lo
    hi = ms if hi is None else hi
    return {"label": label, "judged_by_own_interpolant": own, "metrics": metrics,
            "timings": {"total_s": ms / 1000, "spread": {"total_s": {"min": lo / 1000,
                                                                      "max": hi / 1000}}}}


def test_accuracy_is_the_geometric_mean_of_best_over_value():
    a = rec("a", depth_err_mean=1.0, normal_err_deg_mean=4.0)
    b = rec("b", depth_err_mean=2.0, normal_err_deg_mean=1.0)
    acc = accuracy([a, b], ["depth_err_mean", "normal_err_deg_mean"])
    assert acc["a"] == pytest.approx(math.sqrt(1.0 * 0.25), rel=1e-6)
    assert acc["b"] == pytest.approx(math.sqrt(0.5 * 1.0), rel=1e-6)


def test_a_difference_under_one_percent_is_a_tie_and_over_it_is_not():
    a, b = rec("a", delta_e_mean=1.000), rec("b", delta_e_mean=1.005)
    cell = most_accurate([b, a], ["delta_e_mean"])
    assert cell["tie"] and [w["label"] for w in cell["winners"]] == ["a", "b"]
    c = rec("c", delta_e_mean=1.02)
    cell = most_accurate([a, c], ["delta_e_mean"])
    assert not cell["tie"] and [w["label"] for w in cell["winners"]] == ["a"]


def test_own_interpolant_keeps_its_tag_in_every_claim():
    mine = rec("catmull-rom/tricubic", ms=5.0, own=True, **{k: 0.1 for k in VALUE_METRICS})
    other = rec("trilinear/trilinear", ms=50.0, **{k: 1.0 for k in VALUE_METRICS})
    v = scene_verdict([mine, other], list(VALUE_METRICS))
    cells = [c for _, c in v["families"] if c] + [v["value"], v["fastest"]]
    assert len(cells) == 5
    for c in cells:
        assert c["winners"] == [{"label": "catmull-rom/tricubic", "own": True}]


def test_pinholes_fail_only_above_their_share_of_the_reference_pixels():
    few = {**rec("few", pinholes=4, coverage_fp=0.0, coverage_fn=0.0),
           "details": {"pixels_reference": 10_000}}          # 0.04 % <= 0.1 %
    many = {**rec("many", pinholes=40, coverage_fp=0.0, coverage_fn=0.0),
            "details": {"pixels_reference": 10_000}}         # 0.4 % > 0.1 %
    got = failures([few, many])
    assert [g["label"] for g in got] == ["many"]
    assert got[0]["why"] == "40 pinholes (0.40% of the reference's pixels)"


def test_failed_methods_pinholes_and_coverage_above_the_threshold():
    ok = rec("ok", pinholes=0, coverage_fp=COVERAGE_FAIL, coverage_fn=0.0)
    holes = rec("holes", pinholes=3, coverage_fp=0.0, coverage_fn=0.0)
    misses = rec("misses", pinholes=0, coverage_fp=0.0, coverage_fn=2 * COVERAGE_FAIL)
    got = failures([ok, holes, misses])
    assert [f["label"] for f in got] == ["holes", "misses"]
    assert got[0]["why"] == "3 pinholes" and got[1]["why"].startswith("coverage FN 0.02")


def test_fastest_names_every_method_whose_range_overlaps():
    a = rec("a", ms=10, lo=9, hi=12)
    b = rec("b", ms=11.5, lo=11, hi=14)      # overlaps a's 9-12
    c = rec("c", ms=20, lo=13, hi=25)        # starts above 12: slower beyond the spread
    cell = fastest([c, b, a])
    assert [w["label"] for w in cell["winners"]] == ["a", "b"] and cell["tie"]


def test_best_value_is_accuracy_per_ms_with_its_spread():
    m = dict.fromkeys(VALUE_METRICS, 1.0)
    a = rec("a", ms=10, lo=8, hi=12.5, **m)                # accuracy 1
    b = rec("b", ms=4, lo=4, hi=4, **{k: 4.0 for k in VALUE_METRICS})  # accuracy 1/4
    cell = best_value([a, b])
    # a: 1/10 per ms, range 1/12.5 .. 1/8 = 0.08 .. 0.125; b: 0.25/4 = 0.0625: no overlap
    assert [w["label"] for w in cell["winners"]] == ["a"]
    assert cell["text"] == "0.1 /ms (0.08–0.125)"
    b2 = rec("b", ms=3, lo=3, hi=3, **{k: 4.0 for k in VALUE_METRICS})   # 0.0833: overlaps
    assert best_value([a, b2])["tie"]


def test_coverage_counts_fp_plus_fn_in_geometry():
    a = rec("a", depth_err_mean=1.0, coverage_fp=0.01, coverage_fn=0.01)
    b = rec("b", depth_err_mean=1.0, coverage_fp=0.0, coverage_fn=0.001)
    fams = dict(scene_verdict([a, b], ["depth_err_mean", "coverage_fp",
                                       "coverage_fn"])["families"])
    assert [w["label"] for w in fams["geometry"]["winners"]] == ["b"]
    assert fams["temporal"] is None


def test_no_values_gives_no_claims():
    v = scene_verdict([rec("a")], ["flicker"])
    assert v["families"][2][1] is None and v["value"] is None and v["failed"] == []
