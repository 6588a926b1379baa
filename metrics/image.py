"""Image metrics: a method's image and hit buffer against the reference's, per pixel.

Conventions (DESIGN.md, "Metric definitions"). Inputs are plain arrays, one image (H, W) or a
stack of frames (F, H, W) (then every statistic pools the pixels of all frames):

* masks: bool hit masks (``HitBuffer.mask``); depths: S voxel units (``HitBuffer.depth``);
  normals: unit eye-space vectors (``HitBuffer.normal``), all from :mod:`methods.hits`;
* colours: the *linear* RGB images of :func:`methods.shading.shade` (sRGB / ITU-R BT.709
  primaries, D65 white, values in [0, 1]); lightness maps: CIE L* (0..100) from
  :func:`lightness`.

Unless stated, a statistic is taken over the *common hits* ``mask & ref_mask``; over an empty set
it is NaN. Percentiles are numpy's default (linear interpolation between order statistics).

The registry :data:`metrics.METRICS` maps canonical names to these functions.
"""

from __future__ import annotations

import colour
import numpy as np
from scipy import ndimage as ndi

from isobench.methods.errors import InputError

#: Erosion of the common-hit mask for the Sobel artifact energy, in pixels (DESIGN.md).
SOBEL_EROSION = 2


def _stack(a, ndim, what):
    a = np.asarray(a)
    if a.ndim == ndim:
        return a[None]
    if a.ndim == ndim + 1:
        return a
    raise InputError(f"{what}: expected an array with {ndim} or {ndim + 1} dimensions "
                     f"(one image or a stack of frames), got shape {a.shape}")


def _same(a, b, what):
    if a.shape != b.shape:
        raise InputError(f"{what}: the method's and the reference's arrays differ in shape, "
                         f"{a.shape} vs {b.shape}")


def _stats(x, percentiles=(95,)) -> dict:
    x = np.asarray(x, np.float64).ravel()
    if x.size == 0:
        out = {"mean": float("nan"), "max": float("nan")}
        out.update({f"p{p}": float("nan") for p in percentiles})
        return out
    out = {"mean": float(x.mean()), "max": float(x.max())}
    out.update({f"p{p}": float(np.percentile(x, p)) for p in percentiles})
    return out


def rgb_to_lab(rgb_linear) -> np.ndarray:
    """CIELAB (L* 0..100, a*, b*; D65, CIE 1931 2-degree observer) of linear RGB (..., 3).

    Definition: linear RGB with sRGB / BT.709 primaries and D65 white (IEC 61966-2-1) -> CIE XYZ by
    the sRGB matrix (``colour.RGB_to_XYZ(rgb, "sRGB", apply_cctf_decoding=False)``: the values are
    already linear, so the sRGB encoding that a PNG would carry and its decoding, which cancel, are
    skipped exactly; no 8-bit quantisation) -> CIELAB with the D65 white point
    (``colour.XYZ_to_Lab``; CIE 15:2004). Values are clipped to [0, 1] first, as the shaded images
    are.
    """
    rgb = np.clip(np.asarray(rgb_linear, np.float64), 0.0, 1.0)
    xyz = colour.RGB_to_XYZ(rgb, "sRGB", apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz, colour.RGB_COLOURSPACES["sRGB"].whitepoint)


def lightness(rgb_linear) -> np.ndarray:
    """CIE L* (0..100) of a linear RGB image (..., 3): the L* channel of :func:`rgb_to_lab`,
    i.e. ``L* = 116 f(Y / Y_n) - 16`` of the luminance ``Y`` (CIE 15:2004)."""
    return rgb_to_lab(rgb_linear)[..., 0]


def pinhole_map(mask, ref_mask) -> np.ndarray:
    """Interior pinholes: the reference hits the pixel *and* all 8 neighbours (pixels outside the
    image count as misses) and the method misses the centre. Bool array like ``mask``."""
    m = _stack(mask, 2, "mask").astype(bool)
    r = _stack(ref_mask, 2, "ref_mask").astype(bool)
    _same(m, r, "pinholes")
    full = np.stack([ndi.binary_erosion(f, np.ones((3, 3), bool), border_value=0) for f in r])
    out = full & ~m
    return out if np.ndim(mask) == 3 else out[0]


def coverage(mask, ref_mask) -> dict:
    """Coverage errors of a method's hit mask against the reference's (DESIGN.md).

    With M the method's hit mask, R the reference's and N the pixel count:

    * ``fp`` (false-positive rate) = ``|M & ~R| / |~R|``: the fraction of the pixels the
      reference misses that the method hits (0 if the reference hits everything);
    * ``fn`` (false-negative rate) = ``|~M & R| / |R|``: the fraction of the reference's hits
      the method misses (0 if the reference hits nothing);
    * ``pinholes``: the number of interior pinholes (:func:`pinhole_map`), summed over frames;
    * ``fp_pixels``, ``fn_pixels``: the counts ``|M & ~R|`` and ``|~M & R|``.

    These are the standard binary-classification rates (false positives over actual negatives,
    false negatives over actual positives) with the reference as the actual class.
    """
    m = _stack(mask, 2, "mask").astype(bool)
    r = _stack(ref_mask, 2, "ref_mask").astype(bool)
    _same(m, r, "coverage")
    fp = int((m & ~r).sum())
    fn = int((~m & r).sum())
    neg = int((~r).sum())
    pos = int(r.sum())
    return {"fp": fp / neg if neg else 0.0, "fn": fn / pos if pos else 0.0,
            "pinholes": int(pinhole_map(m, r).sum()), "fp_pixels": fp, "fn_pixels": fn}


