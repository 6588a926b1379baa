"""The source grid S: scalar values on a rectilinear grid with physical spacing.

LaMar, Hamann & Joy (1999), Section 4: S is a rectilinear grid of point values. Arrays are
(z, y, x), C order; spacing is (dz, dy, dx) in physical units (e.g. mm).

*World units.* isobench measures geometry (T spacing, depth) in *S voxel units*: physical
length divided by the finest spacing ``min(spacing)``. For an isotropic S this is exactly one
voxel. ``world_scale`` gives, per axis, the length of one S index step in world units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from isobench.methods.errors import InputError


@dataclass(frozen=True)
class Volume:
    """A validated scalar volume S.

    Attributes
    ----------
    values : float32 array (nz, ny, nx), C order, finite.
    spacing : (dz, dy, dx), positive and finite.
    name : a label for reports.
    """

    values: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    name: str = "volume"
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.values.shape)

    @property
    def world_scale(self) -> np.ndarray:
        """World units per index step along (z, y, x): ``spacing / min(spacing)``."""
        s = np.asarray(self.spacing, dtype=np.float64)
        return s / s.min()

    @property
    def value_range(self) -> tuple[float, float]:
        """(min, max) of the values, kept per S (:func:`methods.per_volume.value_range`)."""
        from isobench.methods.per_volume import value_range
        return value_range(self.values)


def make_volume(values, spacing=(1.0, 1.0, 1.0), name: str = "volume", what: str = "volume",
                dtype=np.float32) -> Volume:
    """Validate ``values`` and ``spacing`` and return a :class:`Volume`.

    Rejects (with :class:`InputError` naming ``what``): non-numeric or complex data, anything not
    3-D, an axis shorter than 2 samples (a cell needs two), NaN or Inf, and spacing that is not
    three positive finite numbers. Integer data are converted to ``dtype`` (float32 by default).
    """
    arr = np.asarray(values)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.integer)
                                   or np.issubdtype(arr.dtype, np.floating)
                                   or arr.dtype == np.bool_):
        raise InputError(f"{what}: expected numeric (integer or float) data, got dtype {arr.dtype}")
    if arr.ndim != 3:
        raise InputError(f"{what}: expected a 3-D array (z, y, x), got {arr.ndim}-D "
                         f"with shape {arr.shape}")
    if min(arr.shape) < 2:
        raise InputError(f"{what}: every axis needs at least 2 samples, got shape {arr.shape}")
    with np.errstate(over="ignore", invalid="ignore"):   # overflow is reported just below
        out = np.ascontiguousarray(arr, dtype=dtype)
    if not np.isfinite(out).all():
        bad = int(np.count_nonzero(~np.isfinite(out)))
        raise InputError(f"{what}: expected finite values, found {bad} NaN/Inf "
                         f"(or values overflowing {np.dtype(dtype).name})")
    try:
        sp = tuple(float(s) for s in spacing)
    except (TypeError, ValueError):
        raise InputError(f"{what}: spacing must be three numbers (dz, dy, dx), "
                         f"got {spacing!r}") from None
    if len(sp) != 3 or not all(np.isfinite(s) and s > 0 for s in sp):
        raise InputError(f"{what}: spacing must be three positive finite numbers (dz, dy, dx), "
                         f"got {spacing!r}")
    return Volume(out, sp, name)
