"""Defaults the command line shows before it parses its arguments, in a module that imports
nothing (the CLI starts without numpy; ``python -m isobench.bench.perf.startup``).

``DEFAULT_FACTOR``: the T factor, T's resolution relative to S: 2, the paper's Nyquist factor
(LaMar, Hamann & Joy 1999, Section 4); :mod:`methods.tgrid` uses it.
``GRADIENTS``: the shading normals' estimators, the first the default (:mod:`methods.gradients`).
:func:`kernel_cache_dir`: where the caster's generated kernels live (:mod:`methods.casting.caster`).
"""

import os
from pathlib import Path

DEFAULT_FACTOR = 2.0
GRADIENTS = ("analytic", "central")


def kernel_cache_dir() -> Path:
    """Where generated kernels live: ``$ISOBENCH_KERNEL_CACHE`` or ``~/.cache/isobench``, then
    ``kernels/`` (made if missing)."""
    root = os.environ.get("ISOBENCH_KERNEL_CACHE")
    base = Path(root) if root else Path(os.path.expanduser("~")) / ".cache" / "isobench"
    path = base / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path
