"""isobench — a benchmark and validation suite for isosurface interpolation schemes.

The method of LaMar, Hamann & Joy, *High-quality rendering of smooth isosurfaces* (1999). One
import namespace, four floors (DESIGN.md, "The house"):

* :mod:`isobench.methods` — the numerics: volumes, views, T grid, resamplers, tracers, the caster;
* :mod:`isobench.metrics` — the scoring: the Embree reference, image and temporal metrics;
* :mod:`isobench.reports` — the results schema, the HTML report, the regression check;
* :mod:`isobench.bench` — volumes and scenes, the study runner, benchmarks, the command line.

In the source tree the floors are the folders ``methods/``, ``metrics/``, ``reports/`` and
``bench/`` at the repository root; ``pyproject.toml`` maps them under this package.
"""

__version__ = "0.1.0"
