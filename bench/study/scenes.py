"""Scenes: declarative descriptions of what to render and score (DESIGN.md, "The house").

A scene is data, a TOML file (parsed with :mod:`tomllib`) or a dict with the same keys, in the
manner of Mitsuba 3's ``load_dict``: names map to registered plugins. Keys (all but ``volume``
optional):

==================  ==============================================================================
key                 meaning (default)
==================  ==============================================================================
``name``            the scene's name (the file's stem, or the volume's name)
``description``     one sentence for the report ("")
``volume``          a phantom name (:data:`bench.volumes.phantoms.PHANTOMS`), a known volume name
                    (:data:`bench.volumes.KNOWN_VOLUMES`, e.g. ``headsq``) or a file path
                    (relative to the TOML file's folder)
``shape``           phantoms only: the S grid [nz, ny, nx] to sample (the phantom's default)
``spacing``         files and known volumes: override [dz, dy, dx] (the file's)
``iso``             the isovalue (a phantom's default isovalue; required otherwise)
``size``            image size: W, [W, H] or "WxH" (160)
``factor``          T factor of the ray-cast methods (2, the paper's Nyquist factor)
``methods``         "all" or a list of method strings (below) ("all")
``metrics``         "all" or a list of metric keys of :data:`reports.schema.METRIC_KEYS`;
                    the others are reported as null ("all")
``reference``       "analytic" (the phantom's field) or "catmull-rom" (S's interpolant)
                    (analytic for phantoms, catmull-rom otherwise)
``ref_factor``      refinement of the reference mesh over S (4)
``solver``          "robust" or "cardano" ("robust"); ``precision``: "float32" | "float64";
                    ``skip``: interval skipping (true)
``repeats``         renders of every frame, for the timings' spread (3; bench.study.spread)
``[camera]``        ``rotate`` [yaw, pitch, roll] degrees ([0, 0, 0]), ``frames`` (1), ``step``
                    degrees between frames (1.0), ``axis`` "yaw" | "pitch" | "roll" ("yaw"),
                    ``zoom`` (1.0): an animation of small rotation steps (bench.study.animation)
``[sweeps]``        optional extra series for the speed / accuracy charts:
                    ``factor`` = [1, 2, 3] T factors of ``factor_method``
                    ("catmull-rom/tricubic"), ``r2`` = [...] Hardy R^2 values (S voxel units^2)
                    of ``r2_method`` ("hardy/tricubic"), ``mesh`` = [1, 2] factors of the
                    marching-cubes competitor; ``enabled`` = false switches them off
==================  ==============================================================================

A *method string* is ``"RESAMPLE/TRACE"`` (registered names, see ``isobench methods``), with
optional parameters ``"RESAMPLE/TRACE@factor=3,r2=0.5"``; ``"marching-cubes/embree@factor=F"``
is the competitor a user would otherwise pick (marching cubes of S, or of S upsampled F times
with Catmull-Rom, traced with Embree); ``"mesh"`` is that competitor at every factor of
``sweeps.mesh`` (1 and 2 by default); ``"all"`` is every registered resampler x tracer plus
``"mesh"``. A TOML file holds one scene (top-level keys) or several (``[[scene]]`` tables).
Built-in scenes are the files in ``bench/scenes/`` (``marschner-lobb``, ``skull`` are the
defaults of ``isobench run``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from isobench.bench.study.animation import AXES, check_frames
from isobench.bench.study.scoring import METRIC_KEYS
from isobench.bench.study.spread import DEFAULT_REPEATS
from isobench.methods import registry
from isobench.methods.errors import InputError
from isobench.methods.tgrid import DEFAULT_FACTOR
from isobench.methods.view import MAX_IMAGE_SIDE, parse_size
from isobench.metrics.reference import DEFAULT_REF_FACTOR

DEFAULT_SCENES = ("marschner-lobb", "skull")
DEFAULT_SIZE = (160, 160)
MESH = ("marching-cubes", "embree")
MESH_LABEL = "marching-cubes/embree"
DEFAULT_SWEEPS = {"factor": [1.0, 2.0, 3.0], "factor_method": "catmull-rom/tricubic",
                  "r2": [0.25, 2.5], "r2_method": "hardy/tricubic", "mesh": [1.0, 2.0]}
SCENE_KEYS = ("name", "description", "volume", "shape", "spacing", "iso", "size", "factor",
              "methods", "metrics", "reference", "ref_factor", "solver", "precision", "skip",
              "camera", "sweeps", "repeats")
CAMERA_KEYS = ("rotate", "frames", "step", "axis", "zoom")
SWEEP_KEYS = ("enabled", "factor", "factor_method", "r2", "r2_method", "mesh")
REFERENCES = ("analytic", "catmull-rom")
METHOD_PARAMS = ("factor", "r2")
MAX_FACTOR = 8.0
MAX_REPEATS = 50


@dataclass(frozen=True)
class MethodSpec:
    """One method of a scene: a resampler and a tracer with their parameters.

    ``factor`` is the T factor (ray casting) or the upsampling factor of S (mesh); ``r2`` is
    Hardy's R^2 (None: Franke's default); ``series`` the chart series it belongs to;
    ``default_factor`` the scene's factor (to name the label).
    """

    resample: str
    trace: str
    factor: float = DEFAULT_FACTOR
    r2: float | None = None
    series: tuple[str, ...] = ("matrix",)
    default_factor: float = DEFAULT_FACTOR

    @property
    def kind(self) -> str:
        return "mesh" if (self.resample, self.trace) == MESH else "raycast"

    @property
    def label(self) -> str:
        """``RESAMPLE/TRACE[@factor=F,r2=R]`` (parameters that differ from the defaults; the
        mesh always names its factor)."""
        parts = []
        if self.kind == "mesh" or self.factor != self.default_factor:
            parts.append(f"factor={self.factor:g}")
        if self.r2 is not None:
            parts.append(f"r2={self.r2:g}")
        base = f"{self.resample}/{self.trace}"
        return f"{base}@{','.join(parts)}" if parts else base

    def identity(self) -> tuple:
        return (self.resample, self.trace, float(self.factor), self.r2)


@dataclass(frozen=True)
class Scene:
    """A validated scene (module docstring). Picklable: only plain values."""

    name: str
    volume: str
    iso: float | None
    description: str = ""
    shape: tuple[int, int, int] | None = None
    spacing: tuple[float, float, float] | None = None
    size: tuple[int, int] = DEFAULT_SIZE
    factor: float = DEFAULT_FACTOR
    methods: tuple[MethodSpec, ...] = ()
    metrics: tuple[str, ...] = METRIC_KEYS
    reference: str = "analytic"
    ref_factor: int = DEFAULT_REF_FACTOR
    solver: str = "robust"
    precision: str = "float32"
    skip: bool = True
    repeats: int = DEFAULT_REPEATS
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frames: int = 1
    step: float = 1.0
    axis: str = "yaw"
    zoom: float = 1.0
    sweeps: dict = field(default_factory=dict, compare=False)
    method_strings: tuple[str, ...] = ("all",)

    @property
    def is_phantom(self) -> bool:
        from isobench.bench.volumes.phantoms import PHANTOMS
        return self.volume in PHANTOMS

    def camera(self) -> dict:
        return {"rotate": list(self.rotate), "frames": self.frames, "step": self.step,
                "axis": self.axis, "zoom": self.zoom}

    def method(self, label: str) -> MethodSpec:
        for m in self.methods:
            if m.label == label:
                return m
        raise InputError(f"scene {self.name!r}: no method {label!r}")


# -- parsing helpers -----------------------------------------------------------------------

def _where(src: str, key: str) -> str:
    return f"{src}: {key}" if src else key


def _number(v, what, positive=False, integer=False):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if ok and integer:
        ok = int(v) == v
    if ok and positive:
        ok = v > 0
    if not ok:
        kind = "a positive " if positive else "a "
        kind += "integer" if integer else "number"
        raise InputError(f"{what}: expected {kind}, got {v!r}")
    return int(v) if integer else float(v)


def _numbers(v, n, what, positive=False, integer=False):
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise InputError(f"{what}: expected a list of {n} numbers, got {v!r}")
    return tuple(_number(x, what, positive, integer) for x in v)


def _size(v, what):
    if isinstance(v, str):
        return parse_size(v, what)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v, v]
    w, h = _numbers(v, 2, what, positive=True, integer=True)
    if max(w, h) > MAX_IMAGE_SIDE:
        raise InputError(f"{what}: expected sides up to {MAX_IMAGE_SIDE}, got {v!r}")
    return w, h


def _choice(v, choices, what):
    if v not in choices:
        raise InputError(f"{what}: expected one of {', '.join(choices)}, got {v!r}")
    return v


def _check_keys(d, allowed, what):
    if not isinstance(d, dict):
        raise InputError(f"{what}: expected a table of keys, got {type(d).__name__}")
    extra = [k for k in d if k not in allowed]
    if extra:
        raise InputError(f"{what}: unknown key {extra[0]!r}; expected some of "
                         f"{', '.join(allowed)}")


def parse_method(text: str, default_factor: float = DEFAULT_FACTOR,
                 what: str = "methods") -> MethodSpec:
    """A :class:`MethodSpec` from ``"RESAMPLE/TRACE[@factor=F,r2=R]"`` (module docstring);
    the resampler and tracer must be registered (or be the mesh competitor)."""
    if not isinstance(text, str) or "/" not in text:
        raise InputError(f"{what}: expected 'RESAMPLE/TRACE[@factor=F,r2=R]', 'mesh' or "
                         f"'all', got {text!r}")
    base, _, opts = text.strip().partition("@")
    resample, _, trace = base.partition("/")
    resample, trace = resample.strip(), trace.strip()
    if (resample, trace) != MESH:
        if resample == MESH[0] or trace == MESH[1]:
            raise InputError(f"{what} {text!r}: the mesh competitor is {MESH_LABEL!r}")
        registry.get_resampler(resample)
        registry.get_tracer(trace)
    params = {}
    for item in filter(None, (s.strip() for s in opts.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or key not in METHOD_PARAMS:
            raise InputError(f"{what} {text!r}: expected parameters key=value with key one of "
                             f"{', '.join(METHOD_PARAMS)}, got {item!r}")
        try:
            num = float(val)
        except ValueError:
            num = math.nan
        if not (math.isfinite(num) and num > 0):
            raise InputError(f"{what} {text!r}: {key} must be a positive number, got {val!r}")
        params[key] = num
    factor = params.get("factor", 1.0 if (resample, trace) == MESH else default_factor)
    if factor > MAX_FACTOR:
        raise InputError(f"{what} {text!r}: factor must be at most {MAX_FACTOR:g}")
    if (resample, trace) == MESH and factor != int(factor):
        raise InputError(f"{what} {text!r}: the mesh's factor must be an integer")
    if "r2" in params and resample != "hardy":
        raise InputError(f"{what} {text!r}: r2 applies to the hardy resampler only")
    return MethodSpec(resample, trace, float(factor), params.get("r2"), ("matrix",),
                      float(default_factor))


def _all_methods(default_factor) -> list[str]:
    registry.load_entry_points()
    return [f"{r}/{t}" for r in registry.RESAMPLERS for t in registry.TRACERS] + ["mesh"]


def expand_methods(items, default_factor: float, sweeps: dict, what: str = "methods"
                   ) -> tuple[MethodSpec, ...]:
    """The scene's methods: ``items`` ("all" or a list of method strings, "mesh", "all") and
    the sweep series of ``sweeps`` (empty to skip), deduplicated, in order. A method in
    several series keeps one entry with all their names."""
    if isinstance(items, str):
        items = [items]
    if not isinstance(items, (list, tuple)) or not items:
        raise InputError(f"{what}: expected 'all' or a non-empty list of method strings, "
                         f"got {items!r}")
    specs: list[MethodSpec] = []
    mesh_factors = sweeps.get("mesh", DEFAULT_SWEEPS["mesh"]) or DEFAULT_SWEEPS["mesh"]

    def add(spec: MethodSpec, series: str):
        for i, s in enumerate(specs):
            if s.identity() == spec.identity():
                if series not in s.series:
                    specs[i] = replace(s, series=s.series + (series,))
                return
        specs.append(replace(spec, series=(series,)))

    for item in items:
        if not isinstance(item, str):
            raise InputError(f"{what}: expected method strings, got {item!r}")
        names = _all_methods(default_factor) if item.strip() == "all" else [item.strip()]
        for name in names:
            if name == "mesh":
                for f in mesh_factors:
                    add(parse_method(f"{MESH_LABEL}@factor={f:g}", default_factor, what), "mesh")
            else:
                spec = parse_method(name, default_factor, what)
                add(spec, "mesh" if spec.kind == "mesh" else "matrix")
    if sweeps:
        base = parse_method(sweeps["factor_method"], default_factor, f"{what}: sweeps")
        for f in sweeps.get("factor", []):
            add(replace(base, factor=float(f)), "factor")
        base = parse_method(sweeps["r2_method"], default_factor, f"{what}: sweeps")
        if base.resample != "hardy":
            raise InputError(f"sweeps.r2_method: expected a hardy/... method, got "
                             f"{sweeps['r2_method']!r}")
        from isobench.methods.resamplers.hardy import default_r2
        add(base, "r2")                       # Franke's default R^2 belongs to the series
        for r2 in sweeps.get("r2", []):
            if not math.isclose(r2, default_r2()):
                add(replace(base, r2=float(r2)), "r2")
    return tuple(specs)


def _parse_sweeps(d, src) -> dict:
    if d is None or d is False:
        return {}
    if d is True:
        d = {}
    _check_keys(d, SWEEP_KEYS, _where(src, "sweeps"))
    if d.get("enabled", True) is False:
        return {}
    if "enabled" in d and not isinstance(d["enabled"], bool):
        raise InputError(f"{_where(src, 'sweeps.enabled')}: expected true or false")
    out = dict(DEFAULT_SWEEPS)
    for key in ("factor", "r2", "mesh"):
        if key in d:
            v = d[key]
            if not isinstance(v, list):
                raise InputError(f"{_where(src, 'sweeps.' + key)}: expected a list of numbers, "
                                 f"got {v!r}")
            out[key] = [_number(x, _where(src, f"sweeps.{key}"), positive=True) for x in v]
    for key in ("factor_method", "r2_method"):
        if key in d:
            if not isinstance(d[key], str):
                raise InputError(f"{_where(src, 'sweeps.' + key)}: expected a method string")
            out[key] = d[key]
    return out


def scene_from_dict(d: dict, name: str | None = None, base_dir: Path | None = None,
                    src: str = "", overrides: dict | None = None) -> Scene:
    """Validate a scene dict (module docstring) and return a :class:`Scene`.

    ``name`` is the fallback name, ``base_dir`` resolves relative volume paths, ``src`` names
    the dict's origin in messages (e.g. the TOML file), ``overrides`` replaces keys (the CLI's
    ``--iso``, ``--size``, ...: keys of the dict or of the camera table). Bad input raises
    :class:`methods.errors.InputError` naming the key and what was expected.
    """
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES

    _check_keys(d, SCENE_KEYS, src or "scene")
    d = dict(d)
    cam = dict(d.pop("camera", {}) or {})
    _check_keys(cam, CAMERA_KEYS, _where(src, "camera"))
    for k, v in (overrides or {}).items():
        if v is None:
            continue
        if k == "sweeps" and v is True and isinstance(d.get("sweeps"), dict):
            d["sweeps"] = {**d["sweeps"], "enabled": True}
        else:
            (cam if k in CAMERA_KEYS else d)[k] = v
    volume = d.get("volume")
    if not isinstance(volume, str) or not volume:
        raise InputError(f"{_where(src, 'volume')}: expected a phantom name, a known volume "
                         f"name or a file path, got {volume!r}")
    is_phantom = volume in PHANTOMS
    if not is_phantom and volume not in KNOWN_VOLUMES:
        path = Path(volume).expanduser()
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.exists():
            raise InputError(f"{_where(src, 'volume')}: {volume!r} is neither a phantom "
                             f"({', '.join(PHANTOMS)}), a known volume "
                             f"({', '.join(KNOWN_VOLUMES)}) nor an existing file")
        volume = str(path.resolve())
    sc_name = d.get("name", name or Path(volume).name.split(".")[0])
    if not isinstance(sc_name, str) or not sc_name.strip() or "/" in sc_name:
        raise InputError(f"{_where(src, 'name')}: expected a name without '/', got {sc_name!r}")
    shape = None
    if "shape" in d:
        if not is_phantom:
            raise InputError(f"{_where(src, 'shape')}: applies to phantoms only ({volume!r} "
                             f"is data; its shape is the file's)")
        shape = _numbers(d["shape"], 3, _where(src, "shape"), positive=True, integer=True)
        if min(shape) < 4:
            raise InputError(f"{_where(src, 'shape')}: expected at least 4 samples per axis")
    spacing = None
    if "spacing" in d:
        if is_phantom:
            raise InputError(f"{_where(src, 'spacing')}: a phantom's spacing is fixed")
        spacing = _numbers(d["spacing"], 3, _where(src, "spacing"), positive=True)
    iso = d.get("iso")
    if iso is None:
        if not is_phantom:
            raise InputError(f"{_where(src, 'iso')}: volume {volume!r} needs an isovalue "
                             f"(iso = ... in the scene, or --iso)")
        iso = PHANTOMS[volume].default_iso
    iso = _number(iso, _where(src, "iso"))
    factor = _number(d.get("factor", DEFAULT_FACTOR), _where(src, "factor"), positive=True)
    if factor > MAX_FACTOR:
        raise InputError(f"{_where(src, 'factor')}: expected at most {MAX_FACTOR:g}, got "
                         f"{factor!r}")
    size = _size(d.get("size", list(DEFAULT_SIZE)), _where(src, "size"))
    metrics = d.get("metrics", "all")
    if metrics == "all":
        metrics = METRIC_KEYS
    if isinstance(metrics, str) or not isinstance(metrics, (list, tuple)) or not metrics:
        raise InputError(f"{_where(src, 'metrics')}: expected 'all' or a list of "
                         f"{', '.join(METRIC_KEYS)}, got {metrics!r}")
    for m in metrics:
        _choice(m, METRIC_KEYS, _where(src, "metrics"))
    reference = _choice(d.get("reference", "analytic" if is_phantom else "catmull-rom"),
                        REFERENCES, _where(src, "reference"))
    if reference == "analytic" and not is_phantom:
        raise InputError(f"{_where(src, 'reference')}: 'analytic' needs a phantom; use "
                         f"'catmull-rom' for data")
    ref_factor = _number(d.get("ref_factor", DEFAULT_REF_FACTOR), _where(src, "ref_factor"),
                         positive=True, integer=True)
    if ref_factor > 8:
        raise InputError(f"{_where(src, 'ref_factor')}: expected at most 8, got {ref_factor}")
    solver = _choice(d.get("solver", "robust"), ("robust", "cardano"), _where(src, "solver"))
    precision = _choice(d.get("precision", "float32"), ("float32", "float64"),
                        _where(src, "precision"))
    skip = d.get("skip", True)
    if not isinstance(skip, bool):
        raise InputError(f"{_where(src, 'skip')}: expected true or false, got {skip!r}")
    repeats = _number(d.get("repeats", DEFAULT_REPEATS), _where(src, "repeats"),
                      positive=True, integer=True)
    if repeats > MAX_REPEATS:
        raise InputError(f"{_where(src, 'repeats')}: expected at most {MAX_REPEATS}, got "
                         f"{repeats}")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise InputError(f"{_where(src, 'description')}: expected a string")
    rotate = _numbers(cam.get("rotate", [0.0, 0.0, 0.0]), 3, _where(src, "camera.rotate"))
    frames = check_frames(cam.get("frames", 1), _where(src, "camera.frames"))
    step = _number(cam.get("step", 1.0), _where(src, "camera.step"))
    axis = _choice(cam.get("axis", "yaw"), AXES, _where(src, "camera.axis"))
    zoom = _number(cam.get("zoom", 1.0), _where(src, "camera.zoom"), positive=True)
    sweeps = _parse_sweeps(d.get("sweeps"), src)
    items = d.get("methods", "all")
    methods = expand_methods(items, factor, sweeps, _where(src, "methods"))
    return Scene(name=sc_name.strip(), volume=volume, iso=iso, description=description,
                 shape=shape, spacing=spacing, size=size, factor=factor, methods=methods,
                 metrics=tuple(metrics), reference=reference, ref_factor=ref_factor,
                 solver=solver, precision=precision, skip=skip, repeats=repeats,
                 rotate=rotate, frames=frames,
                 step=step, axis=axis, zoom=zoom, sweeps=sweeps,
                 method_strings=tuple([items] if isinstance(items, str) else items))


def read_toml(path) -> dict:
    """Parse a TOML file; a syntax error becomes one :class:`InputError` line."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"scene {str(path)!r}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"scene {str(path)!r}: is a directory, expected a .toml file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"scene {str(path)!r}: invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"scene {str(path)!r}: invalid TOML: not UTF-8 text") from None


