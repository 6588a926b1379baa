"""Numerical stability at the extremes: root solvers, corner-case scenes, precision and Hardy's
conditioning, each measured against an independent reference (``isobench stress``).

LaMar, Hamann & Joy (1999) intersect each cell's cubic analytically (Section 5, Cardan's formula,
eqs. 5-6); the places where that is numerically delicate are double and triple roots (grazing
rays), a vanishing leading coefficient (locally quadratic data, DESIGN.md "Errata"), roots on
cell boundaries (an isovalue equal to grid values) and extreme value scales. This module measures
each of them. Every section is a function returning plain data (numbers, strings, lists, dicts),
written by :func:`run_stress` as one JSON document (:data:`SCHEMA_NAME`, version
:data:`SCHEMA_VERSION`) and shown by :mod:`reports.stability`.

1. **Roots** (:func:`cubic_suite`): the cubics of :func:`cubic_cases`, solved by each solver of
   :data:`SOLVERS` on [0, 1], against the exact real roots of the *given float64 coefficients*
   computed with mpmath (:func:`mp_roots`; the number of real roots from the exact rational
   discriminant, multiple roots from exact rational formulas, the others by
   ``mpmath.polyroots`` at 60 + (decimal spread of the coefficients) digits).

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

2. **Scenes** (:func:`scene_suite`): the volumes, isovalues and views of :func:`stress_scenes`,
   rendered by every method of :data:`SCENE_METHODS` (the 6 resampler x tracer combinations;
   tricubic with both solvers) and compared with the reference of :func:`bench.study.scoring.
   build_reference` (the analytic field where the scene has one, else S's Catmull-Rom
   interpolant), pixel by pixel (:func:`compare_hits`):

   * *NaN pixels*: hit pixels with a non-finite depth or normal, or any pixel with a non-finite
     colour;
   * *pinholes*: :func:`metrics.image.pinhole_map` (the reference hits the pixel and its 8
     neighbours, the method misses it);
   * *false hits*: the method hits a pixel where the reference misses the pixel and its 8
     neighbours (the counterpart of a pinhole; disagreements on a silhouette, one pixel wide,
     are counted in ``fp`` and ``fn`` only);
   * where no surface can be seen (a constant volume; an isovalue equal to the maximum, a
     single point) the expected answer is *no hits*, checked for the method and the reference;
   * for scenes with the isovalue equal to grid values, every ray's crossings are enumerated
     (:func:`ray_crossings`): a *crack* is a crossing exactly on a T plane that neither
     adjacent cell reports, a *double hit* one reported by both cells at different positions.

3. **Precision** (:func:`precision_suite`): float32 against float64 T, and the float32 root
   solvers against the float64 ones, on phantoms: pixels whose hit flag differs, depth and
   normal differences on common hits, and the largest CIE L* difference.

4. **Hardy** (:func:`hardy_suite`): the 2-norm condition number of the 64 x 64 multiquadric
   matrix (:func:`methods.resamplers.hardy.hardy_inverse`) over decades of R^2, whether the
   :class:`~methods.resamplers.hardy.HardyConditionWarning` is raised, whether T is finite, how
   far T is from S at S's own vertices (Hardy interpolates, so this is 0 in exact arithmetic)
   and the depth error of a sphere against its analytic field.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

SCHEMA_NAME = "isobench.stability"
SCHEMA_VERSION = 1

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
#: Two reports of one boundary crossing farther apart than this (T cells) are a double hit.
DOUBLE_HIT_GAP = 1e-9
#: A tricubic+cardano pixel disagrees with tricubic+robust on the same T if exactly one of them
#: hits, or their depths differ by more than this (S voxels).
SOLVER_DEPTH_TOL = 1e-3
_FLT_MAX = float(np.finfo(np.float32).max)
_FLT_MIN = float(np.finfo(np.float32).tiny)

#: (resampler, tracer, solver) of the scene suite: the 6 combinations, tricubic with both solvers.
SCENE_METHODS = tuple((r, t, s) for r in ("trilinear", "catmull-rom", "hardy")
                      for t, s in (("trilinear", "robust"), ("tricubic", "robust"),
                                   ("tricubic", "cardano")))


def method_label(resample: str, trace: str, solver: str) -> str:
    """``RESAMPLE/TRACE``, with ``+SOLVER`` for the tricubic tracer."""
    return f"{resample}/{trace}" + (f"+{solver}" if trace == "tricubic" else "")


# =============================================================================================
# 1. Roots
# =============================================================================================


@dataclass(frozen=True)
class CubicCase:
    """One cubic ``c0 + c1 t + c2 t^2 + c3 t^3`` to be solved on [0, 1]."""

    family: str
    name: str
    coeffs: tuple[float, float, float, float]


def _from_roots(roots, scale=1.0) -> tuple[float, float, float, float]:
    """Float64 coefficients (c0..c3) of ``scale * prod(t - r)`` (rounded: the case is the
    rounded polynomial, whose exact roots the reference computes)."""
    c = np.real(np.poly(np.asarray(roots, dtype=complex)))[::-1] * scale
    return tuple(float(x) for x in c) + (0.0,) * (4 - len(c))


def _segment64(g) -> tuple[float, float, float, float]:
    """The Catmull-Rom segment's power coefficients (methods.catmull_rom.segment) in float64."""
    g0, g1, g2, g3 = (float(x) for x in g)
    return (g1, 0.5 * (g2 - g0), 0.5 * (2.0 * g0 - 5.0 * g1 + 4.0 * g2 - g3),
            0.5 * (-g0 + 3.0 * g1 - 3.0 * g2 + g3))


