"""Temporal metrics over an animation: how much a method's artifacts ripple from frame to frame.

LaMar, Hamann & Joy (1999), Section 7: trilinear resampling leaves stripes that "ripple" when the
object turns; tricubic resampling and tracing make them nearly vanish. These metrics put a number
on it (DESIGN.md, "Metric definitions"). Inputs are stacks over frames t = 0 .. F-1 of CIE L*
images (F, H, W) (:func:`metrics.image.lightness` of the shaded linear RGB) and hit masks
(F, H, W), frames of a camera path in small rotation steps (:mod:`bench.study.animation`).

A metric that needs more frames than given returns ``None`` (not 0: a single frame shows no
flicker, it does not show the absence of flicker); over an empty pixel set it is NaN.
"""

from __future__ import annotations

import numpy as np

from isobench.methods.errors import InputError


def _frames(a, what, dtype=None):
    a = np.asarray(a, dtype)
    if a.ndim != 3:
        raise InputError(f"{what}: expected a stack of frames (F, H, W), got shape {a.shape}")
    return a


def flicker(L, ref_L, mask, ref_mask) -> float | None:
    """Reference-based temporal flicker in L* units.

    Definition: with the error image ``e_t = L*_method,t - L*_ref,t``,
    ``flicker = mean |e_{t+1} - e_t|`` pooled over all consecutive pairs (t, t+1) and, in each
    pair, over the pixels hit by the method and by the reference in both frames
    (``M_t & R_t & M_{t+1} & R_{t+1}``). A stationary error (the same e in every frame) gives 0;
    an error alternating between +d and -d gives 2d. ``None`` for fewer than 2 frames.
    """
    L = _frames(L, "L", np.float64)
    R = _frames(ref_L, "ref_L", np.float64)
    M = _frames(mask, "mask", bool)
    MR = _frames(ref_mask, "ref_mask", bool)
    if not (L.shape == R.shape == M.shape == MR.shape):
        raise InputError(f"flicker: frame stacks differ in shape: {L.shape}, {R.shape}, "
                         f"{M.shape}, {MR.shape}")
    if len(L) < 2:
        return None
    e = L - R
    both = M & MR
    valid = both[1:] & both[:-1]
    if not valid.any():
        return float("nan")
    return float(np.abs(e[1:] - e[:-1])[valid].mean())


def flicker_free(L, mask) -> float | None:
    """Reference-free temporal flicker in L* units: the temporal second difference of the
    method's own lightness.

    Definition: ``mean |L_{t+1} - 2 L_t + L_{t-1}|`` of the method's L* pooled over
    t = 1 .. F-2 and, for each t, over the pixels the method hits in all three frames
    (``M_{t-1} & M_t & M_{t+1}``). Under a small, constant rotation step, smooth shading changes
    almost linearly from frame to frame (its second difference is O(step^2)), while artifacts
    that are fixed to the grid and move against the surface do not; no reference is needed (so
    nothing is subtracted). ``None`` for fewer than 3 frames.
    """
    L = _frames(L, "L", np.float64)
    M = _frames(mask, "mask", bool)
    if L.shape != M.shape:
        raise InputError(f"flicker_free: L and mask differ in shape, {L.shape} vs {M.shape}")
    if len(L) < 3:
        return None
    valid = M[:-2] & M[1:-1] & M[2:]
    if not valid.any():
        return float("nan")
    return float(np.abs(L[2:] - 2.0 * L[1:-1] + L[:-2])[valid].mean())
