"""``isobench stress`` separates documented limits from failures and exits 1 when a solver
fails a case it claims to handle (issue 15, item 6)."""

import json

from isobench.bench.cli.main import main
from isobench.bench.stress import claims
from isobench.bench.stress.suite import cubic_cases, cubic_suite


def _row(solver, family, count_ok, error):
    return {"solver": solver, "family": family, "case": "c", "count_ok": count_ok,
            "error": error, "wrong": (not count_ok) or error > 1e-6}


def test_classify_by_hand():
    roots = {"solvers": {"robust": {}, "cardano": {}},
             "cases": [_row("robust", "near-triple", True, 2e-5),     # limit
                       _row("robust", "near-triple", False, 2e-5),    # wrong count: failure
                       _row("robust", "near-triple", True, 1e-3),     # beyond the limit
                       _row("robust", "simple", True, 2e-6),          # failure
                       _row("robust", "simple", True, 1e-7),          # right
                       _row("cardano", "simple", False, 1.0)]}        # not claimed
    c = claims.classify(roots)
    assert c["robust"]["limits"] == 1 and len(c["robust"]["failures"]) == 3
    assert c["cardano"] == {"failures": [], "limits": 0, "unclaimed": 1}


def test_robust_fails_only_within_its_documented_limit():
    res = cubic_suite(cubic_cases(quick=True), solvers=("robust",))
    c = claims.classify(res)["robust"]
    assert c["failures"] == []
    assert c["limits"] == res["solvers"]["robust"]["wrong"] > 0


def test_stress_exit_status(tmp_path, monkeypatch, capsys):
    argv = ["stress", "--quick", "--sections", "roots", "-o"]
    assert main(argv + [str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    robust = next(x for x in out.splitlines() if x.split()[1:3] == ["roots", "robust"])
    assert robust.startswith("ok ") and "within documented limits" in robust
    assert not any(x.startswith("FAIL") for x in out.splitlines()), out
    # claim that the textbook formula handles everything: its wrong cubics are failures now
    monkeypatch.setitem(claims.CLAIMS, "cardano", ("*",))
    assert main(argv + [str(tmp_path / "b")]) == 1
    captured = capsys.readouterr()
    assert "claims to handle" in captured.err
    assert any(x.startswith("FAIL roots  cardano") for x in captured.out.splitlines())
    doc = json.loads((tmp_path / "b" / "stability.json").read_text())
    assert doc["summary"]["claim_failures"] > 0 and doc["summary"]["ok"] is False