def common_mask(mask, ref_mask, depth=None, ref_depth=None) -> np.ndarray:
    """Pixels hit by both (``mask & ref_mask``), and finite in both depths if given."""
    c = np.asarray(mask, bool) & np.asarray(ref_mask, bool)
    if depth is not None:
        c &= np.isfinite(depth) & np.isfinite(ref_depth)
    return c


def depth_error(depth, ref_depth, mask=None) -> dict:
    """Depth error ``|d - d_ref|`` in S voxel units (DESIGN.md; depths as in
    :mod:`methods.hits`: distance from the image plane along the view direction).

    Over ``mask`` (default: the pixels where both depths are finite, i.e. the common hits):
    ``mean``, ``p95`` and ``max``.
    """
    d = np.asarray(depth, np.float64)
    r = np.asarray(ref_depth, np.float64)
    _same(d, r, "depth_error")
    m = np.isfinite(d) & np.isfinite(r)
    if mask is not None:
        m &= np.asarray(mask, bool)
    return _stats(np.abs(d - r)[m])


def normal_angle(normal, ref_normal) -> np.ndarray:
    """Angle in degrees between unit normals (..., 3): ``degrees(arccos(clip(n . n_ref)))``
    (both re-normalised; a zero vector gives NaN)."""
    a = np.asarray(normal, np.float64)
    b = np.asarray(ref_normal, np.float64)
    _same(a, b, "normal_error")
    with np.errstate(invalid="ignore", divide="ignore"):
        a = a / np.linalg.norm(a, axis=-1, keepdims=True)
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
        # atan2 of |a x b| and a . b is accurate at small angles, unlike arccos
        cross = np.linalg.norm(np.cross(a, b), axis=-1)
        return np.degrees(np.arctan2(cross, np.sum(a * b, axis=-1)))


def normal_error(normal, ref_normal, mask) -> dict:
    """Normal angular error in degrees (DESIGN.md): the angle between the method's and the
    reference's eye-space unit normals (:func:`normal_angle`, computed as
    ``atan2(|n x n_ref|, n . n_ref)``), over ``mask`` (the common hits): ``mean``, ``p95``,
    ``max``."""
    ang = normal_angle(normal, ref_normal)
    m = np.asarray(mask, bool) & np.isfinite(ang)
    return _stats(ang[m])


def delta_e_map(rgb, ref_rgb, lab=None, ref_lab=None) -> np.ndarray:
    """The per-pixel CIEDE2000 map of :func:`delta_e_2000`:
    ``colour.delta_E(rgb_to_lab(rgb), rgb_to_lab(ref_rgb), method="CIE 2000")``. ``lab`` and
    ``ref_lab``, where given, are those CIELAB images already computed (:func:`rgb_to_lab` of
    the same images), so a caller that needs them anyway converts each image once."""
    a = np.asarray(rgb)
    b = np.asarray(ref_rgb)
    _same(a, b, "delta_e_2000")
    lab = rgb_to_lab(a) if lab is None else np.asarray(lab)
    ref_lab = rgb_to_lab(b) if ref_lab is None else np.asarray(ref_lab)
    _same(lab, a, "delta_e_2000 (lab)")
    _same(ref_lab, b, "delta_e_2000 (ref_lab)")
    return np.asarray(colour.delta_E(lab, ref_lab, method="CIE 2000"))


def delta_e_2000(rgb, ref_rgb, mask=None, de_map=None) -> dict:
    """CIEDE2000 colour difference between the method's and the reference's shaded images.

    Definition: both linear RGB images go to CIELAB D65 by :func:`rgb_to_lab`, then
    ``colour.delta_E(lab, lab_ref, method="CIE 2000")`` per pixel (Sharma, Wu & Dalal 2005,
    "The CIEDE2000 color-difference formula: implementation notes, supplementary test data, and
    mathematical observations", Color Res. Appl. 30(1)). Over ``mask`` (pass the pixels hit by
    either, ``mask | ref_mask``, so coverage errors count with the background colour): ``mean``,
    ``p95`` and ``max``; all pixels if ``mask`` is None. ``de_map``: the per-pixel map
    (:func:`delta_e_map`) of these images where the caller has it already.
    """
    a = np.asarray(rgb)
    b = np.asarray(ref_rgb)
    _same(a, b, "delta_e_2000")
    de = delta_e_map(a, b) if de_map is None else np.asarray(de_map)
    _same(de, a[..., 0], "delta_e_2000 (de_map)")
    m = np.ones(de.shape, bool) if mask is None else np.asarray(mask, bool)
    return _stats(np.asarray(de)[m])


