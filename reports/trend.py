"""Step detection in a metric's history: did a value move beyond its run-to-run spread?

In the manner of asv's regression detection (``asv.step_detect``: a piecewise-constant fit of
the series, steps kept only where they exceed the noise), simplified to the one question a CI
gate asks: *is there one step, where, and how large is it against the noise?*

Definitions, for a series ``y_0 .. y_{n-1}`` ordered in time (one value per recorded run, or per
commit: :func:`per_commit` takes the median of the runs of one commit):

* *noise* ``sigma``: the robust scale of the series' run-to-run variation, from the median
  absolute deviation of the residuals about a split at ``k`` (values minus the median of their
  own side): ``sigma = 1.4826 MAD`` (the MAD of a normal sample estimates 0.6745 sigma), floored
  at ``abs_floor`` and at ``rel_floor * |median|`` so a series of identical values (sigma 0)
  does not flag a rounding change;
* a *step at k* (``min_side <= k <= n - min_side``): ``delta = median(y_k..) - median(..y_{k-1})``;
* the series *has a step* when the best ``k`` (largest ``|delta| / sigma``) gives
  ``|delta| > threshold * sigma``. With ``threshold`` 5 and ``sigma`` from the MAD, a series of
  independent normal noise flags with a probability well under 1e-3 per series of ~20 runs.

:func:`check_latest` answers the gate's question for a new value against the last ``window`` values
of the history: ``|y - median| > threshold * sigma`` (sigma from their MAD and the floors). All
functions are pure (lists of floats in, dataclasses out) so the report and the command line share
them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAD_TO_SIGMA = 1.4826
DEFAULT_THRESHOLD = 5.0
DEFAULT_WINDOW = 10
DEFAULT_MIN_SIDE = 2


@dataclass(frozen=True)
class Step:
    """The best single step of a series: at index ``index`` (the first value after it), of
    size ``delta`` (after minus before, medians), ``sigma`` the noise, ``flagged`` whether
    ``|delta| > threshold * sigma``."""

    index: int
    delta: float
    sigma: float
    before: float
    after: float
    flagged: bool

    @property
    def score(self) -> float:
        return abs(self.delta) / self.sigma if self.sigma > 0 else float("inf")


def robust_sigma(residuals, centre: float = 0.0, abs_floor: float = 1e-12,
                 rel_floor: float = 1e-6) -> float:
    """``1.4826 * median(|residuals|)``, floored at ``abs_floor`` and ``rel_floor * |centre|``."""
    r = np.abs(np.asarray(residuals, float))
    mad = float(np.median(r)) if r.size else 0.0
    return max(MAD_TO_SIGMA * mad, abs_floor, rel_floor * abs(centre))


def detect_step(values, threshold: float = DEFAULT_THRESHOLD, min_side: int = DEFAULT_MIN_SIDE,
                abs_floor: float = 1e-12, rel_floor: float = 1e-6) -> Step | None:
    """The best single step of ``values`` (module docstring), or None when the series is too
    short (fewer than ``2 * min_side`` finite values)."""
    y = np.asarray([v for v in values if v is not None and np.isfinite(v)], float)
    n = len(y)
    if n < 2 * min_side:
        return None
    best = None
    for k in range(min_side, n - min_side + 1):
        a, b = float(np.median(y[:k])), float(np.median(y[k:]))
        resid = np.concatenate([y[:k] - a, y[k:] - b])
        sigma = robust_sigma(resid, float(np.median(y)), abs_floor, rel_floor)
        step = Step(k, b - a, sigma, a, b, abs(b - a) > threshold * sigma)
        if best is None or step.score > best.score:
            best = step
    return best


@dataclass(frozen=True)
class Latest:
    """A new value against the recent history: ``median`` and ``sigma`` of the last values,
    ``z = (value - median) / sigma``, ``flagged`` when ``|z| > threshold``."""

    value: float
    median: float
    sigma: float
    n: int
    flagged: bool

    @property
    def z(self) -> float:
        return (self.value - self.median) / self.sigma


def check_latest(history, value: float, window: int = DEFAULT_WINDOW,
                 threshold: float = DEFAULT_THRESHOLD, abs_floor: float = 1e-12,
                 rel_floor: float = 1e-6, min_runs: int = 3) -> Latest | None:
    """``value`` against the last ``window`` finite values of ``history`` (module docstring);
    None when fewer than ``min_runs`` values are recorded."""
    y = np.asarray([v for v in history if v is not None and np.isfinite(v)][-window:], float)
    if len(y) < min_runs or value is None or not np.isfinite(value):
        return None
    med = float(np.median(y))
    sigma = robust_sigma(y - med, med, abs_floor, rel_floor)
    return Latest(float(value), med, sigma, len(y), abs(value - med) > threshold * sigma)


def per_commit(points) -> tuple[list[str], list[float]]:
    """``points`` (commit, value) in time order -> (commits in order of first appearance, the
    median of each commit's values)."""
    order: list[str] = []
    groups: dict[str, list[float]] = {}
    for commit, v in points:
        if commit not in groups:
            order.append(commit)
            groups[commit] = []
        if v is not None and np.isfinite(v):
            groups[commit].append(float(v))
    keep = [c for c in order if groups[c]]
    return keep, [float(np.median(groups[c])) for c in keep]
