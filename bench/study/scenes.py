"""Scenes: declarative descriptions of what to render and score (DESIGN.md, "The house").

A scene is data, a TOML file (read by :mod:`bench.study.scene_files`) or a dict with the same
keys, in the manner of Mitsuba 3's ``load_dict``: names map to registered plugins. Keys (all but
``volume`` optional):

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
``iso``             the isovalue (a phantom's or known volume's default isovalue; required
                    for files)
``size``            image size: W, [W, H] or "WxH" (256: :data:`methods.defaults.DEFAULT_SIZE`,
                    the default of every command)
``factor``          T factor of the ray-cast methods (2, the paper's Nyquist factor)
``methods``         "all" or a list of method strings (below) ("all")
``metrics``         "all" or a list of metric keys of :data:`reports.schema.METRIC_KEYS`;
                    the others are reported as null ("all")
``decimate``        data only: truth by decimation, the methods see every D-th sample of the
                    volume (spacing times D) and the reference is built from the full
                    resolution (:func:`bench.volumes.sources.decimate_volume`); 1 = off
                    (2 for data; phantoms keep their analytic truth and take ``shape``)
``prefilter``       "none" or "gaussian:SIGMA" (SIGMA in full-resolution voxels): an
                    antialiasing filter applied before decimating ("none")
``invert``          true: the solid is {f < iso} instead of {f > iso} (a distance field's
                    inside): S, the isovalue and a phantom's field are negated, so ``iso`` is
                    given in the volume's own units and the scene's stored ``iso`` is -iso
                    (false)
``reference``       "analytic" (the phantom's field), "decimated" (the full-resolution data),
                    "neutral" (the quintic B-spline of S, :mod:`metrics.fields`) or
                    "catmull-rom" (S's Catmull-Rom interpolant: explicit opt-in only; it is
                    the catmull-rom and tricubic methods' own) (analytic for phantoms,
                    decimated for data with ``decimate`` > 1, neutral otherwise)
``crop``            the report's zoom window [row, col, size] in image pixels (default: the
                    32 x 32 window where the methods disagree most, chosen by the run)
``ref_factor``      refinement of the reference mesh over S (4; ``decimate`` for decimated
                    truth, so the mesh is marching cubes of the full-resolution samples)
``solver``          a registered root solver ("robust"); ``precision``: "float32" | "float64";
                    ``skip``: interval skipping (true)
``gradient``        the shading normals of the ray-cast methods that name none themselves:
                    "analytic" | "central" (:mod:`methods.gradients`) ("analytic")
``repeats``         renders of every frame, for the timings' spread (3; bench.study.spread)
``[camera]``        ``rotate`` [yaw, pitch, roll] degrees and ``zoom`` (the volume's default
                    camera, :func:`bench.volumes.sources.default_camera`), ``frames`` (1 for
                    phantoms, 6 for data), ``step``
                    degrees between frames (1.0), ``axis`` "yaw" | "pitch" | "roll" ("yaw"),
                    an animation of small rotation steps (bench.study.animation)
``[sweeps]``        optional extra series for the speed / accuracy charts:
                    ``factor`` = [1, 2, 3] T factors of ``factor_method``
                    ("catmull-rom/tricubic"), ``mesh`` = [1, 2] factors of the marching-cubes
                    competitor; ``NAME`` = [...] values of a resampler or tracer parameter
                    that declares sweep values (Hardy's ``r2``, the adaptive ``tol``;
                    ``isobench methods`` lists the suggested values) for ``NAME_method``
                    (``RESAMPLE/tricubic``, ``catmull-rom/TRACE``), only where named;
                    ``enabled`` = false switches them off
``[external]``      ``NAME = "COMMAND TEMPLATE"``: external renderers judged like the methods,
                    as ``external:NAME`` (:mod:`bench.study.external`: placeholders ``{volume}``,
                    ``{volume_npy}``, ``{iso}``, ``{cameras}``, ``{out}``; no shell)
==================  ==============================================================================

A *method string* is ``"RESAMPLE/TRACE"`` (registered names, see ``isobench methods``), with
optional parameters ``"RESAMPLE/TRACE@factor=3,NAME=V"`` (the T factor, ``gradient=central``
for the normals and the resampler's declared parameters, ``isobench methods``);
``"marching-cubes/embree@factor=F"``
is the competitor a user would otherwise pick, the plain pipeline a user writes
(:func:`bench.study.mesh_peers.skimage_mesh`): scikit-image's marching cubes of S (F = 1), or of
S upsampled F times with Catmull-Rom (F > 1), with its own vertex normals, traced with Embree.
It is a user's mesh, not the reference's: no padding, so no caps where the surface meets S's
faces (a ray into such a cut sees through the opening, where the methods and the reference see
the face), no borrowed gradient, no depth polish. ``"mesh"`` is that competitor at every factor of
``sweeps.mesh`` (1 and 2 by default); ``"all"`` is every registered resampler x tracer plus
``"mesh"``. A TOML file holds one scene (top-level keys) or several (``[[scene]]`` tables).
Built-in scenes are the files in ``bench/scenes/`` (``marschner-lobb``, ``skull`` and ``cthead``
are the defaults of ``isobench run``; ``cthead`` needs the data folder and is skipped with one
printed line where it is absent).
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field, replace
from pathlib import Path

from isobench.bench.study.animation import AXES, check_frames
from isobench.bench.study.scoring import METRIC_KEYS
from isobench.bench.study.spread import DEFAULT_REPEATS
from isobench.methods import registry
from isobench.methods.defaults import DEFAULT_SIZE as DEFAULT_IMAGE_SIDE
from isobench.methods.defaults import GRADIENTS
from isobench.methods.errors import InputError
from isobench.methods.gradients import check_gradient
from isobench.methods.tgrid import DEFAULT_FACTOR
from isobench.methods.view import MAX_IMAGE_SIDE, parse_size
from isobench.metrics import REFERENCE_KINDS
from isobench.metrics.reference import DEFAULT_REF_FACTOR

DEFAULT_SCENES = ("marschner-lobb", "skull", "cthead")
DATA_FRAMES = 6
DEFAULT_DECIMATE = 2
DEFAULT_SIZE = (DEFAULT_IMAGE_SIDE, DEFAULT_IMAGE_SIDE)
MESH = ("marching-cubes", "embree")
#: the resample name of an external method (its trace is the program's name; bench.study.external)
EXTERNAL = "external"
MESH_LABEL = "marching-cubes/embree"
#: the sweeps of every scene with a ``[sweeps]`` table; a declared parameter's series (Hardy's
#: ``r2``, the adaptive ``tol``) runs where the scene names it (:func:`default_sweeps`)
DEFAULT_SWEEPS = {"factor": [1.0, 2.0, 3.0], "factor_method": "catmull-rom/tricubic",
                  "mesh": [1.0, 2.0]}
SCENE_KEYS = ("name", "description", "volume", "shape", "spacing", "iso", "size", "factor",
              "methods", "metrics", "reference", "ref_factor", "solver", "precision", "skip",
              "camera", "sweeps", "decimate", "prefilter", "repeats", "external", "crop", "invert",
              "gradient")
CAMERA_KEYS = ("rotate", "frames", "step", "axis", "zoom")
SWEEP_KEYS = ("enabled", "factor", "factor_method", "mesh")
REFERENCES = REFERENCE_KINDS
MAX_FACTOR = 8.0
MAX_REPEATS = 50


@dataclass(frozen=True)
class MethodSpec:
    """One method of a scene: a resampler and a tracer with their parameters.

    ``resample`` and ``trace`` are registered names (checked when the scene is read; the specs
    are :attr:`resampler` and :attr:`tracer`); ``factor`` is the T factor (ray casting) or the
    upsampling factor of S (mesh); ``params`` the resampler's declared parameters given in the
    scene, as sorted ``(name, value)`` pairs (the others take their defaults); ``series`` the
    chart series it belongs to; ``default_factor`` the scene's factor (to name the label);
    ``gradient`` the shading normals' estimator (:mod:`methods.gradients`; ray casting only).
    """

    resample: str
    trace: str
    factor: float = DEFAULT_FACTOR
    params: tuple[tuple[str, float], ...] = ()
    series: tuple[str, ...] = ("matrix",)
    default_factor: float = DEFAULT_FACTOR
    command: tuple[str, ...] = ()
    gradient: str = GRADIENTS[0]

    @property
    def kind(self) -> str:
        if self.resample == EXTERNAL:
            return "external"
        return "mesh" if (self.resample, self.trace) == MESH else "raycast"

    @property
    def resampler(self):
        return registry.get_resampler(self.resample)

    @property
    def tracer(self):
        return registry.get_tracer(self.trace)

    @property
    def label(self) -> str:
        """``RESAMPLE/TRACE[@factor=F,NAME=V...]`` (parameters that differ from the defaults;
        the mesh always names its factor); ``external:NAME`` for an external program."""
        if self.kind == "external":
            return f"{EXTERNAL}:{self.trace}"
        parts = []
        if self.kind == "mesh" or self.factor != self.default_factor:
            parts.append(f"factor={self.factor:g}")
        if self.gradient != GRADIENTS[0]:
            parts.append(f"gradient={self.gradient}")
        parts += [f"{k}={v:g}" for k, v in self.params]
        base = f"{self.resample}/{self.trace}"
        return f"{base}@{','.join(parts)}" if parts else base

    def identity(self) -> tuple:
        return (self.resample, self.trace, float(self.factor), self.params, self.command,
                self.gradient)

    def split_params(self) -> tuple[dict, dict]:
        """The given parameters as ``(the resampler's, the tracer's)``."""
        own = {p.name for p in self.tracer.params}
        return ({k: v for k, v in self.params if k not in own},
                {k: v for k, v in self.params if k in own})

    def with_param(self, name: str, value: float) -> MethodSpec:
        params = dict(self.params)
        params[name] = float(value)
        return replace(self, params=tuple(sorted(params.items())))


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
    decimate: int = 1
    prefilter: str = "none"
    method_strings: tuple[str, ...] = ("all",)
    #: S and the isovalue negated (the solid {f < iso} of the volume's own values)
    invert: bool = False
    crop: tuple[int, int, int] | None = field(default=None, compare=False)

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


def _method_options(text: str, opts: str, what: str) -> dict:
    params = {}
    for item in filter(None, (o.strip() for o in opts.split(","))):
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise InputError(f"{what} {text!r}: expected parameters key=value, got {item!r}")
        try:
            params[key] = float(val)
        except ValueError:
            params[key] = val.strip()
    return params


def parse_method(text: str, default_factor: float = DEFAULT_FACTOR,
                 what: str = "methods", default_gradient: str = GRADIENTS[0]) -> MethodSpec:
    """A :class:`MethodSpec` from ``"RESAMPLE/TRACE[@factor=F,gradient=G,NAME=V...]"`` (module
    docstring): the resampler and tracer must be registered (or be the mesh competitor), each
    NAME a parameter the resampler declares, checked by its spec; G (default
    ``default_gradient``) one of :data:`methods.defaults.GRADIENTS`."""
    if not isinstance(text, str) or "/" not in text:
        raise InputError(f"{what}: expected 'RESAMPLE/TRACE[@factor=F,NAME=V]', 'mesh' or "
                         f"'all', got {text!r}")
    base, _, opts = text.strip().partition("@")
    resample, _, trace = base.partition("/")
    resample, trace = resample.strip(), trace.strip()
    params = _method_options(text, opts, what)
    factor = params.pop("factor", 1.0 if (resample, trace) == MESH else default_factor)
    gradient = GRADIENTS[0] if (resample, trace) == MESH else params.pop("gradient",
                                                                         default_gradient)
    if not (isinstance(factor, float) and math.isfinite(factor) and factor > 0):
        raise InputError(f"{what} {text!r}: factor must be a positive number, got {factor!r}")
    if factor > MAX_FACTOR:
        raise InputError(f"{what} {text!r}: factor must be at most {MAX_FACTOR:g}")
    if (resample, trace) == MESH:
        if factor != int(factor):
            raise InputError(f"{what} {text!r}: the mesh's factor must be an integer")
        if params:
            raise InputError(f"{what} {text!r}: the mesh takes only factor")
    else:
        if resample == MESH[0] or trace == MESH[1]:
            raise InputError(f"{what} {text!r}: the mesh competitor is {MESH_LABEL!r}")
        own = {p.name for p in registry.get_tracer(trace).params}
        try:
            registry.get_resampler(resample).check_tracer(trace)
            gradient = check_gradient(gradient)
            params = {**registry.get_resampler(resample).check_params(
                {k: v for k, v in params.items() if k not in own}),
                **registry.get_tracer(trace).check_params(
                    {k: v for k, v in params.items() if k in own})}
        except InputError as exc:
            raise InputError(f"{what} {text!r}: {exc}") from None
    return MethodSpec(resample, trace, float(factor), tuple(sorted(params.items())),
                      ("matrix",), float(default_factor), gradient=gradient)


def _all_methods(default_factor) -> list[str]:
    registry.load_entry_points()
    return [f"{r}/{t}" for r, spec in registry.RESAMPLERS.items() for t in registry.TRACERS
            if spec.pairs_with(t)] + ["mesh"]


def param_sweeps() -> dict[str, str]:
    """Parameter name -> its default series' method (``RESAMPLE/tricubic`` for a resampler's,
    ``catmull-rom/TRACE`` for a tracer's, e.g. the adaptive TOL), for every declared parameter
    with sweep values (:attr:`methods.registry.Param.sweep`)."""
    registry.load_entry_points()
    out = {p.name: f"{spec.name}/tricubic" for spec in registry.RESAMPLERS.values()
           for p in spec.params if p.sweep}
    out.update({p.name: f"catmull-rom/{spec.name}" for spec in registry.TRACERS.values()
                for p in spec.params if p.sweep})
    return out


def _declared(method: MethodSpec, name: str):
    """The :class:`~methods.registry.Param` ``name`` of the method's resampler or tracer."""
    for spec in (method.resampler, method.tracer):
        if name in {p.name for p in spec.params}:
            return spec.param(name)
    return None


