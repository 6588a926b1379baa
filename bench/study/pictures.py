"""The report's pictures: false-colour maps and looping animations, written atomically.

The runner (:mod:`bench.study.matrix`) turns per-pixel arrays into files the HTML report shows;
:mod:`reports` only receives their paths and the colour scales (DESIGN.md: ``reports/`` imports
nothing of ours but its schema). A *scale* is plain data, ``{"cmap": matplotlib colormap name,
"vmin", "vmax", "label"}``; the report draws its colour bar from the same numbers.

* PNG through OpenImageIO (:func:`bench.imageio.write_srgb8_png`);
* animations through Pillow (:func:`write_animation`): GIF (``Image.save(save_all=True,
  loop=0)``; the format every browser plays without a server; frames quantised to an adaptive
  256-colour palette) or lossless WebP. The report's animations play forward and back
  (ping-pong, :func:`write_gif`), so a turntable of small steps loops smoothly.

This is the project's one picture pipeline: the study's pictures (:mod:`bench.study.tasks`)
and ``isobench animate`` (:mod:`bench.cli.score`) draw their maps with the same
:data:`SCALES` through :func:`colormap` and write them with the same writers.
"""

from __future__ import annotations

import numpy as np

from isobench.bench.imageio import atomic_path, to_srgb8, write_srgb8_png

GIF_FRAME_MS = 140
MAP_BACKGROUND = (232, 235, 238)
#: Colours of the pixels only the method (green) or only the reference (magenta) hits.
ONLY_METHOD, ONLY_REFERENCE = (0, 204, 0), (204, 0, 204)

#: The fixed colour scales of the pictures (a per-scene ``sobel`` scale is added by the study).
SCALES = {
    "delta_e": {"cmap": "magma", "vmin": 0.0, "vmax": 10.0, "label": "CIEDE2000"},
    "l_error": {"cmap": "berlin", "vmin": -5.0, "vmax": 5.0,
                "label": "L* error (method - reference)"},
    "sobel_fixed": {"cmap": "gray", "vmin": 0.0, "vmax": 10.0,
                    "label": "Sobel magnitude of L* (L* per pixel)"},
}


def colormap(values: np.ndarray, scale: dict, mask: np.ndarray | None = None,
             background=MAP_BACKGROUND) -> np.ndarray:
    """8-bit RGB (H, W, 3) of ``values`` through ``scale`` (clipped to [vmin, vmax]); pixels
    outside ``mask`` get ``background`` (a light grey, so the dark ends of the maps stand out
    from it)."""
    from matplotlib import colormaps

    lo, hi = float(scale["vmin"]), float(scale["vmax"])
    t = np.clip((np.nan_to_num(np.asarray(values, np.float64)) - lo) / max(hi - lo, 1e-30),
                0.0, 1.0)
    rgb = colormaps[scale["cmap"]](t)[..., :3]
    out = np.round(rgb * 255.0).astype(np.uint8)
    if mask is not None:
        out[~np.asarray(mask, bool)] = np.asarray(background, np.uint8)
    return out


def error_map(l_method, l_reference, mask, ref_mask, scale=None) -> np.ndarray:
    """8-bit RGB of L*_method - L*_reference through ``scale`` (default
    ``SCALES["l_error"]``) on the common hits;
    :data:`ONLY_METHOD` / :data:`ONLY_REFERENCE` where one of them hits; the background where
    neither does."""
    m, r = np.asarray(mask, bool), np.asarray(ref_mask, bool)
    out = colormap(np.where(m & r, l_method - l_reference, 0.0), scale or SCALES["l_error"],
                   m | r)
    out[m & ~r] = ONLY_METHOD
    out[~m & r] = ONLY_REFERENCE
    return out


def write_map(path, values, scale, mask=None) -> str:
    """Write ``values`` as a false-colour PNG (:func:`colormap`)."""
    write_srgb8_png(path, colormap(values, scale, mask))
    return str(path)


