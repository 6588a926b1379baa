"""The floors of issue 14 (cost that follows what the rays see), measured in one run.

Run ``python -m isobench.bench.perf.floors [-o isobench-bench/floors.json] [--quick]``; the
performance suite (:mod:`bench.perf.suite`) runs it too. It prints a table and writes JSON;
nothing is asserted (timings are data). Every timing is ``repeats`` (>= 3) runs with their
spread (:func:`bench.study.spread.spread`: median, min, max) and the load average of the machine
before and after (``os.getloadavg``). Marschner-Lobb, iso 0.5, view (30, 20, 0):

* *first frame*, n^3 at size^2 (default 256^3, 1024^2), the runs of the methods and the
  mesh pipeline interleaved round by round (a drifting load falls on every side alike),
  each after the process's threads are idle again (:func:`bench.perf.timing.settle`:
  Embree's spin after a trace would fall on the next run), in a process whose kernels are
  loaded (one untimed frame of the same view and size first: a small warm-up frame leaves
  some of lazy T's paths, its bands and growing passes, to load on the first large frame,
  0.63 s against 0.50 s after it, catmull-rom) but with nothing kept from an earlier frame
  (:func:`methods.workspace.release` and :func:`methods.per_volume.forget` before each
  run): catmull-rom/tricubic and trilinear/trilinear against the plain mesh pipeline
  (:func:`bench.study.mesh_peers.skimage_mesh`: marching cubes with its own normals, Embree
  build, one trace; also run once untimed first, its first run being slower too, 1.78 s
  against 1.5 s). Floors: <= 1/3 and <= 1/5 of the mesh's time;
* *per frame of a 24-frame animation* (each run after :func:`settle` too; 0.5 degree yaw
  steps; the frame buffers and the plan's
  S intervals are kept from frame to frame): each method's mean frame against the mesh built
  once and re-traced (build / frames + the mean re-trace). Floor: within 2x;
* *peak RSS* of a 512^3 frame at 1024^2 in a fresh process (``VmHWM``,
  :func:`bench.perf.suite._timed_frame`). Floor: < 4 GiB;
* *exponents*: frame time against the volume edge n in {64, ..., 512} at 1024^2 (fitted on
  128-512) and against the image side 256..2048 at 256^3, each frame in a fresh process (its
  peak counted from the first frame on, not the phantom's making), fitted by least squares on
  log-log (:func:`bench.perf.suite.exponent_tables`). Floor: n-exponent <= 2.3 (the
  surface grows as n^2; T as n^3); the pixel exponent is reported (ideal 1).

A timing floor's verdict is the medians'. It holds beyond the noise only where every pair
of runs, one of each side, gives it too (:func:`verdicts`, ``beyond_spread``); where the
spreads straddle the floor, the table and the report say "within the spread" after it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from isobench.bench.perf.suite import exponent_tables, ml_volume
from isobench.bench.perf.timing import (
    environment,
    interleaved,
    print_table,
    settle,
    write_json,
)
from isobench.bench.study.spread import spread
from isobench.methods import per_volume, workspace
from isobench.methods.render import render
from isobench.methods.view import View

VIEW = (30.0, 20.0, 0.0)
METHODS = (("catmull-rom", "tricubic"), ("trilinear", "trilinear"))
#: (method, the mesh pipeline's time over the method's at most) for the first frame
FIRST_FRAME_FLOORS = {"catmull-rom/tricubic": 3.0, "trilinear/trilinear": 5.0}
ANIMATION_FLOOR = 2.0
RSS_FLOOR_MB = 4096.0
VOLUME_EXPONENT_FLOOR = 2.3


def load() -> float:
    """The 1-minute load average (NaN where the system does not say)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _timed(fn, repeats: int) -> tuple[dict, list]:
    """The :func:`spread` of ``repeats`` timed calls of ``fn`` (seconds, each after
    :func:`settle`), and the results."""
    seconds, results = [], []
    for _ in range(repeats):
        settle()
        t0 = time.perf_counter()
        results.append(fn())
        seconds.append(time.perf_counter() - t0)
    return spread(seconds), results