def cubic_cases(quick: bool = False) -> list[CubicCase]:
    """The cubic cases, by family (deterministic; ``quick`` keeps about a quarter of them).

    ``simple`` (control: separated roots), ``near-double`` (roots r, r + 10^-k), ``near-triple``
    (r, r + d, r + 2d), ``tiny-leading`` (c3 = +-10^-k on a quadratic), ``zero-leading`` (c3 = 0:
    quadratics and lines), ``cr-quadratic`` (Catmull-Rom segments of locally quadratic float32
    data, the paper's c3 ~ 0 case, DESIGN.md "Errata"), ``extreme-scale`` (all coefficients
    times 1e+-20 .. 1e+-300), ``boundary`` (roots exactly at, or 1e-12 from, t = 0 and 1),
    ``near-miss`` ((t - r)^2 +- eps: a ray grazing the surface), ``degenerate`` (zero and
    constant polynomials), ``random-cr`` (Catmull-Rom segments of random float32 profiles).
    """
    rng = np.random.default_rng(1999)
    out: list[CubicCase] = []

    def add(family, name, c):
        out.append(CubicCase(family, name, tuple(float(x) for x in c)))

    # simple
    n = 0
    while n < 16:
        r = np.sort(rng.uniform(0.05, 0.95, 3))
        if np.min(np.diff(r)) < 0.15:
            continue
        scale = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-2, 2))
        add("simple", f"roots {r[0]:.3f} {r[1]:.3f} {r[2]:.3f}", _from_roots(r, scale))
        n += 1
    for r in ([0.2, 1.7, -0.6], [0.8, 2.5, 3.0]):
        add("simple", f"one root {r[0]}", _from_roots(r, -2.0))
    # near-double
    for r in (0.1, 0.3, 0.5, 0.77):
        for k in range(1, 15):
            d = 10.0 ** -k
            add("near-double", f"{r} and {r}+1e-{k}", _from_roots([r, r + d, 1.6]))
    for r in (0.25, 0.5, 0.75, 0.3, 0.7):
        add("near-double", f"double {r}", _from_roots([r, r, 0.9 if r < 0.8 else 0.1]))
    # near-triple
    for r in (0.25, 0.3, 0.6):
        for k in range(1, 9):
            d = 10.0 ** -k
            add("near-triple", f"{r}, +1e-{k}, +2e-{k}", _from_roots([r, r + d, r + 2 * d]))
    for r in (0.5, 0.25, 0.125, 0.75, 0.3, 1.0 / 3.0):
        add("near-triple", f"triple {r:.6g}", _from_roots([r, r, r], 2.0))
    # tiny leading coefficient on the quadratic (t - 0.3)(t - 0.7)
    for k in (4, 6, 8, 10, 12, 13, 14, 15, 16, 18, 20, 30, 100, 300):
        for s in (1.0, -1.0):
            add("tiny-leading", f"c3 = {s * 10.0 ** -k:g}", (0.21, -1.0, 1.0, s * 10.0 ** -k))
    add("tiny-leading", "c3 = 1e-20, double 0.5", (0.25, -1.0, 1.0, 1e-20))
    add("tiny-leading", "c3 = 1e-15, 3 roots", (-0.048, 0.56, -1.2, 1e-15))
    # zero leading coefficient
    for _ in range(6):
        a, b = np.sort(rng.uniform(0.02, 0.98, 2))
        add("zero-leading", f"quadratic {a:.3f} {b:.3f}", _from_roots([a, b], 1.5))
    add("zero-leading", "quadratic double 0.5", (0.25, -1.0, 1.0, 0.0))
    add("zero-leading", "quadratic none", (0.5, -1.0, 1.0, 0.0))
    add("zero-leading", "quadratic, c3 = -0.0", (0.12, -0.8, 1.0, -0.0))
    add("zero-leading", "linear", (-0.25, 1.0, 0.0, 0.0))
    add("zero-leading", "linear, tiny slope", (-1e-300, 1e-290, 0.0, 0.0))
    add("zero-leading", "linear, c2 = c3 = -0.0", (-0.6, 1.0, -0.0, -0.0))
    # Catmull-Rom segments of locally quadratic float32 data
    for m in range(20):
        a = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-1, 1))
        b = float(rng.uniform(-2, 2))
        c = float(rng.uniform(-5, 5)) * 10.0 ** int(rng.integers(0, 4))
        u = float(rng.uniform(0, 20))
        ts = float(rng.uniform(0.05, 0.95))
        g = np.array([a * (k + u) ** 2 + b * (k + u) + c for k in (-1, 0, 1, 2)], np.float32)
        iso = a * (ts + u) ** 2 + b * (ts + u) + c
        c0, c1, c2, c3 = _segment64(g)
        add("cr-quadratic", f"quadratic data {m}", (c0 - iso, c1, c2, c3))
    # extreme scales
    bases = {"separated": _from_roots([0.1, 0.55, 0.9]),
             "near-double 1e-6": _from_roots([0.3, 0.3 + 1e-6, 0.7]),
             "triple 0.5": _from_roots([0.5, 0.5, 0.5]),
             "quadratic": (0.21, -1.0, 1.0, 0.0), "ends 0, 0.5, 1": _from_roots([0.0, 0.5, 1.0])}
    for s in (1e-300, 1e-200, 1e-100, 1e-20, 1e20, 1e100, 1e200, 1e300, -1e-150, -1e150):
        for name, c in bases.items():
            add("extreme-scale", f"{name} x {s:g}", tuple(x * s for x in c))
    # boundary
    for name, r, s in (("0, 0.5, 1", [0.0, 0.5, 1.0], 1.0), ("0, 0.4, 2", [0.0, 0.4, 2.0], -0.7),
                       ("1, 0.3, 0.7", [1.0, 0.3, 0.7], 3.3), ("double 0", [0.0, 0.0, 0.6], 1.0),
                       ("double 1", [1.0, 1.0, 0.2], 1.0), ("triple 1", [1.0, 1.0, 1.0], 1.0),
                       ("-1e-12, 0.5, 2", [-1e-12, 0.5, 2.0], 1.0),
                       ("1+1e-12, 0.4, -3", [1.0 + 1e-12, 0.4, -3.0], 1.0),
                       ("1e-12, 0.5, 3", [1e-12, 0.5, 3.0], 1.0),
                       ("1-1e-12, 0.3, -2", [1.0 - 1e-12, 0.3, -2.0], 1.0)):
        add("boundary", name, _from_roots(r, s))
    add("boundary", "triple 0", (0.0, 0.0, 0.0, 1.0))
    # near-miss: (t - r)^2 + s eps, times (t - 2.5)
    for r in (0.3, 0.6):
        for k in range(2, 17, 2):
            for s in (1.0, -1.0):
                e = s * 10.0 ** -k
                q = np.polymul([1.0, -2.0 * r, r * r + e], [1.0, -2.5])
                add("near-miss", f"(t-{r})^2 {'+' if s > 0 else '-'} 1e-{k}",
                    tuple(float(x) for x in q[::-1]))
    # degenerate
    for c in ((0.0, 0.0, 0.0, 0.0), (-0.0, 0.0, -0.0, 0.0), (2.5, 0.0, 0.0, 0.0),
              (-1e-300, 0.0, 0.0, 0.0)):
        add("degenerate", f"{c}", c)
    # random Catmull-Rom segments
    for m in range(40):
        g = rng.uniform(-1, 1, 4).astype(np.float32)
        iso = float(rng.uniform(g.min(), g.max()))
        c0, c1, c2, c3 = _segment64(g)
        add("random-cr", f"random profile {m}", (c0 - iso, c1, c2, c3))
    if quick:
        out = out[::4]
    return out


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


