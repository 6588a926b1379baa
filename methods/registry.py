"""Plugin registries: resamplers, tracers and root solvers by canonical name, with their specs.

In the manner of colour-science's ``colour.difference.DELTA_E_METHODS`` with ``delta_E(...,
method=...)``: a mapping from a canonical name to a *spec* that carries everything the rest of
the project needs to know about the method, and one lookup per kind that rejects an unknown name
with the list of valid ones. Nothing outside a method's own module (and its registration below)
knows its name or its parameters:

* a :class:`ResamplerSpec` declares its parameters (:class:`Param`: name, default, check, help),
  and its *S-side bound* for sparse T (:mod:`methods.casting.sparse`): a function giving, per S
  cell, an interval holding every value the resampler takes in that cell, or None (no proven
  bound: sparse T falls back to dense and says so);
* a :class:`TracerSpec` names the module holding its numba interpolant
  (:mod:`methods.casting.caster`) and declares its *overshoot factor* (the bound of its patch over
  the range of its stencil values, see :attr:`TracerSpec.overshoot`), or None (sparse T falls back
  to dense);
* a :class:`SolverSpec` names the numba root solver the caster compiles in.

Functions are referenced as ``"module:attribute"`` strings and imported on first use
(:func:`resolve`), so listing the methods imports no numerics. Third-party packages register
through the entry-point groups ``isobench.resamplers``, ``isobench.tracers`` and
``isobench.solvers``, whose objects are a spec (or a callable returning one, or a list of
specs); a plugin that reuses a registered name is refused with one warning line.
"""

from __future__ import annotations

import importlib
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points

from isobench.methods.errors import InputError


class PluginWarning(UserWarning):
    """A plugin was refused, or a method's declaration makes a feature fall back."""


def resolve(ref):
    """``"module:attribute"`` -> the attribute (imported on first use); a callable -> itself."""
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def ref_module(ref) -> str | None:
    """The name of the module a reference (string or callable) lives in."""
    if isinstance(ref, str):
        return ref.partition(":")[0]
    return getattr(ref, "__module__", None)


def positive_number(value, name: str) -> float:
    """A :attr:`Param.check`: ``value`` as a finite float > 0, or InputError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not (math.isfinite(v) and v > 0):
        raise InputError(f"{name}: expected a positive number, got {value!r}")
    return v


def positive_integer(value, name: str) -> int:
    """``value`` as an int >= 1 (an integral float too; not a bool), or InputError naming
    ``name``."""
    try:
        ok = not isinstance(value, bool) and int(value) == value >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{name}: expected a positive integer, got {value!r}")
    return int(value)


def unit_interval(value, name: str) -> float:
    """A :attr:`Param.check`: ``value`` as a float in [0, 1], or InputError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not 0.0 <= v <= 1.0:
        raise InputError(f"{name}: expected a number in [0, 1], got {value!r}")
    return v


@dataclass(frozen=True)
class Param:
    """One parameter of a method.

    ``default`` is a number or a ``"module:attribute"`` / callable of the volume's world scale
    (dz, dy, dx) giving it (e.g. Franke's R^2 for Hardy); ``check(value, name)`` returns the
    checked value or raises :class:`InputError` naming the parameter; ``sweep`` holds the
    values of the parameter's default chart series (bench.study.scenes; empty: none).
    """

    name: str
    default: object
    check: Callable = positive_number
    help: str = ""
    sweep: tuple[float, ...] = ()

    def default_for(self, world_scale=(1.0, 1.0, 1.0)) -> float:
        d = self.default
        return float(resolve(d)(tuple(world_scale)) if isinstance(d, str) or callable(d)
                     else d)


class _DeclaresParams:
    """What a spec with ``name`` and ``params`` (a tuple of :class:`Param`) can do."""

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(f"{name}: not a parameter of {self.name!r}; expected one of "
                         f"{', '.join(p.name for p in self.params) or 'none'}")

    def check_params(self, params: dict) -> dict:
        """``params`` checked against the declared ones (an unknown name is an error)."""
        return {k: self.param(k).check(v, k) for k, v in params.items()}

    def resolve_params(self, params: dict, world_scale=(1.0, 1.0, 1.0)) -> dict:
        """Every declared parameter: the checked given value or the default."""
        given = self.check_params(params)
        return {p.name: given[p.name] if p.name in given else p.default_for(world_scale)
                for p in self.params}


