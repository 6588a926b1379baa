"""The performance benchmark (issue: performance): isobench against its peers, in one run.

Run ``python -m isobench.bench.perf [-o isobench-bench/perf.json] [--quick] [--max-size 256]``. It
prints tables and writes JSON (timings are data; nothing is asserted). All numbers come from the
same run on the same machine:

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


def plain_pipelines(vol, iso, view):
    """The peers a user would pick (:mod:`bench.study.mesh_peers`): scikit-image's marching
    cubes with its own normals and, where VTK is installed, ``vtkFlyingEdges3D``, each with an
    Embree build and one trace. Yields (label, build seconds, trace seconds, mesh)."""
    from isobench.bench.study.mesh_peers import skimage_mesh, vtk_flying_edges_mesh
    builders = [skimage_mesh] + ([vtk_flying_edges_mesh] if vtk_available() else [])
    for build in builders:
        mesh = build(vol, iso)
        hits = mesh.trace(view)
        yield mesh.label, mesh.build_s, hits.stats["trace_s"], mesh


def mesh_pipeline(vol, iso, view, factor):
    """The reference renderer's pipeline as a peer (labelled apart from the plain ones):
    marching cubes of S (``factor`` 1: S itself; 2: S upsampled with Catmull-Rom), normals from
    the Catmull-Rom gradient, Embree build, one trace. Returns (build s, trace s, mesh)."""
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
    for label, build, trace, mesh in plain_pipelines(vol, iso, view):
        rows.append(_mesh_row(n, size, f"mesh: {label}", build, trace, mesh, view, frames))
    for factor in ((1, 2) if n <= 128 else (1,)):     # x2 of 256^3 is 512^3 samples
        build, trace, mesh = mesh_pipeline(vol, iso, view, factor)
        mem, _ = peak_mb(lambda fa=factor: mesh_pipeline(vol, iso, view, fa))
        rows.append(_mesh_row(n, size, f"mesh: reference pipeline x{factor} (Catmull-Rom "
                              f"normals)", build, trace, mesh, view, frames, mem))
    return rows


def _mesh_row(n, size, label, build, trace, mesh, view, frames, mem=None) -> dict:
    """One mesh peer's row: one frame = build + trace; per frame of the animation = the build
    amortised over the frames + one re-trace (the mean of the animation's traces)."""
    t0 = time.perf_counter()
    for f in range(frames):
        mesh.trace(view.rotated(d_yaw=0.5 * f))
    per_trace = (time.perf_counter() - t0) / frames
    return {"S": f"{n}^3", "size": size, "method": label, "first_ms": (build + trace) * 1e3,
            "single_ms": (build + trace) * 1e3,
            "per_frame_ms": (build / frames + per_trace) * 1e3, "build_ms": build * 1e3,
            "retrace_ms": per_trace * 1e3, "peak_mb": mem,
            "triangles": int(len(mesh.triangles))}


EXPONENT_SNIPPET = """
import json, sys, time
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import render
from isobench.methods.view import View
n, size, repeats = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
ph = get_phantom("marschner-lobb")
vol = ph.volume((n, n, n))
view = View(30, 20, 0, size, size)
render(vol, ph.default_iso, View(30, 20, 0, 8, 8))
def hwm():
    return [int(line.split()[1]) for line in open("/proc/self/status")
            if line.startswith("VmHWM")][0] / 1024
setup = hwm()           # making the phantom (float64, then float32) and the warm-up
try:                    # the peak from here on: the frames, with the volume held
    open("/proc/self/clear_refs", "w").write("5")
except OSError:
    pass
t = []
for _ in range(repeats):
    t0 = time.perf_counter()
    r = render(vol, ph.default_iso, view)
    t.append(time.perf_counter() - t0)
print(json.dumps({"seconds": t, "resample_s": r.timings["resample_s"],
                  "pixels_hit": int(r.hits.mask.sum()), "rss_mb": hwm(),
                  "setup_rss_mb": setup, "bands": r.hits.stats.get("bands")}))
"""


def _timed_frame(n: int, size: int, repeats: int) -> dict:
    """One catmull-rom/tricubic frame of Marschner-Lobb n^3 at size^2 in a fresh process (its
    own peak RSS; kernels loaded by a warm-up frame): median, min and max of ``repeats``.
    ``rss_mb``: the peak resident memory of the frames (the volume held, ``/proc`` ``VmHWM``
    reset after the warm-up), ``setup_rss_mb``: the peak before, of making the phantom."""
    import json
    import subprocess

    import numpy as np
    p = subprocess.run([sys.executable, "-c", EXPONENT_SNIPPET, str(n), str(size),
                        str(repeats)], capture_output=True, text=True)
    if p.returncode != 0:
        return {"n": n, "size": size, "error": (p.stderr.strip().splitlines() or ["?"])[-1]}
    d = json.loads(p.stdout.strip().splitlines()[-1])
    t = np.asarray(d["seconds"])
    return {"n": n, "size": size, "median_ms": float(np.median(t)) * 1e3,
            "min_ms": float(t.min()) * 1e3, "max_ms": float(t.max()) * 1e3,
            "resample_ms": d["resample_s"] * 1e3, "rss_mb": d["rss_mb"],
            "setup_rss_mb": d["setup_rss_mb"], "bands": d["bands"],
            "pixels_hit": d["pixels_hit"]}


def fit_exponent(xs, ys) -> float:
    """The least-squares slope of log(y) against log(x): the exponent of y ~ x^p."""
    import numpy as np
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def exponent_tables(volumes, images, fixed_size, fixed_n, repeats, fit_from=128):
    """Frame time against the volume edge n (image fixed) and against the image side (volume
    fixed), with the fitted exponents: a frame should cost ~n^2 (the surface) and ~pixels.
    The volume fit uses n >= ``fit_from``."""
    by_n = [_timed_frame(n, fixed_size, repeats) for n in volumes]
    by_image = [_timed_frame(fixed_n, s, repeats) for s in images]
    ok_n = [r for r in by_n if "median_ms" in r and r["n"] >= fit_from]
    ok_i = [r for r in by_image if "median_ms" in r]
    fits = {"volume_exponent": fit_exponent([r["n"] for r in ok_n],
                                            [r["median_ms"] for r in ok_n])
            if len(ok_n) >= 2 else None,
            "volume_fit_range": [ok_n[0]["n"], ok_n[-1]["n"]] if ok_n else None,
            "pixel_exponent": fit_exponent([r["size"] ** 2 for r in ok_i],
                                           [r["median_ms"] for r in ok_i])
            if len(ok_i) >= 2 else None}
    return by_n, by_image, fits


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
    print("\n== cost against the volume and the image (catmull-rom/tricubic, fresh process each)")
    vols = [32, 48, 64] if args.quick else [n for n in (64, 96, 128, 192, 256, 384, 512)
                                             if n <= max(args.max_size, 512)]
    imgs = [64, 128] if args.quick else [256, 512, 1024, 2048]
    by_n, by_image, fits = exponent_tables(vols, imgs, 128 if args.quick else 512,
                                           32 if args.quick else 128, 3,
                                           fit_from=32 if args.quick else 128)
    out["exponents"] = {"by_volume": by_n, "by_image": by_image, "fits": fits}
    cols = [("n", "S edge", ""), ("size", "image", ""), ("median_ms", "median ms", ".1f"),
            ("min_ms", "min ms", ".1f"), ("max_ms", "max ms", ".1f"),
            ("resample_ms", "resample ms", ".1f"), ("rss_mb", "peak RSS MiB", ".0f"),
            ("error", "refused", "")]
    print_table(by_n + by_image, cols)
    print(f"fitted: frame time ~ n^{fits['volume_exponent']} over n in "
          f"{fits['volume_fit_range']}, ~ pixels^{fits['pixel_exponent']}")
    from isobench.bench.perf import floors
    print("\n== the floors of issue 14 (bench.perf.floors)")
    out["floors"] = (floors.measure(64, 256, 4, 3, 96, (32, 64, 96), (64, 128, 256), fit_from=32)
                     if args.quick else floors.measure(frames=frames))
    floors.print_floors(out["floors"])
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
