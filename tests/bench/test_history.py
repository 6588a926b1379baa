"""The results history (bench.study.history, reports.trend, ``isobench history``, ``check
--history``): steps found where they were injected and not in noise, concurrent appends, a
corrupted file rejected and left alone, real runs recorded."""

import json
import sqlite3
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from isobench.bench.cli.history import trend_rows
from isobench.bench.cli.main import main
from isobench.bench.study.history import SCHEMA_VERSION, History, record_points
from isobench.reports.history import history_figure, history_steps
from isobench.reports.trend import check_latest, detect_step, per_commit


def _results(values: dict, code="c0", spread=None) -> dict:
    """A minimal results document: one record per (scene, method) with the given metrics."""
    recs = []
    for (scene, method), metrics in values.items():
        t = {"total_s": 0.1} if spread is None else {
            "total_s": spread["median"], "repeats": 3,
            "spread": {"total_s": {**spread, "samples": [spread["min"], spread["median"],
                                                        spread["max"]]}}}
        recs.append({"scene": scene, "label": method, "metrics": metrics, "timings": t})
    return {"code_version": code, "environment": {"processor": "test cpu", "cpus": 2},
            "run": {"command": "isobench run"}, "records": recs}


# -- the step detector ------------------------------------------------------------------------

def test_step_found_at_the_injected_index():
    rng = np.random.default_rng(1)
    y = list(0.30 + 0.002 * rng.standard_normal(12)) + list(0.33 + 0.002 * rng.standard_normal(8))
    s = detect_step(y)
    assert s.flagged and s.index == 12
    assert s.before == pytest.approx(0.30, abs=0.003) and s.after == pytest.approx(0.33, abs=0.003)


@pytest.mark.parametrize("seed", range(40))
def test_noise_without_a_step_is_not_flagged(seed):
    rng = np.random.default_rng(seed)
    y = 0.5 + 0.01 * rng.standard_normal(20)
    assert not detect_step(y).flagged


def test_constant_series_and_rounding_are_not_steps():
    assert not detect_step([0.25] * 10).flagged
    assert not detect_step([0.25] * 5 + [0.25 * (1 + 1e-9)] * 5).flagged
    assert detect_step([0.25] * 5 + [0.26] * 5).flagged          # 4 %: a real change
    assert detect_step([1.0, 2.0, 3.0]) is None                  # too short to split


def test_latest_against_the_spread():
    hist = [1.00, 1.02, 0.98, 1.01, 0.99, 1.00]
    # MAD of the residuals about 1.00 is 0.01 -> sigma 0.014826; 5 sigma = 0.074
    lat = check_latest(hist, 1.05)
    assert lat.sigma == pytest.approx(0.014826) and not lat.flagged
    assert check_latest(hist, 1.08).flagged and check_latest(hist, 0.92).flagged
    assert check_latest(hist[:2], 5.0) is None


def test_per_commit_takes_the_median_of_a_commits_runs():
    commits, vals = per_commit([("a", 1.0), ("a", 3.0), ("a", 2.0), ("b", 5.0), ("c", None)])
    assert commits == ["a", "b"] and vals == [2.0, 5.0]


# -- the database -----------------------------------------------------------------------------

def _synthetic_history(path, n=14, step_at=9):
    """n runs, one commit each; sobel of catmull-rom steps up by 0.05 at commit ``step_at``."""
    rng = np.random.default_rng(7)
    with History(path) as h:
        for i in range(n):
            cr = 0.20 + (0.05 if i >= step_at else 0.0) + 0.002 * rng.standard_normal()
            tl = 0.40 + 0.002 * rng.standard_normal()
            res = _results({("ml", "catmull-rom/tricubic"): {"sobel_energy": cr},
                            ("ml", "trilinear/trilinear"): {"sobel_energy": tl}},
                           spread={"median": 0.1, "min": 0.09, "max": 0.12})
            h.append(res, when=f"2026-01-{i + 1:02d}T00:00:00Z",
                     commit=(f"{i:02d}" + "a" * 38, False))


def test_history_command_flags_the_step_at_the_right_commit(tmp_path, capsys):
    path = tmp_path / "h.sqlite"
    _synthetic_history(path)
    assert main(["history", "--history", str(path), "--metric", "sobel_energy",
                 "--chart", str(tmp_path / "h.svg")]) == 0
    out = capsys.readouterr().out
    cr = next(line for line in out.splitlines() if "catmull-rom/tricubic  sobel_energy" in line)
    tl = next(line for line in out.splitlines() if "trilinear/trilinear  sobel_energy" in line)
    assert "STEP at 09aaaaaaaa" in cr and "STEP" not in tl
    assert (tmp_path / "h.svg").read_text().startswith("<?xml")
    with History(path) as h:
        series = {k: [p.__dict__ | {"label": p.label} for p in h.series(*k)]
                  for k in h.keys(quantity="sobel_energy")}
    steps = history_steps(series)
    assert [(s["method"], s["at"]) for s in steps] == [("catmull-rom/tricubic", "09aaaaaaaa")]
    history_figure(series, tmp_path / "again.svg")


