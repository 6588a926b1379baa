"""``isobench score`` and ``isobench animate``: a method against the reference, in numbers and
in pictures.

Both render the method (``--resample``/``--trace``) and the Embree reference
(:class:`metrics.reference.ReferenceMesh`, built once per run: the analytic field of a phantom,
the Catmull-Rom interpolant of S for a file) over a turntable camera path
(:mod:`bench.study.animation`: ``--frames`` views, ``--step`` degrees of ``--axis`` apart, from
``--rotate``) and score them with :func:`bench.study.scoring.score`.

``score --json`` prints one JSON object: ``params`` (the scene and method), ``metrics`` (exactly
:data:`bench.study.scoring.METRIC_KEYS`), ``details`` (further statistics) and ``timings``
(seconds; with ``--repeats N``, default 3, every frame is rendered N times, each stage is the
median over the N passes of the path's total, ``timings.spread`` holds per stage
``{median, min, max, samples}`` (one sample per pass) and ``details.repeat_mismatches`` counts
repeated renders that were not bit-identical to the first).
A metric that cannot be measured is ``null``: ``flicker`` with fewer than 2 frames,
``flicker_free`` with fewer than 3 (a single frame does not show the absence of flicker), a
statistic over an empty pixel set.

``animate -o DIR`` writes, for frame t = 000, 001, ...: ``method_t.png`` and
``reference_t.png`` (the shaded images, sRGB), ``error_t.png`` (L*_method - L*_ref on the common
hits in a diverging map, blue -ERROR_SCALE .. white 0 .. red +ERROR_SCALE L*; green: only the
method hits, magenta: only the reference hits; black: neither) and ``sobel_t.png`` (the Sobel
magnitude of the method's L*, the paper's Fig. 6c/d, black 0 .. white SOBEL_SCALE L*/pixel), the
animations ``method``, ``reference``, ``error`` and ``sobel`` as ``.gif`` and lossless ``.webp``,
and ``score.json`` (as ``score --json``). DIR must not exist or be empty; everything is written
into a temporary folder beside it that is renamed to DIR at the end, so a failure leaves no
partial output.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from isobench.bench.cli.render import (
    add_method_arguments,
    add_view_arguments,
    add_volume_arguments,
    finite_float,
    load,
    method_params,
    output_dir,
    positive_float,
)
from isobench.bench.imageio import atomic_dir, atomic_path, to_srgb8, write_png, write_srgb8_png
from isobench.bench.study.animation import AXES, check_frames
from isobench.bench.study.spread import DEFAULT_REPEATS
from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.render import check_iso
from isobench.methods.view import View, parse_size, parse_triplet
from isobench.metrics.reference import DEFAULT_REF_FACTOR

ERROR_SCALE = 5.0       # L* units at the ends of the error colour map
SOBEL_SCALE = 10.0      # L* per pixel shown as white in the Sobel maps
MAX_REF_FACTOR = 16
FRAME_MS = 80


def _args(p, frames: int, size: str) -> None:
    add_volume_arguments(p)
    p.add_argument("--iso", type=finite_float, default=None,
                   help="isovalue (default: the phantom's default isovalue; required for files)")
    add_method_arguments(p)
    add_view_arguments(p)
    p.add_argument("--size", default=size, help=f"image size W or WxH (default {size})")
    p.add_argument("--zoom", type=positive_float, default=1.0,
                   help="magnification of the view (default 1: S's bounding sphere fills it)")
    p.add_argument("--frames", type=int, default=frames,
                   help=f"frames of the turntable path (default {frames})")
    p.add_argument("--step", type=finite_float, default=1.0,
                   help="degrees between frames (default 1)")
    p.add_argument("--axis", choices=AXES, default="yaw",
                   help="the angle the path turns (default yaw: a turntable)")
    p.add_argument("--ref-factor", type=int, default=DEFAULT_REF_FACTOR,
                   help=f"reference mesh resolution relative to S (default {DEFAULT_REF_FACTOR})")


def _repeats(text: str) -> int:
    from isobench.bench.study.scenes import MAX_REPEATS
    try:
        v = int(text)
    except ValueError:
        v = 0
    if not 1 <= v <= MAX_REPEATS:
        raise argparse.ArgumentTypeError(f"expected an integer in 1..{MAX_REPEATS}, got "
                                         f"{text!r}")
    return v


def _score_args(p) -> None:
    _args(p, 1, "256")
    p.add_argument("--repeats", type=_repeats, default=DEFAULT_REPEATS,
                   help=f"render every frame this many times; timings are the median with "
                        f"min-max (default {DEFAULT_REPEATS})")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _animate_args(p) -> None:
    _args(p, 24, "256")
    p.add_argument("-o", "--output", required=True, help="output folder (new or empty)")


def _setup(args):
    """Validate the arguments (cheap checks first), load the volume and its field."""
    yaw, pitch, roll = parse_triplet(args.rotate)
    w, h = parse_size(args.size)
    view = View(yaw, pitch, roll, w, h, args.zoom)
    check_frames(args.frames)
    if not 1 <= args.ref_factor <= MAX_REF_FACTOR:
        raise InputError(f"--ref-factor: expected an integer in 1..{MAX_REF_FACTOR}, "
                         f"got {args.ref_factor}")
    registry.get_resampler(args.resample)
    registry.get_tracer(args.trace)
    vol = load(args)
    fld = None
    iso = args.iso
    if vol.meta.get("source") == "phantom":
        from isobench.bench.volumes.phantoms import get_phantom

        fld = get_phantom(vol.meta["phantom"]).field(vol.shape)
        if iso is None:
            iso = vol.meta["default_iso"]
    elif iso is None:
        raise InputError(f"--iso: required for the volume {args.volume} (only phantoms have a "
                         f"default isovalue)")
    iso = check_iso(vol, iso)
    return vol, fld, iso, view


def _run(args, keep_frames: bool):
    from isobench.bench.study.scoring import score

    vol, fld, iso, view = _setup(args)
    return score(vol, fld, iso, args.resample, args.trace, view, args.frames, args.step,
                 axis=args.axis, factor=args.factor, solver=args.solver,
                 precision=args.precision, skip=not args.no_skip, ref_factor=args.ref_factor,
                 keep_frames=keep_frames, repeats=getattr(args, "repeats", 1),
                 **method_params(args))


def _clean(x):
    """JSON-safe: NaN and infinities to None, numpy scalars to Python numbers."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def score_json(s) -> dict:
    """The ``score --json`` object of a :class:`bench.study.scoring.Score`."""
    return _clean({"params": s.params, "metrics": s.metrics, "details": s.details,
                   "timings": s.timings})


