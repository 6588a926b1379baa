"""Hardy's conditioning in ``isobench stress``: the 2-norm condition number of the 64 x 64
multiquadric matrix (:func:`methods.resamplers.hardy.hardy_inverse`) over decades of R^2,
whether the :class:`~methods.resamplers.hardy.HardyConditionWarning` is raised, whether T is
finite, how far T is from S at S's own vertices (Hardy interpolates, so this is 0 in exact
arithmetic) and the depth error of a sphere against its analytic field."""

from __future__ import annotations

import warnings

import numpy as np

from isobench.bench.stress.scenes import compare_hits


def hardy_suite(r2_values=None, size: int = 32) -> dict:
    """Hardy's 64 x 64 system over decades of R^2 (module docstring)."""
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
