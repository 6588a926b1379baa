"""isobench-demo: an out-of-tree plugin registered through entry points only.

* ``sharp-trilinear`` (:mod:`isobench_demo.sharp`): a resampler with its own parameter
  ``sharpness``; its S-side bound is the min / max of the S cell's 8 values.
* ``keys6`` (:mod:`isobench_demo.keys6`): a 6-tap tracer (Keys' 6-point cubic convolution
  kernel along each axis) with its own proven cell bound and overshoot factor (27/8).

This module holds only the specs (strings name the numerics), so listing the methods imports no
numba.
"""

from isobench.methods.errors import InputError
from isobench.methods.registry import Param, ResamplerSpec, TracerSpec, positive_number

MAX_SHARPNESS = 100.0


def check_sharpness(value, name: str) -> float:
    """A positive number up to MAX_SHARPNESS (beyond it t^p underflows: s(1/2) = 0/0)."""
    p = positive_number(value, name)
    if p > MAX_SHARPNESS:
        raise InputError(f"{name}: expected a number in (0, {MAX_SHARPNESS:g}], got {value!r}")
    return p


SHARP_TRILINEAR = ResamplerSpec(
    "sharp-trilinear", "isobench_demo.sharp:resample_sharp_trilinear",
    "trilinear with each local coordinate sharpened, t^p / (t^p + (1-t)^p)",
    "isobench-demo (a test plugin)",
    (Param("sharpness", 2.0, check_sharpness,
           "exponent p of the sharpened local coordinates (1: trilinear)"),),
    s_bound="isobench.methods.tracers.trilinear:cell_bounds")

KEYS6 = TracerSpec(
    "keys6", "isobench_demo.keys6", "Keys' 6-point cubic convolution cells: a cubic per cell",
    "Keys 1981, IEEE TASSP 29(6), eq. (27) (the 6-point kernel)", overshoot=(3.0 / 2.0) ** 3)