# =============================================================================================
# 2. Scenes
# =============================================================================================


class AnalyticField:
    """A :class:`methods.field.Field` from two callables of world (z, y, x) points (N, 3)."""

    def __init__(self, value, gradient):
        self._value = value
        self._gradient = gradient

    def value(self, points):
        p = np.asarray(points, np.float64)
        return np.asarray(self._value(p.reshape(-1, 3)), np.float64).reshape(p.shape[:-1])

    def gradient(self, points):
        p = np.asarray(points, np.float64)
        return np.asarray(self._gradient(p.reshape(-1, 3)), np.float64).reshape(p.shape)


class ScaledField:
    """``scale * fld``: the field of a volume whose values were multiplied by ``scale``."""

    def __init__(self, fld, scale: float):
        self.fld = fld
        self.scale = float(scale)

    def value(self, points):
        return self.scale * np.asarray(self.fld.value(points), np.float64)

    def gradient(self, points):
        return self.scale * np.asarray(self.fld.gradient(points), np.float64)


def _quadric_field(centre, radius2, sign=1.0, offset=1.0):
    """``sign * (offset - |p - centre|^2 / radius2)`` in world coordinates."""
    c = np.asarray(centre, np.float64)

    def value(p):
        return sign * (offset - ((p - c) ** 2).sum(-1) / radius2)

    def gradient(p):
        return sign * (-2.0 * (p - c) / radius2)

    return AnalyticField(value, gradient)


def _sample(fld, shape, spacing=(1.0, 1.0, 1.0)):
    """The field sampled at the grid points (index * world_scale) of an S grid."""
    ws = np.asarray(spacing, np.float64) / min(spacing)
    idx = np.indices(shape, dtype=np.float64).reshape(3, -1).T * ws
    return fld.value(idx).reshape(shape)


@dataclass
class StressScene:
    """A corner-case scene: a volume, an isovalue, a view, its reference field and what is
    expected (``"reference"``: agree with the reference; ``"none"``: no hits at all).

    ``reference_scale`` != 1: the volume's values are the reference's times that scale (the
    isosurface of s f at s iso is that of f at iso), and the reference is built on the unscaled
    values, because skimage's marching cubes loses accuracy at tiny value scales (at 1e-20 its
    vertices move by up to half a voxel); the reference built on the scaled values is compared
    too (``reference_at_scale_diff``)."""

    name: str
    description: str
    build: object                      # () -> (Volume, field or None)
    iso: float | None = None           # None: the phantom's default
    rotate: tuple = (20.0, 10.0, 0.0)
    expect: str = "reference"
    crossings: bool = False            # enumerate crossings (iso equal to grid values)
    factor: float = 2.0
    tags: tuple = field(default_factory=tuple)
    reference_scale: float = 1.0       # the volume is the reference's times this (see below)


def _make_volume(values, spacing=(1.0, 1.0, 1.0), name="stress"):
    from isobench.methods.volume import make_volume
    return make_volume(values, spacing, name=name)


def _ramp():
    def value(p):
        return p[:, 0]

    def gradient(p):
        g = np.zeros_like(p)
        g[:, 0] = 1.0
        return g

    fld = AnalyticField(value, gradient)
    return _make_volume(_sample(fld, (17, 17, 17)), name="ramp z"), fld


def _neg_quadric():
    fld = _quadric_field((8.0, 8.0, 8.0), 1.0, offset=0.0)   # f = -|p - c|^2
    return _make_volume(_sample(fld, (17, 17, 17)), name="-|p - c|^2"), fld


def _constant():
    return _make_volume(np.full((10, 10, 10), 7.0), name="constant 7"), None


def _binary():
    fld = _quadric_field((8.0, 8.0, 8.0), 5.5 ** 2)
    v = (_sample(fld, (17, 17, 17)) >= 0).astype(np.float64)
    return _make_volume(v, name="binary ball"), None


