"""S sizes, ratios and milliseconds in the performance section: read (:func:`voxels`) and
written for display (:func:`size_text`, :func:`times_text`, :func:`ms_text`)."""

from __future__ import annotations

import math
import re


def voxels(s: str) -> int | None:
    """The number of voxels of an S size written ``"N^3"`` or ``"NxNxN"``; None otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*\^\s*3\s*", s)
    if m:
        return int(m.group(1)) ** 3
    m = re.fullmatch(r"\s*\d+(\s*x\s*\d+)+\s*", s)
    if m:
        return math.prod(int(x) for x in re.findall(r"\d+", s))
    return None


def times_text(v: float) -> str:
    """A ratio for display: ``0.62×``, ``12.3×``."""
    return f"{v:.2f}×" if v < 10 else f"{v:.3g}×"


def size_text(text: str) -> str:
    """An S size for display: ``64^3`` as ``64³``."""
    return re.sub(r"\s*\^\s*3", "³", text)


def ms_text(v) -> str:
    """Milliseconds for display with 3 significant digits at most (``"–"`` for none)."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"
