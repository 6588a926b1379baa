"""``isobench render``, ``resample``, ``methods`` and ``phantoms``.

Start-up: this module, like every command module, imports only the registry and the standard
library at the top; the numerics (numba), image IO and plotting are imported by the command
that uses them, so ``isobench --help`` parses at once (``python -m isobench.bench.perf.startup``).
"""

from __future__ import annotations

import argparse
import math
import warnings
from pathlib import Path

from isobench.methods import registry
from isobench.methods.defaults import DEFAULT_FACTOR, DEFAULT_SIZE, GRADIENTS
from isobench.methods.errors import InputError


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def declared_params() -> dict:
    """Parameter name -> (its :class:`~methods.registry.Param`, the resamplers declaring it)."""
    registry.load_entry_points()
    out: dict = {}
    for spec in registry.RESAMPLERS.values():
        for p in spec.params:
            out.setdefault(p.name, (p, []))[1].append(spec.name)
    return out


def add_param_arguments(p) -> None:
    """One flag ``--NAME`` per parameter a registered resampler declares (its spec's help);
    a parameter whose flag the command already has is left out (say so: a warning line)."""
    for name, (param, owners) in declared_params().items():
        flag = f"--{name.replace('_', '-')}"
        if flag in p._option_string_actions:
            warnings.warn(f"{p.prog}: parameter {name!r} of {', '.join(owners)} has no flag: "
                          f"{flag} is the command's own", registry.PluginWarning, stacklevel=2)
            continue
        p.add_argument(flag, dest=f"param_{name}", default=None, metavar="V",
                       help=f"{param.help} ({', '.join(owners)} only)")


def method_params(args, resampler) -> dict:
    """The parameters given as flags, checked against the resampler's spec: a flag for a
    parameter the resampler does not declare is an error naming it. ``--adaptive TOL`` makes
    the tracer ``adaptive`` (of ``--trace tricubic``, the default) with ``tol`` = TOL."""
    spec = registry.get_resampler(resampler)
    given = {k[len("param_"):]: v for k, v in vars(args).items()
             if k.startswith("param_") and v is not None}
    params = spec.check_params(given)
    if getattr(args, "adaptive", None) is not None:
        if registry.get_tracer(args.trace).name not in ("tricubic", "adaptive"):
            raise InputError(f"--adaptive: mixes trilinear and tricubic cells; expected "
                             f"--trace tricubic (the default), got {args.trace!r}")
        args.trace = "adaptive"
        params["tol"] = registry.get_tracer("adaptive").param("tol").check(args.adaptive,
                                                                            "--adaptive")
    return params


#: ``--invert``'s help: the solid's side of the isovalue (README, "Command line").
INVERT_HELP = ("the solid is {f < iso} instead of {f > iso} (the volume and the isovalue are "
               "negated): for distance fields, which are negative inside")
SPACING_HELP = "override the volume's spacing: DZ,DY,DX (a .npy has none: 1,1,1)"


def add_volume_arguments(p) -> None:
    """The volume (a file, phantom or known name), ``--spacing`` and ``--invert``."""
    p.add_argument("volume", help="a volume file (.npy .nrrd .nii .nii.gz .mhd .mha) or a "
                   "built-in phantom or data name (see 'isobench phantoms')")
    p.add_argument("--spacing", help=SPACING_HELP)
    p.add_argument("--invert", action="store_true", help=INVERT_HELP)


def add_view_arguments(p) -> None:
    p.add_argument("--rotate", default=None,
                   help="YAW,PITCH,ROLL in degrees (default: the phantom's or known volume's "
                        "own camera, see 'isobench phantoms'; 30,20,0 for a file)")
    p.add_argument("--factor", type=positive_float, default=DEFAULT_FACTOR,
                   help="T resolution relative to S (default 2, the paper's Nyquist factor)")


