"""Headlight shading and the T-gradient -> eye-normal map against their closed forms."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isobench.methods.hits import HitBuffer
from isobench.methods.render import normals_from_t_gradient
from isobench.methods.shading import Material, shade


def _hits(mask, normal):
    h, w = mask.shape
    return HitBuffer(mask, np.where(mask, 1.0, np.nan), normal.astype(np.float32),
                     np.zeros((h, w), np.int32), np.zeros((h, w), np.int32))


def test_shade_is_lambert_plus_blinn_phong_headlight():
    m = Material()
    nz = np.array([[1.0, 0.5, 0.0], [0.2, 0.9, 0.7]])
    normal = np.zeros(nz.shape + (3,))
    normal[..., 2] = nz
    normal[..., 0] = np.sqrt(1 - nz ** 2)
    mask = np.array([[True, True, True], [False, True, True]])
    rgb = shade(_hits(mask, normal), m)
    expect = np.clip(np.asarray(m.albedo) * (m.ambient + m.diffuse * nz[..., None])
                     + m.specular * nz[..., None] ** m.shininess, 0, 1)
    expect[~mask] = m.background
    np.testing.assert_allclose(rgb, expect, rtol=1e-6, atol=1e-7)
    assert rgb.dtype == np.float32


def test_shade_clips_to_unit_range_and_paints_background():
    m = Material(albedo=(2.0, 1.0, 0.0), ambient=0.5, diffuse=1.0, specular=0.9,
                 background=(1.5, -0.2, 0.3))
    mask = np.array([[True, False]])
    normal = np.array([[[0, 0, 1.0], [0, 0, 1.0]]])
    rgb = shade(_hits(mask, normal), m)
    np.testing.assert_allclose(rgb[0, 0], [1.0, 1.0, 0.9], rtol=1e-6)
    np.testing.assert_allclose(rgb[0, 1], [1.0, 0.0, 0.3], rtol=1e-6)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-1e3, 1e3)] * 3), min_size=1, max_size=30))
def test_eye_normals_are_unit_viewer_facing_and_parallel_to_gradient(grads):
    g = np.array(grads, np.float64)[None]
    mask = np.ones(g.shape[:2], bool)
    n = normals_from_t_gradient(g, mask).astype(np.float64)[0]
    eye = np.stack([g[0, :, 2], -g[0, :, 1], -g[0, :, 0]], axis=-1)
    norm = np.linalg.norm(eye, axis=-1)
    zero = norm == 0
    np.testing.assert_allclose(n[zero], np.tile([0, 0, 1.0], (zero.sum(), 1)))
    unit = eye[~zero] / norm[~zero, None]
    unit = np.where(unit[:, 2:3] < 0, -unit, unit)
    np.testing.assert_allclose(n[~zero], unit, atol=1e-6)
    assert np.all(n[:, 2] >= 0)


def test_eye_normals_are_zero_without_a_hit():
    g = np.ones((2, 2, 3))
    mask = np.array([[True, False], [False, False]])
    n = normals_from_t_gradient(g, mask)
    assert np.all(n[~mask] == 0) and np.isclose(np.linalg.norm(n[0, 0]), 1.0)
