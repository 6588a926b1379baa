"""Built-in analytic phantoms: scalar fields with closed-form values and gradients.

A phantom is a continuous scalar field plus a default sampling of it. ``volume(shape)`` samples
the field at the grid points of an S grid of that shape (world point of index (z, y, x) =
index * ``Volume.world_scale``, see :mod:`methods.volume`); ``field(shape)`` returns the very
function that ``volume(shape)`` samples, with its analytic gradient d f / d world (z, y, x), for
the reference renderer (DESIGN.md, "The house": phantoms supply their analytic field).

*Shape.* Every phantom is defined in a *canonical frame* tied to its default grid. A phantom
sampled at another shape is the same object at another resolution: the canonical frame is centred on
the grid centre and scaled uniformly by ``s = min_i (n_i - 1) / (d_i - 1)`` (n the requested, d the
default shape), so lengths quoted "in voxels" below are voxels of the default grid. The
Marschner-Lobb signal is the exception that proves the rule: its canonical frame is the cube [-1,
1]^3 spanned by the grid on every axis (index 0 -> -1, n - 1 -> +1), as in Marschner & Lobb (1994).

Phantoms (LaMar, Hamann & Joy 1999 use a CT skull and an equine metacarpal, Section 7; these
phantoms give the same kind of surfaces with a known ground truth):

* ``sphere``: f = 1 - |p - c|^2 / rho^2. Quadratic, so Catmull-Rom reproduces it exactly.
* ``torus``: f = 1 - ((sqrt(x^2 + y^2) - R)^2 + z^2) / a^2, axis along z (array axis 0).
* ``marschner-lobb``: the Marschner & Lobb (1994) test signal.
* ``skull``: a smooth CT-like head (air, a bony shell with bumps and holes, brain), the stand-in
  for the paper's 64 x 64 x 68 CT skull of Figs. 6-10.
"""

from __future__ import annotations

import math

import numpy as np

from isobench.bench.volumes.skull_kernel import skull_points
from isobench.methods.errors import InputError
from isobench.methods.volume import Volume, make_volume

__all__ = ["PHANTOMS", "MarschnerLobb", "Phantom", "PhantomField", "Skull", "Sphere", "Torus",
           "get_phantom"]


def _as_shape(shape, what: str) -> tuple[int, int, int]:
    """Validate a grid shape: three integers >= 2 (a cell needs two samples per axis)."""
    try:
        out = tuple(int(n) for n in shape)
        ok = len(out) == 3 and all(float(n) == float(m) for n, m in zip(out, shape, strict=True))
    except (TypeError, ValueError):
        ok = False
    if not ok or min(out) < 2:
        raise InputError(f"{what}: shape must be three integers >= 2 (z, y, x), got {shape!r}")
    return out


