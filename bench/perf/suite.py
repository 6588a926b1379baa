"""The performance benchmark (issue: performance): isobench against its peers, in one run.

Run ``python -m isobench.bench.perf [-o isobench-bench/perf.json] [--quick] [--max-size 256]``. It
prints
tables and writes JSON (timings are data; nothing is asserted). All numbers come from the same
run on the same machine:

* resampling throughput (output Mvox/s), in steady state (each tool keeps its output buffer
  from call to call; calls interleaved round by round), of every resampler against scipy's
  ``ndimage.affine_transform`` (order 1 and 3) and VTK's ``vtkImageReslice`` (linear and cubic)
  at S = 64^3, 128^3, 256^3 (Marschner-Lobb), factor 2, one oblique view; ratios to VTK;
* frame time of each combination against the mesh pipeline (scikit-image marching cubes of S at
  factor 1 and 2, Embree scene build, trace) on the same data, view and image size, for one
  frame and per frame of a 24-frame animation (the mesh is built once and re-traced; the paper's
  method resamples every frame);
* scaling with S size and image size (256^2 to 1024^2), 1 against 2 threads;
* the limits of the resampling kernels (:mod:`bench.perf.limits`): arithmetic (S in L1), the kernel
  on S in and beyond L2, memory write bandwidth;
* peak memory of each stage (tracemalloc: the numpy arrays the stage allocates, which are all of
  isobench's large buffers; numba kernels allocate only small per-row scratch).
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc

from isobench.bench.perf.limits import limits_table
from isobench.bench.perf.peers import scipy_affine, vtk_available, vtk_reslicer
from isobench.bench.perf.timing import best_of_interleaved, environment, print_table, write_json
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods import registry, workspace
from isobench.methods.field import CatmullRomField
from isobench.methods.parallel import set_threads, threads
from isobench.methods.render import render, resample
from isobench.methods.view import View

VIEW = (30.0, 20.0, 0.0)


def ml_volume(n: int):
    ph = get_phantom("marschner-lobb")
    return ph.volume((n, n, n)), ph.default_iso


def peak_mb(fn) -> tuple[float, object]:
    """Peak traced allocation (MiB) while ``fn`` runs, and its result. Kept frame buffers are
    dropped first (:mod:`methods.workspace`), so that ``fn`` allocates, and counts, its own."""
    workspace.release()
    tracemalloc.start()
    try:
        out = fn()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak / 2**20, out


def resampling_table(sizes, repeat):
    rows = []
    for n in sizes:
        rows.extend(_resampling_rows(n, repeat))
    return rows


def _resampling_rows(n, repeat):
    rows = []
    vol, _ = ml_volume(n)
    ref = resample(vol, View(*VIEW), "trilinear", 2.0)
    nvox = ref.values.size
    shape = ref.values.shape
    t_to_s, bg = ref.t_to_s, ref.background
    del ref
    # steady state, frame after frame: isobench keeps T (methods.workspace), VTK re-executes
    # one vtkImageReslice, which keeps its output array; scipy allocates anew each call
    cands = {name: (lambda m=name: resample(vol, View(*VIEW), m, 2.0))
             for name in registry.RESAMPLERS if not (name == "hardy" and n > 128)}
    cands["scipy order 1"] = lambda: scipy_affine(vol.values, t_to_s, shape, bg, 1)
    if n <= 128:
        cands["scipy order 3"] = lambda: scipy_affine(vol.values, t_to_s, shape, bg, 3)
    if vtk_available():
        for mode in ("linear", "cubic"):
            cands[f"vtk {mode}"] = vtk_reslicer(vol.values, t_to_s, shape, bg, mode, threads())
    big = nvox >= 5e7
    # interleaved rounds: isobench and its peers see the same spells of a shared machine
    times = best_of_interleaved(cands, repeat=2 if big else repeat, warmup=0 if big else 1)
    for name in cands:
        rows.append({"S": f"{n}^3", "T": "x".join(map(str, shape)), "method": name,
                     "seconds": times[name], "mvox_s": nvox / times[name] / 1e6})
    for mine, peer in (("catmull-rom", "vtk cubic"), ("trilinear", "vtk linear")):
        if peer in times:
            rows.append({"S": f"{n}^3", "T": "", "method": f"ratio {mine} / {peer}",
                         "seconds": float("nan"), "mvox_s": times[peer] / times[mine]})
    return rows


def mesh_pipeline(vol, iso, view, factor):
    """Marching cubes of S (``factor`` 1: S itself; 2: S upsampled with Catmull-Rom), Embree
    build, one trace. Returns (build seconds, trace seconds, mesh)."""
    from isobench.metrics.reference import ReferenceMesh
    t0 = time.perf_counter()
    mesh = ReferenceMesh.build(CatmullRomField(vol), vol, iso, ref_factor=factor,
                               newton_steps=0)
    mesh.trace(view)                     # the first trace builds the Embree scene
    t1 = time.perf_counter()
    hits = mesh.trace(view)
    return t1 - t0 - hits.stats.get("trace_s", 0.0), hits.stats.get("trace_s", 0.0), mesh


def frame_table(n, size, frames):
    vol, iso = ml_volume(n)
    rows = []
    view = View(*VIEW, size, size)
    big = n > 128            # the 256^3 floor: the paper's best and cheapest against the mesh
    combos = ([("catmull-rom", "tricubic"), ("trilinear", "trilinear")] if big else
              [(rs, tr) for rs in registry.RESAMPLERS for tr in registry.TRACERS])
    for rs, tr in combos:
        if rs == "hardy" and n > 64:
            continue
        t0 = time.perf_counter()
        render(vol, iso, view, rs, tr)           # first in this process: kernels load, buffers
        first = time.perf_counter() - t0
        single = min(render(vol, iso, view, rs, tr).timings["total_s"] for _ in range(2))
        t0 = time.perf_counter()
        for f in range(frames):
            render(vol, iso, view.rotated(d_yaw=0.5 * f), rs, tr)
        per = (time.perf_counter() - t0) / frames
        mem, _ = peak_mb(lambda r=rs, t=tr: render(vol, iso, view, r, t))
        rows.append({"S": f"{n}^3", "size": size, "method": f"{rs}/{tr}",
                     "first_ms": first * 1e3, "single_ms": single * 1e3,
                     "per_frame_ms": per * 1e3,
                     "build_ms": 0.0, "peak_mb": mem})
    for factor in ((1, 2) if n <= 128 else (1,)):     # x2 of 256^3 is 512^3 samples
        build, trace, mesh = mesh_pipeline(vol, iso, view, factor)
        t0 = time.perf_counter()
        for f in range(frames):
            mesh.trace(view.rotated(d_yaw=0.5 * f))
        per_trace = (time.perf_counter() - t0) / frames
        mem, _ = peak_mb(lambda fa=factor: mesh_pipeline(vol, iso, view, fa))
        rows.append({"S": f"{n}^3", "size": size, "method": f"mesh (marching cubes x{factor})",
                     "single_ms": (build + trace) * 1e3,
                     "per_frame_ms": (build / frames + per_trace) * 1e3,
                     "build_ms": build * 1e3, "peak_mb": mem,
                     "triangles": int(len(mesh.triangles))})
    return rows


def scaling_table(sizes, images):
    rows = []
    for th in (1, 2):
        set_threads(th)
        for n in sizes:
            vol, iso = ml_volume(n)
            for size in images:
                view = View(*VIEW, size, size)
                render(vol, iso, view)
                r = min((render(vol, iso, view) for _ in range(2)),
                        key=lambda x: x.timings["total_s"])
                row = {"threads": th, "S": f"{n}^3", "size": size}
                row.update({k: v * 1e3 for k, v in r.timings.items()})
                rows.append(row)
    set_threads(2)
    return rows


SPARSE_SNIPPET = """
import resource, sys, time, json
from isobench.methods.render import render
from isobench.methods.view import View
from isobench.bench.volumes.sources import load_volume
from isobench.bench.volumes.phantoms import get_phantom
name, n, iso = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
sparse, size = sys.argv[4] == "1", int(sys.argv[5])
vol = load_volume(name) if n == 0 else get_phantom(name).volume((n, n, n))
view = View(30, 20, 0, size, size)
render(vol, iso, view, sparse=sparse)
best = None
for _ in range(2):
    r = render(vol, iso, view, sparse=sparse)
    best = r.timings if best is None or r.timings["total_s"] < best["total_s"] else best