def test_timing_spread_is_stored(tmp_path):
    path = tmp_path / "h.sqlite"
    _synthetic_history(path, n=3)
    with History(path) as h:
        p = h.series("ml", "trilinear/trilinear", "timings.total_s")[0]
    assert (p.value, p.lo, p.hi) == (0.1, 0.09, 0.12)
    assert list(record_points({"metrics": {"a": None, "b": 1}, "timings": {"t": 2.0}})) == \
        [("b", 1.0, None, None), ("timings.t", 2.0, None, None)]
    # "spread" and the count of repeats are no quantities of their own
    pts = list(record_points({"metrics": {}, "timings": {
        "total_s": 0.2, "repeats": 3, "spread": {"total_s": {"min": 0.1, "max": 0.3}}}}))
    assert pts == [("timings.total_s", 0.2, 0.1, 0.3)]


def test_schema_version_and_wal(tmp_path):
    path = tmp_path / "h.sqlite"
    History(path).close()
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    db.commit()
    db.close()
    with pytest.raises(Exception, match="newer isobench"):
        History(path)


@pytest.mark.parametrize("content", [b"not a database at all" * 100, b""])
def test_corrupted_history_is_rejected_and_left_alone(tmp_path, capsys, content):
    path = tmp_path / "h.sqlite"
    if content:
        path.write_bytes(content)
    else:                      # another program's SQLite file
        db = sqlite3.connect(path)
        db.execute("CREATE TABLE other (x)")
        db.commit()
        db.close()
    before = path.read_bytes()
    assert main(["history", "--history", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "left as it is" in err[0]
    assert path.read_bytes() == before


def test_two_processes_append_without_loss(tmp_path):
    path = tmp_path / "h.sqlite"
    History(path).close()
    code = textwrap.dedent(f"""
        import sys
        from isobench.bench.study.history import History
        res = {{"code_version": "c", "environment": {{}}, "run": {{}},
                "records": [{{"scene": "s", "label": "m" + sys.argv[1],
                              "metrics": {{"sobel_energy": float(i)}}, "timings": {{}}}}
                             for i in range(5)]}}
        for k in range(25):
            with History({str(path)!r}) as h:
                h.append(res, commit=("x", False))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", code, str(i)]) for i in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    with History(path) as h:
        assert len(h.runs()) == 50
        n = h.db.execute("SELECT count(*) FROM points").fetchone()[0]
    assert n == 2 * 25 * 5


# -- real runs --------------------------------------------------------------------------------

TINY = """
name = "hist-sphere"
volume = "sphere"
shape = [16, 16, 16]
size = [32, 32]
methods = ["trilinear/trilinear", "catmull-rom/tricubic"]
ref_factor = 2
sweeps = false
[camera]
rotate = [20, 30, 0]
frames = 2
"""


def test_runs_and_checks_are_recorded(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(TINY)
    hist = tmp_path / "h.sqlite"
    for i in range(3):
        assert main(["run", str(scene), "-q", "--no-report", "-o", str(tmp_path / f"o{i}"),
                     "--history", str(hist)]) == 0
    with History(hist) as h:
        runs = h.runs()
        vals = [p.value for p in h.series("hist-sphere", "trilinear/trilinear", "sobel_energy")]
    assert len(runs) == 3 and all(r["kind"] == "run" for r in runs)
    assert len(vals) == 3 and vals[0] == vals[1] == vals[2]       # deterministic renders
    res = json.loads((tmp_path / "o2" / "results.json").read_text())
    rows = trend_rows(res, hist, window=10, threshold=5.0)
    assert rows and all(r["status"] == "steady" for r in rows if "timings" not in r["quantity"])
    assert {r["status"] for r in rows if "timings" in r["quantity"]} <= {"steady", "slower",
                                                                         "faster"}
    # a metric that got worse beyond the spread is flagged
    res["records"][0]["metrics"]["sobel_energy"] *= 1.5
    worse = [r for r in trend_rows(res, hist, 10, 5.0) if r["status"] == "worse"]   # metrics
    assert [(r["method"], r["quantity"]) for r in worse] == \
        [(res["records"][0]["label"], "sobel_energy")]
    capsys.readouterr()
    assert main(["history", "--history", str(hist), "--scene", "hist-sphere"]) == 0
    assert "3 runs in" in capsys.readouterr().out
    # the report shows the history it was appended to
    assert main(["run", str(scene), "-q", "-o", str(tmp_path / "o3"), "--history",
                 str(hist)]) == 0
    html = (tmp_path / "o3" / "index.html").read_text()
    assert 'id="history"' in html and "last 4 recorded runs" in html
    assert (tmp_path / "o3" / "figures" / "history.svg").is_file()
