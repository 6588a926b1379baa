"""reports.figures: the front with the timing spread on hand-made points (ties, overlapping
ranges), its properties, and the Pareto chart's point labels (no two overlap)."""

import itertools
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.reports.figures import (
    OFF_FRONT,
    ON_FRONT,
    WITHIN_SPREAD,
    beaten_beyond_spread,
    build_pareto_figure,
    dominates,
    front_status,
    label_boxes,
    pareto_front,
)
from isobench.reports.html import front_tiers, undominated


def labels(points):
    return [p[4] for p in pareto_front(points)]


def test_front_on_hand_made_points():
    pts = [(10.0, 9.0, 11.0, 5.0, "A"),     # fastest, least accurate
           (10.5, 10.0, 12.0, 3.0, "B"),    # overlaps A, more accurate: A is out
           (20.0, 19.0, 21.0, 3.0, "C"),    # as accurate as B and slower beyond the spread
           (20.0, 18.0, 22.0, 1.0, "D"),    # most accurate
           (20.5, 19.5, 21.5, 1.0, "E"),    # ties D: overlapping, equally accurate
           (5.0, 4.0, 6.0, math.nan, "F")]  # not measured
    assert labels(pts) == ["B", "D", "E"]


def test_faster_beyond_the_spread_and_as_accurate_dominates():
    g, h = (1.0, 0.9, 1.1, 2.0, "G"), (2.0, 1.9, 2.1, 2.0, "H")
    assert dominates(g, h) and not dominates(h, g)
    assert labels([g, h]) == ["G"]


def test_overlapping_ranges_count_as_equally_fast():
    i, j = (1.0, 0.5, 1.5, 2.0, "I"), (1.2, 1.0, 2.0, 1.0, "J")
    assert labels([i, j]) == ["J"]             # I's lower median is within the spread
    # the ranges only touch: still not faster beyond the spread
    k, m = (1.0, 0.5, 1.0, 2.0, "K"), (1.5, 1.0, 2.0, 2.0, "M")
    assert labels([k, m]) == ["K", "M"]


def test_faster_and_less_accurate_both_stay():
    k, m = (1.0, 0.9, 1.1, 2.0, "K"), (2.0, 1.9, 2.1, 1.0, "M")
    assert labels([k, m]) == ["K", "M"]


def test_exact_ties_are_both_on_the_front():
    a, b = (1.0, 0.8, 1.2, 1.0, "a"), (1.0, 0.8, 1.2, 1.0, "b")
    assert labels([a, b]) == ["a", "b"]
    z1, z2 = (1.0, 1.0, 1.0, 1.0, "z1"), (1.0, 1.0, 1.0, 1.0, "z2")   # no spread at all
    assert labels([z1, z2]) == ["z1", "z2"]


def test_the_fastest_method_is_not_on_every_front():
    """The old front put the fastest method on every front by definition."""
    fast, good = (10.0, 8.0, 14.0, 9.0, "fast"), (11.0, 9.0, 15.0, 1.0, "good")
    assert labels([fast, good]) == ["good"]


_point = st.tuples(st.integers(0, 6), st.integers(0, 3), st.integers(0, 5))


def _pts(raw):
    """(lo, spread, error) integers -> points (time, lo, hi, error, index)."""
    return [(lo + w / 2, float(lo), float(lo + w), float(y), i)
            for i, (lo, w, y) in enumerate(raw)]


@settings(deadline=None)   # no timing in tests: a loaded machine is slow
@given(st.lists(_point, min_size=1, max_size=8))
def test_front_properties(raw):
    pts = _pts(raw)
    front = pareto_front(pts)
    assert front                                            # never empty
    on = {p[4] for p in front}
    for p in pts:
        beaten = any(dominates(q, p) for q in pts if q is not p)
        assert (p[4] not in on) == beaten
    ys = [p[3] for p in front]
    assert ys == sorted(ys, reverse=True)                   # a step line


@settings(deadline=None)   # no timing in tests: a loaded machine is slow
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 5)), min_size=1, max_size=8))
def test_without_spread_it_is_the_classical_front(raw):
    pts = [(float(x), float(x), float(x), float(y), i) for i, (x, y) in enumerate(raw)]
    classical = {p[4] for p in pts
                 if not any(q[0] <= p[0] and q[3] <= p[3] and (q[0] < p[0] or q[3] < p[3])
                            for q in pts)}
    assert set(labels(pts)) == classical


def tiers(points):
    status = front_status(points)
    return {p[4]: status[id(p[4])] for p in points if id(p[4]) in status}


def test_tiers_on_hand_made_points():
    pts = [(10.0, 9.0, 11.0, 5.0, "A"),     # overlaps B, less accurate: within the spread
           (10.5, 10.0, 12.0, 3.0, "B"),    # on the front
           (20.0, 19.0, 21.0, 3.0, "C"),    # as accurate as B, slower beyond the spread: off
           (20.0, 18.0, 22.0, 1.0, "D"),    # most accurate: on
           (30.0, 29.0, 31.0, 1.0, "E"),    # as accurate as D, slower beyond it: off
           (5.0, 4.0, 6.0, math.nan, "F")]  # not measured: no tier
    assert tiers(pts) == {"A": WITHIN_SPREAD, "B": ON_FRONT, "C": OFF_FRONT, "D": ON_FRONT,
                          "E": OFF_FRONT}


