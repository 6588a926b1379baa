"""The corner-case scenes of ``isobench stress``: every method on volumes, isovalues and views
where ray casting is numerically delicate, against an independent reference.

:func:`scene_suite`: the volumes, isovalues and views of :func:`stress_scenes`,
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
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from isobench.bench.stress.crossings import ray_crossings
from isobench.bench.stress.fields import (
    aniso_sphere,
    binary_ball,
    constant,
    face_cut_ball,
    negative_quadric,
    ramp,
    sphere,
    thin_disc,
)

#: A tricubic+cardano pixel disagrees with tricubic+robust on the same T if exactly one of them
#: hits, or their depths differ by more than this (S voxels).
SOLVER_DEPTH_TOL = 1e-3

#: (resampler, tracer, solver) of the scene suite: the 6 combinations, tricubic with both solvers.
SCENE_METHODS = tuple((r, t, s) for r in ("trilinear", "catmull-rom", "hardy")
                      for t, s in (("trilinear", "robust"), ("tricubic", "robust"),
                                   ("tricubic", "cardano")))


def method_label(resample: str, trace: str, solver: str) -> str:
    """``RESAMPLE/TRACE``, with ``+SOLVER`` for the tricubic tracer."""
    return f"{resample}/{trace}" + (f"+{solver}" if trace == "tricubic" else "")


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


def stress_scenes(quick: bool = False) -> list[StressScene]:
    """The corner-case scenes (module docstring); ``quick``: a subset of 8."""
    s = [
        StressScene("iso-grid-ramp", "f = z, iso = 8: the isovalue equals a plane of grid "
                    "values, so every root lies on a cell boundary", ramp, 8.0, (0, 0, 0),
                    crossings=True, tags=("iso on grid",)),
        StressScene("iso-grid-sphere", "f = -|p - c|^2 (integers), iso = -25: a sphere "
                    "through grid points; view along an axis", negative_quadric, -25.0, (0, 0, 0),
                    crossings=True, tags=("iso on grid",)),
        StressScene("iso-grid-sphere-45", "the same sphere seen at yaw 45", negative_quadric, -25.0,
                    (45, 0, 0), crossings=True, tags=("iso on grid", "rotation 45")),
        StressScene("constant", "a constant volume (7), iso = 7: no surface, expected no hits",
                    constant, 7.0, expect="none", tags=("constant",)),
        StressScene("binary-step", "a binary ball (0/1, radius 5.5), iso 0.5; reference: the "
                    "Catmull-Rom interpolant of S", binary_ball, 0.5, tags=("binary",)),
        StressScene("thin-2", "a disc 2 voxels thick (shape 2 x 17 x 17), capped by S's faces",
                    thin_disc(2), 0.0, (30, 20, 0), tags=("thin",)),
        StressScene("thin-3", "the disc, 3 voxels thick", thin_disc(3), 0.0, (30, 20, 0),
                    tags=("thin",)),
        StressScene("thin-4", "the disc, 4 voxels thick", thin_disc(4), 0.0, (30, 20, 0),
                    tags=("thin",)),
        StressScene("aniso-10", "a sphere on a grid with spacing 10:1:1 (6 x 33 x 33)",
                    aniso_sphere, 0.0, (20, 30, 0), tags=("anisotropy",)),
        StressScene("aniso-10-axis", "the anisotropic sphere seen along z", aniso_sphere, 0.0,
                    (0, 0, 0), tags=("anisotropy",)),
        StressScene("scale-1e-20", "the sphere phantom (17^3) times 1e-20", sphere(1e-20), 0.0,
                    tags=("value scale",), reference_scale=1e-20),
        StressScene("scale-1e+20", "the sphere phantom (17^3) times 1e+20", sphere(1e20), 0.0,
                    tags=("value scale",), reference_scale=1e20),
        StressScene("rot-0", "the sphere phantom (17^3), rotation exactly 0", sphere(), 0.0,
                    (0, 0, 0), tags=("rotation",)),
        StressScene("rot-45", "yaw exactly 45", sphere(), 0.0, (45, 0, 0), tags=("rotation",)),
        StressScene("rot-45-45-45", "yaw, pitch, roll 45", sphere(), 0.0, (45, 45, 45),
                    tags=("rotation",)),
        StressScene("rot-90", "yaw exactly 90", sphere(), 0.0, (90, 0, 0), tags=("rotation",)),
        StressScene("rot-90-90-90", "yaw, pitch, roll 90", sphere(), 0.0, (90, 90, 90),
                    tags=("rotation",)),
        StressScene("rot-1e-7", "yaw, pitch, roll 1e-7 degrees", sphere(), 0.0,
                    (1e-7, 1e-7, 1e-7), tags=("rotation",)),
        StressScene("face-cut-0", "a ball cut by S's z = 0 face, seen face on (the cap lies in "
                    "T's first plane)", face_cut_ball, 0.0, (0, 0, 0), tags=("closure",)),
        StressScene("face-cut-90", "the cut ball seen from the side (yaw 90)", face_cut_ball, 0.0,
                    (90, 0, 0), tags=("closure", "rotation 90")),
        StressScene("face-cut-1e-7", "the cut ball at 1e-7 degrees", face_cut_ball, 0.0,
                    (1e-7, 1e-7, 0), tags=("closure",)),
        StressScene("tangent-point", "the sphere phantom with iso = its maximum (1, one grid "
                    "point): a single point, expected no hits", sphere(), 1.0, (0, 0, 0),
                    expect="none", tags=("grazing",)),
        StressScene("edge-on-plane", "f = z seen along x: rays parallel to the plane z = 8.3",
                    ramp, 8.3, (90, 0, 0), tags=("grazing",)),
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