def _thin(n):
    def build():
        fld = _quadric_field((0.0, 8.0, 8.0), 36.0)

        def value(p):
            q = p.copy()
            q[:, 0] = 0.0
            return fld.value(q)

        def gradient(p):
            q = p.copy()
            q[:, 0] = 0.0
            g = fld.gradient(q)
            g[:, 0] = 0.0
            return g

        f = AnalyticField(value, gradient)
        return _make_volume(_sample(f, (n, 17, 17)), name=f"disc {n} thick"), f
    return build


def _aniso():
    spacing = (10.0, 1.0, 1.0)
    fld = _quadric_field((25.0, 16.0, 16.0), 14.0 ** 2)
    return _make_volume(_sample(fld, (6, 33, 33), spacing), spacing, "sphere, 10:1:1"), fld


def _sphere(scale=1.0):
    def build(unscaled=False):
        from isobench.bench.volumes.phantoms import get_phantom
        ph = get_phantom("sphere")
        shape = (17, 17, 17)
        vol = ph.volume(shape)
        fld = ph.field(shape)
        if scale != 1.0 and not unscaled:
            vol = _make_volume(vol.values.astype(np.float64) * scale, name=f"sphere x{scale:g}")
            fld = ScaledField(fld, scale)
        return vol, fld
    return build


def _face_cut():
    fld = _quadric_field((0.0, 8.0, 8.0), 36.0)
    return _make_volume(_sample(fld, (17, 17, 17)), name="ball cut by z = 0"), fld


def stress_scenes(quick: bool = False) -> list[StressScene]:
    """The corner-case scenes (module docstring, section 2); ``quick``: a subset of 8."""
    s = [
        StressScene("iso-grid-ramp", "f = z, iso = 8: the isovalue equals a plane of grid "
                    "values, so every root lies on a cell boundary", _ramp, 8.0, (0, 0, 0),
                    crossings=True, tags=("iso on grid",)),
        StressScene("iso-grid-sphere", "f = -|p - c|^2 (integers), iso = -25: a sphere "
                    "through grid points; view along an axis", _neg_quadric, -25.0, (0, 0, 0),
                    crossings=True, tags=("iso on grid",)),
        StressScene("iso-grid-sphere-45", "the same sphere seen at yaw 45", _neg_quadric, -25.0,
                    (45, 0, 0), crossings=True, tags=("iso on grid", "rotation 45")),
        StressScene("constant", "a constant volume (7), iso = 7: no surface, expected no hits",
                    _constant, 7.0, expect="none", tags=("constant",)),
        StressScene("binary-step", "a binary ball (0/1, radius 5.5), iso 0.5; reference: the "
                    "Catmull-Rom interpolant of S", _binary, 0.5, tags=("binary",)),
        StressScene("thin-2", "a disc 2 voxels thick (shape 2 x 17 x 17), capped by S's faces",
                    _thin(2), 0.0, (30, 20, 0), tags=("thin",)),
        StressScene("thin-3", "the disc, 3 voxels thick", _thin(3), 0.0, (30, 20, 0),
                    tags=("thin",)),
        StressScene("thin-4", "the disc, 4 voxels thick", _thin(4), 0.0, (30, 20, 0),
                    tags=("thin",)),
        StressScene("aniso-10", "a sphere on a grid with spacing 10:1:1 (6 x 33 x 33)", _aniso,
                    0.0, (20, 30, 0), tags=("anisotropy",)),
        StressScene("aniso-10-axis", "the anisotropic sphere seen along z", _aniso, 0.0,
                    (0, 0, 0), tags=("anisotropy",)),
        StressScene("scale-1e-20", "the sphere phantom (17^3) times 1e-20", _sphere(1e-20), 0.0,
                    tags=("value scale",), reference_scale=1e-20),
        StressScene("scale-1e+20", "the sphere phantom (17^3) times 1e+20", _sphere(1e20), 0.0,
                    tags=("value scale",), reference_scale=1e20),
        StressScene("rot-0", "the sphere phantom (17^3), rotation exactly 0", _sphere(), 0.0,
                    (0, 0, 0), tags=("rotation",)),
        StressScene("rot-45", "yaw exactly 45", _sphere(), 0.0, (45, 0, 0), tags=("rotation",)),
        StressScene("rot-45-45-45", "yaw, pitch, roll 45", _sphere(), 0.0, (45, 45, 45),
                    tags=("rotation",)),
        StressScene("rot-90", "yaw exactly 90", _sphere(), 0.0, (90, 0, 0), tags=("rotation",)),
        StressScene("rot-90-90-90", "yaw, pitch, roll 90", _sphere(), 0.0, (90, 90, 90),
                    tags=("rotation",)),
        StressScene("rot-1e-7", "yaw, pitch, roll 1e-7 degrees", _sphere(), 0.0,
                    (1e-7, 1e-7, 1e-7), tags=("rotation",)),
        StressScene("face-cut-0", "a ball cut by S's z = 0 face, seen face on (the cap lies in "
                    "T's first plane)", _face_cut, 0.0, (0, 0, 0), tags=("closure",)),
        StressScene("face-cut-90", "the cut ball seen from the side (yaw 90)", _face_cut, 0.0,
                    (90, 0, 0), tags=("closure", "rotation 90")),
        StressScene("face-cut-1e-7", "the cut ball at 1e-7 degrees", _face_cut, 0.0,
                    (1e-7, 1e-7, 0), tags=("closure",)),
        StressScene("tangent-point", "the sphere phantom with iso = its maximum (1, one grid "
                    "point): a single point, expected no hits", _sphere(), 1.0, (0, 0, 0),
                    expect="none", tags=("grazing",)),
        StressScene("edge-on-plane", "f = z seen along x: rays parallel to the plane z = 8.3",
                    _ramp, 8.3, (90, 0, 0), tags=("grazing",)),
    ]
    if quick:
        keep = {"iso-grid-sphere", "constant", "thin-2", "aniso-10", "scale-1e-20", "rot-90",
                "face-cut-0", "tangent-point"}
        s = [x for x in s if x.name in keep]
    return s


