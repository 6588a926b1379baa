"""The volumes of the corner-case scenes of ``isobench stress`` (:mod:`bench.stress.scenes`):
analytic fields in world (z, y, x) coordinates, sampled on S grids, each builder returning
``(Volume, field or None)`` (None: no analytic field, the reference is S's Catmull-Rom
interpolant)."""

from __future__ import annotations

import numpy as np


class AnalyticField:
    """A :class:`methods.field.Field` from two callables of world (z, y, x) points (N, 3)."""

    def __init__(self, value, gradient):
        self._value = value
        self._gradient = gradient

    def value(self, points):
        p = np.asarray(points, np.float64)
        return np.asarray(self._value(p.reshape(-1, 3)), np.float64).reshape(p.shape[:-1])

    def gradient(self, points):
        p = np.asarray(points, np.float64)
        return np.asarray(self._gradient(p.reshape(-1, 3)), np.float64).reshape(p.shape)


class ScaledField:
    """``scale * fld``: the field of a volume whose values were multiplied by ``scale``."""

    def __init__(self, fld, scale: float):
        self.fld = fld
        self.scale = float(scale)

    def value(self, points):
        return self.scale * np.asarray(self.fld.value(points), np.float64)

    def gradient(self, points):
        return self.scale * np.asarray(self.fld.gradient(points), np.float64)


def quadric_field(centre, radius2, sign=1.0, offset=1.0):
    """``sign * (offset - |p - centre|^2 / radius2)`` in world coordinates."""
    c = np.asarray(centre, np.float64)

    def value(p):
        return sign * (offset - ((p - c) ** 2).sum(-1) / radius2)

    def gradient(p):
        return sign * (-2.0 * (p - c) / radius2)

    return AnalyticField(value, gradient)


def sample_field(fld, shape, spacing=(1.0, 1.0, 1.0)):
    """The field sampled at the grid points (index * world_scale) of an S grid."""
    ws = np.asarray(spacing, np.float64) / min(spacing)
    idx = np.indices(shape, dtype=np.float64).reshape(3, -1).T * ws
    return fld.value(idx).reshape(shape)


def stress_volume(values, spacing=(1.0, 1.0, 1.0), name="stress"):
    """A :class:`methods.volume.Volume` of ``values`` (z, y, x) with ``spacing``."""
    from isobench.methods.volume import make_volume
    return make_volume(values, spacing, name=name)


def ramp():
    """f = z on 17^3."""
    def value(p):
        return p[:, 0]

    def gradient(p):
        g = np.zeros_like(p)
        g[:, 0] = 1.0
        return g

    fld = AnalyticField(value, gradient)
    return stress_volume(sample_field(fld, (17, 17, 17)), name="ramp z"), fld


def negative_quadric():
    """f = -|p - c|^2 on 17^3, c = (8, 8, 8): integer values, spheres through grid points."""
    fld = quadric_field((8.0, 8.0, 8.0), 1.0, offset=0.0)   # f = -|p - c|^2
    return stress_volume(sample_field(fld, (17, 17, 17)), name="-|p - c|^2"), fld


def constant():
    """A constant volume (7) on 10^3, no field."""
    return stress_volume(np.full((10, 10, 10), 7.0), name="constant 7"), None


def binary_ball():
    """A ball of radius 5.5 on 17^3 as 0/1 values, no field."""
    fld = quadric_field((8.0, 8.0, 8.0), 5.5 ** 2)
    v = (sample_field(fld, (17, 17, 17)) >= 0).astype(np.float64)
    return stress_volume(v, name="binary ball"), None


def thin_disc(n):
    """The builder of a disc of radius 6 (a cylinder along z) on n x 17 x 17: n voxels thick,
    capped by S's faces."""
    def build():
        fld = quadric_field((0.0, 8.0, 8.0), 36.0)

        def value(p):
            q = p.copy()
            q[:, 0] = 0.0
            return fld.value(q)

        def gradient(p):
            q = p.copy()
            q[:, 0] = 0.0
            g = fld.gradient(q)
            g[:, 0] = 0.0
            return g

        f = AnalyticField(value, gradient)
        return stress_volume(sample_field(f, (n, 17, 17)), name=f"disc {n} thick"), f
    return build


def aniso_sphere():
    """A sphere of radius 14 on 6 x 33 x 33 with spacing 10:1:1."""
    spacing = (10.0, 1.0, 1.0)
    fld = quadric_field((25.0, 16.0, 16.0), 14.0 ** 2)
    return stress_volume(sample_field(fld, (6, 33, 33), spacing), spacing, "sphere, 10:1:1"), fld


def sphere(scale=1.0):
    """The builder of the sphere phantom on 17^3, its values times ``scale``; the builder's
    ``unscaled=True`` gives the phantom itself (the reference of a scaled scene)."""
    def build(unscaled=False):
        from isobench.bench.volumes.phantoms import get_phantom
        ph = get_phantom("sphere")
        shape = (17, 17, 17)
        vol = ph.volume(shape)
        fld = ph.field(shape)
        if scale != 1.0 and not unscaled:
            vol = stress_volume(vol.values.astype(np.float64) * scale, name=f"sphere x{scale:g}")
            fld = ScaledField(fld, scale)
        return vol, fld
    return build


def face_cut_ball():
    """A ball of radius 6 centred on S's z = 0 face, on 17^3."""
    fld = quadric_field((0.0, 8.0, 8.0), 36.0)
    return stress_volume(sample_field(fld, (17, 17, 17)), name="ball cut by z = 0"), fld