def default_sweeps() -> dict:
    """The sweeps of a scene that asks for them without values (module docstring)."""
    out = dict(DEFAULT_SWEEPS)
    for name, method in param_sweeps().items():
        # a parameter's series runs where the scene names it (NAME = [...]): a plugin's
        # declared sweep adds no rows to scenes that did not ask for it
        out[name] = []
        out[f"{name}_method"] = method
    return out


def expand_methods(items, default_factor: float, sweeps: dict, what: str = "methods",
                   gradient: str = GRADIENTS[0]) -> tuple[MethodSpec, ...]:
    """The scene's methods: ``items`` ("all" or a list of method strings, "mesh", "all") and
    the sweep series of ``sweeps`` (empty to skip), deduplicated, in order. A method in
    several series keeps one entry with all their names. ``gradient``: the normals of the
    ray-cast methods that name none."""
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
                spec = parse_method(name, default_factor, what, gradient)
                add(spec, "mesh" if spec.kind == "mesh" else "matrix")
    if sweeps:
        base = parse_method(sweeps["factor_method"], default_factor, f"{what}: sweeps",
                            gradient)
        for f in sweeps.get("factor", []):
            add(replace(base, factor=float(f)), "factor")
        for name in _swept_params(sweeps):
            _add_param_series(add, name, sweeps, default_factor, what, gradient)
    return tuple(specs)