def nan_pixels(hits, rgb) -> int:
    """Pixels with a non-finite colour, or hit with a non-finite depth or normal."""
    bad = ~np.isfinite(rgb).all(axis=-1)
    bad |= hits.mask & ~np.isfinite(hits.depth)
    bad |= hits.mask & ~np.isfinite(hits.normal).all(axis=-1)
    return int(bad.sum())


def compare_hits(hits, rgb, ref) -> dict:
    """The scene metrics of a method's hits against the reference's (module docstring)."""
    from scipy import ndimage as ndi

    from isobench.metrics.image import pinhole_map

    m = np.asarray(hits.mask, bool)
    r = np.asarray(ref.mask, bool)
    near_ref = ndi.binary_dilation(r, np.ones((3, 3), bool))
    common = m & r
    d = np.abs(hits.depth - ref.depth)[common]
    d = d[np.isfinite(d)]
    return {"hits": int(m.sum()), "ref_hits": int(r.sum()), "nan": nan_pixels(hits, rgb),
            "pinholes": int(pinhole_map(m, r).sum()), "false_hits": int((m & ~near_ref).sum()),
            "fp": int((m & ~r).sum()), "fn": int((~m & r).sum()),
            "depth_err_max": float(d.max()) if d.size else None,
            "depth_err_p95": float(np.percentile(d, 95)) if d.size else None}


def ray_crossings(res, iso: float, tracer: str = "tricubic", solver: str = "robust",
                  rows=None, cols=None) -> dict:
    """Every crossing of ``iso`` along the pixel rays of a resampled T, cell by cell, as the
    caster computes them but without stopping at the first (module docstring, section 2).

    The profile at each T plane is the caster's (:data:`methods.casting.caster.PROFILE_SNAP`
    snapping
    included); each cell's segment is solved on [0, 1] with ``solver``. Returns per ray
    ``crossings`` (positions k + t, ascending) and totals: ``boundary`` (crossings exactly on a T
    plane: the snapped profile is iso there and changes sign across it), ``cracks`` (boundary
    crossings that neither adjacent cell reports), ``double_hits`` (boundary crossings reported
    at two positions more than :data:`DOUBLE_HIT_GAP` apart: two hits for one crossing) and
    ``shared`` (boundary crossings reported by both adjacent cells at one position, to within
    DOUBLE_HIT_GAP: the closed intervals share the plane, so this is one hit)."""
    import importlib

    from isobench.methods import registry
    from isobench.methods.casting.caster import PROFILE_SNAP
    from isobench.methods.casting.roots import ROOT_SOLVERS, ROOT_SOLVERS32
    from isobench.methods.resamplers.shared import ray_major

    mod = importlib.import_module(registry.get_tracer(tracer).module)
    solve = {**ROOT_SOLVERS, **ROOT_SOLVERS32}[solver]
    t = ray_major(res.values).astype(np.float64)
    nj, ni, nk = t.shape
    jrow, icol = res.grid.pixel_t_coords()
    rows = range(len(jrow)) if rows is None else rows
    cols = range(len(icol)) if cols is None else cols
    n_taps, lo = mod.N_TAPS, mod.LO
    wj = np.empty(n_taps)
    wi = np.empty(n_taps)
    out = np.empty(3)
    per_ray = {}
    boundary = cracks = doubles = shared = 0
    for r in rows:
        jf = jrow[r]
        if not 0.0 <= jf <= nj - 1.0:
            continue
        j0 = min(int(np.floor(jf)), nj - 2)
        mod.weights(jf - j0, wj)
        jidx = np.clip(j0 + lo + np.arange(n_taps), 0, nj - 1)
        for c in cols:
            fi = icol[c]
            if not 0.0 <= fi <= ni - 1.0:
                continue
            i0 = min(int(np.floor(fi)), ni - 2)
            mod.weights(fi - i0, wi)
            iidx = np.clip(i0 + lo + np.arange(n_taps), 0, ni - 1)
            prof = np.zeros(nk)
            for a in range(n_taps):          # the caster's summation order
                s = np.zeros(nk)
                for b in range(n_taps):
                    s = s + wi[b] * t[jidx[a], iidx[b]]
                prof = prof + wj[a] * s
            snap = np.abs(prof - iso) <= PROFILE_SNAP * np.maximum(np.abs(prof), abs(iso))
            prof = np.where(snap, iso, prof)
            found = []
            for k in range(nk - 1):
                g = prof[np.clip(k + lo + np.arange(n_taps), 0, nk - 1)]
                c0, c1, c2, c3 = mod.segment(g)
                n = solve(c0 - iso, c1, c2, c3, 0.0, 1.0, out)
                found += [(k, float(out[m])) for m in range(n)]
            pos = sorted(k + tt for k, tt in found)
            per_ray[(r, c)] = pos
            for k in range(1, nk - 1):
                if prof[k] == iso and (prof[k - 1] - iso) * (prof[k + 1] - iso) < 0:
                    boundary += 1
                    near = sorted(kk + tt for kk, tt in found
                                  if (kk == k - 1 and tt >= 1.0 - 1e-6)
                                  or (kk == k and tt <= 1e-6))
                    if not near:
                        cracks += 1
                    elif near[-1] - near[0] > DOUBLE_HIT_GAP:
                        doubles += 1
                    elif len(near) > 1:
                        shared += 1
    return {"crossings": per_ray, "boundary": boundary, "cracks": cracks,
            "double_hits": doubles, "shared": shared}