def _interleaved(runs: dict, repeats: int) -> dict:
    """Per name of ``runs`` (name -> a function to time) the :func:`spread` of ``repeats``
    calls (:func:`bench.perf.timing.interleaved`, each after :func:`settle`), the last call's
    result and the load average before and after all of them."""
    before = load()
    samples, last = interleaved(runs, repeats, before_each=settle, keep=True)
    after = load()
    return {name: (spread(samples[name]), last[name], [before, after]) for name in runs}


def first_frames(vol, iso, view, repeats: int) -> list[dict]:
    """The first-frame rows: each method (kernels loaded by an untimed frame, buffers and
    per-volume data released before each run) and the plain mesh pipeline (build + one trace,
    after an untimed run of it), their runs interleaved (:func:`_interleaved`)."""
    from isobench.bench.study.mesh_peers import skimage_mesh

    def frame(rs, tr):
        def run():
            workspace.release()
            per_volume.forget()
            out = render(vol, iso, view, rs, tr)
            # numbers only: the render (its plan holds the S side's grids) is dropped, so
            # that nothing of it is kept while the next run is timed
            return out.timings["resample_s"], dict(out.hits.stats), out.resampled.plan.vertices
        return run

    def mesh_frame():
        mesh = skimage_mesh(vol, iso)
        mesh.trace(view)
        return mesh.build_s, int(len(mesh.triangles))      # numbers only, as above

    runs = {f"{rs}/{tr}": frame(rs, tr) for rs, tr in METHODS}
    runs["mesh: skimage + embree"] = mesh_frame
    for fn in runs.values():
        fn()                                # kernels loaded, every path of the frame
    timed = _interleaved(runs, repeats)
    rows = []
    for rs, tr in METHODS:
        s, (resample_s, stats, plan_vertices), loads = timed[f"{rs}/{tr}"]
        rows.append({"method": f"{rs}/{tr}", "seconds": s, "load": loads,
                     "resample_s": resample_s,
                     "vertices_resampled": stats.get("vertices_resampled"),
                     "plan_vertices": plan_vertices,
                     "lazy_passes": stats.get("lazy_passes")})
    s, (build_s, triangles), loads = timed["mesh: skimage + embree"]
    rows.append({"method": "mesh: skimage + embree", "seconds": s, "load": loads,
                 "build_s": build_s, "triangles": triangles})
    workspace.release()
    return rows


def animation(vol, iso, view, frames: int, repeats: int) -> list[dict]:
    """Seconds per frame of a ``frames``-frame animation, per method and for the mesh built
    once and re-traced (build amortised over the frames + the mean re-trace)."""
    from isobench.bench.study.mesh_peers import skimage_mesh
    views = [view.rotated(d_yaw=0.5 * f) for f in range(frames)]
    rows = []
    for rs, tr in METHODS:
        def run(rs=rs, tr=tr):
            for v in views:
                render(vol, iso, v, rs, tr)
        before = load()
        s, _ = _timed(run, repeats)
        rows.append({"method": f"{rs}/{tr}", "seconds": _scaled(s, 1.0 / frames),
                     "load": [before, load()]})

    def mesh_run():
        mesh = skimage_mesh(vol, iso)
        mesh.trace(views[0])                     # the build commits the scene on first use
        build = time.perf_counter()
        for v in views:
            mesh.trace(v)
        retrace = (time.perf_counter() - build) / frames
        return mesh.build_s / frames + retrace
    before = load()
    _, per = _timed(mesh_run, repeats)
    rows.append({"method": "mesh: skimage + embree", "seconds": spread(per),
                 "load": [before, load()]})
    return rows


def _scaled(s: dict, factor: float) -> dict:
    return spread([x * factor for x in s["samples"]])


def _ratio_range(num: dict, den: dict) -> list[float]:
    """The least and greatest ratio of a sample of ``num`` to one of ``den`` (spreads)."""
    return [num["min"] / den["max"], num["max"] / den["min"]]