def external_methods(table, what: str = "external") -> tuple[MethodSpec, ...]:
    """The scene's external programs (``[external]``: ``NAME = "COMMAND TEMPLATE"``,
    :mod:`bench.study.external`) as methods ``external:NAME``; None or empty: none."""
    from isobench.bench.study.external import parse_external
    if not table:
        return ()
    if not isinstance(table, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                              for k, v in table.items()):
        raise InputError(f"{what}: expected a table NAME = \"COMMAND TEMPLATE\", got {table!r}")
    out = []
    for name, command in table.items():
        prog = parse_external(command, name, f"{what}.{name}")
        out.append(MethodSpec(EXTERNAL, prog.name, 1.0, (), ("external",), 1.0, prog.template))
    return tuple(out)


def _swept_params(sweeps: dict) -> list[str]:
    return [k for k in sweeps if k not in SWEEP_KEYS and not k.endswith("_method")]


def _add_param_series(add, name: str, sweeps: dict, default_factor: float, what: str,
                      gradient: str = GRADIENTS[0]) -> None:
    """The series of parameter ``name``: its method at the default and at each swept value;
    none for an empty list of values (as ``factor = []``)."""
    if not sweeps.get(name):
        return
    key = f"{name}_method"
    base = parse_method(sweeps.get(key, ""), default_factor, f"{what}: sweeps.{key}", gradient)
    param = _declared(base, name)
    if param is None:
        raise InputError(f"sweeps.{key}: expected a method whose resampler or tracer declares "
                         f"{name!r}, got {sweeps.get(key)!r}")
    default = param.default_for()
    add(base, name)                           # the default value belongs to the series
    for v in sweeps.get(name, []):
        if not math.isclose(v, default):
            add(base.with_param(name, param.check(v, name)), name)