hwm = [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM")]
print(json.dumps({"timings": best, "t_voxels": int(r.grid.size),
                  "maxrss_mb": (hwm[0] if hwm else
                                resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024,
                  "pixels_hit": int(r.hits.mask.sum())}))
"""


def sparse_table(quick: bool):
    """Dense against sparse (methods.casting.sparse) catmull-rom/tricubic frames, each in a fresh
    process: times, effective Mvox/s (T's dense size over the resampling time) and the peak
    resident memory of the process (``VmHWM`` of /proc/self/status, which counts only memory
    actually touched; ``ru_maxrss`` would inherit the parent's high-water mark)."""
    import json
    import subprocess
    cases = [("skull", 68 if quick else 256, 1500.0), ("headsq", 0, 1150.0)]
    rows = []
    for name, n, iso in cases:
        for sparse in (False, True):
            p = subprocess.run([sys.executable, "-c", SPARSE_SNIPPET, name, str(n), str(iso),
                                "1" if sparse else "0", "256" if quick else "512"],
                               capture_output=True, text=True)
            if p.returncode != 0:
                print(f"sparse case {name} skipped: {p.stderr.strip().splitlines()[-1:]}")
                continue
            d = json.loads(p.stdout.strip().splitlines()[-1])
            t = d["timings"]
            rows.append({"volume": name if n == 0 else f"{name} {n}^3",
                         "mode": "sparse" if sparse else "dense",
                         "resample_ms": t["resample_s"] * 1e3, "bounds_ms": t["bounds_s"] * 1e3,
                         "trace_ms": t["trace_s"] * 1e3, "total_ms": t["total_s"] * 1e3,
                         "effective_mvox_s": d["t_voxels"] / t["resample_s"] / 1e6,
                         "maxrss_mb": d["maxrss_mb"], "pixels_hit": d["pixels_hit"]})
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="isobench-bench/perf.json")
    p.add_argument("--quick", action="store_true", help="small sizes only (a smoke run)")
    p.add_argument("--max-size", type=int, default=256, help="largest S side (default 256)")
    args = p.parse_args(argv)
    sizes = [n for n in (64, 128, 256) if n <= args.max_size]
    if args.quick:
        sizes = [32, 64]
    out = {"environment": environment(), "view": VIEW, "factor": 2.0}

    print(f"== resampling throughput, output Mvox/s (factor 2, view {VIEW})")
    out["resampling"] = resampling_table(sizes, 2 if args.quick else 3)
    print_table(out["resampling"], [("S", "S", ""), ("T", "T", ""), ("method", "method", ""),
                                    ("mvox_s", "Mvox/s (or ratio)", ".2f"),
                                    ("seconds", "seconds", ".3f")])

    frames = 4 if args.quick else 24
    out["frames"] = []
    for n, size in ([(32, 128)] if args.quick else [(64, 512), (sizes[-1], 1024)]):
        nf = frames if n <= 128 else 3
        print(f"\n== frame time, S {n}^3, {size}x{size}, {nf}-frame animation")
        rows = frame_table(n, size, nf)
        out["frames"].extend(rows)
        print_table(rows, [("method", "method", ""), ("first_ms", "first in process ms", ".1f"),
                           ("single_ms", "one frame ms", ".1f"),
                           ("per_frame_ms", f"per frame of {nf} ms", ".1f"),
                           ("build_ms", "mesh build ms", ".1f"), ("peak_mb", "peak MiB", ".0f")])

    print("\n== scaling (catmull-rom/tricubic), ms per stage")
    out["scaling"] = scaling_table(sizes[:2], [128] if args.quick else [256, 512, 1024])
    print_table(out["scaling"], [("threads", "threads", ""), ("S", "S", ""), ("size", "image", ""),
                                 ("resample_s", "resample", ".1f"), ("bounds_s", "bounds", ".1f"),
                                 ("trace_s", "trace", ".1f"), ("shade_s", "shade", ".1f"),
                                 ("total_s", "total", ".1f")])
    print("\n== model only what the scene requires: dense against sparse T (catmull-rom/tricubic)")
    out["sparse"] = sparse_table(args.quick)
    print_table(out["sparse"], [("volume", "volume", ""), ("mode", "mode", ""),
                                ("resample_ms", "resample ms", ".1f"),
                                ("bounds_ms", "bounds ms", ".1f"), ("trace_ms", "trace ms", ".1f"),
                                ("total_ms", "total ms", ".1f"),
                                ("effective_mvox_s", "effective Mvox/s", ".1f"),
                                ("maxrss_mb", "peak RSS MiB", ".0f"),
                                ("pixels_hit", "pixels hit", "")])
    print("\n== limits of the resampling kernels (1 thread, ns per computed T vertex)")
    out["limits"] = limits_table([ml_volume(n)[0] for n in
                                  ([32, 64] if args.quick else [n for n in sizes if n != 128])],
                                 View(*VIEW))
    print_table(out["limits"], [("kernel", "kernel", ""), ("case", "case", ""),
                                ("ns_per_vertex", "ns/vertex", ".1f"),
                                ("mvox_s", "Mvox/s", ".1f")])
    print(f"\nwrote {write_json(args.output, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