def _beyond(met: bool, ratio_range: list[float], at_least: bool, target: float) -> bool:
    # whether every ratio of samples gives the verdict the medians give
    lo, hi = ratio_range
    if at_least:
        return lo >= target if met else hi < target
    return hi <= target if met else lo > target


def verdicts(first: list[dict], anim: list[dict], rss: dict | None, fits: dict,
             big: str = "512^3 at 1024^2") -> list[dict]:
    """The floors against the measurements: per floor the measured value (medians; the
    spread is in the rows), the target and ``met`` (True, False, or None: not measured).
    A timing floor also carries ``range``, the least and greatest ratio of one run's time to
    another's over the two spreads, and ``beyond_spread``: whether the verdict holds over all
    of that range (False: the spreads straddle the floor, so the medians' verdict is not
    claimed beyond the noise)."""
    out = []
    by = {r["method"]: r for r in first}
    mesh = by.get("mesh: skimage + embree")
    for method, times in FIRST_FRAME_FLOORS.items():
        r = by.get(method)
        ratio = (mesh["seconds"]["median"] / r["seconds"]["median"]) if r and mesh else None
        span = _ratio_range(mesh["seconds"], r["seconds"]) if ratio is not None else None
        out.append({"floor": f"{method} first frame <= 1/{times:g} of the mesh pipeline",
                    "value": ratio, "unit": "mesh time / method time", "target": times,
                    "met": None if ratio is None else ratio >= times, "range": span,
                    "beyond_spread": None if ratio is None
                    else _beyond(ratio >= times, span, True, times)})
    aby = {r["method"]: r for r in anim}
    amesh = aby.get("mesh: skimage + embree")
    for method in FIRST_FRAME_FLOORS:
        r = aby.get(method)
        ratio = (r["seconds"]["median"] / amesh["seconds"]["median"]) if r and amesh else None
        span = _ratio_range(r["seconds"], amesh["seconds"]) if ratio is not None else None
        out.append({"floor": f"{method} per animation frame within {ANIMATION_FLOOR:g}x of "
                             f"the mesh's", "value": ratio, "unit": "method / mesh",
                    "target": ANIMATION_FLOOR,
                    "met": None if ratio is None else ratio <= ANIMATION_FLOOR, "range": span,
                    "beyond_spread": None if ratio is None
                    else _beyond(ratio <= ANIMATION_FLOOR, span, False, ANIMATION_FLOOR)})
    mb = None if rss is None else rss.get("rss_mb")
    out.append({"floor": f"{big} peak RSS < {RSS_FLOOR_MB:g} MiB", "value": mb,
                "unit": "MiB", "target": RSS_FLOOR_MB,
                "met": None if mb is None else mb < RSS_FLOOR_MB,
                "note": None if rss is None else rss.get("error")})
    p = fits.get("volume_exponent")
    out.append({"floor": f"frame time exponent in the volume edge n <= "
                         f"{VOLUME_EXPONENT_FLOOR:g} ({fits.get('volume_fit_range')})",
                "value": p, "unit": "exponent", "target": VOLUME_EXPONENT_FLOOR,
                "met": None if p is None else p <= VOLUME_EXPONENT_FLOOR})
    q = fits.get("pixel_exponent")
    out.append({"floor": "frame time exponent in the pixels (reported; ideal 1)", "value": q,
                "unit": "exponent", "target": None, "met": None})
    return out


def measure(n=256, size=1024, frames=24, repeats=3, big_n=512,
            volumes=(64, 128, 256, 384, 512), images=(256, 512, 1024, 2048),
            exponents=None, fit_from=128) -> dict:
    """Everything of the module docstring; ``exponents`` (``exponent_tables``' result) is
    reused where the caller measured it already (the suite)."""
    vol, iso = ml_volume(n)
    view = View(*VIEW, size, size)
    result = {"environment": environment(), "view": VIEW, "S": n, "size": size,
              "frames": frames, "repeats": repeats}
    result["first_frame"] = first_frames(vol, iso, view, repeats)
    result["animation"] = animation(vol, iso, view, frames, repeats)
    if exponents is None:
        exponents = exponent_tables(volumes, images, size, n, repeats, fit_from=fit_from)
    by_n, by_image, fits = exponents
    result["exponents"] = {"by_volume": by_n, "by_image": by_image, "fits": fits}
    rss = next((r for r in by_n if r["n"] == big_n and r.get("size") == size), None)
    result["rss"] = rss
    result["floors"] = verdicts(result["first_frame"], result["animation"], rss, fits,
                                f"{big_n}^3 at {size}^2")
    return result