def write_image(path, rgb_linear) -> str:
    """Write a linear RGB image as an sRGB PNG."""
    write_srgb8_png(path, to_srgb8(rgb_linear))
    return str(path)


def ping_pong(frames: list) -> list:
    """``f0 .. fn-1`` then back ``fn-2 .. f1``: a loop without a jump."""
    return list(frames) + list(frames[-2:0:-1])


def write_animation(path, frames_srgb8: list[np.ndarray], frame_ms: int = GIF_FRAME_MS
                    ) -> str:
    """Write 8-bit frames ((H, W) grey or (H, W, 3) RGB) as a looping animation, GIF or
    lossless WebP by the suffix of ``path`` (atomically)."""
    from PIL import Image

    images = [Image.fromarray(np.ascontiguousarray(f, np.uint8)).convert("RGB")
              for f in frames_srgb8]
    with atomic_path(path) as tmp:
        if str(path).endswith(".webp"):
            images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:],
                           duration=frame_ms, loop=0, lossless=True)
        else:
            images = [im.quantize(256, dither=Image.Dither.NONE) for im in images]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=frame_ms, loop=0, disposal=1, optimize=False)
    return str(path)


def write_gif(path, frames_srgb8: list[np.ndarray], frame_ms: int = GIF_FRAME_MS) -> str:
    """Write 8-bit RGB frames as a looping animated GIF, forward and back (ping-pong)."""
    return write_animation(path, ping_pong(frames_srgb8), frame_ms)


