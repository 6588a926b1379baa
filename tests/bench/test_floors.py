"""The floors benchmark of issue 14 (bench.perf.floors): the verdicts from known numbers, and a
real tiny run's record."""

import math
import subprocess
import sys

from isobench.bench.perf.floors import measure, verdicts
from isobench.bench.study.spread import spread


def _row(method, *seconds):
    return {"method": method, "seconds": spread(seconds), "load": [0.0, 0.0]}


def _rows(cr, tri, mesh):
    # the rows of one table: each method's seconds and the mesh pipeline's
    return [_row("catmull-rom/tricubic", *cr), _row("trilinear/trilinear", *tri),
            _row("mesh: skimage + embree", *mesh)]


def test_verdicts_from_known_numbers():
    first = _rows((1.0, 0.9, 1.2), (0.7, 0.7, 0.8), (3.0, 3.3, 2.9))
    anim = _rows((0.5, 0.6, 0.5), (0.1, 0.1, 0.1), (0.2, 0.2, 0.2))
    fits = {"volume_exponent": 2.31, "volume_fit_range": [128, 512], "pixel_exponent": 0.9}
    got = verdicts(first, anim, {"rss_mb": 4095.0}, fits)
    values = [f["value"] for f in got]
    # medians: cr 1.0, tri 0.7, mesh 3.0 -> 3.0 and 3/0.7; animation 0.5/0.2, 0.1/0.2
    assert math.isclose(values[0], 3.0) and math.isclose(values[1], 3.0 / 0.7)
    assert math.isclose(values[2], 2.5) and math.isclose(values[3], 0.5)
    assert [f["met"] for f in got] == [True, False, False, True, True, False, None]
    assert values[4] == 4095.0 and values[5] == 2.31 and values[6] == 0.9
    assert len(got) == 7


def test_a_verdict_is_claimed_beyond_the_spread_only_where_every_pair_of_runs_gives_it():
    from isobench.bench.perf.floors import status_text
    # mesh 3.0 (2.9-3.3): cr 0.9-1.2 gives ratios 2.9/1.2 = 2.42 .. 3.3/0.9 = 3.67 (straddles
    # 3); tri 0.5-0.55 gives 5.27 .. 6.6 (all >= 5)
    first = _rows((1.0, 0.9, 1.2), (0.5, 0.55, 0.52), (3.0, 3.3, 2.9))
    # animation: cr 0.5-0.6 over mesh 0.2-0.25: 2.0 .. 3.0 (not met, straddling 2 from 2.0);
    # tri 0.1 over 0.2-0.25: 0.4 .. 0.5 (met throughout)
    anim = _rows((0.5, 0.6, 0.55), (0.1, 0.1, 0.1), (0.22, 0.2, 0.25))
    got = verdicts(first, anim, {"rss_mb": 100.0}, {"volume_exponent": 1.0})
    cr, tri, acr, atri = got[:4]
    assert math.isclose(cr["range"][0], 2.9 / 1.2) and math.isclose(cr["range"][1], 3.3 / 0.9)
    assert cr["met"] and cr["beyond_spread"] is False
    assert status_text(cr) == "met, within the spread"
    assert math.isclose(tri["range"][0], 2.9 / 0.55) and tri["met"] and tri["beyond_spread"]
    assert status_text(tri) == "met"
    assert math.isclose(acr["value"], 0.55 / 0.22) and not acr["met"]
    assert math.isclose(acr["range"][0], 0.5 / 0.25) and acr["beyond_spread"] is False
    assert status_text(acr) == "NOT MET, within the spread"
    assert atri["met"] and atri["beyond_spread"] and math.isclose(atri["range"][1], 0.1 / 0.2)
    # a single number (memory, an exponent) has no spread here
    assert all(f.get("beyond_spread") is None for f in got[4:])
    # a not-met floor beyond the spread: every pair of runs misses it
    slow = verdicts([_row("catmull-rom/tricubic", 2.0, 2.1), _row("mesh: skimage + embree",
                                                                    3.0, 3.1)], [], None, {})
    assert slow[0]["met"] is False and slow[0]["beyond_spread"] is True
    assert status_text(slow[0]) == "NOT MET"


def test_settle_waits_while_a_thread_of_the_process_burns_cpu_and_not_longer():
    import threading
    import time

    from isobench.bench.perf.timing import SETTLE_WINDOW, settle
    assert settle() < 1.0                                   # idle: a window or a few
    end = time.perf_counter() + 0.4

    def spin():                                             # a worker spinning, as Embree's
        while time.perf_counter() < end:
            pass
    worker = threading.Thread(target=spin)
    worker.start()
    waited = settle(max_s=3.0)
    worker.join()
    assert 0.3 < waited < 1.4                               # until it stopped
    end = time.perf_counter() + 0.8                         # busier than max_s: max_s
    worker = threading.Thread(target=spin)
    worker.start()
    waited = settle(max_s=0.2)
    worker.join()
    assert 0.2 <= waited <= 0.2 + 2 * SETTLE_WINDOW


def test_an_unmeasured_floor_says_so():
    got = verdicts([], [], None, {})
    assert all(f["met"] is None and f["value"] is None for f in got)


def test_a_tiny_real_run_records_spreads_and_floors():
    r = measure(24, 48, frames=2, repeats=3, big_n=32, volumes=(16, 24, 32), images=(32, 48),
                fit_from=24)
    assert [row["method"] for row in r["first_frame"]] == [
        "catmull-rom/tricubic", "trilinear/trilinear", "mesh: skimage + embree"]
    for row in r["first_frame"] + r["animation"]:
        s = row["seconds"]
        assert len(s["samples"]) == 3 and s["min"] <= s["median"] <= s["max"]
        assert len(row["load"]) == 2
    cubic = r["first_frame"][0]
    assert 0 < cubic["vertices_resampled"] <= cubic["plan_vertices"]
    assert r["rss"]["n"] == 32 and r["rss"]["rss_mb"] > 0
    assert len(r["floors"]) == 7 and r["floors"][4]["value"] == r["rss"]["rss_mb"]
    assert math.isfinite(r["exponents"]["fits"]["volume_exponent"])


def test_runs_alone():
    p = subprocess.run([sys.executable, "-m", "isobench.bench.perf.floors", "--help"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "floors" in p.stdout


def test_the_exponent_is_fitted_from_fit_from_on():
    # the fit uses the sizes from fit_from on: a known slope of 2 there, a wild point below
    rows = {16: 1000.0, 24: 24.0 ** 2, 32: 32.0 ** 2}
    from isobench.bench.perf import suite
    ok = [n for n in rows if n >= 24]
    assert abs(suite.fit_exponent(ok, [rows[n] for n in ok]) - 2.0) < 1e-12
