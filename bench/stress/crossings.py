"""Every crossing of an isovalue along the pixel rays of a resampled T (``isobench stress``,
corner-case scenes with the isovalue equal to grid values, :mod:`bench.stress.scenes`).

The caster stops at a ray's first crossing; :func:`ray_crossings` enumerates them all, cell by
cell, with the caster's profile and root solver, so that a crossing exactly on a T plane can be
checked: a *crack* is such a crossing that neither adjacent cell reports, a *double hit* one
reported by both cells at different positions (farther apart than :data:`DOUBLE_HIT_GAP`).
"""

from __future__ import annotations

import numpy as np

#: Two reports of one boundary crossing farther apart than this (T cells) are a double hit.
DOUBLE_HIT_GAP = 1e-9


def _taps(mod, f: float, n: int, w):
    """The (clipped) indices of the tracer's taps for the pixel coordinate ``f`` on an axis of
    ``n`` T planes, with their weights written into ``w``; None when ``f`` is outside
    [0, n - 1]."""
    if not 0.0 <= f <= n - 1.0:
        return None
    f0 = min(int(np.floor(f)), n - 2)
    mod.weights(f - f0, w)
    return np.clip(f0 + mod.LO + np.arange(mod.N_TAPS), 0, n - 1)


def _snapped_profile(t, jidx, wj, iidx, wi, iso: float):
    """The profile along one pixel ray of T (ray-major, float64) at every T plane, summed in the
    caster's order, with values within :data:`methods.casting.caster.PROFILE_SNAP` of ``iso``
    set to ``iso``, as the caster does."""
    from isobench.methods.casting.caster import PROFILE_SNAP

    nk = t.shape[2]
    prof = np.zeros(nk)
    for a in range(len(wj)):             # the caster's summation order
        s = np.zeros(nk)
        for b in range(len(wi)):
            s = s + wi[b] * t[jidx[a], iidx[b]]
        prof = prof + wj[a] * s
    snap = np.abs(prof - iso) <= PROFILE_SNAP * np.maximum(np.abs(prof), abs(iso))
    return np.where(snap, iso, prof)


def _cell_roots(mod, solve, prof, iso: float) -> list[tuple[int, float]]:
    """Every ``(k, t)``: a root t in [0, 1] of cell k's segment of the profile minus ``iso``."""
    n_taps, lo = mod.N_TAPS, mod.LO
    nk = len(prof)
    out = np.empty(3)
    found = []
    for k in range(nk - 1):
        g = prof[np.clip(k + lo + np.arange(n_taps), 0, nk - 1)]
        c0, c1, c2, c3 = mod.segment(g)
        n = solve(c0 - iso, c1, c2, c3, 0.0, 1.0, out)
        found += [(k, float(out[m])) for m in range(n)]
    return found


def _boundary_counts(prof, found, iso: float, counts: dict) -> None:
    """Add one ray's boundary crossings (the profile is ``iso`` on a T plane and changes sign
    across it) to ``counts``, each as a crack, a double hit or shared (:func:`ray_crossings`)."""
    for k in range(1, len(prof) - 1):
        if prof[k] == iso and (prof[k - 1] - iso) * (prof[k + 1] - iso) < 0:
            counts["boundary"] += 1
            near = sorted(kk + tt for kk, tt in found
                          if (kk == k - 1 and tt >= 1.0 - 1e-6)
                          or (kk == k and tt <= 1e-6))
            if not near:
                counts["cracks"] += 1
            elif near[-1] - near[0] > DOUBLE_HIT_GAP:
                counts["double_hits"] += 1
            elif len(near) > 1:
                counts["shared"] += 1


def ray_crossings(res, iso: float, tracer: str = "tricubic", solver: str = "robust",
                  rows=None, cols=None) -> dict:
    """Every crossing of ``iso`` along the pixel rays of a resampled T, cell by cell, as the
    caster computes them but without stopping at the first (module docstring).

    The profile at each T plane is the caster's (:data:`methods.casting.caster.PROFILE_SNAP`
    snapping included); each cell's segment is solved on [0, 1] with ``solver``. Returns per
    ray ``crossings`` (positions k + t, ascending) and totals: ``boundary`` (crossings exactly
    on a T plane: the snapped profile is iso there and changes sign across it), ``cracks``
    (boundary crossings that neither adjacent cell reports), ``double_hits`` (boundary
    crossings reported at two positions more than :data:`DOUBLE_HIT_GAP` apart: two hits for
    one crossing) and ``shared`` (boundary crossings reported by both adjacent cells at one
    position, to within DOUBLE_HIT_GAP: the closed intervals share the plane, so this is one
    hit)."""
    import importlib

    from isobench.methods import registry
    from isobench.methods.casting.roots import ROOT_SOLVERS
    from isobench.methods.casting.roots32 import ROOT_SOLVERS32
    from isobench.methods.resamplers.shared import ray_major

    mod = importlib.import_module(registry.get_tracer(tracer).module)
    solve = {**ROOT_SOLVERS, **ROOT_SOLVERS32}[solver]
    t = ray_major(res.values).astype(np.float64)
    nj, ni, _ = t.shape
    jrow, icol = res.grid.pixel_t_coords()
    rows = range(len(jrow)) if rows is None else rows
    cols = range(len(icol)) if cols is None else cols
    wj = np.empty(mod.N_TAPS)
    wi = np.empty(mod.N_TAPS)
    per_ray = {}
    counts = {"boundary": 0, "cracks": 0, "double_hits": 0, "shared": 0}
    for r in rows:
        jidx = _taps(mod, jrow[r], nj, wj)
        if jidx is None:
            continue
        for c in cols:
            iidx = _taps(mod, icol[c], ni, wi)
            if iidx is None:
                continue
            prof = _snapped_profile(t, jidx, wj, iidx, wi, iso)
            found = _cell_roots(mod, solve, prof, iso)
            per_ray[(r, c)] = sorted(k + tt for k, tt in found)
            _boundary_counts(prof, found, iso, counts)
    return {"crossings": per_ray, **counts}