def sobel(lightness_map) -> np.ndarray:
    """Sobel gradient magnitude of an L* image (H, W) or stack (F, H, W), per frame:
    :func:`skimage.filters.sobel` (kernels ``[1, 0, -1] x [1, 2, 1] / 4``, magnitude
    ``sqrt((s_row^2 + s_col^2) / 2)``, reflecting borders) in L* units per pixel."""
    from skimage.filters import sobel as sk_sobel

    L = _stack(lightness_map, 2, "lightness")
    out = np.stack([sk_sobel(np.asarray(f, np.float64)) for f in L])
    return out if np.ndim(lightness_map) == 3 else out[0]


def sobel_maps(L, ref_L) -> dict:
    """The Sobel maps of the paper's Fig. 6c/d (LaMar, Hamann & Joy 1999): ``method``
    (:func:`sobel` of the method's L*), ``reference`` (of the reference's L*) and
    ``difference`` (method minus reference), as arrays for reports and animations."""
    sm = sobel(L)
    sr = sobel(ref_L)
    return {"method": sm, "reference": sr, "difference": sm - sr}


def eroded(mask, pixels: int = SOBEL_EROSION) -> np.ndarray:
    """``mask`` (H, W) or (F, H, W) eroded by ``pixels`` with a 3 x 3 square structuring
    element (all pixels within Chebyshev distance ``pixels`` must be set; the image's outside
    counts as unset), per frame (:func:`scipy.ndimage.binary_erosion`)."""
    m = _stack(mask, 2, "mask").astype(bool)
    if pixels <= 0:
        out = m
    else:
        out = np.stack([ndi.binary_erosion(f, np.ones((3, 3), bool), iterations=pixels,
                                           border_value=0) for f in m])
    return out if np.ndim(mask) == 3 else out[0]


def sobel_energy(L, ref_L, mask, erosion: int = SOBEL_EROSION) -> float:
    """Sobel artifact energy: the paper's Fig. 6c/d (LaMar, Hamann & Joy 1999: Sobel-filtered
    renderings that show trilinear resampling's stripes) as one number (DESIGN.md).

    Definition: ``mean over E of (sobel(L*_method) - sobel(L*_ref))^2``, with :func:`sobel` the
    scikit-image Sobel magnitude of each CIE L* image (L* per pixel) and E the common-hit mask
    ``mask`` eroded by ``erosion`` pixels (:func:`eroded`), which keeps the 3 x 3 Sobel window off
    the silhouettes. Units: (L* per pixel)^2. Pooled over frames for stacks. NaN if E is empty.
    """
    a = _stack(L, 2, "L")
    b = _stack(ref_L, 2, "ref_L")
    _same(a, b, "sobel_energy")
    e = eroded(_stack(mask, 2, "mask"), erosion)
    diff = sobel(a) - sobel(b)
    return float(np.mean(diff[e] ** 2)) if e.any() else float("nan")


def srgb_encode(rgb_linear) -> np.ndarray:
    """sRGB-encoded values in [0, 1] (IEC 61966-2-1 transfer function) of linear RGB."""
    return np.asarray(colour.cctf_encoding(np.clip(np.asarray(rgb_linear, np.float64), 0, 1),
                                           function="sRGB"))


def flip_map(rgb, ref_rgb) -> np.ndarray:
    """The FLIP error map (H, W) or (F, H, W) in [0, 1] of LDR-FLIP (Andersson et al. 2020,
    "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM CGIT 3(2)) via
    ``flip_evaluator.evaluate(reference, test, "LDR")`` on the sRGB-encoded images (float32,
    default 67 pixels per degree), per frame."""
    import flip_evaluator

    a = _stack(rgb, 3, "rgb")
    b = _stack(ref_rgb, 3, "ref_rgb")
    _same(a, b, "flip")
    maps = []
    for test, ref in zip(a, b, strict=True):
        emap, _, _ = flip_evaluator.evaluate(srgb_encode(ref).astype(np.float32),
                                             srgb_encode(test).astype(np.float32), "LDR",
                                             applyMagma=False)
        maps.append(np.asarray(emap, np.float64).reshape(ref.shape[:2]))
    out = np.stack(maps)
    return out if np.ndim(rgb) == 4 else out[0]


def flip_error(rgb, ref_rgb, mask=None) -> dict:
    """FLIP (Andersson et al. 2020) between the method's and the reference's shaded images.

    ``mean``: the mean of :func:`flip_map` over ``mask`` (pass the pixels hit by either, as for
    :func:`delta_e_2000`; the map itself is computed on whole images, so FLIP's spatial filters
    see the silhouettes); ``mean_image``: FLIP's own mean over all pixels of all frames.
    """
    fmap = flip_map(rgb, ref_rgb)
    m = np.ones(fmap.shape, bool) if mask is None else np.asarray(mask, bool)
    return {"mean": float(fmap[m].mean()) if m.any() else float("nan"),
            "mean_image": float(fmap.mean())}
