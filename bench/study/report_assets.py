"""A scene's report material beside its copied pictures (:func:`bench.study.matrix.run_matrix`):
the difference maps redrawn with scales over all the scene's methods, the zoom window and
each method's reproducing command (``results.json`` ``scenes[].crop`` / ``commands``,
:data:`reports.schema.SCENE_OPTIONAL`)."""

from __future__ import annotations

from pathlib import Path

from isobench.bench.study.scenes import Scene


def scene_scaled_maps(folders: list[tuple[Path, Path]]) -> dict:
    """Draw a scene's difference maps with scales over all its methods
    (:func:`bench.study.pictures.scene_scales`) from the records' cached arrays
    (``maps.npz``, verified when the record was taken from the cache or just written) into
    the output folder's picture folders (``folders``: per method its record's folder and its
    picture folder); returns the scales (the colour bars of the scene's entry; none for no
    methods). A task of its own (picklable arguments and result): the scenes are drawn side
    by side."""
    from isobench.bench.study.cache import read_npz_entry
    from isobench.bench.study.pictures import draw_difference_maps, scene_scales
    arrays = []
    for d, sub in folders:
        a = read_npz_entry(d / "maps.npz")
        if a is None:
            raise RuntimeError(f"cache entry {d}/maps.npz vanished or went bad during the run")
        arrays.append((a, sub))
    if not arrays:
        return {}
    scales = scene_scales([a for a, _ in arrays])
    for a, sub in arrays:
        draw_difference_maps(a, scales, sub)
    return scales


def scene_views_info(sc: Scene, entry: dict, out_dir: Path) -> dict:
    """A scene's report fields beside its pictures (:data:`reports.schema.SCENE_OPTIONAL`):
    the zoom window (:func:`bench.study.pictures.scene_crop`) and each method's command
    (:func:`bench.study.commands.score_command`)."""
    from isobench.bench.study.commands import score_command
    from isobench.bench.study.pictures import scene_crop
    pngs = [out_dir / entry["reference"]["reference"]] + \
        [out_dir / a["image"] for a in entry["methods"].values()]
    return {"crop": scene_crop(sc.crop, pngs),
            "commands": {m.label: score_command(sc, m) for m in sc.methods}}
