"""isobench.metrics — the scoring: the Embree reference renderer, analytic ground truth,
image and temporal metrics (DESIGN.md, "The house", floor 2; imports ``methods`` only).

* :mod:`metrics.reference`: :class:`~metrics.reference.ReferenceMesh`, a marching-cubes mesh of
  a continuous field traced with Embree (embreex).
* :mod:`metrics.groundtruth`: :class:`~metrics.groundtruth.GroundTruth`, the first root of the
  analytic field along every pixel ray.
* :mod:`metrics.image`, :mod:`metrics.temporal`, :mod:`metrics.resampling_error`: the metrics,
  registered by canonical name in :data:`METRICS` (dispatch with :func:`metric`; scoring,
  bench.study.scoring, calls every metric through it).

The registry holds ``"module:function"`` references, imported on first use (colour-science,
which :mod:`metrics.image` needs, takes about a second to import), so importing this package
costs nothing; the functions are also attributes of the package (``isobench.metrics.coverage``).
"""

from __future__ import annotations

from isobench.methods.errors import InputError
from isobench.methods.registry import resolve

#: refinement of the reference mesh over S (metrics.reference; here, so that the command line
#: shows it without importing numpy)
DEFAULT_REF_FACTOR = 4
#: What a reference can be built from (metrics.reference; the results schema, which may not
#: import this floor, lists the same kinds: tests/metrics/test_reference_mesh.py checks it)
REFERENCE_KINDS = ("analytic", "decimated", "neutral", "catmull-rom")

_IMAGE = "isobench.metrics.image"
_TEMPORAL = "isobench.metrics.temporal"

#: Canonical metric name -> ``"module:function"`` (in the manner of colour's
#: ``DELTA_E_METHODS``); :func:`register_metric` adds one.
METRICS = {
    "coverage": f"{_IMAGE}:coverage",
    "depth_error": f"{_IMAGE}:depth_error",
    "normal_error": f"{_IMAGE}:normal_error",
    "delta_e_2000": f"{_IMAGE}:delta_e_2000",
    "sobel_energy": f"{_IMAGE}:sobel_energy",
    "flip": f"{_IMAGE}:flip_error",
    "flicker": f"{_TEMPORAL}:flicker",
    "flicker_free": f"{_TEMPORAL}:flicker_free",
    "resampling_error": "isobench.metrics.resampling_error:measure",
}
#: helpers that are no metric of their own (the lightness and Sobel maps the metrics read)
_HELPERS = {"lightness": f"{_IMAGE}:lightness", "sobel_maps": f"{_IMAGE}:sobel_maps",
            "sobel": f"{_IMAGE}:sobel"}


def register_metric(name: str, ref) -> None:
    """Register a metric function (or ``"module:function"``); a taken name is an error."""
    if name in METRICS:
        raise InputError(f"metric {name!r}: the name is already registered")
    METRICS[name] = ref


def metric(name: str):
    """The metric function registered as ``name`` in :data:`METRICS`."""
    try:
        return resolve(METRICS[name])
    except (KeyError, TypeError):
        raise InputError(f"metric {name!r}: unknown; expected one of "
                         f"{', '.join(sorted(METRICS))}") from None


def __getattr__(attr: str):
    table = {**{resolve_name(v): v for v in METRICS.values()}, **_HELPERS}
    if attr in table:
        return resolve(table[attr])
    raise AttributeError(f"module 'isobench.metrics' has no attribute {attr!r}")


def resolve_name(ref) -> str:
    return ref.partition(":")[2] if isinstance(ref, str) else ref.__name__


__all__ = ["METRICS", "coverage", "delta_e_2000", "depth_error", "flicker", "flicker_free",
           "flip_error", "lightness", "metric", "normal_error", "register_metric",
           "sobel_energy", "sobel_maps"]
