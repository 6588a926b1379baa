"""External methods: any program that writes depth per frame, judged like a built-in method.

A user's renderer (a GLSL or CUDA ray caster, a VTK pipeline, an OSPRay scene) takes part in a
study as ``external:NAME``: isobench writes its inputs, runs it once for all frames of the scene,
reads one EXR per frame and scores the frames against the same reference as every other method.

**The command** is an argument template, split like argv (:func:`shlex.split`; no shell), with the
placeholders

===============  ================================================================================
``{volume}``     S as NRRD (``volume.nrrd``: the values in (z, y, x) C order written with
                 ``index_order="C"``, i.e. the NRRD's fastest axis is x, and ``spacings`` (x, y, z))
``{volume_npy}`` the same values as ``.npy`` (z, y, x); spacing in the cameras file
``{iso}``        the isovalue (``repr`` of the float); the solid is ``{f > iso}``
``{cameras}``    a JSON file (:func:`cameras_document`): per frame the image size and the exact
                 orthographic camera
``{out}``        a folder where the program writes ``frame_0000.exr``, ``frame_0001.exr``, ...
===============  ================================================================================

**A frame** is an OpenEXR file of the frame's size with a ``Z`` channel: the depth of the first
hit along the pixel's ray, from the image plane, in S voxel units (world units, below), ``inf``
(or any value >= 1e30) on a miss. Optional: ``N.X N.Y N.Z`` the unit surface normal in eye space
(x right, y up, z toward the viewer, facing the viewer) and ``R G B`` linear colour. What a
program does not write is *not measured*: without normals the normal error is null, and without
colour and normals the shading metrics (Sobel energy, flicker, ΔE, FLIP) are null; with normals
but no colour isobench shades the hits with its own material. A program may also write
``timings.json`` into ``{out}``: ``{"frame_s": [seconds of frame 0, ...]}``, its own per-frame
times (isobench always times the whole program).

**The camera** (the convention of the built-in caster, :mod:`methods.view`): world coordinates
are S index times ``world_scale`` (the spacing divided by the finest spacing, so one world unit
is one finest S voxel), in (z, y, x) order. Per frame the cameras file gives ``origin`` (the
world point on the image plane where the ray of pixel (row 0, column 0) starts, at the pixel's
centre), ``row_step`` and ``col_step`` (world vectors from one pixel centre to the next down a
column and along a row), and ``direction`` (the unit world direction of every ray). Pixel
(r, c)'s ray is ``origin + r row_step + c col_step + t direction``, ``t >= 0`` its depth. The same
is given in S index space (``*_index``: divide each world (z, y, x) component by
``world_scale``). Worked example: a 3 x 3 x 3 volume of unit spacing (centre (1, 1, 1),
bounding-sphere radius sqrt(3)), view (0, 0, 0), 2 x 2 pixels, zoom 1: the pixel size is
2 sqrt(3) / 2 = sqrt(3), ``direction`` (1, 0, 0) (along +z), ``origin`` =
(1 - sqrt(3), 1 - sqrt(3)/2, 1 - sqrt(3)/2), ``row_step`` (0, sqrt(3), 0), ``col_step``
(0, 0, sqrt(3)); a surface at z = 1 is at depth sqrt(3) in every pixel.
"""

from __future__ import annotations

import json
import shlex
import shutil
import string
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from isobench.methods.errors import InputError
from isobench.methods.hits import HitBuffer
from isobench.methods.view import ImagePlane, View
from isobench.methods.volume import Volume

PLACEHOLDERS = ("volume", "volume_npy", "iso", "cameras", "out")
MISS_DEPTH = 1e30
FRAME_NAME = "frame_{:04d}.exr"
DEFAULT_TIMEOUT_S = 3600.0


@dataclass(frozen=True)
class ExternalProgram:
    """An external method: its argv template (module docstring) and its name."""

    template: tuple[str, ...]
    name: str

    @property
    def label(self) -> str:
        return f"external:{self.name}"