def _parse_sweeps(d, src) -> dict:
    if d is None or d is False:
        return {}
    if d is True:
        d = {}
    params = param_sweeps()
    allowed = SWEEP_KEYS + tuple(params) + tuple(f"{k}_method" for k in params)
    _check_keys(d, allowed, _where(src, "sweeps"))
    if d.get("enabled", True) is False:
        return {}
    if "enabled" in d and not isinstance(d["enabled"], bool):
        raise InputError(f"{_where(src, 'sweeps.enabled')}: expected true or false")
    out = default_sweeps()
    for key in ("factor", "mesh", *params):
        if key in d:
            v = d[key]
            if not isinstance(v, list):
                raise InputError(f"{_where(src, 'sweeps.' + key)}: expected a list of numbers, "
                                 f"got {v!r}")
            # a parameter's values are checked by its own spec (the adaptive TOL may be 0)
            out[key] = [_number(x, _where(src, f"sweeps.{key}"), positive=key not in params)
                        for x in v]
    for key in ("factor_method", *(f"{k}_method" for k in params)):
        if key in d:
            if not isinstance(d[key], str):
                raise InputError(f"{_where(src, 'sweeps.' + key)}: expected a method string")
            out[key] = d[key]
    return out


def _truth_keys(d, is_phantom: bool, src: str) -> tuple[int, str]:
    """The scene's ``decimate`` and ``prefilter`` keys (module docstring), validated."""
    from isobench.bench.volumes.sources import parse_prefilter
    decimate = _number(d.get("decimate", 1 if is_phantom else DEFAULT_DECIMATE),
                       _where(src, "decimate"), positive=True, integer=True)
    if is_phantom and decimate != 1:
        raise InputError(f"{_where(src, 'decimate')}: phantoms keep their analytic truth; "
                         f"choose their resolution with shape = [...], got decimate = "
                         f"{decimate}")
    if decimate > 8:
        raise InputError(f"{_where(src, 'decimate')}: expected at most 8, got {decimate}")
    prefilter = d.get("prefilter", "none")
    try:
        parse_prefilter(prefilter)
    except InputError:
        raise InputError(f"{_where(src, 'prefilter')}: expected 'none' or 'gaussian:SIGMA' "
                         f"with SIGMA > 0 (full-resolution voxels), got {prefilter!r}") from None
    if prefilter != "none" and decimate == 1:
        raise InputError(f"{_where(src, 'prefilter')}: applies only with decimate >= 2")
    return int(decimate), prefilter