def add_image_arguments(p, scene: bool = False) -> None:
    """``--zoom`` and ``--size``, one definition for ``render``, ``score``, ``animate`` and
    ``run`` (``scene``: not given means the scene's own, whose default is the same)."""
    first = "the scene's camera, else " if scene else ""
    p.add_argument("--zoom", type=positive_float, default=None,
                   help=f"magnification (default: {first}the volume's camera, see 'isobench "
                        f"phantoms'; 1 for a file: S's bounding sphere fills the image)")
    p.add_argument("--size", default=None if scene else str(DEFAULT_SIZE),
                   help=f"image size W or WxH (default {DEFAULT_SIZE}, the same in render, "
                        f"score, animate and run" + ("; a scene file may set its own)" if scene
                                                    else ")"))


def add_path_arguments(p, frames: int | None) -> None:
    """``--frames``, ``--step`` and ``--axis`` of the turntable path (``score``, ``animate``,
    ``run``); ``frames`` None: the scene's (``run``)."""
    from isobench.bench.study.animation import AXES
    p.add_argument("--frames", type=int, default=frames,
                   help="frames of the turntable path (default " +
                        (f"{frames})" if frames is not None else
                         "the scene's; 1 for a phantom, 6 for data)"))
    p.add_argument("--step", type=finite_float, default=None if frames is None else 1.0,
                   help="degrees between frames (default 1)")
    p.add_argument("--axis", choices=AXES, default=None if frames is None else "yaw",
                   help="the angle the path turns (default yaw: a turntable)")


def add_method_arguments(p) -> None:
    p.add_argument("--resample", default="catmull-rom", help="resampler (isobench methods)")
    p.add_argument("--trace", default="tricubic", help="tracer (isobench methods)")
    p.add_argument("--solver", default="robust", choices=list(registry.solver_names()),
                   help="cubic root solver of the tracer (default robust; see "
                        "'isobench methods')")
    p.add_argument("--precision", default="float32", choices=["float32", "float64"],
                   help="storage precision of T (default float32)")
    add_param_arguments(p)
    p.add_argument("--adaptive", default=None, metavar="TOL",
                   help="adaptive degree: trilinear bricks where within TOL of tricubic "
                        "(TOL relative to the data range: 0.01 or 1%%), tricubic elsewhere")
    p.add_argument("--no-skip", action="store_true", help="disable interval skipping")
    p.add_argument("--dense", action="store_true",
                   help="resample all of T, not only the part the isosurface can reach")


def view_defaults(args) -> tuple[tuple[float, float, float], float]:
    """``(rotate, zoom)`` of the command: ``--rotate`` / ``--zoom`` where given, else the
    volume's default camera (:func:`bench.volumes.sources.default_camera`)."""
    from isobench.bench.volumes.sources import default_camera
    from isobench.methods.view import parse_triplet
    rotate, zoom = default_camera(args.volume)
    if getattr(args, "rotate", None) is not None:
        rotate = parse_triplet(args.rotate)
    if getattr(args, "zoom", None) is not None:
        zoom = args.zoom
    return tuple(rotate), float(zoom)


def volume_iso(args, vol) -> float:
    """``--iso``, else the phantom's or known volume's default isovalue, else InputError;
    negated with ``--invert`` (``vol`` is then the negated volume, :func:`load`)."""
    from isobench.bench.volumes.sources import default_iso
    from isobench.methods.render import check_iso
    iso = args.iso if args.iso is not None else default_iso(args.volume)
    if iso is None:
        raise InputError(f"--iso: required for the volume {args.volume} (only phantoms and "
                         f"known volumes have a default isovalue)")
    if getattr(args, "invert", False):
        return check_iso(vol, -float(iso))
    return check_iso(vol, iso)


def parse_spacing(args):
    """``--spacing DZ,DY,DX`` as three positive floats, None where not given."""
    from isobench.methods.view import parse_triplet
    if getattr(args, "spacing", None) is None:
        return None
    try:
        spacing = parse_triplet(args.spacing, "--spacing")
    except InputError:
        spacing = ()
    if len(spacing) != 3 or not all(s > 0 for s in spacing):
        raise InputError(f"--spacing: expected three positive numbers DZ,DY,DX, got "
                         f"{args.spacing!r}")
    return spacing