def _as_points(points) -> np.ndarray:
    """Points as a float64 array of shape (..., 3), world (z, y, x)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise InputError(f"points: expected an array of shape (N, 3) world (z, y, x), "
                         f"got shape {p.shape}")
    return p


class PhantomField:
    """A phantom's field for one grid shape, in that grid's world frame.

    Definition: ``value(p) = F(q)``, ``gradient(p) = grad_q F(q) * scale`` with
    ``q = (p - centre) * scale`` (per axis), where F is the phantom's canonical function.
    Implements :class:`methods.field.Field`. Points are (N, 3) world (z, y, x) float64
    (any leading shape works); the result has shape (N,) for values and (N, 3) for gradients.
    """

    def __init__(self, phantom: Phantom, shape: tuple[int, int, int], centre: np.ndarray,
                 scale: np.ndarray):
        self.phantom = phantom
        self.shape = shape
        self.centre = np.asarray(centre, dtype=np.float64)
        self.scale = np.asarray(scale, dtype=np.float64)

    def canonical(self, points) -> np.ndarray:
        """Canonical coordinates q = (p - centre) * scale of world points p."""
        return (_as_points(points) - self.centre) * self.scale

    def value(self, points) -> np.ndarray:
        """Field values at world points (N, 3): shape (N,), float64."""
        return self.phantom.canonical_value(self.canonical(points))

    def gradient(self, points) -> np.ndarray:
        """Analytic gradient d f / d world (z, y, x) at points (N, 3): shape (N, 3), float64."""
        return self.phantom.canonical_gradient(self.canonical(points)) * self.scale

    def value_and_gradient(self, points) -> tuple[np.ndarray, np.ndarray]:
        """``(value(points), gradient(points))`` in one pass where the phantom shares the work
        (:meth:`Phantom.canonical_value_and_gradient`); the same numbers as the two calls."""
        v, g = self.phantom.canonical_value_and_gradient(self.canonical(points))
        return v, g * self.scale

    def __repr__(self) -> str:
        return f"PhantomField({self.phantom.name!r}, shape={self.shape})"


class NegatedField:
    """``-f`` of a field ``f`` (value and gradient negated; :class:`methods.field.Field`): a
    phantom's truth where the solid is {f < iso} (``--invert``, the scene key ``invert``)."""

    def __init__(self, fld):
        self.fld = fld

    def value(self, points):
        return -self.fld.value(points)

    def gradient(self, points):
        return -self.fld.gradient(points)

    def value_and_gradient(self, points):
        joint = getattr(self.fld, "value_and_gradient", None)
        if joint is None:
            return self.value(points), self.gradient(points)
        v, g = joint(points)
        return -v, -g

    def __repr__(self) -> str:
        return f"NegatedField({self.fld!r})"


