"""isobench.metrics — the scoring: the Embree reference renderer, analytic ground truth,
image and temporal metrics (DESIGN.md, "The house", floor 2; imports ``methods`` only).

* :mod:`metrics.reference`: :class:`~metrics.reference.ReferenceMesh`, a marching-cubes mesh of
  a continuous field traced with Embree (embreex).
* :mod:`metrics.groundtruth`: :class:`~metrics.groundtruth.GroundTruth`, the first root of the
  analytic field along every pixel ray.
* :mod:`metrics.image`, :mod:`metrics.temporal`, :mod:`metrics.resampling_error`: the metrics,
  registered by canonical name in :data:`METRICS` (dispatch with :func:`metric`).
"""

from __future__ import annotations

from isobench.methods.errors import InputError
from isobench.metrics.image import (
    coverage,
    delta_e_2000,
    depth_error,
    flip_error,
    lightness,
    normal_error,
    sobel_energy,
    sobel_maps,
)
from isobench.metrics.resampling_error import measure as resampling_error
from isobench.metrics.temporal import flicker, flicker_free

#: Canonical metric name -> function (in the manner of colour's ``DELTA_E_METHODS``).
METRICS = {
    "coverage": coverage,
    "depth_error": depth_error,
    "normal_error": normal_error,
    "delta_e_2000": delta_e_2000,
    "sobel_energy": sobel_energy,
    "flip": flip_error,
    "flicker": flicker,
    "flicker_free": flicker_free,
    "resampling_error": resampling_error,
}


def metric(name: str):
    """The metric function registered as ``name`` in :data:`METRICS`."""
    try:
        return METRICS[name]
    except (KeyError, TypeError):
        raise InputError(f"metric {name!r}: unknown; expected one of "
                         f"{', '.join(sorted(METRICS))}") from None


__all__ = ["METRICS", "coverage", "delta_e_2000", "depth_error", "flicker", "flicker_free",
           "flip_error", "lightness", "metric", "normal_error", "resampling_error", "sobel_energy",
           "sobel_maps"]
