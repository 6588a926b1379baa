"""What a scene's reference is built from, and which methods share its interpolant.

DESIGN.md, "The house": no method may be judged by its own interpolant, and where one is (an
explicit ``reference = "catmull-rom"``), no such verdict is silent. :func:`reference_info` is the
``reference`` object of each scene in results.json; :func:`judged_by_own_interpolant` is each
record's flag.

A method's interpolants (:func:`method_interpolants`): the ``interpolant`` its resampler's and its
tracer's specs declare (:mod:`methods.registry`; trilinear resampler and tracer: ``trilinear``;
Catmull-Rom resampler and tricubic tracer: ``catmull-rom``, the tricubic tracer being the
Catmull-Rom spline through T; Hardy: ``hardy``), and for the marching-cubes competitor (the plain
pipeline, :func:`bench.study.mesh_peers.skimage_mesh`) the interpolant it meshes: factor 1, S's
samples, whose vertices marching cubes puts on S's cell edges by linear interpolation, where
S's ``trilinear`` interpolant is linear; factor > 1, S upsampled with the ``catmull-rom`` spline
(its fine samples are that spline's values, interpolated linearly along the fine edges). A
reference's interpolant (:data:`REFERENCE_INTERPOLANT`): ``catmull-rom`` for the Catmull-Rom
reference, ``quintic-bspline`` for the decimated and neutral ones (not a method under
test), none for an analytic field.
"""

from __future__ import annotations

from isobench.bench.study.scenes import MethodSpec, Scene

REFERENCE_INTERPOLANT = {"analytic": None, "decimated": "quintic-bspline",
                         "neutral": "quintic-bspline", "catmull-rom": "catmull-rom"}
_WORDS = {None: "the phantom's analytic field and gradient",
          "quintic-bspline": "quintic B-spline (scipy spline_filter, order 5) and its gradient",
          "catmull-rom": "tricubic Catmull-Rom spline of S (the catmull-rom resampler's and the "
                         "tricubic tracer's own)"}


def method_interpolants(method: MethodSpec) -> set[str]:
    """The interpolants a method evaluates (module docstring)."""
    if method.kind == "external":
        return set()                  # unknown: an external program's own business
    if method.kind == "mesh":
        return {"trilinear" if method.factor == 1 else "catmull-rom"}
    return {method.resampler.interpolant_name, method.tracer.interpolant_name}


def judged_by_own_interpolant(scene: Scene, method: MethodSpec) -> bool:
    """True when the scene's reference interpolant is one the method evaluates itself."""
    ref = REFERENCE_INTERPOLANT[scene.reference]
    return ref is not None and ref in method_interpolants(method)


def _x(shape) -> str:
    return "×".join(str(int(n)) for n in shape)


def _ordinal(n: int) -> str:
    return {2: "2nd", 3: "3rd"}.get(n, f"{n}th")


def reference_words(kind: str, s_shape, full_shape=None, source_shape=None,
                    decimate: int = 1, prefilter: str = "none") -> tuple[str, str]:
    """``(built_from, interpolant)`` in words for a reference of ``kind`` (module docstring):
    what the reference surface comes from and what the methods see, and its field."""
    if kind == "analytic":
        built = f"the phantom's analytic field (methods see it sampled at {_x(s_shape)})"
    elif kind == "decimated":
        src = "" if source_shape is None or list(source_shape) == list(full_shape) else \
            f", trimmed from {_x(source_shape)}"
        pre = "" if prefilter == "none" else f" after a {prefilter} prefilter"
        built = (f"full-resolution data ({_x(full_shape)}{src}), methods see every "
                 f"{_ordinal(decimate)} sample ({_x(s_shape)}){pre}")
    else:
        built = f"S itself ({_x(s_shape)}): no analytic field and no finer data"
    interp = REFERENCE_INTERPOLANT[kind]
    of = {"decimated": " of the full-resolution data", "neutral": " of S"}.get(kind, "")
    return built, _WORDS[interp] + (of if interp == "quintic-bspline" else "")


def reference_info(scene: Scene, s_shape, full_shape=None, source_shape=None) -> dict:
    """The scene's ``reference`` object of results.json: ``kind``, ``built_from`` and
    ``interpolant`` (:func:`reference_words`) and ``shares_interpolant_with`` (labels of the
    methods judged by their own interpolant)."""
    built, words = reference_words(scene.reference, s_shape, full_shape, source_shape,
                                   scene.decimate, scene.prefilter)
    shares = [m.label for m in scene.methods if judged_by_own_interpolant(scene, m)]
    return {"kind": scene.reference, "built_from": built, "interpolant": words,
            "shares_interpolant_with": shares}
