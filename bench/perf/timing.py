"""Small timing helpers shared by the benchmarks (asv-style: warm up, repeat, take the best)."""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path


def best_of(fn, repeat: int = 5, warmup: int = 1) -> float:
    """Seconds of the fastest of ``repeat`` calls of ``fn`` after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def interleaved(fns: dict, repeat: int, warmup: int = 0, before_each=None,
                keep: bool = False) -> tuple[dict, dict]:
    """The seconds of ``repeat`` calls of each of ``fns`` (name -> callable), the calls
    interleaved round by round (a b c, a b c, ...), so that a slow spell of a shared machine
    touches every candidate alike; ``warmup`` untimed rounds first, and ``before_each()``
    (untimed) before every timed call. Returns (name -> list of seconds, name -> the last
    call's result where ``keep``, else nothing: a result is dropped before the next call)."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    seconds = {name: [] for name in fns}
    last = {}
    for _ in range(repeat):
        for name, fn in fns.items():
            if before_each is not None:
                before_each()
            t0 = time.perf_counter()
            result = fn()
            seconds[name].append(time.perf_counter() - t0)
            if keep:
                last[name] = result
            del result
    return seconds, last


def best_of_interleaved(fns: dict, repeat: int = 3, warmup: int = 1) -> dict:
    """Seconds of the fastest of ``repeat`` calls of each of ``fns`` (name -> callable),
    :func:`interleaved`, ``warmup`` rounds first."""
    seconds, _ = interleaved(fns, repeat, warmup)
    return {name: min(s, default=float("inf")) for name, s in seconds.items()}


#: :func:`settle`'s window (s) and the share of it in CPU time below which the process is idle
SETTLE_WINDOW = 0.05
SETTLE_SHARE = 0.1


def settle(max_s: float = 2.0) -> float:
    """Wait, untimed, until this process's threads are idle: a window of
    :data:`SETTLE_WINDOW` s with less than :data:`SETTLE_SHARE` of it in CPU time, at most
    ``max_s``; return the seconds waited. Embree's worker threads spin for about 0.1 s of CPU
    after a trace, so a run timed right after the mesh pipeline's paid for it: catmull-rom's
    first frame 0.513 s (median of 8) right after a mesh run, 0.463 s after one and a settling
    pause, 0.456 s after another catmull-rom frame."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < max_s:
        c0 = time.process_time()
        time.sleep(SETTLE_WINDOW)
        if time.process_time() - c0 < SETTLE_SHARE * SETTLE_WINDOW:
            break
    return time.perf_counter() - t0


def environment() -> dict:
    """Machine and package versions, for the JSON a benchmark writes."""
    import numba
    import numpy
    import scipy
    env = {"python": platform.python_version(), "machine": platform.machine(),
           "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
           "numba_threads": numba.config.NUMBA_NUM_THREADS, "numpy": numpy.__version__,
           "numba": numba.__version__, "scipy": scipy.__version__}
    env["vtk"] = _vtk_version()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    env["processor"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return env


def _vtk_version() -> str | None:
    """VTK's version, or None where it is not installed: its own word where it is loaded,
    else its distribution's (importing VTK to ask takes about a second)."""
    vtk = sys.modules.get("vtk")
    if vtk is not None:
        return vtk.vtkVersion.GetVTKVersion()
    from importlib import metadata
    try:
        return metadata.version("vtk")
    except metadata.PackageNotFoundError:
        return None


def write_json(path, payload: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload, indent=2))
    os.replace(tmp, path)
    return path


def print_table(rows: list[dict], columns: list[tuple[str, str, str]]) -> None:
    """Print rows as a table; columns are (key, header, format)."""
    cells = [[format(r[k], f) if isinstance(r.get(k), (int, float)) else str(r.get(k, ""))
              for k, _, f in columns] for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, (_, h, _) in enumerate(columns)]
    print("  ".join(h.ljust(w) for (_, h, _), w in zip(columns, widths)))
    for c in cells:
        print("  ".join(v.ljust(w) for v, w in zip(c, widths)))
