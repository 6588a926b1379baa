"""Defaults the command line shows before it parses its arguments, in a module that imports
nothing (the CLI starts without numpy; ``python -m isobench.bench.perf.startup``).

``DEFAULT_FACTOR``: the T factor, T's resolution relative to S: 2, the paper's Nyquist factor
(LaMar, Hamann & Joy 1999, Section 4); :mod:`methods.tgrid` uses it.
``GRADIENTS``: the shading normals' estimators, the first the default (:mod:`methods.gradients`).
:func:`kernel_cache_dir`: where the caster's generated kernels live (:mod:`methods.casting.caster`).
:func:`user_cache_dir`: the user's isobench cache (``score``'s references, the task costs).
``DEFAULT_SIZE``: the image side of ``render``, ``score``, ``animate`` and ``run`` (issue 16: at
least 256^2, so the artifacts are visible).
"""

import os
from pathlib import Path

DEFAULT_FACTOR = 2.0
GRADIENTS = ("analytic", "central")
DEFAULT_SIZE = 256


def user_cache_dir() -> Path:
    """The user's isobench cache: ``$ISOBENCH_CACHE``, else ``$XDG_CACHE_HOME/isobench``, else
    ``~/.cache/isobench`` (not made here)."""
    root = os.environ.get("ISOBENCH_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or Path(os.path.expanduser("~")) / ".cache"
    return Path(base) / "isobench"


def kernel_cache_dir() -> Path:
    """Where generated kernels live: ``$ISOBENCH_KERNEL_CACHE`` or ``~/.cache/isobench``, then
    ``kernels/`` (made if missing)."""
    root = os.environ.get("ISOBENCH_KERNEL_CACHE")
    base = Path(root) if root else Path(os.path.expanduser("~")) / ".cache" / "isobench"
    path = base / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path