def nice_ceiling(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 times a power of ten that is >= x (a clean bar end)."""
    if not np.isfinite(x) or x <= 0:
        return 1.0
    p = 10.0 ** np.floor(np.log10(x))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * p >= x * (1 - 1e-12):
            return float(m * p)
    return float(10 * p)


#: The side (pixels) of the report's zoom window.
CROP_SIZE = 32


def disagreement_window(lightness_maps, size: int = CROP_SIZE) -> list[int]:
    """``[row, col, side]`` of the ``side`` x ``side`` window (``side = min(size, H, W)``)
    where the maps disagree most: the window with the largest sum of the per-pixel spread
    (max - min over the maps, e.g. L* of every method and of the reference). Sums by a
    summed-area table; the first such window in row-major order on a tie."""
    stack = np.asarray(lightness_maps, np.float64)
    if stack.ndim != 3 or stack.shape[0] < 1:
        raise ValueError(f"expected a stack (n, H, W) of maps, got shape {stack.shape}")
    spread = np.nan_to_num(stack.max(axis=0) - stack.min(axis=0))
    h, w = spread.shape
    side = int(min(size, h, w))
    sat = np.zeros((h + 1, w + 1))
    sat[1:, 1:] = spread.cumsum(0).cumsum(1)
    sums = sat[side:, side:] - sat[:-side, side:] - sat[side:, :-side] + sat[:-side, :-side]
    row, col = np.unravel_index(int(np.argmax(sums)), sums.shape)
    return [int(row), int(col), side]


def png_lightness(path) -> np.ndarray:
    """CIE L* (H, W) of an 8-bit sRGB PNG (:func:`metrics.image.lightness` of its decoded
    linear RGB)."""
    import colour
    from PIL import Image

    from isobench.metrics.image import lightness
    with Image.open(path) as im:
        srgb = np.asarray(im.convert("RGB"), np.float64) / 255.0
    return lightness(colour.cctf_decoding(srgb, function="sRGB"))


def scene_crop(crop, pngs: list) -> list[int]:
    """The zoom window of a scene's report (``[row, col, side]``): the scene's own ``crop``
    (moved inside the image if the run's image size cut it off), else
    :func:`disagreement_window` of the L* of ``pngs`` (the reference's and every method's
    image; those of another size than the first are left out)."""
    maps = [png_lightness(p) for p in pngs]
    maps = [m for m in maps if m.shape == maps[0].shape]
    h, w = maps[0].shape
    if crop is None:
        return disagreement_window(maps)
    row, col, side = (int(x) for x in crop)
    side = min(side, h, w)
    return [min(max(row, 0), h - side), min(max(col, 0), w - side), side]


#: The per-scene difference scales (:func:`scene_scales`): key -> (colormap, symmetric, label).
SCENE_SCALES = {
    "sobel_diff": ("berlin", True, "Sobel(method) − Sobel(reference) (L* per pixel)"),
    "delta_e": ("magma", False, "CIEDE2000 ΔE (ΔE units)"),
    "l_error": ("berlin", True, "L* error, method − reference (L* units)"),
}
#: The percentile of the per-scene scales (robust against a few extreme pixels).
SCALE_PERCENTILE = 99.0


def map_arrays(sobel_diff, delta_e, l_error, mask, ref_mask) -> dict:
    """What :func:`draw_difference_maps` draws from, as float32 arrays (saved with a
    method's cached record): the first frame's Sobel difference and ΔE map, every frame's L*
    error, and the hit masks of the method and of the reference (frames, H, W)."""
    return {"sobel_diff": np.asarray(sobel_diff, np.float32),
            "delta_e": np.asarray(delta_e, np.float32),
            "l_error": np.asarray(l_error, np.float32),
            "mask": np.asarray(mask, bool), "ref_mask": np.asarray(ref_mask, bool)}


def _pixels(arrays: dict, key: str) -> np.ndarray:
    from isobench.metrics.image import eroded
    m, r = arrays["mask"], arrays["ref_mask"]
    where = {"sobel_diff": eroded(m[0] & r[0]), "delta_e": m[0] | r[0],
             "l_error": m & r}[key]
    return np.abs(arrays[key][where]).astype(np.float64)


def scene_scales(all_arrays: list[dict]) -> dict:
    """The colour scales of a scene's difference maps over *all* its methods: for each of
    :data:`SCENE_SCALES`, vmax = :func:`nice_ceiling` of the :data:`SCALE_PERCENTILE`-th
    percentile of |value| over every method's pixels of that map (the common hits away from
    the silhouettes, :func:`metrics.image.eroded`, for the Sobel difference, as the Sobel
    metric; the union of the hits for ΔE; the common hits for the L* error); symmetric maps span
    [-vmax, vmax], ΔE [0, vmax]."""
    out = {}
    for key, (cmap, symmetric, label) in SCENE_SCALES.items():
        vals = np.concatenate([_pixels(a, key) for a in all_arrays] or [np.zeros(0)])
        vmax = nice_ceiling(float(np.percentile(vals, SCALE_PERCENTILE)) if vals.size else 1.0)
        out[key] = {"cmap": cmap, "vmin": -vmax if symmetric else 0.0, "vmax": vmax,
                    "label": f"{label}; scale: p{SCALE_PERCENTILE:g} of |value| over the "
                             "scene's methods"}
    return out


def draw_difference_maps(arrays: dict, scales: dict, folder) -> dict:
    """Write a method's ``sobel_diff.png``, ``delta_e.png`` and ``error.gif`` into ``folder``
    with the scene's ``scales`` (:func:`scene_scales`); returns name -> path."""
    from pathlib import Path
    folder = Path(folder)
    m, r = arrays["mask"], arrays["ref_mask"]
    either = m[0] | r[0]
    write_map(folder / "sobel_diff.png", arrays["sobel_diff"], scales["sobel_diff"], either)
    write_map(folder / "delta_e.png", arrays["delta_e"], scales["delta_e"], either)
    write_gif(folder / "error.gif",
              [error_map(arrays["l_error"][t], 0.0, m[t], r[t], scales["l_error"])
               for t in range(len(m))])
    return {n: str(folder / n) for n in ("sobel_diff.png", "delta_e.png", "error.gif")}
