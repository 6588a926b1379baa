"""The core speed benchmark (issue: core): resampler throughput and frame times.

Run ``python -m isobench.bench.perf.speed [-o isobench-bench/speed.json] [--quick]``. It prints
tables and writes JSON; it asserts nothing (timings are data, not tests).

* resampling throughput, output Mvox/s, of every registered resampler and, side by side in the
  same run, VTK's ``vtkImageReslice`` (cubic = the same Catmull-Rom scheme, and linear) and
  scipy's ``affine_transform`` (order 1), on Marschner-Lobb 64^3 and headsq, factor 2;
* ms per frame of every resampler x tracer combination at 512x512 (each stage, and total);
* the JIT cost: a first run in a fresh process with empty kernel caches, then a second run
  that loads the cached kernels.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from isobench.bench.perf.peers import scipy_affine, vtk_available, vtk_reslicer
from isobench.bench.perf.timing import best_of, environment, print_table, write_json
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods import registry
from isobench.methods.render import render, resample
from isobench.methods.view import View

VIEW = (30.0, 20.0, 0.0)


def scenes(quick: bool):
    ml = get_phantom("marschner-lobb")
    out = [("marschner-lobb 64^3", ml.volume((64, 64, 64)), ml.default_iso)]
    try:
        from isobench.bench.volumes.sources import load_volume
        out.append(("headsq", load_volume("headsq"), 1150.0))
    except Exception as exc:  # noqa: BLE001 - headsq is optional (needs ../shared/data)
        print(f"headsq skipped: {exc}")
    return out[:1] if quick else out


def bench_resample(vol, factor, repeat):
    rows = []
    ref = resample(vol, View(*VIEW), "trilinear", factor)
    nvox = ref.values.size
    for name in registry.RESAMPLERS:
        s = best_of(lambda n=name: resample(vol, View(*VIEW), n, factor), repeat)
        rows.append({"method": name, "seconds": s, "mvox_s": nvox / s / 1e6})
    peers = [("scipy affine_transform order 1",
              lambda: scipy_affine(vol.values, ref.t_to_s, ref.values.shape, ref.background, 1))]
    if vtk_available():
        for mode in ("cubic", "linear"):
            # one filter re-executed, as isobench reuses its T (steady state for both)
            peers.append((f"vtkImageReslice {mode}", vtk_reslicer(
                vol.values, ref.t_to_s, ref.values.shape, ref.background, mode)))
    for name, fn in peers:
        s = best_of(fn, repeat)
        rows.append({"method": name, "seconds": s, "mvox_s": nvox / s / 1e6})
    return ref.values.shape, rows


def bench_frames(vol, iso, size, factor, repeat):
    rows = []
    for rs in registry.RESAMPLERS:
        for tr in registry.TRACERS:
            view = View(*VIEW, size, size)
            render(vol, iso, view, rs, tr, factor)
            best = None
            for _ in range(repeat):
                r = render(vol, iso, view, rs, tr, factor)
                if best is None or r.timings["total_s"] < best.timings["total_s"]:
                    best = r
            row = {"resample": rs, "trace": tr}
            row.update({k: v * 1e3 for k, v in best.timings.items()})
            row["trace_only_ms"] = (best.timings["bounds_s"] + best.timings["trace_s"]) * 1e3
            rows.append(row)
    return rows


JIT_SNIPPET = """
import time; t0 = time.perf_counter()
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import render
from isobench.methods.view import View
ph = get_phantom('marschner-lobb'); vol = ph.volume((64, 64, 64))
for rs, tr in [('catmull-rom', 'tricubic'), ('trilinear', 'trilinear')]:
    render(vol, ph.default_iso, View(30, 20, 0, 64, 64), rs, tr)
print(time.perf_counter() - t0)
"""


def bench_jit():
    """Seconds of a first run with empty caches, and of a second run with warm caches."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
                   ISOBENCH_KERNEL_CACHE=cache)
        runs = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", JIT_SNIPPET], check=True, env=env,
                           capture_output=True, text=True)
            runs.append(time.perf_counter() - t0)
    return {"first_run_s": runs[0], "cached_run_s": runs[1]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="isobench-bench/speed.json")
    p.add_argument("--quick", action="store_true", help="one scene, fewer repeats")
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--factor", type=float, default=2.0)
    args = p.parse_args(argv)
    repeat = 2 if args.quick else 5
    result = {"environment": environment(), "view": VIEW, "factor": args.factor,
              "size": args.size, "scenes": []}
    for label, vol, iso in scenes(args.quick):
        tshape, rrows = bench_resample(vol, args.factor, repeat)
        print(f"\n== {label} {vol.shape} -> T {tshape}: resampling, output Mvox/s")
        print_table(rrows, [("method", "method", ""), ("mvox_s", "Mvox/s", ".1f"),
                            ("seconds", "seconds", ".4f")])
        frows = bench_frames(vol, iso, args.size, args.factor, max(2, repeat - 2))
        print(f"\n== {label}: ms per frame at {args.size}x{args.size} (best of runs)")
        print_table(frows, [("resample", "resample", ""), ("trace", "trace", ""),
                            ("resample_s", "resample", ".1f"), ("bounds_s", "bounds", ".1f"),
                            ("trace_s", "trace", ".1f"), ("shade_s", "shade", ".1f"),
                            ("total_s", "total", ".1f"), ("trace_only_ms", "bounds+trace", ".1f")])
        result["scenes"].append({"scene": label, "shape": vol.shape, "t_shape": tshape,
                                 "resampling": rrows, "frames_ms": frows})
    jit = bench_jit()
    print(f"\n== JIT: first run {jit['first_run_s']:.1f} s (empty caches), "
          f"cached run {jit['cached_run_s']:.1f} s")
    result["jit"] = jit
    print(f"\nwrote {write_json(args.output, result)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
