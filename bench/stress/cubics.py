"""The cubics of the root-solver section of ``isobench stress`` (:mod:`bench.stress.roots`).

LaMar, Hamann & Joy (1999) intersect each cell's cubic analytically (Section 5, Cardan's formula,
eqs. 5-6). The cases here are the places where that is numerically delicate: double and triple
roots (grazing rays), a vanishing leading coefficient (locally quadratic data, DESIGN.md
"Errata"), roots on cell boundaries and extreme value scales, with separated roots as control.
Each case is the *rounded* float64 polynomial; its exact roots are computed from those
coefficients by :func:`bench.stress.roots.mp_roots`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


# Each family below is a function of the suite's random generator returning (name, coefficients)
# pairs; :func:`cubic_cases` calls them in the order of :data:`_FAMILIES`, so the generator's
# draws, and with them the cases, do not depend on how the families are split into functions.

def _simple(rng) -> list:
    """Separated roots in [0.05, 0.95] at random scales, and two with one root in [0, 1]."""
    out = []
    n = 0
    while n < 16:
        r = np.sort(rng.uniform(0.05, 0.95, 3))
        if np.min(np.diff(r)) < 0.15:
            continue
        scale = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-2, 2))
        out.append((f"roots {r[0]:.3f} {r[1]:.3f} {r[2]:.3f}", _from_roots(r, scale)))
        n += 1
    for r in ([0.2, 1.7, -0.6], [0.8, 2.5, 3.0]):
        out.append((f"one root {r[0]}", _from_roots(r, -2.0)))
    return out


def _near_double(rng) -> list:
    """Roots r and r + 10^-k, and exact double roots."""
    out = []
    for r in (0.1, 0.3, 0.5, 0.77):
        for k in range(1, 15):
            d = 10.0 ** -k
            out.append((f"{r} and {r}+1e-{k}", _from_roots([r, r + d, 1.6])))
    for r in (0.25, 0.5, 0.75, 0.3, 0.7):
        out.append((f"double {r}", _from_roots([r, r, 0.9 if r < 0.8 else 0.1])))
    return out


def _near_triple(rng) -> list:
    """Roots r, r + d, r + 2d, and exact triple roots."""
    out = []
    for r in (0.25, 0.3, 0.6):
        for k in range(1, 9):
            d = 10.0 ** -k
            out.append((f"{r}, +1e-{k}, +2e-{k}", _from_roots([r, r + d, r + 2 * d])))
    for r in (0.5, 0.25, 0.125, 0.75, 0.3, 1.0 / 3.0):
        out.append((f"triple {r:.6g}", _from_roots([r, r, r], 2.0)))
    return out


def _tiny_leading(rng) -> list:
    """c3 = +-10^-k on the quadratic (t - 0.3)(t - 0.7), and two more."""
    out = []
    for k in (4, 6, 8, 10, 12, 13, 14, 15, 16, 18, 20, 30, 100, 300):
        for s in (1.0, -1.0):
            out.append((f"c3 = {s * 10.0 ** -k:g}", (0.21, -1.0, 1.0, s * 10.0 ** -k)))
    out.append(("c3 = 1e-20, double 0.5", (0.25, -1.0, 1.0, 1e-20)))
    out.append(("c3 = 1e-15, 3 roots", (-0.048, 0.56, -1.2, 1e-15)))
    return out


def _zero_leading(rng) -> list:
    """c3 = 0: quadratics and lines."""
    out = []
    for _ in range(6):
        a, b = np.sort(rng.uniform(0.02, 0.98, 2))
        out.append((f"quadratic {a:.3f} {b:.3f}", _from_roots([a, b], 1.5)))
    out += [("quadratic double 0.5", (0.25, -1.0, 1.0, 0.0)),
            ("quadratic none", (0.5, -1.0, 1.0, 0.0)),
            ("quadratic, c3 = -0.0", (0.12, -0.8, 1.0, -0.0)),
            ("linear", (-0.25, 1.0, 0.0, 0.0)),
            ("linear, tiny slope", (-1e-300, 1e-290, 0.0, 0.0)),
            ("linear, c2 = c3 = -0.0", (-0.6, 1.0, -0.0, -0.0))]
    return out


def _cr_quadratic(rng) -> list:
    """Catmull-Rom segments of locally quadratic float32 data (the paper's c3 ~ 0 case)."""
    out = []
    for m in range(20):
        a = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-1, 1))
        b = float(rng.uniform(-2, 2))
        c = float(rng.uniform(-5, 5)) * 10.0 ** int(rng.integers(0, 4))
        u = float(rng.uniform(0, 20))
        ts = float(rng.uniform(0.05, 0.95))
        g = np.array([a * (k + u) ** 2 + b * (k + u) + c for k in (-1, 0, 1, 2)], np.float32)
        iso = a * (ts + u) ** 2 + b * (ts + u) + c
        c0, c1, c2, c3 = _segment64(g)
        out.append((f"quadratic data {m}", (c0 - iso, c1, c2, c3)))
    return out