def load(args):
    """The command's volume (:func:`bench.volumes.sources.load_volume`) with ``--spacing``;
    with ``--invert`` its values negated (the solid {f < iso} becomes {-f > -iso})."""
    from isobench.bench.volumes.sources import load_volume, negated
    vol = load_volume(args.volume, spacing=parse_spacing(args))
    return negated(vol) if getattr(args, "invert", False) else vol


def output_path(text: str, suffixes: tuple[str, ...], what: str = "-o") -> Path:
    from isobench.reports.files import check_writable
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {text}: expected a file name ending in {' or '.join(suffixes)}")
    if not path.parent.exists():
        raise InputError(f"{what} {text}: folder {path.parent} does not exist")
    check_writable(path.parent, what)          # before any work
    return path


def output_dir(text: str, what: str = "-o") -> Path:
    """A new or empty output folder whose parent exists, or :class:`InputError`."""
    from isobench.reports.files import check_writable
    out = Path(text)
    if not out.parent.exists():
        raise InputError(f"{what} {text}: folder {out.parent} does not exist")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"{what} {text}: expected a new or empty folder")
    check_writable(out.parent, what)           # before any work (DIR is made beside it)
    return out


def _render_args(p):
    add_volume_arguments(p)
    p.add_argument("--iso", type=finite_float, default=None,
                   help="isovalue (default: the phantom's or known volume's; required for files)")
    add_method_arguments(p)
    add_view_arguments(p)
    add_image_arguments(p)
    p.add_argument("-o", "--output", required=True, help="output .png (an .exr is written beside)")
    p.add_argument("--gradient", choices=GRADIENTS, default=GRADIENTS[0],
                   help="shading normals: the tracer's interpolant (default) or central "
                        "differences of T")


def run_render(args) -> int:
    from isobench.bench.imageio import write_exr, write_png
    from isobench.methods.render import render
    from isobench.methods.view import View, parse_size
    out = output_path(args.output, (".png",))
    (yaw, pitch, roll), zoom = view_defaults(args)
    w, h = parse_size(args.size)
    resampler = registry.get_resampler(args.resample)
    params = method_params(args, resampler)
    tracer = registry.get_tracer(args.trace)
    vol = load(args)
    iso = volume_iso(args, vol)
    r = render(vol, iso, View(yaw, pitch, roll, w, h, zoom), resampler, tracer,
               args.factor, args.solver, not args.no_skip, args.precision,
               sparse=not args.dense, gradient=args.gradient, **params)
    write_png(out, r.rgb)
    try:
        write_exr(out.with_suffix(".exr"), r.rgb, r.hits)
    except BaseException:
        out.unlink(missing_ok=True)            # both files or neither
        raise
    s = r.hits.stats
    t = r.timings
    grid = "no T (direct)" if r.resampled is None else f"T {r.grid.shape}"
    print(f"{vol.name} {vol.shape} -> {grid}, {args.resample}/{args.trace}, {w}x{h}")
    print("stage     seconds")
    for key in ("resample_s", "bounds_s", "trace_s", "shade_s", "total_s"):
        print(f"{key[:-2]:<9} {t[key]:.4f}")
    print(f"pixels hit {s['pixels_hit']}, cells tested {s['cells_tested']}, "
          f"cells skipped {s['cells_skipped']}, columns skipped {s['columns_skipped']}")
    if s["sparse"] not in ("on", "off"):
        print(s["sparse"])
    print(f"wrote {out} and {out.with_suffix('.exr')}")
    return 0


def _resample_args(p):
    add_volume_arguments(p)
    p.add_argument("--method", default="catmull-rom", help="resampler (isobench methods)")
    p.add_argument("--precision", default="float32", choices=["float32", "float64"])
    add_param_arguments(p)
    add_view_arguments(p)
    p.add_argument("-o", "--output", required=True, help="output .npz (values, t_to_s)")


