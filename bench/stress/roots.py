"""The root-solver section of ``isobench stress``: each solver of :data:`SOLVERS` on the cubics
of :func:`bench.stress.cubics.cubic_cases`, against exact roots.

LaMar, Hamann & Joy (1999) intersect each cell's cubic analytically (Section 5, Cardan's formula,
eqs. 5-6). :func:`cubic_suite` solves every case on [0, 1] and compares the roots with the exact
real roots of the *given float64 coefficients* computed with mpmath (:func:`mp_roots`; the number of
real roots from the exact rational discriminant, multiple roots from exact rational formulas, the
others by ``mpmath.polyroots`` at 60 + (decimal spread of the coefficients) digits).

* *Root error* of a root t against an exact root t*: ``|t - t*| / max(|t*|, 2**-10)``: the
  relative error, with |t*| floored at 2**-10 so that roots at the cell's near end (t* = 0,
  which an isovalue on a grid plane produces) are measured in absolute terms.
* A case's *error*: the Hausdorff distance, in root error, between the solver's roots and
  the exact roots in [0, 1] (each exact root to the nearest reported one, and each reported
  root to the nearest exact or *optional* root). Optional roots may be reported or not:
  real roots outside [0, 1] by at most :data:`ROOT_TOL`, and complex pairs x +- iy with
  ``y <= ROOT_TOL`` (a near-tangency, which a solver may call a double root).
* *Wrong count*: an exact root (or cluster of exact roots closer than :data:`COUNT_RADIUS`)
  with no reported root within COUNT_RADIUS (missed), a reported root farther than
  COUNT_RADIUS from every exact and optional root (spurious), or more reported roots in a
  cluster than it has distinct exact and optional roots (duplicated).
* A case is *wrong* if its count is wrong or its error exceeds :data:`ROOT_TOL` (1e-6, a
  millionth of a T cell). Cases whose coefficients a float32 variant cannot represent (the
  largest coefficient outside float32's normal range) are *skipped* for it.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np

from isobench.bench.stress.cubics import CubicCase, cubic_cases

#: Root solvers measured (methods.casting.roots): name -> (algorithm, precision).
SOLVERS = {"robust": ("robust", "float64"), "cardano": ("cardano", "float64"),
           "robust32": ("robust", "float32 coefficients"),
           "cardano32": ("cardano", "float32 arithmetic")}
#: A case is wrong if its root error exceeds this (a millionth of a T cell).
ROOT_TOL = 1e-6
#: Radius (root error) within which a reported root is taken to be meant for an exact root.
COUNT_RADIUS = 1e-3
#: Root errors are relative, with |t*| floored at this (module docstring).
ROOT_FLOOR = 2.0**-10
_FLT_MAX = float(np.finfo(np.float32).max)
_FLT_MIN = float(np.finfo(np.float32).tiny)


def _discriminant(c) -> tuple[int, Fraction]:
    """(degree, exact discriminant) of the polynomial with float coefficients c (ascending)."""
    f = [Fraction(x) for x in c]
    while f and f[-1] == 0:
        f.pop()
    deg = len(f) - 1
    if deg == 2:
        cc, b, a = f
        return 2, b * b - 4 * a * cc
    if deg == 3:
        d, cc, b, a = f
        return 3, (18 * a * b * cc * d - 4 * b ** 3 * d + b * b * cc * cc - 4 * a * cc ** 3
                   - 27 * a * a * d * d)
    return deg, Fraction(0)


def mp_roots(c) -> tuple[list[float], list[tuple[float, float]]]:
    """The exact real roots (distinct, ascending, as floats) and complex pairs ``(x, |y|)`` of
    ``c0 + c1 t + c2 t^2 + c3 t^3`` with the given float64 coefficients (module docstring)."""
    import mpmath

    f = [Fraction(x) for x in c]
    while f and f[-1] == 0:
        f.pop()
    deg = len(f) - 1
    if deg <= 0:
        return [], []
    if deg == 1:
        return [float(-f[0] / f[1])], []
    deg, disc = _discriminant(c)
    if deg == 2:
        cc, b, a = f
        if disc == 0:
            return [float(-b / (2 * a))], []
    else:
        d, cc, b, a = f
        d0 = b * b - 3 * a * cc
        if disc == 0:          # a multiple root (Cardano's cases, exactly)
            if d0 == 0:
                return [float(-b / (3 * a))], []
            double = (9 * a * d - b * cc) / (2 * d0)
            simple = (4 * a * b * cc - 9 * a * a * d - b ** 3) / (a * d0)
            return sorted({float(double), float(simple)}), []
    nonzero = [abs(x) for x in c if x != 0.0]
    spread = math.ceil(math.log10(max(nonzero)) - math.log10(min(nonzero)))
    dps = 60 + spread
    with mpmath.workdps(dps):
        coeffs = [mpmath.mpf(x) for x in c[:deg + 1]]
        roots = mpmath.polyroots(coeffs, maxsteps=4000, extraprec=4 * dps, asc=True)
        roots = [mpmath.mpc(r) for r in roots]
    if disc > 0:                 # all real, distinct
        return sorted(float(r.real) for r in roots), []
    # deg 3 with one real root, or deg 2 with none
    roots.sort(key=lambda r: abs(r.imag))
    if deg == 3:
        real = [float(roots[0].real)]
        pair = roots[1]
    else:
        real = []
        pair = roots[0]
    return real, [(float(pair.real), float(abs(pair.imag)))]


def root_error(t: float, exact: float) -> float:
    """``|t - t*| / max(|t*|, ROOT_FLOOR)`` (module docstring)."""
    return abs(t - exact) / max(abs(exact), ROOT_FLOOR)


def score_roots(got, real, pairs, lo: float = 0.0, hi: float = 1.0, tol: float = ROOT_TOL):
    """Compare a solver's roots with the exact ones (module docstring): a dict with ``error``
    (Hausdorff, in root error), ``missed``, ``spurious``, ``duplicated`` (counts),
    ``count_ok`` and ``wrong``."""
    got = [float(x) for x in got]
    required = [r for r in real if lo <= r <= hi]
    optional = [r for r in real if not lo <= r <= hi
                and root_error(r, min(max(r, lo), hi)) <= tol]
    optional += [x for x, y in pairs if y <= tol * max(abs(x), ROOT_FLOOR)
                 and root_error(x, min(max(x, lo), hi)) <= tol]
    points = sorted([(r, True) for r in required] + [(r, False) for r in optional])
    # clusters of exact points closer than COUNT_RADIUS
    clusters: list[list[tuple[float, bool]]] = []
    for p in points:
        if clusters and root_error(p[0], clusters[-1][-1][0]) <= COUNT_RADIUS:
            clusters[-1].append(p)
        else:
            clusters.append([p])
    assigned = [0] * len(clusters)
    spurious = 0
    err = 0.0
    for s in got:
        if not points:
            spurious += 1
            err = math.inf
            continue
        d = [min(root_error(s, p[0]) for p in cl) for cl in clusters]
        m = int(np.argmin(d))
        err = max(err, d[m])
        if d[m] > COUNT_RADIUS:
            spurious += 1
        else:
            assigned[m] += 1
    missed = 0
    duplicated = 0
    for cl, n in zip(clusters, assigned):
        n_req = sum(1 for _, req in cl if req)
        if n_req and n == 0:
            missed += 1
        if n > len({x for x, _ in cl}):
            duplicated += n - len({x for x, _ in cl})
        for x, req in cl:
            if req:
                err = max(err, min((root_error(s, x) for s in got), default=math.inf))
    count_ok = missed == 0 and spurious == 0 and duplicated == 0
    return {"error": err, "missed": missed, "spurious": spurious, "duplicated": duplicated,
            "count_ok": count_ok, "wrong": (not count_ok) or err > tol}


def _float32_representable(c) -> bool:
    """Whether a float32 variant can represent the polynomial: its largest coefficient is a
    normal float32 (or it is zero)."""
    m = max(abs(x) for x in c)
    return m == 0.0 or _FLT_MIN <= m <= _FLT_MAX


def cubic_suite(cases: list[CubicCase] | None = None, solvers=tuple(SOLVERS),
                tol: float = ROOT_TOL) -> dict:
    """Solve every case with every solver on [0, 1] and score it against :func:`mp_roots`
    (module docstring). Returns ``{"definitions", "solvers": {name: summary}, "families",
    "cases": [...]}``; a summary holds ``cases``, ``skipped``, ``wrong``, ``wrong_count``,
    ``inaccurate`` (count right, error > tol), ``max_error`` (over cases with the right count),
    ``max_error_family`` and ``worst`` (the 5 cases of largest error or wrong count)."""
    from isobench.methods.casting.roots import solve_cubic

    cases = cubic_cases() if cases is None else cases
    t0 = time.perf_counter()
    refs = [mp_roots(c.coeffs) for c in cases]
    ref_s = time.perf_counter() - t0
    rows = []
    summary = {}
    families: dict[str, dict] = {}
    for name in solvers:
        algo, prec = SOLVERS[name]
        s = {"algorithm": algo, "precision": prec, "cases": 0, "skipped": 0, "wrong": 0,
             "wrong_count": 0, "inaccurate": 0, "max_error": 0.0, "max_error_case": None,
             "worst": []}
        scored = []
        for case, (real, pairs) in zip(cases, refs):
            fam = families.setdefault(case.family, {}).setdefault(
                name, {"cases": 0, "skipped": 0, "wrong": 0, "max_error": 0.0})
            if name.endswith("32") and not _float32_representable(case.coeffs):
                s["skipped"] += 1
                fam["skipped"] += 1
                continue
            got = solve_cubic(*case.coeffs, 0.0, 1.0, method=name)
            sc = score_roots(got, real, pairs, 0.0, 1.0, tol)
            s["cases"] += 1
            fam["cases"] += 1
            if sc["wrong"]:
                s["wrong"] += 1
                fam["wrong"] += 1
            if not sc["count_ok"]:
                s["wrong_count"] += 1
            elif sc["error"] > tol:
                s["inaccurate"] += 1
            if sc["count_ok"]:
                if sc["error"] > s["max_error"]:
                    s["max_error"] = sc["error"]
                    s["max_error_case"] = f"{case.family}: {case.name}"
                fam["max_error"] = max(fam["max_error"], sc["error"])
            scored.append((case, got, sc))
            rows.append({"solver": name, "family": case.family, "case": case.name,
                         "roots": [float(x) for x in got], "error": sc["error"],
                         "count_ok": sc["count_ok"], "wrong": sc["wrong"]})
        bad = sorted(scored, key=lambda x: (x[2]["count_ok"], -x[2]["error"]))
        s["worst"] = [{"family": c.family, "case": c.name, "coeffs": list(c.coeffs),
                       "roots": [float(x) for x in g], "error": sc["error"],
                       "count_ok": sc["count_ok"], "missed": sc["missed"],
                       "spurious": sc["spurious"], "duplicated": sc["duplicated"]}
                      for c, g, sc in bad[:5] if sc["wrong"]]
        summary[name] = s
    exact = [{"family": c.family, "case": c.name, "coeffs": list(c.coeffs), "real": r,
              "complex": [list(p) for p in p_]} for c, (r, p_) in zip(cases, refs)]
    return {"definitions": {"root_error": "|t - t*| / max(|t*|, 2^-10)", "tol": tol,
                            "count_radius": COUNT_RADIUS, "interval": [0.0, 1.0],
                            "reference": "exact real roots of the float64 coefficients "
                                         "(exact rational discriminant and multiple roots; "
                                         "mpmath.polyroots at 60+ digits)"},
            "n_cases": len(cases), "reference_s": ref_s, "solvers": summary,
            "families": families, "cases": rows, "exact": exact}

