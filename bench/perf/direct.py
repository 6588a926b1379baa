"""The rotation step measured: the direct path against the rotated one (issue 13, item 1).

Run ``python -m isobench.bench.perf.direct [-o isobench-bench/direct.json] [--quick]``. It prints
a table and writes JSON; it asserts nothing (timings are data, not tests).

Per scene (Marschner-Lobb at 64^3 and the skull phantom, each with its own camera and its
analytic field as the reference; 256^2, a 3-frame turntable of 1 degree), for both interpolants:
the direct path (``direct/tricubic``, ``direct/trilinear``: rays through S) and the rotated path
(``catmull-rom/tricubic``, ``trilinear/trilinear``) at T factors 1, 2 and 3, each scored with
:func:`bench.study.scoring.score` against one reference mesh per scene: time per frame (the
median pass over the frames, per frame, with the fastest and slowest pass), its stages, Sobel
artifact energy, depth and normal error, flicker. ``gain``: the direct path's time over the
rotated path's; ``cost``: the rotated path's Sobel energy (depth error) minus the direct path's.
"""

from __future__ import annotations

import argparse

from isobench.bench.perf.timing import environment, print_table, write_json
from isobench.bench.study.scoring import build_reference, score
from isobench.bench.volumes.phantoms import get_phantom
from isobench.methods.render import render
from isobench.methods.view import View

PAIRS = (("tricubic", "catmull-rom"), ("trilinear", "trilinear"))
SCENES = (("marschner-lobb", (64, 64, 64)), ("skull", None))
METRICS = ("sobel_energy", "depth_err_mean", "normal_err_deg_mean", "flicker")


def measure(name, shape, size, factors, frames, repeats) -> list[dict]:
    ph = get_phantom(name)
    vol = ph.volume(shape)
    fld = ph.field(shape)
    view = View(*ph.default_rotate, size, size, ph.default_zoom
                if hasattr(ph, "default_zoom") else 1.0)
    ref = build_reference(vol, fld, ph.default_iso)
    rows = []
    for trace, rotated in PAIRS:
        runs = [("direct", None)] + [(rotated, f) for f in factors]
        base = None
        for resample, factor in runs:
            # kernels loaded (or compiled) and buffers touched before anything is timed
            render(vol, ph.default_iso, View(*ph.default_rotate, 16, 16), resample, trace,
                   factor or 2.0)
            s = score(vol, fld, ph.default_iso, resample, trace, view, frames=frames,
                      factor=factor or 2.0, reference=ref, keep_frames=False, repeats=repeats)
            t = s.timings                       # per stage: the median pass's path total
            row = {"scene": f"{name} {'x'.join(map(str, vol.shape))}", "method":
                   f"{resample}/{trace}", "factor": "-" if factor is None else factor,
                   "ms": 1000 * t["render_s"] / frames,
                   **{f"{k}_ms": 1000 * t[k] / frames for k in ("resample_s", "bounds_s",
                                                                 "trace_s")},
                   **{k: s.metrics[k] for k in METRICS}}
            spread = t["spread"]["render_s"]
            row["ms_min"] = 1000 * spread["min"] / frames
            row["ms_max"] = 1000 * spread["max"] / frames
            base = base or row
            row["gain"] = base["ms"] / row["ms"]
            row["sobel_cost"] = row["sobel_energy"] - base["sobel_energy"]
            row["depth_cost"] = row["depth_err_mean"] - base["depth_err_mean"]
            rows.append(row)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="isobench-bench/direct.json")
    p.add_argument("--quick", action="store_true", help="64^2, factor 2, 1 frame, 1 repeat")
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    size, factors, frames, repeats = ((64, (2.0,), 1, 1) if args.quick else
                                      (args.size, (1.0, 2.0, 3.0), 3, args.repeats))
    rows = [r for name, shape in SCENES
            for r in measure(name, shape, size, factors, frames, repeats)]
    print_table(rows, [("scene", "scene", ""), ("method", "method", ""), ("factor", "F", "g"),
                       ("ms", "ms/frame", ".1f"), ("ms_min", "min", ".1f"),
                       ("ms_max", "max", ".1f"), ("resample_s_ms", "resample", ".1f"),
                       ("bounds_s_ms", "bounds", ".1f"), ("trace_s_ms", "trace", ".1f"),
                       ("gain", "gain", ".2f"), ("sobel_energy", "Sobel", ".4f"),
                       ("sobel_cost", "cost", "+.4f"), ("depth_err_mean", "depth", ".4f"),
                       ("depth_cost", "cost", "+.4f"), ("normal_err_deg_mean", "normal", ".3f"),
                       ("flicker", "flicker", ".4f")])
    path = write_json(args.output, {"environment": environment(), "size": size,
                                    "frames": frames, "repeats": repeats, "rows": rows})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
