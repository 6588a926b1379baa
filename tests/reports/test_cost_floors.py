"""The cost floors of issue 14 in the report's performance section (reports.perf.floor_status)."""

from isobench.bench.perf.floors import verdicts
from isobench.bench.study.spread import spread
from isobench.reports.perf.floor_status import cost_floors


def _row(method, *seconds):
    return {"method": method, "seconds": spread(seconds), "load": [1.0, 1.0]}


def test_cost_floors_carry_the_verdicts_and_the_spreads():
    first = [_row("catmull-rom/tricubic", 1.0, 0.9, 1.2), _row("trilinear/trilinear", 0.5),
             _row("mesh: skimage + embree", 3.0, 3.3, 2.9)]
    anim = [_row("catmull-rom/tricubic", 0.5), _row("trilinear/trilinear", 0.1),
            _row("mesh: skimage + embree", 0.2)]
    fits = {"volume_exponent": 2.5, "volume_fit_range": [128, 512], "pixel_exponent": 0.9}
    section = {"first_frame": first, "animation": anim,
               "floors": verdicts(first, anim, {"rss_mb": None, "error": "refused"}, fits)}
    got = cost_floors(section)
    assert [f["status"] for f in got] == ["met", "met", "not met", "met", "not measured",
                                          "not met"]
    assert "1.00 s (0.90–1.20, 3 runs) against 3.00 s (2.90–3.30, 3 runs)" in got[0]["text"]
    assert "refused" in got[4]["text"] and "pixels" in got[5]["text"]
    # catmull-rom's runs give mesh / method ratios 2.9/1.2 .. 3.3/0.9, straddling the floor 3
    assert got[0]["beyond_spread"] is False
    assert got[0]["text"].endswith("(met, within the spread: 2.42–3.67 over its runs)")
    assert got[1]["beyond_spread"] is True and got[1]["text"].endswith("(met)")


def test_no_section_no_entries():
    assert cost_floors(None) == [] and cost_floors({}) == []