class Phantom:
    """Base class of the analytic phantoms.

    Attributes: ``name``, ``description`` (one sentence), ``default_shape`` (z, y, x),
    ``default_iso``, ``spacing`` (dz, dy, dx), and the default camera ``default_rotate`` (yaw,
    pitch, roll degrees) and ``default_zoom`` that show the surface: the one its built-in scene,
    ``isobench run``, ``render``, ``score`` and ``animate`` use (one source of truth; oblique,
    never straight down an axis onto a face of S's box). Subclasses define the canonical function
    ``canonical_value(q)`` and its gradient ``canonical_gradient(q)`` (q: (..., 3) canonical
    (z, y, x)); the default canonical frame is default-grid voxels about the grid centre,
    scaled uniformly with the shape (see the module docstring).
    """

    name: str = ""
    description: str = ""
    default_shape: tuple[int, int, int] = (41, 41, 41)
    default_iso: float = 0.0
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    default_rotate: tuple[float, float, float] = (30.0, 20.0, 0.0)
    default_zoom: float = 1.0

    @property
    def world_scale(self) -> np.ndarray:
        """World units per index step along (z, y, x): ``spacing / min(spacing)``."""
        s = np.asarray(self.spacing, dtype=np.float64)
        return s / s.min()

    def canonical_value_and_gradient(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``(canonical_value(q), canonical_gradient(q))``; a phantom whose value and gradient
        share their intermediate terms computes them once (the same numbers)."""
        return self.canonical_value(q), self.canonical_gradient(q)

    def shape_or_default(self, shape=None) -> tuple[int, int, int]:
        if shape is None:
            return tuple(self.default_shape)
        return _as_shape(shape, f"phantom {self.name!r}")

    def frame(self, shape: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
        """World centre of the grid and the per-axis canonical units per world unit."""
        ws = self.world_scale
        n = np.asarray(shape, dtype=np.float64)
        d = np.asarray(self.default_shape, dtype=np.float64)
        centre = (n - 1.0) / 2.0 * ws
        s = float(np.min((n - 1.0) / (d - 1.0)))
        return centre, np.full(3, 1.0 / s)

    def field(self, shape=None) -> PhantomField:
        """The continuous field that ``volume(shape)`` samples (value and analytic gradient)."""
        shape = self.shape_or_default(shape)
        centre, scale = self.frame(shape)
        return PhantomField(self, shape, centre, scale)

    def volume(self, shape=None) -> Volume:
        """Sample the field at the grid points (index * world_scale) of an S grid of ``shape``.

        Values are evaluated in float64 and stored float32 (:func:`methods.volume.make_volume`).
        """
        shape = self.shape_or_default(shape)
        fld = self.field(shape)
        ws = self.world_scale
        nz, ny, nx = shape
        yy, xx = np.meshgrid(np.arange(ny) * ws[1], np.arange(nx) * ws[2], indexing="ij")
        out = np.empty(shape, dtype=np.float64)
        for k in range(nz):          # one z slice at a time keeps memory flat for big shapes
            pts = np.stack([np.full_like(yy, k * ws[0]), yy, xx], axis=-1)
            out[k] = fld.value(pts)
        vol = make_volume(out, self.spacing, name=self.name, what=f"phantom {self.name!r}")
        vol.meta.update(source="phantom", phantom=self.name, default_iso=self.default_iso)
        return vol

    def canonical_value(self, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def canonical_gradient(self, q: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<phantom {self.name!r} {self.default_shape} iso={self.default_iso}>"


class Sphere(Phantom):
    """Sphere: f(q) = 1 - |q|^2 / rho^2, rho = 14 voxels, centre = the grid centre.

    Higher inside; f = 1 at the centre, 0 on the sphere |q| = rho (the default isosurface).
    grad f = -2 q / rho^2. A quadratic, so the Catmull-Rom spline (LaMar et al. 1999,
    Section 3, Eq. for the tricubic approximant) reproduces it exactly away from the borders.
    """

    name = "sphere"
    description = ("A sphere of radius 14 voxels, f = 1 - |p - c|^2 / rho^2 (quadratic, so "
                   "Catmull-Rom reproduces it exactly).")
    default_shape = (41, 41, 41)
    default_iso = 0.0
    radius = 14.0

    def canonical_value(self, q):
        return 1.0 - np.sum(q * q, axis=-1) / self.radius**2

    def canonical_gradient(self, q):
        return -2.0 * q / self.radius**2


class Torus(Phantom):
    """Torus about the z axis (array axis 0): f = 1 - ((r - R)^2 + z^2) / a^2, r = sqrt(x^2+y^2).

    R = 11 voxels (centre-line radius), a = 5 voxels (tube radius); (z, y, x) relative to the grid
    centre. Gradient: df/dz = -2 z / a^2, df/dy = -2 (r - R) y / (r a^2), df/dx likewise with x.
    On the axis r = 0 the field has a cone point (deep outside the tube, f = 1 - (R^2+z^2)/a^2);
    there the radial terms are set to 0 (the symmetric subgradient).
    """

    name = "torus"
    description = ("A torus about the z axis with centre-line radius 11 and tube radius 5 "
                   "voxels, f = 1 - ((r - R)^2 + z^2) / a^2.")
    default_shape = (41, 41, 41)
    default_iso = 0.0
    major_radius = 11.0
    minor_radius = 5.0

    def canonical_value(self, q):
        z, y, x = q[..., 0], q[..., 1], q[..., 2]
        r = np.hypot(x, y)
        return 1.0 - ((r - self.major_radius) ** 2 + z * z) / self.minor_radius**2

    def canonical_gradient(self, q):
        z, y, x = q[..., 0], q[..., 1], q[..., 2]
        r = np.hypot(x, y)
        a2 = self.minor_radius**2
        with np.errstate(divide="ignore", invalid="ignore"):
            radial = np.where(r > 0.0, -2.0 * (r - self.major_radius) / (r * a2), 0.0)
        return np.stack([-2.0 * z / a2, radial * y, radial * x], axis=-1)


class MarschnerLobb(Phantom):
    """The Marschner-Lobb test signal (Marschner & Lobb 1994, "An evaluation of reconstruction
    filters for volume rendering", Proc. IEEE Visualization '94, Eq. 1).

    rho(x, y, z) = [1 - sin(pi z / 2) + alpha (1 + rho_r(sqrt(x^2 + y^2)))] / (2 (1 + alpha)),
    rho_r(r) = cos(2 pi f_M cos(pi r / 2)), f_M = 6, alpha = 0.25, on [-1, 1]^3 with z = array
    axis 0; grid index 0 maps to -1 and n - 1 to +1 on every axis. Gradient (chain rule):
    d rho / dz = -(pi / 4) cos(pi z / 2) / (1 + alpha);
    d rho / dx = alpha / (2 (1 + alpha)) * pi^2 f_M sin(2 pi f_M cos(pi r / 2)) sin(pi r / 2) x / r
    (likewise y), with sin(pi r / 2) / r = (pi / 2) sinc(r / 2) smooth at r = 0; times
    d(domain)/d(world) = 2 / ((n - 1) world_scale) per axis. Default 41^3 puts samples on both
    faces (the original study used 40^3); default isovalue 0.5 as in Marschner & Lobb.
    """

    name = "marschner-lobb"
    description = ("The Marschner-Lobb (1994) test signal on [-1, 1]^3, f_M = 6, alpha = 0.25, "
                   "whose high-frequency ripples expose reconstruction-filter errors.")
    default_shape = (41, 41, 41)
    default_iso = 0.5
    default_rotate = (160.0, 40.0, 0.0)       # from above the ripples
    default_zoom = 1.6                        # the ripples fill ~80 % of the image
    f_M = 6.0
    alpha = 0.25

    def frame(self, shape):
        ws = self.world_scale
        n = np.asarray(shape, dtype=np.float64)
        centre = (n - 1.0) / 2.0 * ws
        return centre, 2.0 / ((n - 1.0) * ws)

    def canonical_value(self, q):
        z, y, x = q[..., 0], q[..., 1], q[..., 2]
        r = np.hypot(x, y)
        rho_r = np.cos(2.0 * math.pi * self.f_M * np.cos(math.pi * r / 2.0))
        return ((1.0 - np.sin(math.pi * z / 2.0) + self.alpha * (1.0 + rho_r))
                / (2.0 * (1.0 + self.alpha)))

    def canonical_gradient(self, q):
        z, y, x = q[..., 0], q[..., 1], q[..., 2]
        r = np.hypot(x, y)
        norm = 2.0 * (1.0 + self.alpha)
        dz = -(math.pi / 2.0) * np.cos(math.pi * z / 2.0) / norm
        u = 2.0 * math.pi * self.f_M * np.cos(math.pi * r / 2.0)
        # d rho_r / dr = -sin(u) du/dr, du/dr = -pi^2 f_M sin(pi r / 2); divided by r for x / r.
        sin_over_r = (math.pi / 2.0) * np.sinc(r / 2.0)
        drad_over_r = math.pi**2 * self.f_M * np.sin(u) * sin_over_r
        c = self.alpha / norm * drad_over_r
        return np.stack([dz, c * y, c * x], axis=-1)


def _sigma(t):
    """Smooth step sigma(t) = (1 + tanh t) / 2 and its derivative (1 - tanh^2 t) / 2."""
    th = np.tanh(t)
    return 0.5 * (1.0 + th), 0.5 * (1.0 - th * th)


def _ellipsoid_depth(q, semi_axes, mean_radius, eps=1e-6, grad=True):
    """Signed-distance-like depth of an ellipsoid and its gradient (None unless ``grad``).

    D(q) = m (rho - 1), rho = sqrt(sum (q_i / a_i)^2 + eps^2), m the mean radius: negative
    inside, ~ the distance (within the ratio of the semi-axes) near the surface; smooth
    everywhere (eps removes the cone point at the centre). grad D = m q_i / (a_i^2 rho).
    """
    a = np.asarray(semi_axes, dtype=np.float64)
    rho = np.sqrt(np.sum((q / a) ** 2, axis=-1) + eps * eps)
    return mean_radius * (rho - 1.0), \
        (mean_radius * q / (a * a) / rho[..., None] if grad else None)


class Skull(Phantom):
    """A smooth CT-like skull at the size of the paper's CT skull (LaMar, Hamann & Joy 1999,
    Section 7, Figs. 6-10: a 64 x 64 x 68 CAT scan whose stripe artifacts motivated the paper).

    Canonical frame: voxels about the grid centre of the default (68, 64, 64) grid (z, y, x).
    Tissue classes (CT-like raw values): air 0, brain / soft tissue 1000, bone 3000. With the
    smooth step sigma(t) = (1 + tanh t) / 2 and edge width w = 1.3 voxels (10-90 % rise over
    2 atanh(0.8) w = 2.86 voxels: band-limited like a CT scanner's point-spread function, so that
    the 68 x 64 x 64 samples resolve the edge and the artifacts the paper measures are those of
    the reconstruction, not aliasing of the phantom; at w = 0.65 every reconstruction of the
    samples, the Catmull-Rom reference included, shows contour ripples):

    * outer skull surface d_o = D(q; A_o) - b(q) with A_o = (29, 27, 24) voxels (z, y, x),
      D the ellipsoid depth of :func:`_ellipsoid_depth` and bumps / ridges
      b(q) = sum_j B_j sin(K_j . q + phi_j) (four plane waves, wavelengths 7-13 voxels,
      amplitudes 0.2-0.35 voxels);
    * inner skull surface d_i = D(q; A_o - 3.5): a shell 3.5 voxels thick (2.3-4.7 with bumps);
    * holes: two orbits at the front (+y) and a foramen magnum at the bottom (z < 0),
      ellipsoids E_k with depth d_k cut out of the bone, h = prod_k (1 - sigma(-d_k / w));
    * s_o = sigma(-d_o / w), s_i = sigma(-d_i / w), s_k = sigma(-d_k / w) and
      f = s_o [3000 (1 - s_i) h + 1000 s_i].

    The default isovalue 1500 is the middle of the air / bone ramp, so away from the holes the
    isosurface is the outer skull surface d_o = 0 (within 1e-3 voxels); through the holes one sees
    the inner skull surface (bone / brain ramp, s_i = 3/4). Gradient by the product and chain
    rules: grad s = -sigma'(-d / w) grad d / w, grad h = -sum_k grad s_k prod_{j != k} (1 - s_j),
    grad f = grad s_o [3000 (1 - s_i) h + 1000 s_i]
             + s_o [-3000 h grad s_i + 3000 (1 - s_i) grad h + 1000 grad s_i].
    """

    name = "skull"
    description = ("A smooth CT-like skull (air 0, bone shell 3000 with bumps, orbits and a "
                   "foramen, brain 1000) at the paper's 64 x 64 x 68 size, iso 1500 on the bone.")
    default_shape = (68, 64, 64)
    default_iso = 1500.0
    spacing = (1.0, 1.0, 1.0)
    default_zoom = 1.4

    air, brain, bone = 0.0, 1000.0, 3000.0
    width = 1.3
    outer_axes = (29.0, 27.0, 24.0)
    thickness = 3.5
    # bumps and ridges: (amplitude, unit direction (z, y, x), wavelength, phase), in voxels
    bumps = ((0.35, (0.0, 0.6, 0.8), 11.0, 0.3),
             (0.30, (0.8, 0.0, 0.6), 9.0, 1.1),
             (0.35, (0.6, 0.8, 0.0), 13.0, 2.0),
             (0.20, (0.57735026919, -0.57735026919, 0.57735026919), 7.0, 0.7))
    # holes: (centre (z, y, x), semi-axes (z, y, x)); centres on the mid-shell ellipsoid
    holes = (((-5.0, 22.62, -9.0), (4.0, 6.0, 4.5)),     # right orbit
             ((-5.0, 22.62, 9.0), (4.0, 6.0, 4.5)),      # left orbit
             ((-27.06, -3.0, 0.0), (5.0, 5.5, 4.5)))     # foramen magnum

    def _bump(self, q, grad=True):
        b = np.zeros(q.shape[:-1])
        gb = np.zeros(q.shape) if grad else None
        for amp, direction, wavelength, phase in self.bumps:
            k = 2.0 * math.pi / wavelength * np.asarray(direction)
            arg = q @ k + phase
            b += amp * np.sin(arg)
            if grad:
                gb += (amp * np.cos(arg))[..., None] * k
        return b, gb

    def _parts(self, q, grad=True):
        """The smooth indicators and their gradients: (s_o, s_i, [s_k]) each with grad (None
        unless ``grad``: the values are the same either way, the gradients cost as much
        again)."""
        w = self.width
        ao = np.asarray(self.outer_axes)
        ai = ao - self.thickness
        do, gdo = _ellipsoid_depth(q, ao, float(np.exp(np.mean(np.log(ao)))), grad=grad)
        b, gb = self._bump(q, grad)
        do, gdo = do - b, (gdo - gb if grad else None)
        di, gdi = _ellipsoid_depth(q, ai, float(np.exp(np.mean(np.log(ai)))), grad=grad)
        out = []
        for d, gd in [(do, gdo), (di, gdi)] + [
                _ellipsoid_depth(q - np.asarray(c), ax, float(np.mean(ax)), grad=grad)
                for c, ax in self.holes]:
            s, ds = _sigma(-d / w)
            out.append((s, (-ds / w)[..., None] * gd if grad else None))
        return out[0], out[1], out[2:]

    def canonical_value(self, q):
        return skull_points(self, q, grad=False)[0]

    def canonical_gradient(self, q):
        return skull_points(self, q, grad=True)[1]

    def canonical_value_and_gradient(self, q):
        return skull_points(self, q, grad=True)

    def numpy_value_and_gradient(self, q):
        """The class docstring's formulas with numpy array operations: the readable form of
        what :func:`bench.volumes.skull_kernel.skull_points` computes point by point (and its
        test)."""
        parts = self._parts(q)
        return self._value_of(parts), self._gradient_of(parts)

    def _value_of(self, parts):
        (so, _), (si, _), holes = parts
        h = np.ones_like(so)
        for sk, _ in holes:
            h = h * (1.0 - sk)
        return so * (self.bone * (1.0 - si) * h + self.brain * si) + self.air * (1.0 - so)

    def _gradient_of(self, parts):
        (so, gso), (si, gsi), holes = parts
        h = np.ones_like(so)
        for sk, _ in holes:
            h = h * (1.0 - sk)
        gh = np.zeros_like(gso)
        for k, (_, gsk) in enumerate(holes):
            others = np.ones_like(so)
            for j, (sj, _) in enumerate(holes):
                if j != k:
                    others = others * (1.0 - sj)
            gh -= others[..., None] * gsk
        inner = self.bone * (1.0 - si) * h + self.brain * si
        ginner = ((self.brain - self.bone * h)[..., None] * gsi
                  + (self.bone * (1.0 - si))[..., None] * gh)
        return (inner - self.air)[..., None] * gso + so[..., None] * ginner


PHANTOMS: dict[str, Phantom] = {p.name: p for p in (Sphere(), Torus(), MarschnerLobb(), Skull())}


def get_phantom(name: str) -> Phantom:
    """The registered phantom called ``name`` (see :data:`PHANTOMS`)."""
    try:
        return PHANTOMS[name]
    except (KeyError, TypeError):
        raise InputError(f"phantom: unknown name {name!r}; expected one of "
                         f"{', '.join(sorted(PHANTOMS))}") from None