def parse_external(command: str, name: str | None = None,
                   what: str = "--external") -> ExternalProgram:
    """Check a command template (module docstring) and name it (default: the program's file
    name). Rejects an empty template, an unknown placeholder, a template without ``{out}`` and
    a program that is not found."""
    try:
        argv = tuple(shlex.split(command))
    except ValueError as exc:
        raise InputError(f"{what} {command!r}: {exc}") from None
    if not argv:
        raise InputError(f"{what}: expected a command, got {command!r}")
    fields = set()
    for arg in argv:
        try:
            fields |= {f for _, f, _, _ in string.Formatter().parse(arg) if f is not None}
        except ValueError as exc:
            raise InputError(f"{what} {command!r}: {exc}") from None
    unknown = sorted(fields - set(PLACEHOLDERS))
    if unknown:
        raise InputError(f"{what} {command!r}: unknown placeholder {{{unknown[0]}}}; expected "
                         f"{', '.join('{' + p + '}' for p in PLACEHOLDERS)}")
    if "out" not in fields:
        raise InputError(f"{what} {command!r}: the template has no {{out}} (the folder the "
                         f"program writes its frames to)")
    if shutil.which(argv[0]) is None:
        raise InputError(f"{what} {command!r}: program {argv[0]!r} not found")
    if name is not None and (not name or any(c.isspace() or c in "/\\" for c in name)):
        raise InputError(f"--external-name: expected a name without spaces or slashes, "
                         f"got {name!r}")
    return ExternalProgram(argv, name or _default_name(argv))


def _default_name(argv: tuple[str, ...]) -> str:
    """The program's file name; for ``python [-m] SCRIPT ...`` the script's."""
    rest = list(argv)
    if Path(rest[0]).name.startswith("python") and len(rest) > 1:
        rest = rest[2:] if rest[1] == "-m" and len(rest) > 2 else rest[1:]
    return Path(rest[0]).stem.replace(".", "-") or "program"


def camera_entry(volume: Volume, view: View) -> dict:
    """One frame of the cameras file (module docstring)."""
    plane = ImagePlane.of(volume, view)
    origins, direction = plane.rays_world()
    scale = np.asarray(volume.world_scale, np.float64)
    cam = plane.camera_to_world
    row_step = cam[:, 1] * plane.pixel_size
    col_step = cam[:, 2] * plane.pixel_size
    origin = origins[0, 0]
    return {"width": view.width, "height": view.height,
            "rotate": [view.yaw, view.pitch, view.roll], "zoom": view.zoom,
            "pixel_size": plane.pixel_size, "origin": origin.tolist(),
            "row_step": row_step.tolist(), "col_step": col_step.tolist(),
            "direction": direction.tolist(), "origin_index": (origin / scale).tolist(),
            "row_step_index": (row_step / scale).tolist(),
            "col_step_index": (col_step / scale).tolist(),
            "direction_index": (direction / scale).tolist()}


def cameras_document(volume: Volume, iso: float, views: list[View]) -> dict:
    """The ``{cameras}`` file: the conventions, the volume and one entry per frame."""
    return {"schema": "isobench.cameras", "version": 1,
            "axes": "(z, y, x); world = S index * world_scale; depth in world units",
            "frame_file": FRAME_NAME, "miss_depth": "inf",
            "volume": {"shape": list(volume.shape), "spacing": [float(s) for s in volume.spacing],
                       "world_scale": [float(s) for s in volume.world_scale],
                       "value_range": [float(v) for v in volume.value_range]},
            "iso": float(iso), "solid": "f > iso",
            "frames": [camera_entry(volume, v) for v in views]}


def write_inputs(folder: Path, volume: Volume, iso: float, views: list[View]) -> dict:
    """Write the program's inputs into ``folder``; returns the placeholder values."""
    import nrrd
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "out"
    out.mkdir(exist_ok=True)
    values = np.ascontiguousarray(volume.values)
    nrrd.write(str(folder / "volume.nrrd"), values,
               {"spacings": [float(s) for s in volume.spacing[::-1]]}, index_order="C")
    np.save(folder / "volume.npy", values)
    (folder / "cameras.json").write_text(json.dumps(cameras_document(volume, iso, views),
                                                    indent=1))
    return {"volume": str(folder / "volume.nrrd"), "volume_npy": str(folder / "volume.npy"),
            "iso": repr(float(iso)), "cameras": str(folder / "cameras.json"), "out": str(out)}