def _reference(vol, fld, iso, view, ref_factor):
    """The reference hit buffer (bench.study.scoring.build_reference), or an empty one with the
    error when the reference renderer cannot build a mesh (e.g. iso = the data maximum)."""
    from isobench.bench.study.scoring import build_reference
    from isobench.methods.hits import HitBuffer

    try:
        return build_reference(vol, fld, iso, ref_factor).trace(view), None
    except Exception as exc:  # noqa: BLE001 - recorded in the report, and the answer is known
        return HitBuffer.empty(view.height, view.width), f"{type(exc).__name__}: {exc}"


def run_scene(scene: StressScene, size: int = 48, methods=SCENE_METHODS,
              ref_factor: int = 4) -> dict:
    """Render one stress scene with every method and compare (module docstring)."""
    from isobench.methods.render import cast, check_iso, resample
    from isobench.methods.shading import shade
    from isobench.methods.view import View

    vol, fld = scene.build()
    iso = check_iso(vol, scene.iso, "iso")
    view = View(*scene.rotate, size, size)
    t0 = time.perf_counter()
    at_scale_diff = None
    if scene.reference_scale != 1.0:
        rvol, rfld = scene.build(unscaled=True)
        ref, ref_error = _reference(rvol, rfld, iso / scene.reference_scale, view, ref_factor)
        scaled, _ = _reference(vol, fld, iso, view, ref_factor)
        at_scale_diff = int((scaled.mask != ref.mask).sum())
    else:
        ref, ref_error = _reference(vol, fld, iso, view, ref_factor)
    ref_s = time.perf_counter() - t0
    out = {"name": scene.name, "description": scene.description, "volume": vol.name,
           "shape": list(vol.shape), "spacing": list(vol.spacing), "iso": iso,
           "rotate": list(scene.rotate), "size": size, "expect": scene.expect,
           "tags": list(scene.tags), "reference": "analytic field" if fld is not None
           else "Catmull-Rom interpolant of S", "reference_error": ref_error,
           "reference_hits": int(ref.mask.sum()), "reference_s": ref_s,
           "reference_at_scale_diff": at_scale_diff, "methods": {}}
    resampled = {}
    robust_hits = {}
    for rs, tr, sv in methods:
        label = method_label(rs, tr, sv)
        row = {"resample": rs, "trace": tr, "solver": sv}
        try:
            if rs not in resampled:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    resampled[rs] = resample(vol, view, rs, scene.factor, "float32")
            hits = cast(resampled[rs], iso, tr, sv)
            rgb = shade(hits)
            row.update(compare_hits(hits, rgb, ref))
            if tr == "tricubic" and sv == "robust":
                robust_hits[rs] = hits
            elif tr == "tricubic" and rs in robust_hits:
                row["solver_disagreements"] = solver_disagreements(hits, robust_hits[rs])
            if scene.crossings:
                cr = ray_crossings(resampled[rs], iso, tr, sv)
                row.update(boundary_crossings=cr["boundary"], cracks=cr["cracks"],
                           double_hits=cr["double_hits"], shared_boundary_hits=cr["shared"],
                           first_crossing_mismatch=_first_mismatch(cr, hits, resampled[rs]))
        except Exception as exc:  # noqa: BLE001 - a crash is a finding, reported per method
            row["error"] = f"{type(exc).__name__}: {exc}"
        row["ok"] = _scene_ok(row, scene.expect)
        out["methods"][label] = row
    out["reference_ok"] = scene.expect != "none" or out["reference_hits"] == 0
    return out


def solver_disagreements(hits, robust) -> int:
    """Pixels where a tricubic+cardano render and the tricubic+robust render of the same T
    disagree: exactly one hits, or the depths differ by more than :data:`SOLVER_DEPTH_TOL`."""
    both = hits.mask & robust.mask
    far = np.zeros_like(both)
    far[both] = np.abs(hits.depth[both] - robust.depth[both]) > SOLVER_DEPTH_TOL
    return int(((hits.mask != robust.mask) | far).sum())


def _first_mismatch(cr: dict, hits, res) -> int:
    """Rays the caster hit whose depth is not that of the enumerated first crossing (1e-9)."""
    n = 0
    for (r, c), pos in cr["crossings"].items():
        if hits.mask[r, c]:
            want = float(res.grid.depth_of_k(pos[0])) if pos else math.nan
            n += not abs(want - hits.depth[r, c]) <= 1e-9
    return n


def _scene_ok(row: dict, expect: str) -> bool:
    if "error" in row:
        return False
    ok = row["nan"] == 0 and row["pinholes"] == 0 and row["false_hits"] == 0
    ok = ok and row.get("cracks", 0) == 0 and row.get("double_hits", 0) == 0
    ok = ok and row.get("solver_disagreements", 0) == 0
    ok = ok and row.get("first_crossing_mismatch", 0) == 0
    if expect == "none":
        ok = ok and row["hits"] == 0
    return ok