def _extreme_scale(rng) -> list:
    """Five base polynomials times 1e+-20 .. 1e+-300."""
    bases = {"separated": _from_roots([0.1, 0.55, 0.9]),
             "near-double 1e-6": _from_roots([0.3, 0.3 + 1e-6, 0.7]),
             "triple 0.5": _from_roots([0.5, 0.5, 0.5]),
             "quadratic": (0.21, -1.0, 1.0, 0.0), "ends 0, 0.5, 1": _from_roots([0.0, 0.5, 1.0])}
    return [(f"{name} x {s:g}", tuple(x * s for x in c))
            for s in (1e-300, 1e-200, 1e-100, 1e-20, 1e20, 1e100, 1e200, 1e300, -1e-150, -1e150)
            for name, c in bases.items()]


def _boundary(rng) -> list:
    """Roots exactly at, or 1e-12 from, t = 0 and 1."""
    out = [(name, _from_roots(r, s)) for name, r, s in (
        ("0, 0.5, 1", [0.0, 0.5, 1.0], 1.0), ("0, 0.4, 2", [0.0, 0.4, 2.0], -0.7),
        ("1, 0.3, 0.7", [1.0, 0.3, 0.7], 3.3), ("double 0", [0.0, 0.0, 0.6], 1.0),
        ("double 1", [1.0, 1.0, 0.2], 1.0), ("triple 1", [1.0, 1.0, 1.0], 1.0),
        ("-1e-12, 0.5, 2", [-1e-12, 0.5, 2.0], 1.0),
        ("1+1e-12, 0.4, -3", [1.0 + 1e-12, 0.4, -3.0], 1.0),
        ("1e-12, 0.5, 3", [1e-12, 0.5, 3.0], 1.0),
        ("1-1e-12, 0.3, -2", [1.0 - 1e-12, 0.3, -2.0], 1.0))]
    out.append(("triple 0", (0.0, 0.0, 0.0, 1.0)))
    return out


def _near_miss(rng) -> list:
    """(t - r)^2 +- eps, times (t - 2.5): a ray grazing the surface."""
    out = []
    for r in (0.3, 0.6):
        for k in range(2, 17, 2):
            for s in (1.0, -1.0):
                e = s * 10.0 ** -k
                q = np.polymul([1.0, -2.0 * r, r * r + e], [1.0, -2.5])
                out.append((f"(t-{r})^2 {'+' if s > 0 else '-'} 1e-{k}",
                            tuple(float(x) for x in q[::-1])))
    return out


def _degenerate(rng) -> list:
    """Zero and constant polynomials."""
    return [(f"{c}", c) for c in ((0.0, 0.0, 0.0, 0.0), (-0.0, 0.0, -0.0, 0.0),
                                  (2.5, 0.0, 0.0, 0.0), (-1e-300, 0.0, 0.0, 0.0))]


def _random_cr(rng) -> list:
    """Catmull-Rom segments of random float32 profiles."""
    out = []
    for m in range(40):
        g = rng.uniform(-1, 1, 4).astype(np.float32)
        iso = float(rng.uniform(g.min(), g.max()))
        c0, c1, c2, c3 = _segment64(g)
        out.append((f"random profile {m}", (c0 - iso, c1, c2, c3)))
    return out


_FAMILIES = (("simple", _simple), ("near-double", _near_double), ("near-triple", _near_triple),
             ("tiny-leading", _tiny_leading), ("zero-leading", _zero_leading),
             ("cr-quadratic", _cr_quadratic), ("extreme-scale", _extreme_scale),
             ("boundary", _boundary), ("near-miss", _near_miss), ("degenerate", _degenerate),
             ("random-cr", _random_cr))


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
    out = [CubicCase(family, name, tuple(float(x) for x in c))
           for family, make in _FAMILIES for name, c in make(rng)]
    return out[::4] if quick else out
