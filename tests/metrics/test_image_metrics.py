"""Known answers for the image metrics of metrics.image, on hand-made images."""

from __future__ import annotations

import colour
import flip_evaluator
import numpy as np
import pytest
from scipy import ndimage as ndi

from isobench.methods.errors import InputError
from isobench.metrics import METRICS, metric
from isobench.metrics.image import (
    coverage,
    delta_e_2000,
    depth_error,
    eroded,
    flip_error,
    lightness,
    normal_error,
    pinhole_map,
    rgb_to_lab,
    sobel,
    sobel_energy,
    sobel_maps,
    srgb_encode,
)


def test_registry_names_and_dispatch():
    assert set(METRICS) == {"coverage", "depth_error", "normal_error", "delta_e_2000",
                            "sobel_energy", "flip", "flicker", "flicker_free", "resampling_error"}
    assert metric("coverage") is coverage
    with pytest.raises(InputError, match="unknown"):
        metric("psnr")


# --- coverage -------------------------------------------------------------------------------

def test_coverage_rates_by_hand():
    ref = np.zeros((4, 5), bool)
    ref[1:3, 1:4] = True                      # 6 reference hits, 14 misses
    m = ref.copy()
    m[1, 1] = False                           # one false negative
    m[0, 0] = m[3, 4] = True                  # two false positives
    c = coverage(m, ref)
    assert c["fp_pixels"] == 2 and c["fn_pixels"] == 1
    assert c["fp"] == pytest.approx(2 / 14)
    assert c["fn"] == pytest.approx(1 / 6)
    assert c["pinholes"] == 0                 # no reference pixel has all 8 neighbours hit
    same = coverage(ref, ref)
    assert same["fp"] == same["fn"] == 0.0 and same["pinholes"] == 0


def test_coverage_empty_reference_and_full_reference():
    empty = np.zeros((3, 3), bool)
    full = np.ones((3, 3), bool)
    assert coverage(empty, empty)["fn"] == 0.0          # nothing to miss
    assert coverage(full, full)["fp"] == 0.0            # nothing to add
    assert coverage(full, empty)["fp"] == 1.0
    assert coverage(empty, full)["fn"] == 1.0


def test_pinholes_counted_on_hand_made_mask():
    ref = np.ones((6, 7), bool)
    m = ref.copy()
    m[2, 3] = False          # interior: a pinhole
    m[3, 5] = False          # interior (row 3, column 5 of 7: neighbours 2..4 x 4..6): a pinhole
    m[0, 2] = False          # on the image border: its neighbours are not all inside
    m[4, 6] = False          # last column: not interior
    ph = pinhole_map(m, ref)
    assert ph.sum() == 2 and ph[2, 3] and ph[3, 5]
    assert coverage(m, ref)["pinholes"] == 2
    ref2 = ref.copy()
    ref2[1, 2] = False       # the reference misses a neighbour of (2, 3): not interior any more
    assert coverage(m, ref2)["pinholes"] == 1
    # stacks of frames: summed
    assert coverage(np.stack([m, m]), np.stack([ref, ref]))["pinholes"] == 4


def test_shape_mismatch_is_rejected():
    with pytest.raises(InputError, match="shape"):
        coverage(np.zeros((3, 3), bool), np.zeros((3, 4), bool))


# --- depth and normals ------------------------------------------------------------------------

def test_depth_error_identical_and_known_offset():
    rng = np.random.default_rng(1)
    d = rng.uniform(10, 20, (8, 9))
    d[0, :] = np.nan                         # misses
    assert depth_error(d, d)["max"] == 0.0
    e = depth_error(d + 0.25, d)
    assert e["mean"] == pytest.approx(0.25) and e["p95"] == pytest.approx(0.25)
    assert e["max"] == pytest.approx(0.25)
    off = d.copy()
    off[1, 1] += 3.0                          # one outlier among 7 x 9 = 63 common hits
    e = depth_error(off, d)
    assert e["max"] == pytest.approx(3.0)
    assert e["mean"] == pytest.approx(3.0 / 63)
    mask = np.zeros_like(d, bool)
    mask[1, 1] = True
    assert depth_error(off, d, mask)["mean"] == pytest.approx(3.0)
    assert np.isnan(depth_error(d, d, np.zeros_like(mask))["mean"])