def run_resample(args) -> int:
    import numpy as np

    from isobench.bench.imageio import atomic_path
    from isobench.methods.render import resample
    from isobench.methods.view import View
    out = output_path(args.output, (".npz",))
    (yaw, pitch, roll), _ = view_defaults(args)
    resampler = registry.get_resampler(args.method)
    params = method_params(args, resampler)
    vol = load(args)
    res = resample(vol, View(yaw, pitch, roll), resampler, args.factor, args.precision,
                   **params)
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, values=res.values, t_to_s=res.t_to_s)
    print(f"{vol.name} {vol.shape} -> T {res.grid.shape} with {args.method} in "
          f"{res.seconds:.3f} s ({res.values.size / res.seconds / 1e6:.1f} Mvox/s); wrote {out}")
    return 0


def run_methods(args) -> int:
    """Every registered resampler (its parameters and S-side bound), tracer (its overshoot
    factor) and root solver, from the registry."""
    registry.load_entry_points()
    print("resamplers:")
    for spec in registry.RESAMPLERS.values():
        sparse = "sparse T" if spec.s_bound is not None else "dense T only (no S-side bound)"
        if spec.direct:
            sparse = f"no T: renders from S; tracers {', '.join(spec.tracers)}"
        print(f"  {spec.name:<12} {spec.description} [{spec.citation}]; {sparse}")
        for p in spec.params:
            print(f"    --{p.name.replace('_', '-'):<10} {p.help}{_sweep_text(p)}")
    print("tracers:")
    for spec in registry.TRACERS.values():
        w = (f"overshoot {spec.overshoot:.6g}" if spec.overshoot is not None
             else "no overshoot factor: dense T only")
        if spec.prefilter is not None:
            w = "traces a prefilter of all of T: dense T only"
        print(f"  {spec.name:<12} {spec.description} [{spec.citation}]; {w}")
        for p in spec.params:
            print(f"    @{p.name}=V{'':<7} {p.help}{_sweep_text(p)}")
    print("root solvers:")
    for spec in registry.SOLVERS.values():
        print(f"  {spec.name:<12} {spec.description}")
    return 0


def _sweep_text(param) -> str:
    """A parameter's suggested sweep, as a scene's ``[sweeps]`` would name it."""
    if not param.sweep:
        return ""
    return f" (sweep: [sweeps] {param.name} = [{', '.join(f'{v:g}' for v in param.sweep)}])"


def _camera_text(rotate, zoom) -> str:
    return f"rotate {','.join(f'{a:g}' for a in rotate)} zoom {zoom:g}"


def run_phantoms(args) -> int:
    """List the phantoms and the known real volumes with their default isovalue and camera
    (what ``render``, ``score``, ``animate`` and ``run`` use when none is given)."""
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import FILE_CAMERA, KNOWN_VOLUMES
    print("phantoms (no data files needed):")
    for ph in PHANTOMS.values():
        print(f"  {ph.name:<15} {'x'.join(map(str, ph.default_shape)):<10} "
              f"iso {ph.default_iso:<8g} {_camera_text(ph.default_rotate, ph.default_zoom)}  "
              f"{ph.description}")
    print("real volumes (from ../shared/data or $ISOBENCH_DATA; judged against their full "
          "resolution, the methods see every 2nd sample by default):")
    for name, kv in KNOWN_VOLUMES.items():
        print(f"  {name:<15} iso {kv.default_iso:<8g} {_camera_text(kv.rotate, kv.zoom)}  "
              f"{kv.description} ({kv.surface})")
    print(f"a volume file: --iso required, camera {_camera_text(*FILE_CAMERA)}")
    return 0


COMMANDS = [
    ("render", "render one isosurface image (PNG + EXR) with a resampler and a tracer",
     _render_args, run_render),
    ("resample", "resample a volume into the ray-aligned grid T (.npz: values, t_to_s)",
     _resample_args, run_resample),
    ("methods", "list the registered resamplers, tracers and root solvers",
     lambda p: None, run_methods),
    ("phantoms", "list the built-in phantoms and known real volumes", lambda p: None,
     run_phantoms),
]