def load_scenes(path, overrides: dict | None = None) -> list[Scene]:
    """The scenes of a TOML file: one (top-level keys) or several (``[[scene]]``)."""
    path = Path(path)
    data = read_toml(path)
    src = str(path)
    if "scene" in data:
        if set(data) != {"scene"} or not isinstance(data["scene"], list):
            raise InputError(f"{src}: expected either top-level scene keys or [[scene]] tables "
                             f"only")
        return [scene_from_dict(d, None, path.parent, f"{src} [[scene]] #{i + 1}", overrides)
                for i, d in enumerate(data["scene"])]
    return [scene_from_dict(data, path.stem, path.parent, src, overrides)]


def builtin_scene_dir():
    return resources.files("isobench.bench") / "scenes"


def builtin_scenes() -> dict[str, Path]:
    """Name -> path of the built-in scene files (``bench/scenes/*.toml``)."""
    folder = Path(str(builtin_scene_dir()))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def resolve(items, overrides: dict | None = None) -> list[Scene]:
    """The scenes named by the ``isobench run`` arguments ``items``: each a ``.toml`` file, a
    built-in scene name, or a volume (phantom, known name or file: a scene of its own with the
    CLI's ``overrides``). No items: the default scenes (:data:`DEFAULT_SCENES`). Scene names
    must be unique."""
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES

    builtins = builtin_scenes()
    items = list(items) or list(DEFAULT_SCENES)
    scenes: list[Scene] = []
    for item in items:
        if item.lower().endswith(".toml"):
            scenes += load_scenes(item, overrides)
        elif item in builtins:
            scenes += load_scenes(builtins[item], overrides)
        elif item in PHANTOMS or item in KNOWN_VOLUMES or Path(item).expanduser().exists():
            scenes.append(scene_from_dict({"volume": item}, None, None, item, overrides))
        else:
            raise InputError(f"scene {item!r}: not a .toml file, a built-in scene "
                             f"({', '.join(builtins)}), a phantom ({', '.join(PHANTOMS)}), a "
                             f"known volume ({', '.join(KNOWN_VOLUMES)}) or an existing file")
    names = [s.name for s in scenes]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise InputError(f"scenes: the name {dup!r} is used twice; give one of them another "
                         f"name (name = ... in its TOML)")
    return scenes


def scene_to_dict(scene: Scene) -> dict:
    """A plain dict that :func:`scene_from_dict` turns back into ``scene`` (its methods listed
    by label, the sweeps already expanded into them): what a baseline stores."""
    d = {"name": scene.name, "description": scene.description, "volume": scene.volume,
         "iso": scene.iso, "size": list(scene.size), "factor": scene.factor,
         "methods": [m.label for m in scene.methods], "metrics": list(scene.metrics),
         "reference": scene.reference, "ref_factor": scene.ref_factor, "solver": scene.solver,
         "precision": scene.precision, "skip": scene.skip, "repeats": scene.repeats,
         "camera": scene.camera(), "sweeps": False}
    if scene.shape is not None:
        d["shape"] = list(scene.shape)
    if scene.spacing is not None:
        d["spacing"] = list(scene.spacing)
    return d