_LABELS = {
    "sobel_energy": ("Sobel artifact energy", "(L*/px)^2"),
    "flicker": ("temporal flicker", "L*"),
    "flicker_free": ("flicker, reference-free", "L*"),
    "depth_err_mean": ("depth error, mean", "voxels"),
    "depth_err_p95": ("depth error, p95", "voxels"),
    "normal_err_deg_mean": ("normal error, mean", "degrees"),
    "delta_e_mean": ("CIEDE2000, mean", ""),
    "delta_e_p95": ("CIEDE2000, p95", ""),
    "flip_mean": ("FLIP, mean", ""),
    "coverage_fp": ("false-positive rate", ""),
    "coverage_fn": ("false-negative rate", ""),
    "pinholes": ("interior pinholes", "pixels"),
}


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return "nan" if not math.isfinite(v) else f"{v:.6g}"


def print_score(s) -> None:
    p = s.params
    print(f"{p['volume']} {tuple(p['shape'])} iso {p['iso']:g}, {p['resample']}/{p['trace']}, "
          f"{p['size'][0]}x{p['size'][1]}, rotate {','.join(f'{a:g}' for a in p['rotate'])}, "
          f"{p['frames']} frame(s) of {p['step']:g} deg {p['axis']}; reference: "
          f"{p['reference']}, ref factor {p['ref_factor']}, {p['reference_triangles']} triangles")
    print(f"{'metric':<28} {'key':<20} {'value':>12}  unit")
    for key, value in s.metrics.items():
        label, unit = _LABELS[key]
        print(f"{label:<28} {key:<20} {_fmt(value):>12}  {unit}")
    t = s.timings
    spread = t.get("spread", {})

    def cell(k, v):
        sp = spread.get(k)
        return f"{k[:-2]} {v:.3f}" + (f" ({sp['min']:.3f}-{sp['max']:.3f})" if sp else "")
    print("seconds: " + ", ".join(cell(k, v) for k, v in t.items() if k.endswith("_s")))
    if "repeats" in t:
        print(f"(median over {t['repeats']} passes, min-max in brackets)")


