"""``isobench score`` and ``isobench animate``: a method against the reference, in numbers and
in pictures.

Both render the method (``--resample``/``--trace``) and the Embree reference
(:class:`metrics.reference.ReferenceMesh`, built once per run) over a turntable camera path
(:mod:`bench.study.animation`: ``--frames`` views, ``--step`` degrees of ``--axis`` apart, from
``--rotate``) and score them with :func:`bench.study.scoring.score`.

*The reference* (``--reference``, :mod:`metrics.reference`): a phantom's analytic field; for
data (a known volume or a file) *truth by decimation* by default: the method sees every
``--decimate`` D-th sample of the VOLUME (D = 2; after ``--prefilter gaussian:SIGMA`` if given)
and the reference is built from the VOLUME at full resolution; with ``--decimate 1`` the
neutral quintic B-spline of the volume; ``--reference catmull-rom`` (the catmull-rom and
tricubic methods' own interpolant) only when asked for. The camera defaults to the volume's own
(``isobench phantoms``; 30, 20, 0 for a file), the isovalue to a phantom's or known volume's.

*The reference cache*: the mesh is kept under ``--cache-dir`` (default ``score/`` in the
user's cache, :func:`methods.defaults.user_cache_dir`) with the key ``run`` uses
(:func:`bench.study.cache.reference_key`), so a second ``score`` of the same volume, isovalue
and reference reads it instead of building it; both say which on stderr (a build with its
expected time, :func:`bench.cli.reference.reference_estimate`), and a heartbeat line names a
stage that runs long (:mod:`bench.study.progress`; ``-q``: none). ``--invert`` negates the
volume, the isovalue and a phantom's analytic field (:class:`bench.volumes.phantoms.NegatedField`).

``score --json`` prints one JSON object: ``params`` (the scene and method), ``reference``
(``kind``, ``built_from`` in words and ``shape``: the shape of the data the reference was built
from), ``metrics`` (exactly :data:`bench.study.scoring.METRIC_KEYS`), ``details`` (further
statistics) and ``timings`` (seconds; with ``--repeats N``, default 3, every frame is rendered
N times, each stage is the median over the N passes of the path's total, ``timings.spread``
holds per stage ``{median, min, max, samples}`` (one sample per pass) and
``details.repeat_mismatches`` counts repeated renders that were not bit-identical to the
first). A metric that cannot be measured is ``null``:
``flicker`` and ``flicker_free`` with fewer than 2 frames (a single frame does not show the
absence of flicker), a statistic over an empty pixel set. The ``resample_*`` keys are the
resampling error (:mod:`metrics.resampling_error`), vs S's own interpolant of the resampler and
vs the reference's field; ``details`` adds their counts, maxima at the hits and
``resample_hit_residual_max``.

``animate -o DIR`` writes, for frame t = 000, 001, ...: ``method_t.png`` and ``reference_t.png``
(the shaded images, sRGB), ``error_t.png`` (L*_method - L*_ref on the common hits through the
study's ``l_error`` scale, -5 .. +5 L*; green: only the method hits, magenta: only the reference
hits; grey: neither) and ``sobel_t.png`` (the Sobel magnitude of the method's L*, the paper's Fig.
6c/d, black 0 .. white 10 L*/pixel), drawn by the study's picture pipeline
(:mod:`bench.study.pictures`: the report's scales and writers); the animations ``method``,
``reference``, ``error`` and ``sobel`` as ``.gif`` and lossless ``.webp``, and ``score.json`` (as
``score --json``). DIR must not exist or be empty; everything is written into a temporary folder
beside it that is renamed to DIR at the end, so a failure leaves no partial output.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from isobench.bench.cli.reference import cached_reference, warm_up
from isobench.bench.cli.render import (
    add_image_arguments,
    add_method_arguments,
    add_path_arguments,
    add_view_arguments,
    add_volume_arguments,
    finite_float,
    load,
    method_params,
    output_dir,
    view_defaults,
    volume_iso,
)
from isobench.bench.study.animation import check_frames
from isobench.bench.study.spread import DEFAULT_REPEATS
from isobench.methods import registry
from isobench.methods.defaults import GRADIENTS
from isobench.methods.errors import InputError
from isobench.metrics import DEFAULT_REF_FACTOR, REFERENCE_KINDS

if TYPE_CHECKING:                     # numpy is imported where used: the CLI starts without it
    import numpy as np

MAX_REF_FACTOR = 16
FRAME_MS = 80


def _args(p, frames: int) -> None:
    add_volume_arguments(p)
    p.add_argument("--iso", type=finite_float, default=None,
                   help="isovalue (default: the phantom's default isovalue; required for files)")
    add_method_arguments(p)
    add_view_arguments(p)
    add_image_arguments(p)
    add_path_arguments(p, frames)
    p.add_argument("--ref-factor", type=int, default=None,
                   help=f"reference mesh resolution relative to S (default {DEFAULT_REF_FACTOR}; "
                        f"--decimate D for decimated truth: the full-resolution samples)")
    add_truth_arguments(p)
    p.add_argument("--gradient", choices=GRADIENTS, default=GRADIENTS[0],
                   help="shading normals: the tracer's interpolant (default) or central "
                        "differences of T")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="reuse (or fill) the reference cache here: run's DIR/.cache shares "
                        "its references (default: 'score' in the user's cache, "
                        "~/.cache/isobench)")
    p.add_argument("--no-cache", action="store_true",
                   help="build the reference anew and do not keep it")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress lines on stderr")


def add_truth_arguments(p) -> None:
    """``--decimate`` and ``--prefilter`` (score, animate, run) and ``--reference`` (score,
    animate)."""
    p.add_argument("--decimate", type=int, default=None, metavar="D",
                   help="truth by decimation: the methods see every D-th sample of the volume, "
                        "the reference is built from it at full resolution (default 2 for data, "
                        "1 = off; phantoms keep their analytic field)")
    p.add_argument("--prefilter", default="none", metavar="gaussian:SIGMA",
                   help="antialiasing Gaussian (sigma in full-resolution voxels) applied before "
                        "decimating (default none)")
    p.add_argument("--reference", choices=REFERENCE_KINDS, default=None,
                   help="what the reference is built from (default: analytic for phantoms, "
                        "decimated for data, neutral with --decimate 1; catmull-rom is the "
                        "catmull-rom and tricubic methods' own interpolant)")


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


def add_external_arguments(p, many: bool = False) -> None:
    """``--external "CMD ARGS..."`` and ``--external-name NAME`` (score: one; run: any number,
    paired in order): a program judged like the methods (:mod:`bench.study.external`)."""
    kw = {"action": "append"} if many else {}
    p.add_argument("--external", metavar='"CMD ARGS..."', default=None, **kw,
                   help="judge an external renderer: its argument template (no shell) with "
                        "{volume} {volume_npy} {iso} {cameras} {out}; it writes "
                        "{out}/frame_0000.exr ... with a Z channel (README: 'Judge your own "
                        "renderer')")
    p.add_argument("--external-name", metavar="NAME", default=None, **kw,
                   help="its name in the results, as external:NAME (default: the program's "
                        "file name)")


def external_program(args):
    """The ``--external`` program of ``score`` (checked), or None."""
    if args.external is None:
        if args.external_name is not None:
            raise InputError("--external-name: goes with --external")
        return None
    from isobench.bench.study.external import parse_external
    return parse_external(args.external, args.external_name)


def _score_args(p) -> None:
    _args(p, 1)
    add_external_arguments(p)
    p.add_argument("--repeats", type=_repeats, default=DEFAULT_REPEATS,
                   help=f"render every frame this many times; timings are the median with "
                        f"min-max (default {DEFAULT_REPEATS})")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _animate_args(p) -> None:
    _args(p, 24)
    p.add_argument("-o", "--output", required=True, help="output folder (new or empty)")


def truth(args, vol):
    """``(S, full, kind, decimate)``: what the method sees and what the reference is built
    from (module docstring); ``full`` is the trimmed full-resolution volume or None."""
    from isobench.bench.study.scenes import DEFAULT_DECIMATE
    from isobench.bench.volumes.sources import decimate_volume, parse_prefilter
    phantom = vol.meta.get("source") == "phantom"
    d = args.decimate if args.decimate is not None else (1 if phantom else DEFAULT_DECIMATE)
    if d < 1:
        raise InputError(f"--decimate: expected an integer >= 1, got {d}")
    if phantom and d != 1:
        raise InputError(f"--decimate: phantom {args.volume!r} keeps its analytic truth; "
                         f"expected 1, got {d}")
    try:
        parse_prefilter(args.prefilter)
    except InputError:
        raise InputError(f"--prefilter: expected none or gaussian:SIGMA with SIGMA > 0, got "
                         f"{args.prefilter!r}") from None
    if args.prefilter != "none" and d == 1:
        raise InputError("--prefilter: applies only with --decimate 2 or more")
    kind = args.reference or ("analytic" if phantom else "decimated" if d > 1 else "neutral")
    if kind == "analytic" and not phantom:
        raise InputError(f"--reference analytic: needs a phantom, {args.volume!r} is data")
    if kind == "decimated" and d < 2:
        raise InputError("--reference decimated: needs --decimate 2 or more")
    if d > 1:
        s, full = decimate_volume(vol, d, args.prefilter)
        return s, full, kind, d
    return vol, None, kind, 1


def _setup(args, prog):
    """Validate the arguments (cheap checks first), load the volume, decimate it and get the
    reference (:func:`_reference`): ``(S, fld, iso, view, reference mesh, reference entry)``."""
    from isobench.bench.study.truth import reference_words
    from isobench.methods.view import View, parse_size

    (yaw, pitch, roll), zoom = view_defaults(args)
    w, h = parse_size(args.size)
    view = View(yaw, pitch, roll, w, h, zoom)
    check_frames(args.frames)
    from isobench.bench.study.scoring import check_frames_memory
    check_frames_memory(w, h, args.frames)
    if args.ref_factor is not None and not 1 <= args.ref_factor <= MAX_REF_FACTOR:
        raise InputError(f"--ref-factor: expected an integer in 1..{MAX_REF_FACTOR}, "
                         f"got {args.ref_factor}")
    if args.cache_dir is not None and args.no_cache:
        raise InputError("--cache-dir, --no-cache: give one or the other")
    args.resample = registry.get_resampler(args.resample).name
    args.trace = registry.get_tracer(args.trace).name
    args.params = method_params(args, args.resample)
    vol, full, kind, d = truth(args, load(args))
    iso = volume_iso(args, vol)
    if getattr(args, "external", None) is None:
        warm_up(args, vol, iso, view)
    fld = None
    if kind == "analytic":
        from isobench.bench.volumes.phantoms import get_phantom
        fld = get_phantom(vol.meta["phantom"]).field(vol.shape)
        if args.invert:
            from isobench.bench.volumes.phantoms import NegatedField
            fld = NegatedField(fld)
    ref_factor = args.ref_factor or (d if kind == "decimated" else DEFAULT_REF_FACTOR)
    mesh = cached_reference(args, prog, vol, iso, kind, ref_factor, fld, full, d)
    built, interp = reference_words(kind, vol.shape, None if full is None else full.shape,
                                    vol.meta.get("source_shape"), d, args.prefilter)
    entry = {"kind": kind, "built_from": built, "interpolant": interp,
             "shape": list(full.shape if full is not None else vol.shape)}
    return vol, fld, iso, view, mesh, entry


def _run_external(args, program, vol, iso, view, mesh, entry):
    from isobench.bench.study.animation import camera_path
    from isobench.bench.study.external import score_external
    views = camera_path(view, args.frames, args.step, args.axis)
    s = score_external(vol, iso, program, views, mesh, getattr(args, "repeats", 1))
    s.params = {"volume": vol.name, "shape": list(vol.shape), "spacing": list(vol.spacing),
                "iso": iso, "method": program.label, "command": list(program.template),
                "rotate": [view.yaw, view.pitch, view.roll], "size": [view.width, view.height],
                "zoom": view.zoom, "frames": len(views), "step": float(args.step),
                "axis": args.axis, "ref_factor": mesh.ref_factor,
                "reference": f"{entry['kind']}: {entry['built_from']}",
                "reference_triangles": int(len(mesh.triangles))}
    s.timings["reference_build_s"] = mesh.build_s
    s.reference = entry
    return s


def _run(args, keep_frames: bool, command: str = "isobench score"):
    from isobench.bench.study.progress import Progress
    from isobench.bench.study.scoring import score

    prog = Progress([], enabled=not args.quiet, prefix=command)
    try:
        vol, fld, iso, view, mesh, entry = _setup(args, prog)
        program = external_program(args) if hasattr(args, "external") else None
        if program is not None:
            with prog.step(f"running {program.label} on {args.frames} frame(s)"):
                return _run_external(args, program, vol, iso, view, mesh, entry)
        repeats = getattr(args, "repeats", 1)
        with prog.step(f"rendering {args.resample}/{args.trace} and the reference: "
                       f"{args.frames} frame(s) x {repeats} pass(es), then scoring"):
            s = score(vol, fld, iso, args.resample, args.trace, view, args.frames, args.step,
                      axis=args.axis, factor=args.factor, solver=args.solver,
                      precision=args.precision, skip=not args.no_skip,
                      ref_factor=mesh.ref_factor, reference=mesh, keep_frames=keep_frames,
                      repeats=repeats, gradient=args.gradient, **args.params)
    finally:
        prog.close()
    s.timings["reference_build_s"] = mesh.build_s
    s.params["reference"] = f"{entry['kind']}: {entry['built_from']}"
    if args.invert:
        s.params["invert"] = True
    s.reference = entry
    return s


def _clean(x):
    """JSON-safe: NaN and infinities to None, numpy scalars to Python numbers."""
    import numpy as np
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
    return _clean({"params": s.params, "reference": getattr(s, "reference", None),
                   "metrics": s.metrics, "details": s.details, "timings": s.timings})


_LABELS = {
    "sobel_energy": ("Sobel artifact energy", "(L*/px)^2"),
    "flicker": ("temporal flicker", "L*"),
    "flicker_free": ("flicker, reference-free", "degrees"),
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
_LABELS.update({f"resample_{key}_vs_{ref}": (f"{label} vs {ref}", unit)
                for ref in ("scheme", "truth")
                for key, label, unit in (("rms", "resampling RMS", "data"),
                                         ("max", "resampling max", "data"),
                                         ("rms_rel", "resampling RMS/range", ""),
                                         ("max_rel", "resampling max/range", ""),
                                         ("hit_rms_rel", "resampling at hits", ""),
                                         ("depth_shift_mean", "depth shift", "voxels"))})


def _fmt(v) -> str:
    import numpy as np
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
    """The 8-bit RGB error map of a :class:`bench.study.scoring.Frame`
    (:func:`bench.study.pictures.error_map`)."""
    from isobench.bench.study.pictures import error_map
    return error_map(frame.L, frame.ref_L, frame.hits.mask, frame.ref_hits.mask)


def sobel_image(frame) -> np.ndarray:
    """The 8-bit RGB Sobel map of the method's L* (``SCALES["sobel_fixed"]``, everywhere)."""
    from isobench.bench.study.pictures import SCALES, colormap
    return colormap(frame.sobel, SCALES["sobel_fixed"])


def write_animation(path: Path, frames_8bit: list[np.ndarray]) -> Path:
    """Write 8-bit frames as an animated GIF or lossless WebP (by suffix), looping, FRAME_MS
    per frame (atomically; :func:`bench.study.pictures.write_animation`)."""
    from isobench.bench.study import pictures
    pictures.write_animation(path, frames_8bit, FRAME_MS)
    return path


def run_animate(args) -> int:
    from isobench.bench.imageio import (
        atomic_dir,
        atomic_path,
        to_srgb8,
        write_png,
        write_srgb8_png,
    )
    out = output_dir(args.output)
    s = _run(args, keep_frames=True, command="isobench animate")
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
