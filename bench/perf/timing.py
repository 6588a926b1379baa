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


def best_of_interleaved(fns: dict, repeat: int = 3, warmup: int = 1) -> dict:
    """Seconds of the fastest of ``repeat`` calls of each of ``fns`` (name -> callable), the
    calls interleaved round by round (a b c, a b c, ...), so that a slow spell of a shared
    machine touches every candidate alike; ``warmup`` rounds first."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    best = {name: float("inf") for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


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