def scene_suite(scenes: list[StressScene] | None = None, size: int = 48,
                methods=SCENE_METHODS, ref_factor: int = 4) -> dict:
    """Run :func:`run_scene` on every scene; totals per method label."""
    scenes = stress_scenes() if scenes is None else scenes
    results = [run_scene(s, size, methods, ref_factor) for s in scenes]
    totals = {}
    for res in results:
        for label, row in res["methods"].items():
            t = totals.setdefault(label, {"scenes": 0, "ok": 0, "nan": 0, "pinholes": 0,
                                          "false_hits": 0, "cracks": 0, "double_hits": 0,
                                          "solver_disagreements": 0, "errors": 0,
                                          "failed": []})
            t["scenes"] += 1
            t["ok"] += bool(row["ok"])
            if "error" in row:
                t["errors"] += 1
            for k in ("nan", "pinholes", "false_hits", "cracks", "double_hits",
                      "solver_disagreements"):
                t[k] += int(row.get(k) or 0)
            if not row["ok"]:
                t["failed"].append(res["name"])
    return {"size": size, "ref_factor": ref_factor, "scenes": results, "totals": totals}


# =============================================================================================
# 3. Precision
# =============================================================================================


def _image_diff(a_hits, a_rgb, b_hits, b_rgb) -> dict:
    """Differences of two renders of one view: pixels whose hit flag differs, depth (S voxels)
    and normal (degrees) differences on common hits, largest |L*| difference."""
    from isobench.metrics.image import lightness, normal_angle

    m = a_hits.mask & b_hits.mask
    dd = np.abs(a_hits.depth - b_hits.depth)[m]
    ang = normal_angle(a_hits.normal, b_hits.normal)[m] if m.any() else np.zeros(0)
    dl = np.abs(lightness(a_rgb) - lightness(b_rgb))
    return {"mask_diff": int((a_hits.mask != b_hits.mask).sum()), "common": int(m.sum()),
            "depth_diff_max": float(dd.max()) if dd.size else 0.0,
            "depth_diff_p95": float(np.percentile(dd, 95)) if dd.size else 0.0,
            "normal_diff_deg_max": float(np.nanmax(ang)) if ang.size else 0.0,
            "lightness_diff_max": float(dl.max())}


def precision_suite(phantoms=("sphere", "marschner-lobb"), size: int = 96,
                    rotate=(30.0, 20.0, 10.0), shape=None) -> dict:
    """float32 vs float64 T for every method, and the float32 solvers vs the float64 ones on a
    float64 T (module docstring, section 3); ``shape``: the phantoms' S grid (default theirs)."""
    from isobench.bench.volumes.phantoms import get_phantom
    from isobench.methods.render import cast, resample
    from isobench.methods.shading import shade
    from isobench.methods.view import View

    view = View(*rotate, size, size)
    out = []
    for name in phantoms:
        ph = get_phantom(name)
        vol = ph.volume(shape)
        iso = ph.default_iso
        t_rows = {}
        res = {}
        for prec in ("float32", "float64"):
            for rs in ("trilinear", "catmull-rom", "hardy"):
                res[rs, prec] = resample(vol, view, rs, 2.0, prec)
        for rs, tr, sv in SCENE_METHODS:
            a = cast(res[rs, "float32"], iso, tr, sv)
            b = cast(res[rs, "float64"], iso, tr, sv)
            t_rows[method_label(rs, tr, sv)] = _image_diff(a, shade(a), b, shade(b))
        s_rows = {}
        for rs in ("catmull-rom", "hardy"):
            for sv in ("robust", "cardano"):
                a = cast(res[rs, "float64"], iso, "tricubic", sv + "32")
                b = cast(res[rs, "float64"], iso, "tricubic", sv)
                s_rows[f"{rs}/tricubic: {sv}32 vs {sv}"] = _image_diff(a, shade(a), b, shade(b))
        out.append({"phantom": name, "shape": list(vol.shape), "iso": iso, "rotate": list(rotate),
                    "size": size, "t_precision": t_rows, "solver_precision": s_rows})
    return {"phantoms": out}


# =============================================================================================
# 4. Hardy
# =============================================================================================


def hardy_suite(r2_values=None, size: int = 32) -> dict:
    """Hardy's 64 x 64 system over decades of R^2 (module docstring, section 4)."""
    from isobench.bench.study.scoring import build_reference
    from isobench.bench.volumes.phantoms import get_phantom
    from isobench.methods.errors import InputError
    from isobench.methods.render import cast, resample
    from isobench.methods.resamplers.hardy import (
        COND_WARN,
        HardyConditionWarning,
        default_r2,
        hardy_inverse,
    )
    from isobench.methods.view import View

    r2_values = [10.0 ** k for k in range(-4, 7)] + [1e20] if r2_values is None else r2_values
    ph = get_phantom("sphere")
    vol = ph.volume((13, 13, 13))
    fld = ph.field((13, 13, 13))
    view = View(20.0, 10.0, 0.0, size, size)
    ref = build_reference(vol, fld, 0.0, 4).trace(view)
    rows = []
    for r2 in sorted(set(list(r2_values) + [default_r2()])):
        row = {"r2": float(r2), "default": r2 == default_r2()}
        try:
            _, cond = hardy_inverse((1.0, 1.0, 1.0), r2)
        except InputError as exc:
            row.update(cond=None, error=str(exc), warned=False, finite=None)
            rows.append(row)
            continue
        row["cond"] = cond
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            same = resample(vol, View(0, 0, 0, size, size), "hardy", 1.0, "float64", r2=r2)
            res = resample(vol, view, "hardy", 2.0, "float32", r2=r2)
        row["warned"] = any(issubclass(w.category, HardyConditionWarning) for w in caught)
        row["should_warn"] = cond > COND_WARN
        row["finite"] = bool(np.isfinite(res.values).all() and np.isfinite(same.values).all())
        scale = float(np.abs(vol.values).max())
        row["site_error"] = float(np.abs(same.values - vol.values).max() / scale)
        hits = cast(res, 0.0, "tricubic")
        row.update({k: v for k, v in compare_hits(hits, np.zeros(hits.shape + (3,)), ref).items()
                    if k in ("hits", "ref_hits", "pinholes", "false_hits", "depth_err_p95")})
        rows.append(row)
    aniso = {}
    for ws in ((1.0, 1.0, 1.0), (10.0, 1.0, 1.0), (1.0, 1.0, 10.0)):
        try:
            aniso[":".join(f"{x:g}" for x in ws)] = hardy_inverse(ws, None)[1]
        except InputError as exc:
            aniso[":".join(f"{x:g}" for x in ws)] = str(exc)
    return {"cond_warn": COND_WARN, "volume": "sphere 13^3", "rows": rows,
            "default_r2_cond_by_spacing": aniso}


