"""Timings with their spread: repeated measurements reported as median, min and max.

A benchmark's rule: every number carries its spread, and an ordering is claimed only where it
exceeds the spread. The matrix renders every frame of a method ``repeats`` times
(:data:`DEFAULT_REPEATS`), in passes over the frames (pass r renders frame 0, 1, ... as an
animation would, so each sample is measured as an animation's frame is); each pass is a task
(:func:`bench.study.tasks.task_frames`) and the runner runs pass 0 of every method before pass
1 of any (as :func:`bench.perf.timing.best_of_interleaved` does), so that a slow spell of a
shared machine touches every method alike and each method's spread spans the whole run. The
mesh competitor builds its mesh once per pass.

For a stage of :data:`FRAME_STAGES` the *samples* are one per frame and repeat, frame-major
(``samples[f * repeats + r]``: frame f of pass r), and the record's scalar is their median; the
one-off ``build_s`` has one sample per pass. Peak memory is a maximum, not a timing: no spread.
"""

from __future__ import annotations

import statistics

DEFAULT_REPEATS = 3
FRAME_STAGES = ("resample_s", "bounds_s", "trace_s", "shade_s", "total_s")
SPREAD_STAGES = FRAME_STAGES + ("build_s",)


def spread(samples) -> dict:
    """``{"median", "min", "max", "samples"}`` of a non-empty sequence of seconds; the median
    is :func:`statistics.median` (the mean of the two middle values for an even count)."""
    values = [float(s) for s in samples]
    if not values:
        raise ValueError("spread: expected at least one sample")
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "samples": values}


def frame_samples(per_frame: list[dict], stage: str) -> list[float]:
    """The samples of ``stage`` in frame-major order from per-frame dicts ``{stage: [one
    sample per repeat]}`` (module docstring)."""
    return [float(s) for t in per_frame for s in t[stage]]


def timing_record(per_frame: list[dict], build_samples, repeats: int,
                  loadavg: float | None = None) -> dict:
    """A record's ``timings`` (:data:`reports.schema.TIMING_FIELDS`): per stage the median of
    its samples, the one-off build's median, the largest peak memory, ``repeats`` and
    ``spread`` (per stage :func:`spread`). ``per_frame``: ``{stage: [seconds per repeat],
    "peak_mem_mb": MiB}`` per frame; ``build_samples``: one build time per repeat (None: no
    build, zeros); ``loadavg``: the machine's 1-minute load average the renders ran under."""
    out = {}
    spreads = {k: spread(frame_samples(per_frame, k)) for k in FRAME_STAGES}
    spreads["build_s"] = spread(build_samples if build_samples else [0.0] * repeats)
    for k, s in spreads.items():
        out[k] = s["median"]
    out["peak_mem_mb"] = float(max(t["peak_mem_mb"] for t in per_frame))
    out["repeats"] = int(repeats)
    out["loadavg"] = None if loadavg is None else float(loadavg)
    out["spread"] = spreads
    return out


def loadavg_1min() -> float | None:
    """The machine's 1-minute load average (None where the platform has none)."""
    import os
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def render_digest(hits, rgb) -> str:
    """SHA-256 of a render's hit mask, depth, normal and RGB (their shapes, dtypes and bytes):
    two renders have the same digest exactly when they are identical bit for bit (but for a
    hash collision)."""
    import hashlib

    import numpy as np
    h = hashlib.sha256()
    for a in (hits.mask, hits.depth, hits.normal, rgb):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def bit_identical(hits_a, rgb_a, hits_b, rgb_b) -> bool:
    """Whether two renders of one view are identical bit for bit: hit mask, depth, normal and
    RGB (their bytes, so NaNs and signed zeros count too)."""
    import numpy as np
    return all(np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
               for a, b in ((hits_a.mask, hits_b.mask), (hits_a.depth, hits_b.depth),
                            (hits_a.normal, hits_b.normal), (rgb_a, rgb_b)))


def path_timings(renders, repeats: int) -> dict:
    """``score``'s timings of a camera path rendered in ``repeats`` passes (renders of the
    first pass, each with ``timings["samples"]``: stage -> seconds per pass): per stage the
    median over passes of the path's total, ``repeats``, and ``spread`` (per stage
    :func:`spread` of the per-pass totals; ``render_s`` is the whole render)."""
    stages = {"resample_s": "resample_s", "bounds_s": "bounds_s", "trace_s": "trace_s",
              "shade_s": "shade_s", "render_s": "total_s"}
    spreads = {name: spread([sum(r.timings["samples"][k][p] for r in renders)
                             for p in range(repeats)]) for name, k in stages.items()}
    out = {name: s["median"] for name, s in spreads.items()}
    out["repeats"] = int(repeats)
    out["spread"] = spreads
    return out