def scene_from_dict(d: dict, name: str | None = None, base_dir: Path | None = None,
                    src: str = "", overrides: dict | None = None) -> Scene:
    """Validate a scene dict (module docstring) and return a :class:`Scene`.

    ``name`` is the fallback name, ``base_dir`` resolves relative volume paths, ``src`` names
    the dict's origin in messages (e.g. the TOML file), ``overrides`` replaces keys (the CLI's
    ``--iso``, ``--size``, ...: keys of the dict or of the camera table). Bad input raises
    :class:`methods.errors.InputError` naming the key and what was expected.
    """
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES, default_camera, default_iso

    _check_keys(d, SCENE_KEYS, src or "scene")
    d = dict(d)
    cam = dict(d.pop("camera", {}) or {})
    _check_keys(cam, CAMERA_KEYS, _where(src, "camera"))
    for k, v in (overrides or {}).items():
        if v is None:
            continue
        if k == "sweeps" and v is True and isinstance(d.get("sweeps"), dict):
            d["sweeps"] = {**d["sweeps"], "enabled": True}
        elif k == "external" and isinstance(d.get("external"), dict):
            d["external"] = {**d["external"], **v}            # the command line's are added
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
        iso = default_iso(volume)
        if iso is None:
            raise InputError(f"{_where(src, 'iso')}: volume {volume!r} needs an isovalue "
                             f"(iso = ... in the scene, or --iso)")
    iso = _number(iso, _where(src, "iso"))
    invert = d.get("invert", False)
    if not isinstance(invert, bool):
        raise InputError(f"{_where(src, 'invert')}: expected true or false, got {invert!r}")
    if invert:
        iso = -iso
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
    decimate, prefilter = _truth_keys(d, is_phantom, src)
    reference = _choice(d.get("reference", "analytic" if is_phantom else
                              "decimated" if decimate > 1 else "neutral"),
                        REFERENCES, _where(src, "reference"))
    if reference == "analytic" and not is_phantom:
        raise InputError(f"{_where(src, 'reference')}: 'analytic' needs a phantom; use "
                         f"'decimated' (with decimate >= 2) or 'neutral' for data")
    if reference == "decimated" and decimate < 2:
        raise InputError(f"{_where(src, 'reference')}: 'decimated' needs decimate >= 2 (the "
                         f"methods see every D-th sample), got decimate = {decimate}")
    ref_factor = _number(d.get("ref_factor", decimate if reference == "decimated"
                               else DEFAULT_REF_FACTOR), _where(src, "ref_factor"),
                         positive=True, integer=True)
    if ref_factor > 8:
        raise InputError(f"{_where(src, 'ref_factor')}: expected at most 8, got {ref_factor}")
    solver = _choice(d.get("solver", "robust"), registry.solver_names(), _where(src, "solver"))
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
    cam_rotate, cam_zoom = default_camera(volume)
    rotate = _numbers(cam.get("rotate", list(cam_rotate)), 3, _where(src, "camera.rotate"))
    frames = check_frames(cam.get("frames", 1 if is_phantom else DATA_FRAMES),
                          _where(src, "camera.frames"))
    step = _number(cam.get("step", 1.0), _where(src, "camera.step"))
    axis = _choice(cam.get("axis", "yaw"), AXES, _where(src, "camera.axis"))
    zoom = _number(cam.get("zoom", cam_zoom), _where(src, "camera.zoom"), positive=True)
    sweeps = _parse_sweeps(d.get("sweeps"), src)
    crop = _crop(d.get("crop"), size, _where(src, "crop"))
    items = d.get("methods", "all")
    gradient = _choice(d.get("gradient", GRADIENTS[0]), GRADIENTS, _where(src, "gradient"))
    methods = expand_methods(items, factor, sweeps, _where(src, "methods"), gradient) + \
        external_methods(d.get("external"), _where(src, "external"))
    return Scene(name=sc_name.strip(), volume=volume, iso=iso, description=description,
                 shape=shape, spacing=spacing, size=size, factor=factor, methods=methods,
                 metrics=tuple(metrics), reference=reference, ref_factor=ref_factor,
                 solver=solver, precision=precision, skip=skip, repeats=repeats,
                 rotate=rotate, frames=frames, step=step, axis=axis, zoom=zoom, sweeps=sweeps,
                 decimate=decimate, prefilter=prefilter, crop=crop, invert=invert,
                 method_strings=tuple([items] if isinstance(items, str) else items))