@dataclass
class ExternalRun:
    """What an external program gave: per frame the hit buffer and the colour (None where it
    wrote none), which channels it wrote, and its times."""

    hits: list[HitBuffer]
    rgb: list[np.ndarray | None]
    has_normals: bool
    has_rgb: bool
    wall_s: float
    frame_s: list[float] | None = None
    channels: list[str] = field(default_factory=list)


def run_program(program: ExternalProgram, inputs: dict,
                timeout: float = DEFAULT_TIMEOUT_S) -> float:
    """Run the program on ``inputs`` (placeholder values); returns its wall time in seconds."""
    argv = [arg.format(**inputs) for arg in program.template]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise InputError(f"external program {program.name}: did not finish within "
                         f"{timeout:g} s") from None
    except OSError as exc:
        raise InputError(f"external program {program.name}: cannot run {argv[0]!r} "
                         f"({exc.strerror or exc})") from None
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no message"])[-1]
        raise InputError(f"external program {program.name}: exited with status "
                         f"{p.returncode} ({last})")
    return wall


def read_frame(path: Path, view: View, program: str, index: int):
    """(HitBuffer, rgb or None, channel names) of one frame file (module docstring)."""
    from isobench.bench.imageio import read_image
    where = f"external program {program}, frame {index} ({path.name})"
    if not path.is_file():
        raise InputError(f"{where}: missing")
    try:
        px, names = read_image(path)
    except InputError as exc:
        reason = str(exc).partition(": ")[2].strip()
        raise InputError(f"{where}: not a readable image ({reason})") from None
    h, w = px.shape[:2]
    if (w, h) != (view.width, view.height):
        raise InputError(f"{where}: {w}x{h} pixels, expected {view.width}x{view.height}")
    px = np.asarray(px, np.float32)
    if "Z" not in names:
        raise InputError(f"{where}: no Z channel (has {', '.join(names) or 'none'})")
    z = px[..., names.index("Z")].astype(np.float64)
    if np.isnan(z).any():
        raise InputError(f"{where}: Z is NaN at {int(np.isnan(z).sum())} pixels; expected a "
                         f"depth or inf on a miss")
    mask = z < MISS_DEPTH
    depth = np.where(mask, z, np.nan)
    normal = np.zeros(z.shape + (3,), np.float32)
    has_n = all(c in names for c in ("N.X", "N.Y", "N.Z"))
    if has_n:
        normal = np.stack([px[..., names.index(c)] for c in ("N.X", "N.Y", "N.Z")], -1)
        normal = np.where(mask[..., None], normal, 0.0).astype(np.float32)
        if not np.isfinite(normal).all():
            raise InputError(f"{where}: N.X/N.Y/N.Z not finite at a hit")
    rgb = None
    if all(c in names for c in ("R", "G", "B")):
        rgb = np.stack([px[..., names.index(c)] for c in "RGB"], -1).astype(np.float64)
    return HitBuffer(mask, depth, normal), rgb, names


def read_timings(out: Path, n: int, program: str) -> list[float] | None:
    path = out / "timings.json"
    if not path.exists():
        return None
    try:
        t = json.loads(path.read_text())["frame_s"]
        t = [float(x) for x in t]
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"external program {program}: timings.json: expected "
                         f'{{"frame_s": [seconds, ...]}} ({exc})') from None
    if len(t) != n:
        raise InputError(f"external program {program}: timings.json has {len(t)} frame "
                         f"times, expected {n}")
    return t


def render_external(program: ExternalProgram, volume: Volume, iso: float, views: list[View],
                    workdir: Path, timeout: float = DEFAULT_TIMEOUT_S) -> ExternalRun:
    """Write the inputs into ``workdir``, run the program once and read its frames."""
    inputs = write_inputs(Path(workdir), volume, iso, views)
    wall = run_program(program, inputs, timeout)
    out = Path(inputs["out"])
    frames = [read_frame(out / FRAME_NAME.format(i), v, program.name, i)
              for i, v in enumerate(views)]
    has_n = all("N.X" in f[2] for f in frames)
    has_rgb = all(f[1] is not None for f in frames)
    return ExternalRun([f[0] for f in frames], [f[1] if has_rgb else None for f in frames],
                       has_n, has_rgb, wall, read_timings(out, len(views), program.name),
                       frames[0][2])