def run_score(args) -> int:
    s = _run(args, keep_frames=False)
    if args.json:
        print(json.dumps(score_json(s), allow_nan=False))
    else:
        print_score(s)
    return 0


def error_image(frame) -> np.ndarray:
    """The 8-bit sRGB error image of a :class:`bench.study.scoring.Frame` (module docstring)."""
    from matplotlib import colormaps

    m, r = frame.hits.mask, frame.ref_hits.mask
    diff = np.clip((frame.L - frame.ref_L) / ERROR_SCALE, -1.0, 1.0)
    rgb = np.asarray(colormaps["RdBu_r"](0.5 + 0.5 * np.nan_to_num(diff)))[..., :3]
    rgb = np.where((m & r)[..., None], rgb, 0.0)
    rgb = np.where((m & ~r)[..., None], np.array([0.0, 0.8, 0.0]), rgb)
    rgb = np.where((~m & r)[..., None], np.array([0.8, 0.0, 0.8]), rgb)
    return np.round(rgb * 255.0).astype(np.uint8)


def sobel_image(frame) -> np.ndarray:
    """The 8-bit grey Sobel map of the method's L* (module docstring)."""
    return np.round(np.clip(frame.sobel / SOBEL_SCALE, 0.0, 1.0) * 255.0).astype(np.uint8)


def write_animation(path: Path, frames_8bit: list[np.ndarray]) -> Path:
    """Write 8-bit frames (grey or RGB) as an animated GIF or lossless WebP (by suffix),
    looping, FRAME_MS per frame (atomically)."""
    from PIL import Image

    images = [Image.fromarray(np.ascontiguousarray(f)).convert("RGB") for f in frames_8bit]
    with atomic_path(path) as tmp:
        if path.suffix == ".gif":
            images = [im.quantize(256, dither=Image.Dither.NONE) for im in images]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=FRAME_MS, loop=0)
        else:
            images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:],
                           duration=FRAME_MS, loop=0, lossless=True)
    return path


def run_animate(args) -> int:
    out = output_dir(args.output)
    s = _run(args, keep_frames=True)
    with atomic_dir(out) as tmp:
        seqs = {"method": [], "reference": [], "error": [], "sobel": []}
        for t, f in enumerate(s.frames):
            seqs["method"].append(to_srgb8(f.rgb))
            seqs["reference"].append(to_srgb8(f.ref_rgb))
            seqs["error"].append(error_image(f))
            seqs["sobel"].append(sobel_image(f))
            write_png(tmp / f"method_{t:03d}.png", f.rgb)
            write_png(tmp / f"reference_{t:03d}.png", f.ref_rgb)
            write_srgb8_png(tmp / f"error_{t:03d}.png", seqs["error"][-1])
            write_srgb8_png(tmp / f"sobel_{t:03d}.png", seqs["sobel"][-1])
        for name, seq in seqs.items():
            write_animation(tmp / f"{name}.gif", seq)
            write_animation(tmp / f"{name}.webp", seq)
        with atomic_path(tmp / "score.json") as j:
            j.write_text(json.dumps(score_json(s), allow_nan=False, indent=1) + "\n")
    print_score(s)
    print(f"wrote {len(s.frames)} frames x 4 PNGs, 4 GIFs, 4 WebPs and score.json to {out}")
    return 0


COMMANDS = [
    ("score", "score a method against the Embree reference (every metric; --json for one "
     "JSON object)", _score_args, run_score),
    ("animate", "render a turntable animation of a method, its error against the reference "
     "and its Sobel map (PNG frames, GIF and WebP)", _animate_args, run_animate),
]