# =============================================================================================
# All of it
# =============================================================================================


SECTIONS = ("roots", "scenes", "precision", "hardy")


def run_stress(quick: bool = False, size: int | None = None, sections=SECTIONS,
               progress=None) -> dict:
    """The chosen sections (module docstring) as one JSON-ready document; a section not run is
    None. ``quick`` runs a reduced set (a quarter of the cubics, 8 scenes at 24 x 24, one
    phantom, 5 values of R^2); ``size`` overrides the image side of the scenes and of the
    precision section. NaN and infinities are left as floats (:func:`reports.schema.json_safe`
    turns them into null)."""
    import datetime

    unknown = [x for x in sections if x not in SECTIONS]
    if unknown:
        from isobench.methods.errors import InputError
        raise InputError(f"sections: unknown {', '.join(map(repr, unknown))}; expected any of "
                         f"{', '.join(SECTIONS)}")
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    timings = {}
    doc = {"roots": None, "scenes": None, "precision": None, "hardy": None}
    if "roots" in sections:
        say("roots: cubic cases against mpmath")
        t1 = time.perf_counter()
        doc["roots"] = cubic_suite(cubic_cases(quick))
        timings["roots_s"] = time.perf_counter() - t1
    if "scenes" in sections:
        say("scenes: corner cases against the reference")
        t1 = time.perf_counter()
        doc["scenes"] = scene_suite(stress_scenes(quick), size or (24 if quick else 48),
                                    ref_factor=2 if quick else 4)
        timings["scenes_s"] = time.perf_counter() - t1
    if "precision" in sections:
        say("precision: float32 against float64")
        t1 = time.perf_counter()
        doc["precision"] = precision_suite(("sphere",) if quick else ("sphere", "marschner-lobb"),
                                           size or (32 if quick else 96))
        timings["precision_s"] = time.perf_counter() - t1
    if "hardy" in sections:
        say("hardy: conditioning over R^2")
        t1 = time.perf_counter()
        doc["hardy"] = hardy_suite([1e-2, 1.0, 1e2, 1e4, 1e20] if quick else None,
                                   24 if quick else 32)
        timings["hardy_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    return {"schema": SCHEMA_NAME, "schema_version": SCHEMA_VERSION,
            "generated": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "quick": bool(quick), "sections": list(sections),
            "summary": summarise(doc["roots"], doc["scenes"], doc["hardy"]), **doc,
            "timings": timings}


def summarise(roots: dict | None, scenes: dict | None, hardy: dict | None) -> dict:
    """One line per finding: each solver's wrong cubics, each method's failed scenes, Hardy."""
    lines = []
    if roots:
        tol = roots["definitions"]["tol"]
        for name, s in roots["solvers"].items():
            text = (f"{s['wrong']} of {s['cases']} cubics wrong ({s['wrong_count']} wrong "
                    f"count, {s['inaccurate']} with root error > {tol:g}); max root error "
                    f"{s['max_error']:.3g}")
            if s["skipped"]:
                text += f"; {s['skipped']} outside float32's range"
            lines.append({"section": "roots", "item": name, "ok": s["wrong"] == 0,
                          "text": text})
    if scenes:
        for label, t in scenes["totals"].items():
            text = (f"{t['ok']} of {t['scenes']} scenes clean; NaN {t['nan']}, pinholes "
                    f"{t['pinholes']}, false hits {t['false_hits']}, cracks {t['cracks']}, "
                    f"double hits {t['double_hits']}")
            if "cardano" in label:
                text += f", disagreements with robust {t['solver_disagreements']}"
            if t["failed"]:
                text += f"; failed: {', '.join(t['failed'])}"
            lines.append({"section": "scenes", "item": label, "ok": t["ok"] == t["scenes"],
                          "text": text})
    if hardy:
        rows = [r for r in hardy["rows"] if r.get("cond") is not None]
        bad_warn = [r["r2"] for r in rows if r["should_warn"] != r["warned"]]
        not_finite = [r["r2"] for r in rows if not r["finite"]]
        singular = [r["r2"] for r in hardy["rows"] if r.get("error")]
        useless = [r["r2"] for r in rows if r["site_error"] > 1e-3]
        text = (f"R^2 from {min(r['r2'] for r in hardy['rows']):g} to "
                f"{max(r['r2'] for r in hardy['rows']):g}: condition number "
                f"{min(r['cond'] for r in rows):.3g} .. {max(r['cond'] for r in rows):.3g}; "
                f"warned where cond > {hardy['cond_warn']:g}: "
                f"{'yes' if not bad_warn else 'no, at ' + ', '.join(map(str, bad_warn))}; "
                f"T finite: {'yes' if not not_finite else 'no, at ' + str(not_finite)}; "
                f"T off S by > 1e-3 at its own vertices for R^2 = "
                f"{', '.join(f'{x:g}' for x in useless) or 'none'}; singular (rejected): "
                f"{', '.join(f'{x:g}' for x in singular) or 'none'}")
        lines.append({"section": "hardy", "item": "hardy", "ok": not bad_warn and not not_finite,
                      "text": text})
    return {"lines": lines, "ok": all(x["ok"] for x in lines)}