def test_normal_error_known_angle():
    n = np.zeros((4, 4, 3))
    n[..., 2] = 1.0
    a = np.radians(10.0)
    m = np.zeros_like(n)
    m[..., 0] = np.sin(a)
    m[..., 2] = np.cos(a)
    mask = np.ones((4, 4), bool)
    assert normal_error(n, n, mask)["max"] == 0.0
    e = normal_error(m, n, mask)
    assert e["mean"] == pytest.approx(10.0, abs=1e-12)
    assert e["p95"] == pytest.approx(10.0, abs=1e-12)
    tiny = np.zeros_like(n)
    tiny[..., 0] = 1e-9
    tiny[..., 2] = 1.0
    assert normal_error(tiny, n, mask)["mean"] == pytest.approx(np.degrees(1e-9), rel=1e-6)


# --- colour ----------------------------------------------------------------------------------

def test_lightness_known_values():
    rgb = np.array([[1.0, 1.0, 1.0], [0.18, 0.18, 0.18], [0.0, 0.0, 0.0]])
    L = lightness(rgb)
    assert L[0] == pytest.approx(100.0, abs=1e-3)
    assert L[1] == pytest.approx(116.0 * 0.18 ** (1 / 3) - 16.0, abs=1e-3)
    assert L[2] == pytest.approx(0.0, abs=1e-9)


def test_lab_matches_the_srgb_encode_decode_route():
    rng = np.random.default_rng(2)
    rgb = rng.uniform(0, 1, (50, 3))
    lab_direct = rgb_to_lab(rgb)
    xyz = colour.sRGB_to_XYZ(srgb_encode(rgb), apply_cctf_decoding=True)
    lab_route = colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS[
        "CIE 1931 2 Degree Standard Observer"]["D65"])
    np.testing.assert_allclose(lab_direct, lab_route, atol=1e-9)


def test_delta_e_identical_and_known_pair():
    rng = np.random.default_rng(3)
    a = rng.uniform(0, 1, (6, 7, 3)).astype(np.float32)
    assert delta_e_2000(a, a)["max"] == 0.0
    b = np.clip(a * 0.8 + 0.05, 0, 1).astype(np.float32)
    expect = colour.delta_E(
        colour.XYZ_to_Lab(colour.sRGB_to_XYZ(srgb_encode(a))),
        colour.XYZ_to_Lab(colour.sRGB_to_XYZ(srgb_encode(b))), method="CIE 2000")
    got = delta_e_2000(a, b)
    assert got["mean"] == pytest.approx(float(expect.mean()), rel=1e-9)
    assert got["p95"] == pytest.approx(float(np.percentile(expect, 95)), rel=1e-9)
    mask = np.zeros((6, 7), bool)
    mask[2, 3] = True
    assert delta_e_2000(a, b, mask)["mean"] == pytest.approx(float(expect[2, 3]), rel=1e-9)


def test_delta_e_from_a_given_map_or_lab_is_the_same():
    """delta_e_2000 from a map computed once (delta_e_map, from the images or from their
    CIELAB already converted) gives exactly the statistics it computes itself."""
    from isobench.metrics.image import delta_e_map, rgb_to_lab
    rng = np.random.default_rng(5)
    a, b = rng.random((2, 4, 9, 7, 3))
    mask = rng.random((4, 9, 7)) > 0.3
    de = delta_e_map(a, b)
    assert np.array_equal(de, delta_e_map(a, b, rgb_to_lab(a), rgb_to_lab(b)))
    assert delta_e_2000(a, b, mask, de_map=de) == delta_e_2000(a, b, mask)
    with pytest.raises(InputError):
        delta_e_2000(a, b, mask, de_map=de[0])


def test_delta_e_sharma_pair_through_lab():
    # Sharma, Wu & Dalal (2005), Table 1, pair 1: L*a*b* (50, 2.6772, -79.7751) vs
    # (50, 0, -82.7485): Delta E00 = 2.0425; checks that colour's 'CIE 2000' is the formula.
    d = colour.delta_E(np.array([50.0, 2.6772, -79.7751]), np.array([50.0, 0.0, -82.7485]),
                       method="CIE 2000")
    assert float(d) == pytest.approx(2.0425, abs=1e-4)