@dataclass(frozen=True)
class ResamplerSpec(_DeclaresParams):
    """A resampler: ``function(values, t_to_s, shape, background, dtype, world_scale, ranges,
    **params)`` returns T's values (``ranges``: the sparse plan's vertex ranges or None).

    ``s_bound(values) -> (lo, hi)``, float32 arrays of S's cell shape: every value the resampler
    takes at a point of S cell c lies in ``[lo[c], hi[c]]`` (None: no proven bound); a bound
    whose signature names ``world_scale`` is called ``s_bound(values, world_scale=...,
    **params)`` with the resampler's resolved parameters
    (:func:`methods.casting.sparse.s_intervals`).
    ``field(volume, **params)``: S's own interpolant of the scheme as a
    :class:`methods.field.Field` (the resampling error's "vs scheme"; None: not measured).
    ``interpolant``: the name of the interpolant family it evaluates (default: its own name), so
    that a reference built from the same interpolant is flagged (bench.study.truth).
    ``bands``: ``function`` also takes ``row0`` and ``rows`` and then computes only T's rows
    ``row0 .. row0 + rows - 1`` along j, into an array of that band's shape, each value T's
    bit for bit (lazy T computes T band by band, :mod:`methods.casting.lazy`; a resampler
    without it gets one band, all of T); a resampler with ``bands`` but no ``s_bound`` is
    computed lazily over S's box (:func:`methods.casting.sparse.box_plan`), one without either
    densely. ``direct``: the spec makes no T but renders straight
    from S, ``function(volume, iso, view,
    tracer, factor, solver, skip, material, gradient) -> methods.render.Render`` (its
    ``resampled`` None: no resampling error); ``tracers``: the tracers it pairs with (empty:
    every one).
    """

    name: str
    function: object
    description: str
    citation: str
    params: tuple[Param, ...] = ()
    s_bound: object = None
    field: object = None
    interpolant: str | None = None
    direct: bool = False
    tracers: tuple[str, ...] = ()
    bands: bool = False

    @property
    def interpolant_name(self) -> str:
        return self.interpolant or self.name

    def pairs_with(self, tracer: str) -> bool:
        return not self.tracers or tracer in self.tracers

    def check_tracer(self, tracer: str) -> None:
        """InputError unless this resampler pairs with the tracer named ``tracer``."""
        if not self.pairs_with(tracer):
            raise InputError(f"tracer {tracer!r}: {self.name!r} pairs only with "
                             f"{', '.join(self.tracers)}")


@dataclass(frozen=True)
class TracerSpec(_DeclaresParams):
    """A tracer: ``module`` holds its numba interpolant (:mod:`methods.casting.caster`).

    ``overshoot`` W: for T values in ``[m - h, m + h]`` over a cell's stencil, the cell's
    interpolant lies in ``[m - W h, m + W h]`` (a proven bound, e.g. the largest sum of absolute
    Bernstein weights of the patch; None: none is declared). ``points(T, idx) -> (values,
    gradients)``: its interpolant over T at fractional T indices (N, 3) (the resampling error;
    None: not measured). ``interpolant``: as for :class:`ResamplerSpec`. ``prefilter(T) ->
    array``: what the caster traces instead of T's values (same shape and dtype, any axis order;
    e.g. B-spline coefficients), applied once per cast to the whole of T, so T stays dense
    (:func:`methods.casting.sparse.why_dense`); None: T's values themselves. ``params``: its
    parameters (as a resampler's), passed to the module's ``kernel_args`` (methods.render.cast).
    """

    name: str
    module: str
    description: str
    citation: str
    overshoot: float | None = None
    points: object = None
    interpolant: str | None = None
    prefilter: object = None
    params: tuple[Param, ...] = ()

    @property
    def interpolant_name(self) -> str:
        return self.interpolant or self.name


@dataclass(frozen=True)
class SolverSpec:
    """A root solver: ``function`` (``"module:attribute"``) is a numba function with the
    contract of :mod:`methods.casting.roots` (``n = f(c0, c1, c2, c3, lo, hi, out)``)."""

    name: str
    function: str
    description: str
    citation: str = ""
    #: the solver finds no root of a cubic whose Bernstein coefficients on [0, 1] are all
    #: beyond ``SEGMENT_MARGIN sum |c_i|`` on one side of 0, so the caster may pass such a
    #: segment without calling it (:mod:`methods.casting.caster`, "Segment test"); the image
    #: is then the same
    bernstein_test: bool = False

    @property
    def module(self) -> str:
        return self.function.partition(":")[0]

    @property
    def attribute(self) -> str:
        return self.function.partition(":")[2]


RESAMPLERS: dict[str, ResamplerSpec] = {}
TRACERS: dict[str, TracerSpec] = {}
SOLVERS: dict[str, SolverSpec] = {}
#: module names of the specs registered through entry points (their source enters code_version)
PLUGIN_MODULES: set[str] = set()
_LOADED_ENTRY_POINTS = False
_GROUPS = (("isobench.resamplers", RESAMPLERS, ResamplerSpec),
           ("isobench.tracers", TRACERS, TracerSpec),
           ("isobench.solvers", SOLVERS, SolverSpec))