def _spread_text(s: dict) -> str:
    return f"{s['median']:.2f} ({s['min']:.2f}-{s['max']:.2f})"


def print_floors(result: dict) -> None:
    """Print the timing rows and the floors."""
    rows = [{"what": f"first frame {r['method']}", "s": _spread_text(r["seconds"]),
             "load": "{:.1f}-{:.1f}".format(*r["load"])} for r in result["first_frame"]]
    rows += [{"what": f"per frame of {result['frames']}: {r['method']}",
              "s": _spread_text(r["seconds"]), "load": "{:.1f}-{:.1f}".format(*r["load"])}
             for r in result["animation"]]
    print(f"== ML {result['S']}^3 at {result['size']}^2: seconds, median (min-max) of "
          f"{result['repeats']}")
    print_table(rows, [("what", "what", ""), ("s", "seconds", ""), ("load", "load 1 min", "")])
    ex = result["exponents"]
    print("\n== frame time (catmull-rom/tricubic, fresh process each)")
    print_table(ex["by_volume"] + ex["by_image"],
                [("n", "S edge", ""), ("size", "image", ""), ("median_ms", "median ms", ".0f"),
                 ("min_ms", "min ms", ".0f"), ("max_ms", "max ms", ".0f"),
                 ("rss_mb", "peak RSS MiB", ".0f"), ("setup_rss_mb", "setup peak MiB", ".0f"),
                 ("bands", "bands", ""), ("error", "refused", "")])
    print("\n== floors (issue 14)")
    print_table([dict(f, status=status_text(f),
                      spread="" if not f.get("range") else "{:.3g}-{:.3g}".format(*f["range"]))
                 for f in result["floors"]],
                [("floor", "floor", ""), ("value", "measured", ".3g"),
                 ("spread", "over the spread", ""), ("target", "target", ""),
                 ("status", "status", ""), ("note", "note", "")])


def status_text(floor: dict) -> str:
    """A floor's verdict in words: met, NOT MET or - (not measured), and for a timing floor
    whose spreads straddle its target, "within the spread" after it."""
    text = {True: "met", False: "NOT MET", None: "-"}[floor["met"]]
    if floor["met"] is not None and floor.get("beyond_spread") is False:
        text += ", within the spread"
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="isobench-bench/floors.json")
    p.add_argument("--quick", action="store_true",
                   help="a smoke run: 64^3 at 256^2, 4 frames, small sweeps")
    p.add_argument("--frames", type=int, default=None)
    p.add_argument("--repeats", type=int, default=3, help="at least 3")
    p.add_argument("--n", type=int, default=256, help="S edge of the frame rows")
    p.add_argument("--size", type=int, default=1024, help="image side of the frame rows")
    p.add_argument("--volumes", type=int, nargs="+", default=[64, 128, 256, 384, 512],
                   help="S edges of the volume sweep (the largest: the RSS floor)")
    p.add_argument("--fit-from", type=int, default=128,
                   help="the smallest S edge of the exponent's fit (the floor's: 128)")
    p.add_argument("--images", type=int, nargs="+", default=[256, 512, 1024, 2048])
    args = p.parse_args(argv)
    repeats = max(3, args.repeats)
    if args.quick:
        result = measure(64, 256, args.frames or 4, repeats, 96, (32, 64, 96), (64, 128, 256),
                         fit_from=32)
    else:
        result = measure(args.n, args.size, args.frames or 24, repeats, max(args.volumes),
                         tuple(args.volumes), tuple(args.images), fit_from=args.fit_from)
    print_floors(result)
    print(f"\nwrote {write_json(args.output, result)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