#: The metrics that need the surface normal (without ``N.X N.Y N.Z`` they are not measured)
NEEDS_NORMALS = ("normal_err_deg_mean", "flicker_free")
#: The metrics that need a shaded image (colour, or normals that isobench shades)
NEEDS_SHADING = ("sobel_energy", "flicker", "delta_e_mean", "delta_e_p95", "flip_mean")
#: The metrics of T (an external program has none)
NEEDS_T_PREFIX = "resample_"


def not_measured(has_normals: bool, has_rgb: bool) -> set[str]:
    """The metric keys an external program's frames cannot support (module docstring: what a
    program does not provide is *not measured*, never zero), plus the resampling error."""
    from isobench.reports.schema import METRIC_KEYS
    out = {k for k in METRIC_KEYS if k.startswith(NEEDS_T_PREFIX)}
    if not has_normals:
        out |= set(NEEDS_NORMALS)
    if not (has_normals or has_rgb):
        out |= set(NEEDS_SHADING)
    return out


def frames_for_scoring(run: ExternalRun, material=None) -> list[tuple[HitBuffer, np.ndarray]]:
    """Per frame the hit buffer and a linear RGB image to score: the program's colour, or its
    hits shaded with isobench's material where it wrote normals but no colour, or black where
    it wrote neither (those metrics are then :func:`not_measured`)."""
    from isobench.methods.shading import Material, shade
    material = material or Material()
    out = []
    for hits, rgb in zip(run.hits, run.rgb):
        if rgb is None:
            rgb = shade(hits, material) if run.has_normals else np.zeros(hits.shape + (3,))
        out.append((hits, np.asarray(rgb, np.float64)))
    return out


def score_external(volume: Volume, iso: float, program: ExternalProgram, views: list[View],
                   reference, repeats: int = 1, material=None):
    """Score ``program`` over ``views`` against ``reference`` (a
    :class:`metrics.reference.ReferenceMesh`) as :func:`bench.study.scoring.score` scores a
    built-in method: the program runs ``repeats`` times (its timings' spread), the first run's
    frames are scored, and the metrics it cannot support are None (:func:`not_measured`)."""
    import tempfile
    from types import SimpleNamespace

    from isobench.bench.study.scoring import compare, trace_path
    from isobench.bench.study.spread import path_timings
    from isobench.methods.shading import Material
    material = material or Material()
    runs = []
    for _ in range(int(repeats)):
        with tempfile.TemporaryDirectory(prefix="isobench-external-") as work:
            runs.append(render_external(program, volume, iso, views, Path(work)))
    renders = []
    zero = [0.0] * len(runs)
    for i, ((hits, rgb), v) in enumerate(zip(frames_for_scoring(runs[0], material), views)):
        per = [r.frame_s[i] if r.frame_s else r.wall_s / len(views) for r in runs]
        t = {"resample_s": 0.0, "bounds_s": 0.0, "trace_s": per[0], "shade_s": 0.0,
             "total_s": per[0], "samples": {"resample_s": zero, "bounds_s": zero,
                                            "trace_s": per, "shade_s": zero, "total_s": per}}
        renders.append(SimpleNamespace(hits=hits, rgb=rgb, timings=t,
                                       grid=SimpleNamespace(plane=ImagePlane.of(volume, v))))
    result = compare(renders, trace_path(reference, views, material), views)
    result.timings.update(path_timings(renders, len(runs)))
    missing = not_measured(runs[0].has_normals, runs[0].has_rgb)
    result.metrics.update(dict.fromkeys(missing))
    result.details.update(not_measured=sorted(missing), channels=runs[0].channels,
                          external_wall_s=[r.wall_s for r in runs])
    return result