#: parameter names a method cannot declare: the scenes' and the record's own method keys
RESERVED_PARAMS = ("factor", "solver", "precision", "skip", "gradient")


def _register(table: dict, spec, origin: str = "built-in"):
    reason = None
    if spec.name in table and table[spec.name] is not spec:
        reason = "the name is already registered"
    taken = [p.name for p in getattr(spec, "params", ()) if p.name in RESERVED_PARAMS]
    if taken:
        reason = f"parameter {taken[0]!r} is reserved ({', '.join(RESERVED_PARAMS)})"
    if reason is not None:
        warnings.warn(f"{origin}: refused {type(spec).__name__} {spec.name!r}: {reason}",
                      PluginWarning, stacklevel=3)
        return table.get(spec.name)
    table[spec.name] = spec
    return spec


def register_resampler(spec: ResamplerSpec) -> ResamplerSpec:
    return _register(RESAMPLERS, spec)


def register_tracer(spec: TracerSpec) -> TracerSpec:
    return _register(TRACERS, spec)


def register_solver(spec: SolverSpec) -> SolverSpec:
    return _register(SOLVERS, spec)


def _specs_of(ep, kind) -> list:
    """The specs an entry point gives; one that cannot be loaded is skipped with a warning
    line (a broken plugin must not break every command)."""
    try:
        obj = ep.load()
        if not isinstance(obj, (kind, list, tuple)) and callable(obj):
            obj = obj()
    except Exception as exc:  # noqa: BLE001 - any error of a third-party module
        warnings.warn(f"plugin entry point {ep.name!r} in {ep.group}: not loaded "
                      f"({type(exc).__name__}: {exc})", PluginWarning, stacklevel=3)
        return []
    specs = list(obj) if isinstance(obj, (list, tuple)) else [obj]
    wrong = [type(x).__name__ for x in specs if not isinstance(x, kind)]
    if wrong:
        warnings.warn(f"plugin entry point {ep.name!r} in {ep.group}: not loaded (expected a "
                      f"{kind.__name__}, got {wrong[0]})", PluginWarning, stacklevel=3)
        return []
    return specs


def load_entry_points() -> None:
    """Register the plugins of installed third-party packages (once)."""
    global _LOADED_ENTRY_POINTS
    if _LOADED_ENTRY_POINTS:
        return
    _LOADED_ENTRY_POINTS = True
    installed = entry_points()                   # one scan of the installed distributions
    for group, table, kind in _GROUPS:
        for ep in installed.select(group=group):
            dist = ep.dist.name if getattr(ep, "dist", None) is not None else ep.module
            for spec in _specs_of(ep, kind):
                if _register(table, spec, f"plugin {dist} ({group})") is spec:
                    PLUGIN_MODULES.add(ep.module)
                    for ref in (getattr(spec, "function", None), getattr(spec, "module", None),
                                getattr(spec, "s_bound", None), getattr(spec, "prefilter", None)):
                        module = ref_module(ref) if ref is not None else None
                        if module and not module.startswith("isobench."):
                            PLUGIN_MODULES.add(module)


def _lookup(table: dict, name, kind: str):
    load_entry_points()
    if isinstance(name, (ResamplerSpec, TracerSpec, SolverSpec)):
        return name
    try:
        return table[name]
    except (KeyError, TypeError):
        raise InputError(f"{kind} {name!r}: unknown; expected one of "
                         f"{', '.join(sorted(table))}") from None


def get_resampler(name) -> ResamplerSpec:
    return _lookup(RESAMPLERS, name, "resampler")


def get_tracer(name) -> TracerSpec:
    return _lookup(TRACERS, name, "tracer")


def get_solver(name) -> SolverSpec:
    return _lookup(SOLVERS, name, "solver")


def solver_names() -> tuple[str, ...]:
    load_entry_points()
    return tuple(SOLVERS)


