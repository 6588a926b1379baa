"""Camera paths for animations: a turntable of small rotation steps.

LaMar, Hamann & Joy (1999), Section 7: trilinear resampling's stripe artifacts "ripple" in an
animation of a slowly turning object. A camera path is a list of :class:`methods.view.View`; the
methods and the reference render the very same list (:mod:`bench.study.scoring`).

Frame ``t`` (t = 0 .. frames - 1) is the base view with ``t * step`` degrees added to one of its
angles (``axis``: ``"yaw"`` by default). Since ``camera_to_world = Ry(yaw) Rx(pitch) Rz(roll)``
(:mod:`methods.view`), adding to the yaw left-multiplies by a rotation about the world's fixed
vertical axis: a turntable.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from isobench.methods.errors import InputError

if TYPE_CHECKING:
    from isobench.methods.view import View

AXES = ("yaw", "pitch", "roll")
MAX_FRAMES = 10000


def check_frames(frames, what: str = "--frames") -> int:
    """A frame count: an integer in 1 .. MAX_FRAMES, else :class:`InputError`."""
    try:
        ok = not isinstance(frames, bool) and int(frames) == frames and \
            1 <= int(frames) <= MAX_FRAMES
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{what}: expected an integer in 1..{MAX_FRAMES}, got {frames!r}")
    return int(frames)


def camera_path(base: View, frames: int = 1, step: float = 1.0, axis: str = "yaw") -> list[View]:
    """The views ``base`` rotated by ``t * step`` degrees about ``axis``, t = 0 .. frames - 1
    (module docstring)."""
    frames = check_frames(frames)
    try:
        step = float(step)
    except (TypeError, ValueError):
        step = math.nan
    if not math.isfinite(step):
        raise InputError(f"--step: expected a finite number of degrees, got {step!r}")
    if axis not in AXES:
        raise InputError(f"axis: expected one of {', '.join(AXES)}, got {axis!r}")
    return [base.rotated(**{f"d_{axis}": t * step}) for t in range(frames)]
