"""The precision section of ``isobench stress``: float32 against float64 T, and the float32 root
solvers against the float64 ones, on phantoms: pixels whose hit flag differs, depth and normal
differences on common hits, and the largest CIE L* difference."""

from __future__ import annotations

import numpy as np

from isobench.bench.stress.scenes import SCENE_METHODS, method_label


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
    float64 T (module docstring); ``shape``: the phantoms' S grid (default theirs)."""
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