def _register_builtins() -> None:
    resamplers = "isobench.methods.resamplers"
    tracers = "isobench.methods.tracers"
    fields = "isobench.methods.field"
    register_resampler(ResamplerSpec(
        "trilinear", f"{resamplers}.trilinear:resample_trilinear",
        "trilinear interpolation of the 8 vertices of the S cell",
        "LaMar, Hamann & Joy 1999, Sec. 4, eq. (3)",
        s_bound=f"{tracers}.trilinear:cell_bounds",       # between the cell's 8 values
        field=f"{fields}:TrilinearField", bands=True))
    register_resampler(ResamplerSpec(
        "catmull-rom", f"{resamplers}.catmull_rom:resample_catmull_rom",
        "tricubic Catmull-Rom spline, 64-point stencil",
        "LaMar, Hamann & Joy 1999, Secs. 3-4; Catmull & Rom 1974",
        s_bound=f"{resamplers}.catmull_rom_bound:cell_bounds",   # 64 Bernstein coeffs' hull
        field=f"{fields}:CatmullRomField", bands=True))
    register_resampler(ResamplerSpec(
        "hardy", f"{resamplers}.hardy:resample_hardy",
        "Hardy's multiquadric over the 64-point stencil",
        "LaMar, Hamann & Joy 1999, Sec. 4; Hardy 1971",
        (Param("r2", f"{resamplers}.hardy:default_r2", positive_number,
               "Hardy's R^2 in squared S voxel units (default: Franke's rule)", (0.25, 2.5)),),
        s_bound=f"{resamplers}.hardy_bound:cell_bounds",   # c [s_lo, s_hi] +- r Lambda
        field=f"{fields}:HardyField", bands=True))
    register_resampler(ResamplerSpec(
        "lanczos3", f"{resamplers}.lanczos:resample_lanczos3",
        "Lanczos-3 windowed sinc, 6 taps per axis (216-point stencil), weights normalised",
        "Duchon 1979; Turkowski 1990", s_bound=f"{resamplers}.lanczos:cell_bounds",
        field=f"{resamplers}.lanczos:lanczos_field", bands=True))
    register_resampler(ResamplerSpec(
        "bspline3", f"{resamplers}.bspline:resample_bspline3",
        "interpolating cubic B-spline (prefiltered coefficients, C2), 64-point stencil",
        "Unser, Aldroubi & Eden 1991", s_bound=f"{resamplers}.bspline:cell_bounds",
        field=f"{resamplers}.bspline:bspline_field", bands=True))
    register_resampler(ResamplerSpec(
        "direct", "isobench.methods.direct.render:render_direct",
        "no rotation step: rays traced through S's cells at any direction (3-D DDA); per cell "
        "the trilinear cubic or the tricubic degree-9 polynomial along the ray",
        "LaMar, Hamann & Joy 1999, Sec. 8; Amanatides & Woo 1987; Parker et al. 1998; "
        "Marmitt et al. 2004", direct=True, tracers=("trilinear", "tricubic")))
    register_tracer(TracerSpec(
        "trilinear", f"{tracers}.trilinear", "trilinear cells: a linear segment per cell",
        "LaMar, Hamann & Joy 1999, Secs. 1, 5", overshoot=1.0,
        points=f"{fields}:trilinear_points"))
    register_tracer(TracerSpec(
        "tricubic", f"{tracers}.tricubic", "tricubic Catmull-Rom cells: a cubic per cell",
        "LaMar, Hamann & Joy 1999, Secs. 3, 5", overshoot=(4.0 / 3.0) ** 3,
        points=f"{fields}:catmull_rom_points", interpolant="catmull-rom"))
    register_tracer(TracerSpec(
        "bspline3", f"{tracers}.bspline", "interpolating cubic B-spline cells: a cubic per cell",
        "Unser, Aldroubi & Eden 1991", points=f"{tracers}.bspline:bspline_points",
        prefilter=f"{tracers}.bspline:prefilter"))
    from isobench.methods.casting.adaptive import DEFAULT_TOL, TOL_SWEEP, tolerance
    register_tracer(TracerSpec(
        "adaptive", f"{tracers}.adaptive", "trilinear bricks within TOL of tricubic, tricubic "
        "elsewhere; watertight at degree faces", "LaMar, Hamann & Joy 1999, Sec. 8 (future work)",
        overshoot=(4.0 / 3.0) ** 3, interpolant="catmull-rom",
        params=(Param("tol", DEFAULT_TOL, tolerance, "adaptive degree: TOL relative to the data "
                      "range, 0.01 or 1%", TOL_SWEEP),)))
    roots = "isobench.methods.casting.roots"
    for name, what in (("robust", "safeguarded cubic solver (default; Yuksel 2022)"),
                       ("cardano", "the paper's Cardan formula (Sec. 5, eqs. 5-6)"),
                       ("robust32", "robust with float32 coefficients"),
                       ("cardano32", "Cardan's formula in float32 arithmetic")):
        module = f"{roots}32" if name.endswith("32") else roots
        # robust snaps |p| <= 4 eps sum |c_i| to a root, within the segment test's margin;
        # the others' roundings are their own (the stress suite measures them)
        register_solver(SolverSpec(name, f"{module}:{name}_in", what,
                                   "LaMar, Hamann & Joy 1999, Sec. 5",
                                   bernstein_test=name == "robust"))


_register_builtins()
