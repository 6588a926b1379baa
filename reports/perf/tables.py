"""The tables of the performance section (sortable: each cell's text and sort key) and the line
naming the benchmark's machine."""

from __future__ import annotations

import math

from isobench.reports.perf.text import ms_text, size_text, times_text, voxels


def _cell(v, kind="num", text=None):
    """A table cell ``{"text", "v"}``; ``v`` (the sort key, ``data-v``) None for a text cell
    that sorts by its text, "" for a missing number."""
    if kind in ("text", "label"):
        return {"text": v, "v": None, "cls": "label" if kind == "label" else "txt"}
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return {"text": "–", "v": "", "cls": None}
    if text is None:
        if kind == "ms":
            text = ms_text(v)
        elif kind == "int":
            text = str(v)
        else:
            text = f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return {"text": text, "v": v, "cls": None}


def _size_cell(s):
    return {"text": size_text(s), "v": voxels(s), "cls": None}


def perf_tables(doc):
    res = [r for r in doc["resampling"] if not r["method"].startswith("ratio ")]
    ratio = [r for r in doc["resampling"] if r["method"].startswith("ratio ")]
    t = {}
    t["resampling"] = {
        "id": "perf-resampling",
        "head": [("S", "source grid"), ("T", "resampled grid (z × y × x)"),
                 ("method", "resampler (isobench) or peer (scipy, VTK)"),
                 ("seconds", "best of the repeats"), ("Mvox/s", "output voxels per second")],
        "rows": [[_size_cell(r["S"]), _cell(r["T"].replace("x", " × "), "text"),
                  _cell(r["method"], "label"), _cell(r["seconds"]), _cell(r["mvox_s"])]
                 for r in res]}
    t["ratios"] = {
        "id": "perf-ratios",
        "head": [("S", "source grid"), ("ratio", "throughput of isobench's resampler over "
                                                 "the peer's"), ("value", "× the peer")],
        "rows": [[_size_cell(r["S"]), _cell(r["method"][6:], "label"),
                  _cell(r["mvox_s"], text=None if r["mvox_s"] is None else times_text(r["mvox_s"]))]
                 for r in ratio]}
    t["frames"] = {
        "id": "perf-frames",
        "head": [("S", "source grid"), ("image", "pixels per side"),
                 ("method", "resampler/tracer, or the mesh pipeline"),
                 ("first (ms)", "the first frame of the combination in the process: "
                                "cached kernels load, frame buffers are new"),
                 ("one frame (ms)", "one frame from S (the mesh: build + trace)"),
                 ("per frame (ms)", "mean per frame of the animation (the mesh is built once)"),
                 ("mesh build (ms)", "marching cubes + Embree scene"),
                 ("peak MiB", "tracemalloc peak"), ("triangles", "mesh triangles")],
        "rows": [[_size_cell(r["S"]), _cell(r["size"], "int"), _cell(r["method"], "label"),
                  _cell(r.get("first_ms"), "ms"), _cell(r["single_ms"], "ms"),
                  _cell(r["per_frame_ms"], "ms"),
                  _cell(r["build_ms"], "ms") if r["method"].startswith("mesh") else
                  _cell(None), _cell(r["peak_mb"]), _cell(r.get("triangles"), "int")]
                 for r in doc["frames"]]}
    t["scaling"] = {
        "id": "perf-scaling",
        "head": [("threads", "numba threads"), ("S", "source grid"), ("image", "pixels per side"),
                 ("resample (ms)", ""), ("bounds (ms)", ""), ("trace (ms)", ""),
                 ("shade (ms)", ""), ("total (ms)", "")],
        "rows": [[_cell(r["threads"], "int"), _size_cell(r["S"]), _cell(r["size"], "int"),
                  *(_cell(r[f"{k}_s"], "ms") for k in ("resample", "bounds", "trace", "shade",
                                                        "total"))]
                 for r in doc["scaling"]]}
    t["sparse"] = {
        "id": "perf-sparse",
        "head": [("volume", ""), ("mode", "dense T or sparse T (methods.casting.sparse)"),
                 ("resample (ms)", ""), ("bounds (ms)", ""), ("trace (ms)", ""),
                 ("total (ms)", ""),
                 ("effective Mvox/s", "T's dense voxel count over the resampling time"),
                 ("peak RSS MiB", "peak resident memory of the process (ru_maxrss)"),
                 ("pixels hit", "")],
        "rows": [[_cell(size_text(r["volume"]), "label"), _cell(r["mode"], "text"),
                  *(_cell(r[f"{k}_ms"], "ms") for k in ("resample", "bounds", "trace", "total")),
                  _cell(r["effective_mvox_s"]), _cell(r["maxrss_mb"], text=ms_text(
                      r["maxrss_mb"])), _cell(r["pixels_hit"], "int")]
                 for r in doc["sparse"]]}
    limits = [r for r in doc.get("limits") or [] if isinstance(r, dict)]
    t["limits"] = {
        "id": "perf-limits",
        "head": [("kernel", ""), ("case", "arithmetic: the per-vertex work on an S in L1; "
                                          "kernel: the whole kernel on S of that size; memory: "
                                          "a streaming write (a T vertex is 4 bytes)"),
                 ("ns per vertex", "one thread, per computed T vertex"), ("Mvox/s", "")],
        "rows": [[_cell(str(r.get("kernel")), "label"), _cell(str(r.get("case")), "text"),
                  _cell(r.get("ns_per_vertex")), _cell(r.get("mvox_s"))] for r in limits]}
    return t


def machine(env: dict) -> str:
    """One line naming the machine and the packages of a benchmark's ``environment``."""
    parts = [env.get("processor") or env.get("machine") or "unknown processor"]
    if env.get("machine") and env.get("machine") != parts[0]:
        parts.append(str(env["machine"]))
    if env.get("cpus") is not None:
        parts.append(f"{env['cpus']} CPUs")
    if env.get("numba_threads") is not None:
        parts.append(f"{env['numba_threads']} numba threads")
    pk = [f"{k} {env[k]}" for k in ("python", "numpy", "numba", "scipy") if env.get(k)]
    pk.append(f"VTK {env['vtk']}" if env.get("vtk") else "no VTK")
    return ", ".join(parts) + "; " + ", ".join(pk)
