"""The performance floors of the project, evaluated on a checked benchmark document (the floors
are stated in :mod:`reports.perf`): each met, not met or not measured."""

from __future__ import annotations

import math

from isobench.reports.perf.text import ms_text, size_text, times_text, voxels

FLOOR_CUBIC = 2.0
FLOOR_LINEAR = 1.5
FLOOR_FRAME_SIZE = 1024
FRAME_METHOD = "catmull-rom/tricubic"
#: The plain pipeline a user would pick (bench.study.mesh_peers): the floors' peer.
MESH_METHOD = "mesh: skimage marching_cubes + embree"
RATIO_FLOORS = (("catmull-rom", "vtk cubic", FLOOR_CUBIC, "VTK cubic"),
                ("trilinear", "vtk linear", FLOOR_LINEAR, "VTK linear"))


def floors(doc: dict) -> list[dict]:
    """The performance floors (:mod:`reports.perf`) evaluated on a checked document: one entry
    ``{"floor", "status", "text", "value", "target"}`` per floor and S size, ``status`` one of
    ``"met"``, ``"not met"``, ``"not measured"``; ``text`` says it in one line, e.g.
    ``"catmull-rom resampling at 64³: 0.62× VTK cubic (floor 2×: not met)"``."""
    out = []
    ratios = {}
    for r in doc["resampling"]:
        if r["method"].startswith("ratio "):
            ratios.setdefault(r["method"], []).append(r)
    for mine, peer, target, peer_name in RATIO_FLOORS:
        key = f"ratio {mine} / {peer}"
        floor = f"{mine} resampling ≥ {target:g}× {peer_name} throughput"
        rows = sorted(ratios.get(key, []), key=lambda r: voxels(r["S"]))
        if not rows:
            out.append({"floor": floor, "status": "not measured", "value": None,
                        "target": target,
                        "text": f"{mine} resampling: no ratio to {peer_name} in the data "
                                f"(VTK not installed when the benchmark ran?) (floor "
                                f"{target:g}×: not measured)"})
        for r in rows:
            v = r["mvox_s"]
            if v is None:
                status, shown = "not measured", "ratio not measured"
            else:
                status = "met" if v >= target else "not met"
                shown = f"{times_text(v)} {peer_name}"
            out.append({"floor": floor, "status": status, "value": v, "target": target,
                        "text": f"{mine} resampling at {size_text(r['S'])}: {shown} "
                                f"(floor {target:g}×: {status})"})
    out.append(_frame_floor(doc["frames"]))
    out.extend(cost_floors(doc.get("floors")))
    return out


def _seconds_text(row) -> str:
    s = (row or {}).get("seconds")
    if not s:
        return "not measured"
    return f"{s['median']:.2f} s ({s['min']:.2f}–{s['max']:.2f}, {len(s['samples'])} runs)"


def cost_floors(section: dict | None) -> list[dict]:
    """The floors of the cost benchmark (``bench.perf.floors``, the document's ``floors``
    section, whose verdicts it carries) as floor entries, each text with the spreads of the
    timings it compares, and where those spreads straddle the floor, the ratios over them
    (``beyond_spread`` False: the verdict is the medians', not claimed beyond the noise);
    none where the section is absent."""
    if not section:
        return []
    rows = {("first", r["method"]): r for r in section.get("first_frame", [])}
    rows.update({("anim", r["method"]): r for r in section.get("animation", [])})
    mesh = "mesh: skimage + embree"
    out = []
    reported = [f for f in section.get("floors", []) if f.get("target") is None]
    for f in section.get("floors", []):
        if f.get("target") is None:
            continue                      # reported, not a floor: shown with the exponent's
        status = {True: "met", False: "not met", None: "not measured"}[f.get("met")]
        value = f.get("value")
        shown = "not measured" if value is None else f"{value:.3g} {f.get('unit', '')}"
        method = f["floor"].split(" ")[0]
        kind = "first" if "first frame" in f["floor"] else "anim"
        if (kind, method) in rows:
            shown += (f"; {method} {_seconds_text(rows[(kind, method)])} against "
                      f"{_seconds_text(rows.get((kind, mesh)))}")
        if "exponent" in f["floor"]:
            shown += "".join(f"; {r['floor']}: {r['value']:.3g}" for r in reported
                             if r.get("value") is not None)
        if f.get("note"):
            shown += f"; {f['note']}"
        verdict = status
        if f.get("beyond_spread") is False and f.get("range"):
            # the medians' verdict, not claimed beyond the noise (bench.perf.floors.verdicts)
            verdict += (", within the spread: {:.3g}–{:.3g} over its runs"
                        .format(*f["range"]))
        out.append({"floor": f["floor"], "status": status, "value": value,
                    "target": f["target"], "beyond_spread": f.get("beyond_spread"),
                    "text": f"{f['floor']}: {shown} ({verdict})"})
    return out


def _frame_floor(rows: list[dict]) -> dict:
    n = FLOOR_FRAME_SIZE
    floor = f"{FRAME_METHOD} frame of the largest S at {n}² faster than the mesh pipeline"
    base = {"floor": floor, "target": None}
    at = [r for r in rows if r["size"] == n]
    if not at:
        text = (f"{FRAME_METHOD} frame at {n}²: no frame measured at {n}² "
                "(a --quick run measures small sizes only)")
        pairs = _frame_pair(rows, None)
        if pairs:
            (s, size), cr, mesh = pairs
            text += (f"; at the largest measured, {size_text(s)} at {size}²: {ms_text(cr)} ms "
                     f"against the mesh pipeline's {ms_text(mesh)} ms")
        return {**base, "status": "not measured", "value": None,
                "text": text + " (floor: faster than the mesh: not measured)"}
    pair = _frame_pair(at, n)
    s_big = max((r["S"] for r in at), key=voxels)
    if pair is None or pair[0][0] != s_big:
        return {**base, "status": "not measured", "value": None,
                "text": f"{FRAME_METHOD} frame at {size_text(s_big)}, {n}²: {FRAME_METHOD} or "
                        f"{MESH_METHOD} not measured there "
                        "(floor: faster than the mesh: not measured)"}
    (s, _), cr, mesh = pair
    status = "met" if cr < mesh else "not met"
    speed = mesh / cr if cr > 0 else math.inf
    rel = f"{times_text(speed)} faster" if speed >= 1 else f"{times_text(1 / speed)} slower"
    return {**base, "status": status, "value": speed,
            "text": f"{FRAME_METHOD} frame at {size_text(s)}, {n}²: {ms_text(cr)} ms against the "
                    f"mesh pipeline's {ms_text(mesh)} ms ({MESH_METHOD[6:]}: build and "
                    f"trace), {rel} (floor: faster than the mesh: {status})"}


def _frame_pair(rows, size):
    """((S, size), catmull-rom/tricubic single_ms, mesh x1 single_ms) at the largest S (and,
    with ``size`` None, the largest image) where both were measured; None if nowhere."""
    cells = {}
    for r in rows:
        if r["method"] in (FRAME_METHOD, MESH_METHOD) and r["single_ms"] is not None:
            cells.setdefault((r["S"], r["size"]), {})[r["method"]] = r["single_ms"]
    both = [k for k, v in cells.items() if len(v) == 2 and (size is None or k[1] == size)]
    if not both:
        return None
    k = max(both, key=lambda k: (voxels(k[0]), k[1]))
    return k, cells[k][FRAME_METHOD], cells[k][MESH_METHOD]
