"""Plugin registries: resamplers and tracers by canonical name.

In the manner of colour-science's ``colour.difference.DELTA_E_METHODS`` with ``delta_E(...,
method=...)``: a mapping from a canonical name to the implementation, and one lookup per kind
that rejects an unknown name with the list of valid ones. A new method is one new module plus
one registration line below; third-party packages register through the entry-point groups
``isobench.resamplers`` and ``isobench.tracers``, whose objects are a :class:`ResamplerSpec` or a
:class:`TracerSpec` (or a callable returning one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points

from isobench.methods.errors import InputError


@dataclass(frozen=True)
class ResamplerSpec:
    """A resampler: ``function(values, t_to_s, shape, background, dtype, world_scale, **params)``
    returns T's values."""

    name: str
    function: Callable
    description: str
    citation: str
    params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TracerSpec:
    """A tracer: ``module`` names the module holding its numba interpolant
    (:mod:`methods.casting.caster`)."""

    name: str
    module: str
    description: str
    citation: str


RESAMPLERS: dict[str, ResamplerSpec] = {}
TRACERS: dict[str, TracerSpec] = {}
_LOADED_ENTRY_POINTS = False


def register_resampler(spec: ResamplerSpec) -> ResamplerSpec:
    RESAMPLERS[spec.name] = spec
    return spec


def register_tracer(spec: TracerSpec) -> TracerSpec:
    TRACERS[spec.name] = spec
    return spec


def load_entry_points() -> None:
    """Register the plugins of installed third-party packages (once)."""
    global _LOADED_ENTRY_POINTS
    if _LOADED_ENTRY_POINTS:
        return
    _LOADED_ENTRY_POINTS = True
    for group, table, kind in (("isobench.resamplers", RESAMPLERS, ResamplerSpec),
                               ("isobench.tracers", TRACERS, TracerSpec)):
        for ep in entry_points(group=group):
            obj = ep.load()
            spec = obj if isinstance(obj, kind) else obj()
            if not isinstance(spec, kind):
                raise InputError(f"entry point {ep.name!r} in {group}: expected a "
                                 f"{kind.__name__}, got {type(spec).__name__}")
            table.setdefault(spec.name, spec)


def _lookup(table: dict, name: str, kind: str):
    load_entry_points()
    try:
        return table[name]
    except KeyError:
        raise InputError(f"{kind} {name!r}: unknown; expected one of "
                         f"{', '.join(sorted(table))}") from None


def get_resampler(name: str) -> ResamplerSpec:
    return _lookup(RESAMPLERS, name, "resampler")


def get_tracer(name: str) -> TracerSpec:
    return _lookup(TRACERS, name, "tracer")


def _register_builtins() -> None:
    from isobench.methods.resamplers.catmull_rom import resample_catmull_rom
    from isobench.methods.resamplers.hardy import default_r2, resample_hardy
    from isobench.methods.resamplers.trilinear import resample_trilinear

    register_resampler(ResamplerSpec(
        "trilinear", resample_trilinear, "trilinear interpolation of the 8 vertices of the S cell",
        "LaMar, Hamann & Joy 1999, Sec. 4, eq. (3)"))
    register_resampler(ResamplerSpec(
        "catmull-rom", resample_catmull_rom, "tricubic Catmull-Rom spline, 64-point stencil",
        "LaMar, Hamann & Joy 1999, Secs. 3-4; Catmull & Rom 1974"))
    register_resampler(ResamplerSpec(
        "hardy", resample_hardy, "Hardy's multiquadric over the 64-point stencil",
        "LaMar, Hamann & Joy 1999, Sec. 4; Hardy 1971", {"r2": default_r2()}))
    register_tracer(TracerSpec(
        "trilinear", "isobench.methods.tracers.trilinear",
        "trilinear cells: a linear segment per cell",
        "LaMar, Hamann & Joy 1999, Secs. 1, 5"))
    register_tracer(TracerSpec(
        "tricubic", "isobench.methods.tracers.tricubic",
        "tricubic Catmull-Rom cells: a cubic per cell",
        "LaMar, Hamann & Joy 1999, Secs. 3, 5"))


_register_builtins()