@settings(deadline=None)   # no timing in tests: a loaded machine is slow
@given(st.lists(_point, min_size=1, max_size=8))
def test_tier_properties(raw):
    pts = _pts(raw)
    t = tiers(pts)
    front = {p[4] for p in pareto_front(pts)}
    for p in pts:
        others = [q for q in pts if q is not p]
        decided = all(p[3] < q[3] or p[2] < q[1] for q in others)
        off = any(beaten_beyond_spread(q, p) for q in others)
        assert not (decided and off)                     # the tiers are disjoint
        assert t[p[4]] == (ON_FRONT if decided else OFF_FRONT if off else WITHIN_SPREAD)
        if decided:
            assert p[4] in front                         # on implies the Pareto front
        if off:
            assert p[4] not in front and any(dominates(q, p) for q in others)


@settings(deadline=None)   # no timing in tests: a loaded machine is slow
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 3), st.integers(0, 6),
                          st.integers(0, 3), st.integers(0, 4)), min_size=2, max_size=7))
def test_a_reversed_front_verdict_needs_a_reversed_speed_ordering(raw):
    """Two runs of the same methods (same errors, any time ranges): a method on the front in
    one run and off it beyond the spread in the other exists only where the two runs claim
    opposite speed orderings beyond the spread for some pair."""
    a = [(lo + w / 2, float(lo), float(lo + w), float(y), i)
         for i, (lo, w, _, _, y) in enumerate(raw)]
    b = [(lo + w / 2, float(lo), float(lo + w), float(y), i)
         for i, (_, _, lo, w, y) in enumerate(raw)]
    ta, tb = tiers(a), tiers(b)

    def faster(x, y):
        return x[2] < y[1]
    for first, second, t1, t2 in ((a, b, ta, tb), (b, a, tb, ta)):
        for i in t1:
            if t1[i] == ON_FRONT and t2[i] == OFF_FRONT:
                assert any(faster(first[i], first[j]) and faster(second[j], second[i])
                           for j in range(len(raw)) if j != i)


def _record(label, ms, lo, hi, errors, series=("matrix",), resample="hardy", r2=None,
            factor=2.0):
    sp = {"median": ms / 1e3, "min": lo / 1e3, "max": hi / 1e3, "samples": [lo / 1e3, hi / 1e3]}
    return {"label": label, "resample": resample, "trace": "tricubic", "series": list(series),
            "params": {"factor": factor, "r2": r2}, "kind": "raycast",
            "metrics": dict(errors), "timings": {"total_s": ms / 1e3, "spread": {"total_s": sp}}}


def test_undominated_counts_metrics():
    recs = [_record("fast", 10, 8, 14, {"a": 9.0, "b": 1.0}),
            _record("good", 11, 9, 15, {"a": 1.0, "b": 2.0}),
            _record("slow", 50, 45, 55, {"a": 1.0, "b": 0.5})]
    assert undominated(recs, ["a", "b"]) == {"fast": ["b"], "good": ["a"], "slow": ["b"]}


def test_front_tiers_of_records():
    recs = [_record("fast", 10, 8, 14, {"a": 9.0}),
            _record("good", 11, 9, 15, {"a": 1.0}),
            _record("slow", 50, 45, 55, {"a": 1.0})]
    assert front_tiers(recs, ["a"]) == {"fast": {"on": [], "within": ["a"]},
                                        "good": {"on": ["a"], "within": []},
                                        "slow": {"on": [], "within": []}}


def test_point_labels_do_not_overlap():
    """Hardy's R^2 sweep ends at two points that coincide (the skull's 'R²=0.25' and 'R²=2.5'
    collided): their labels start at the same offset from the same point, so unplaced they
    would cover each other."""
    recs = [_record("hardy/tricubic@r2=0.25", 100, 90, 110, {"sobel_energy": 1.0},
                    series=("r2",), r2=0.25),
            _record("hardy/tricubic@r2=2.5", 100.5, 90, 110, {"sobel_energy": 1.001},
                    series=("r2",), r2=2.5),
            _record("hardy/tricubic", 101, 90, 110, {"sobel_energy": 1.0005},
                    series=("r2",), r2=1.0),
            _record("catmull-rom/tricubic@factor=1", 50, 45, 55, {"sobel_energy": 2.0},
                    series=("factor",), resample="catmull-rom", factor=1.0),
            _record("catmull-rom/tricubic@factor=2", 50.2, 45, 55, {"sobel_energy": 2.0},
                    series=("factor",), resample="catmull-rom", factor=2.0),
            _record("catmull-rom/tricubic@factor=3", 50.1, 45, 55, {"sobel_energy": 2.001},
                    series=("factor",), resample="catmull-rom", factor=3.0)]
    fig = build_pareto_figure(recs, "labels", metrics=("sobel_energy",))
    texts = [t for ax in fig.axes for t in ax.texts if t.get_gid() == "point-label"]
    assert sorted(t.get_text() for t in texts) == ["R²=0.25", "R²=2.5", "×1", "×2", "×3"]
    boxes = label_boxes(fig)
    assert len(boxes) == 5 and all(b.width > 0 and b.height > 0 for b in boxes)
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), (a, b)
