"""Defaults the command line shows before it parses its arguments, in a module that imports
nothing (the CLI starts without numpy; ``python -m isobench.bench.perf.startup``).

``DEFAULT_FACTOR``: the T factor, T's resolution relative to S: 2, the paper's Nyquist factor
(LaMar, Hamann & Joy 1999, Section 4); :mod:`methods.tgrid` uses it.
``GRADIENTS``: the shading normals' estimators, the first the default (:mod:`methods.gradients`).
"""

DEFAULT_FACTOR = 2.0
GRADIENTS = ("analytic", "central")
