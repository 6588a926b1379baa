"""The direct path: rays traced through S itself, at any direction, with no rotation step.

LaMar, Hamann & Joy (1999), Section 8 ("We also will investigate the elimination of the
rotation steps"). Each pixel's ray walks S's cells (:mod:`methods.direct.kernel`, a 3-D DDA after
Amanatides & Woo 1987); per cell the interpolant along the ray is a polynomial in the ray
parameter (:mod:`methods.direct.segments`): a cubic for the trilinear interpolant (Parker et al.
1998; Marmitt et al. 2004), solved with the project's robust cubic solver, and of degree 9 for
the tricubic Catmull-Rom interpolant, whose first root is isolated by Bernstein subdivision
(:mod:`methods.direct.bernstein`). :func:`methods.direct.render.render_direct` is the entry the
registry's ``direct`` spec names.
"""