def test_flip_identical_zero_and_matches_the_package():
    rng = np.random.default_rng(4)
    a = rng.uniform(0.2, 0.8, (32, 40, 3)).astype(np.float32)
    assert flip_error(a, a)["mean"] == 0.0
    b = a.copy()
    b[8:16, 8:16] = 0.0
    got = flip_error(b, a)
    _, mean, _ = flip_evaluator.evaluate(srgb_encode(a).astype(np.float32),
                                         srgb_encode(b).astype(np.float32), "LDR")
    assert got["mean_image"] == pytest.approx(mean, rel=1e-5)
    mask = np.zeros((32, 40), bool)
    mask[8:16, 8:16] = True
    assert flip_error(b, a, mask)["mean"] > got["mean_image"]


# --- Sobel -----------------------------------------------------------------------------------

def _independent_sobel(L):
    """skimage's Sobel magnitude, from scipy.ndimage.sobel: each axis response is
    ndimage's divided by 4 (kernel [1, 2, 1] / 4), magnitude sqrt((sr^2 + sc^2) / 2)."""
    sr = ndi.sobel(L, axis=0, mode="reflect") / 4.0
    sc = ndi.sobel(L, axis=1, mode="reflect") / 4.0
    return np.sqrt((sr**2 + sc**2) / 2.0)


def test_sobel_matches_scipy():
    rng = np.random.default_rng(5)
    L = rng.uniform(0, 100, (20, 30))
    np.testing.assert_allclose(sobel(L), _independent_sobel(L), atol=1e-10)


def test_sobel_energy_identical_is_zero():
    rng = np.random.default_rng(6)
    L = rng.uniform(0, 100, (20, 20))
    assert sobel_energy(L, L, np.ones((20, 20), bool)) == 0.0


def test_sobel_energy_stripes_vs_smooth_by_hand():
    h, w, d, g = 24, 32, 6.0, 1.5
    x = np.arange(w)
    flat = np.full((h, w), 50.0)
    stripes = 50.0 + d * ((x // 2) % 2)[None, :] * np.ones((h, 1))   # period 4: a a b b
    ramp = 50.0 + g * x[None, :] * np.ones((h, 1))
    mask = np.ones((h, w), bool)
    # stripes: |L[c+1] - L[c-1]| = d at every column, smoothing sums to 1 -> row response d,
    # magnitude d / sqrt(2); energy against a flat reference = d^2 / 2 exactly
    e_stripes = sobel_energy(stripes, flat, mask)
    assert e_stripes == pytest.approx(d**2 / 2)
    # ramp: L[c+1] - L[c-1] = 2 g -> magnitude sqrt(2) g, energy 2 g^2
    e_ramp = sobel_energy(ramp, flat, mask)
    assert e_ramp == pytest.approx(2 * g**2)
    assert e_stripes - e_ramp == pytest.approx(d**2 / 2 - 2 * g**2)   # 18 - 4.5 = 13.5
    # independently with scipy.ndimage over the eroded mask
    inner = np.zeros((h, w), bool)
    inner[2:-2, 2:-2] = True
    expect = np.mean((_independent_sobel(stripes) - _independent_sobel(flat))[inner] ** 2)
    assert e_stripes == pytest.approx(expect)


def test_sobel_energy_erodes_the_common_mask_by_two():
    m = np.zeros((12, 12), bool)
    m[2:10, 2:10] = True
    e = eroded(m)
    assert e.sum() == 16 and e[4:8, 4:8].all()
    ref_L = np.full((12, 12), 40.0)
    # a difference on the mask's outermost ring (row 2) reaches Sobel rows 1..3: not the core
    L = ref_L.copy()
    L[2, 2:10] = 90.0
    assert sobel_energy(L, ref_L, m) == 0.0
    # one row further in (row 3) reaches row 4, the core's first row: Sobel there is
    # |90 - 40| * (1 + 2 + 1) / 4 / sqrt(2) on the 4 core columns, 0 on the other 12 pixels
    L[3, 2:10] = 90.0
    L[2, 2:10] = 40.0
    assert sobel_energy(L, ref_L, m) == pytest.approx(4 * (50.0**2 / 2) / 16)
    assert np.isnan(sobel_energy(L, ref_L, np.zeros_like(m)))


def test_sobel_maps_are_arrays_of_the_image_shape():
    rng = np.random.default_rng(7)
    L = rng.uniform(0, 100, (3, 10, 12))
    maps = sobel_maps(L, L * 0.5)
    assert set(maps) == {"method", "reference", "difference"}
    assert maps["method"].shape == (3, 10, 12)
    np.testing.assert_allclose(maps["difference"], maps["method"] - maps["reference"])
