"""``isobench render``, ``resample``, ``methods`` and ``phantoms``."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from isobench.bench.imageio import atomic_path, write_exr, write_png
from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.render import SOLVERS, check_iso, render, resample
from isobench.methods.tgrid import DEFAULT_FACTOR
from isobench.methods.view import View, parse_size, parse_triplet
from isobench.reports.files import check_writable


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def add_volume_arguments(p) -> None:
    p.add_argument("volume", help="a volume file (.npy .nrrd .nii .nii.gz .mhd .mha) or a "
                   "built-in phantom or data name (see 'isobench phantoms')")
    p.add_argument("--spacing", help="override the spacing: DZ,DY,DX")


def add_view_arguments(p) -> None:
    p.add_argument("--rotate", default=None,
                   help="YAW,PITCH,ROLL in degrees (default: the phantom's or known volume's "
                        "own camera, see 'isobench phantoms'; 30,20,0 for a file)")
    p.add_argument("--factor", type=positive_float, default=DEFAULT_FACTOR,
                   help="T resolution relative to S (default 2, the paper's Nyquist factor)")


def add_method_arguments(p) -> None:
    p.add_argument("--resample", default="catmull-rom", help="resampler (isobench methods)")
    p.add_argument("--trace", default="tricubic", help="tracer (isobench methods)")
    p.add_argument("--solver", default="robust", choices=list(SOLVERS),
                   help="cubic root solver of the tracer (default robust; robust32 and "
                        "cardano32 are float32 variants, see methods.casting.roots)")
    p.add_argument("--precision", default="float32", choices=["float32", "float64"],
                   help="storage precision of T (default float32)")
    p.add_argument("--r2", type=positive_float, default=None,
                   help="Hardy's R^2 in squared S voxel units (default: Franke's rule)")
    p.add_argument("--no-skip", action="store_true", help="disable interval skipping")
    p.add_argument("--dense", action="store_true",
                   help="resample all of T, not only the part the isosurface can reach")


def view_defaults(args) -> tuple[tuple[float, float, float], float]:
    """``(rotate, zoom)`` of the command: ``--rotate`` / ``--zoom`` where given, else the
    volume's default camera (:func:`bench.volumes.sources.default_camera`)."""
    from isobench.bench.volumes.sources import default_camera
    rotate, zoom = default_camera(args.volume)
    if getattr(args, "rotate", None) is not None:
        rotate = parse_triplet(args.rotate)
    if getattr(args, "zoom", None) is not None:
        zoom = args.zoom
    return tuple(rotate), float(zoom)


def volume_iso(args, vol) -> float:
    """``--iso``, else the phantom's or known volume's default isovalue, else InputError."""
    from isobench.bench.volumes.sources import default_iso
    iso = args.iso if args.iso is not None else default_iso(args.volume)
    if iso is None:
        raise InputError(f"--iso: required for the volume {args.volume} (only phantoms and "
                         f"known volumes have a default isovalue)")
    return check_iso(vol, iso)


def load(args):
    from isobench.bench.volumes.sources import load_volume
    spacing = None
    if getattr(args, "spacing", None) is not None:
        try:
            spacing = parse_triplet(args.spacing, "--spacing")
        except InputError:
            spacing = ()
        if len(spacing) != 3 or not all(s > 0 for s in spacing):
            raise InputError(f"--spacing: expected three positive numbers DZ,DY,DX, got "
                             f"{args.spacing!r}")
    return load_volume(args.volume, spacing=spacing)


def method_params(args) -> dict:
    return {"r2": args.r2} if args.r2 is not None and args.resample == "hardy" else {}


def output_path(text: str, suffixes: tuple[str, ...], what: str = "-o") -> Path:
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{what} {text}: expected a file name ending in {' or '.join(suffixes)}")
    if not path.parent.exists():
        raise InputError(f"{what} {text}: folder {path.parent} does not exist")
    check_writable(path.parent, what)          # before any work
    return path


def output_dir(text: str, what: str = "-o") -> Path:
    """A new or empty output folder whose parent exists, or :class:`InputError`."""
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
    p.add_argument("--zoom", type=positive_float, default=None,
                   help="magnification (default: the volume's camera; 1 for a file)")
    p.add_argument("--size", default="512", help="image size W or WxH (default 512)")
    p.add_argument("-o", "--output", required=True, help="output .png (an .exr is written beside)")


def run_render(args) -> int:
    out = output_path(args.output, (".png",))
    (yaw, pitch, roll), zoom = view_defaults(args)
    w, h = parse_size(args.size)
    registry.get_resampler(args.resample)
    registry.get_tracer(args.trace)
    vol = load(args)
    iso = volume_iso(args, vol)
    r = render(vol, iso, View(yaw, pitch, roll, w, h, zoom), args.resample, args.trace,
               args.factor, args.solver, not args.no_skip, args.precision,
               sparse=not args.dense, **method_params(args))
    write_png(out, r.rgb)
    try:
        write_exr(out.with_suffix(".exr"), r.rgb, r.hits)
    except BaseException:
        out.unlink(missing_ok=True)            # both files or neither
        raise
    s = r.hits.stats
    t = r.timings
    print(f"{vol.name} {vol.shape} -> T {r.grid.shape}, {args.resample}/{args.trace}, "
          f"{w}x{h}")
    print("stage     seconds")
    for key in ("resample_s", "bounds_s", "trace_s", "shade_s", "total_s"):
        print(f"{key[:-2]:<9} {t[key]:.4f}")
    print(f"pixels hit {s['pixels_hit']}, cells tested {s['cells_tested']}, "
          f"cells skipped {s['cells_skipped']}, columns skipped {s['columns_skipped']}")
    print(f"wrote {out} and {out.with_suffix('.exr')}")
    return 0


def _resample_args(p):
    add_volume_arguments(p)
    p.add_argument("--method", default="catmull-rom", help="resampler (isobench methods)")
    p.add_argument("--precision", default="float32", choices=["float32", "float64"])
    p.add_argument("--r2", type=positive_float, default=None, help="Hardy's R^2")
    add_view_arguments(p)
    p.add_argument("-o", "--output", required=True, help="output .npz (values, t_to_s)")


def run_resample(args) -> int:
    out = output_path(args.output, (".npz",))
    (yaw, pitch, roll), _ = view_defaults(args)
    registry.get_resampler(args.method)
    vol = load(args)
    params = {"r2": args.r2} if args.r2 is not None and args.method == "hardy" else {}
    res = resample(vol, View(yaw, pitch, roll), args.method, args.factor, args.precision,
                   **params)
    with atomic_path(out) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, values=res.values, t_to_s=res.t_to_s)
    print(f"{vol.name} {vol.shape} -> T {res.grid.shape} with {args.method} in "
          f"{res.seconds:.3f} s ({res.values.size / res.seconds / 1e6:.1f} Mvox/s); wrote {out}")
    return 0


def run_methods(args) -> int:
    registry.load_entry_points()
    print("resamplers:")
    for spec in registry.RESAMPLERS.values():
        print(f"  {spec.name:<12} {spec.description} [{spec.citation}]")
    print("tracers:")
    for spec in registry.TRACERS.values():
        print(f"  {spec.name:<12} {spec.description} [{spec.citation}]")
    print("root solvers: robust (default), cardano; float32 variants: robust32, cardano32")
    return 0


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
