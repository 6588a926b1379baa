"""What each root solver is claimed to handle, and its documented limits: the exit status of
``isobench stress``.

A wrong cubic (:func:`bench.stress.suite.cubic_suite`: wrong root count, or a root error above
``ROOT_TOL``) is a *failure* when its solver claims the case (:data:`CLAIMS`) and it is not a
documented limit (:data:`LIMITS`); ``isobench stress`` then exits 1. The other wrong cases are
reported as what they are:

* ``robust`` (the default solver) claims every case. Its one documented limit: three roots
  within ~1e-5 of one another (``near-triple``) merge, with the right count and a root error up
  to ``NEAR_TRIPLE_ERROR``: a triple root moves by the cube root of the coefficients' rounding
  (``(2^-53)^(1/3)`` ~ 5e-6, times the spread of the coefficients), far below a T cell.
* ``cardano``, ``robust32``, ``cardano32`` are the comparison solvers (the textbook formula,
  float32 arithmetic): they claim no case; their wrong cubics are the findings the report shows.
"""

from __future__ import annotations

#: solver -> the case families it is claimed to handle ("*": every family).
CLAIMS = {"robust": ("*",), "cardano": (), "robust32": (), "cardano32": ()}
#: Root error within which a near-triple case of the right count is a documented limit.
NEAR_TRIPLE_ERROR = 5e-5


def documented_limit(row: dict) -> bool:
    """Whether a wrong case (a row of ``cubic_suite(...)["cases"]``) is a documented limit."""
    return row["family"] == "near-triple" and row["count_ok"] and \
        row["error"] <= NEAR_TRIPLE_ERROR


def claimed(row: dict) -> bool:
    families = CLAIMS.get(row["solver"], ())
    return "*" in families or row["family"] in families


def classify(roots: dict) -> dict:
    """Per solver: ``failures`` (claimed, wrong, not a limit: names), ``limits`` (wrong within
    a documented limit) and ``unclaimed`` (wrong, not claimed) counts."""
    out = {name: {"failures": [], "limits": 0, "unclaimed": 0} for name in roots["solvers"]}
    for row in roots["cases"]:
        if not row["wrong"]:
            continue
        c = out.setdefault(row["solver"], {"failures": [], "limits": 0, "unclaimed": 0})
        if not claimed(row):
            c["unclaimed"] += 1
        elif documented_limit(row):
            c["limits"] += 1
        else:
            c["failures"].append(f"{row['family']}: {row['case']}")
    return out