def _crop(v, size, what):
    """The report's zoom window ``[row, col, side]`` in image pixels, inside the image
    (``size`` is [W, H]); None when not set (the report chooses it)."""
    if v is None:
        return None
    row, col, side = _numbers(v, 3, what, integer=True)
    w, h = size
    if side < 1 or row < 0 or col < 0 or row + side > h or col + side > w:
        raise InputError(f"{what}: expected [row, col, size] of a window inside the {w}x{h} "
                         f"image, got {list(v)!r}")
    return (row, col, side)


def scene_to_dict(scene: Scene) -> dict:
    """A plain dict that :func:`scene_from_dict` turns back into ``scene`` (its methods listed
    by label, the sweeps already expanded into them): what a baseline stores."""
    d = {"name": scene.name, "description": scene.description, "volume": scene.volume,
         "iso": -scene.iso if scene.invert else scene.iso, "size": list(scene.size),
         "factor": scene.factor,
         "methods": [m.label for m in scene.methods if m.kind != "external"],
         "metrics": list(scene.metrics),
         "reference": scene.reference, "ref_factor": scene.ref_factor, "solver": scene.solver,
         "precision": scene.precision, "skip": scene.skip, "repeats": scene.repeats,
         "camera": scene.camera(), "sweeps": False}
    if not scene.is_phantom:
        d.update(decimate=scene.decimate, prefilter=scene.prefilter)
    if scene.shape is not None:
        d["shape"] = list(scene.shape)
    if scene.spacing is not None:
        d["spacing"] = list(scene.spacing)
    if scene.crop is not None:
        d["crop"] = list(scene.crop)
    if scene.invert:
        d["invert"] = True
    ext = {m.trace: shlex.join(m.command) for m in scene.methods if m.kind == "external"}
    if ext:
        d["external"] = ext
    return d
