"""Scene files: the TOML files that hold scenes (one, as top-level keys, or several, as
``[[scene]]`` tables; the keys are those of :mod:`bench.study.scenes`), the built-in scenes in
``bench/scenes/`` and the ``isobench run`` arguments that name scenes (:func:`resolve`)."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from isobench.bench.study.scenes import DEFAULT_SCENES, Scene, scene_from_dict
from isobench.methods.errors import InputError


def read_toml(path) -> dict:
    """Parse a TOML file; a syntax error becomes one :class:`InputError` line."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"scene {str(path)!r}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"scene {str(path)!r}: is a directory, expected a .toml file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"scene {str(path)!r}: invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"scene {str(path)!r}: invalid TOML: not UTF-8 text") from None


def load_scenes(path, overrides: dict | None = None) -> list[Scene]:
    """The scenes of a TOML file: one (top-level keys) or several (``[[scene]]``)."""
    path = Path(path)
    data = read_toml(path)
    src = str(path)
    if "scene" in data:
        if set(data) != {"scene"} or not isinstance(data["scene"], list):
            raise InputError(f"{src}: expected either top-level scene keys or [[scene]] tables "
                             f"only")
        return [scene_from_dict(d, None, path.parent, f"{src} [[scene]] #{i + 1}", overrides)
                for i, d in enumerate(data["scene"])]
    return [scene_from_dict(data, path.stem, path.parent, src, overrides)]


def builtin_scene_dir():
    return resources.files("isobench.bench") / "scenes"


def builtin_scenes() -> dict[str, Path]:
    """Name -> path of the built-in scene files (``bench/scenes/*.toml``)."""
    folder = Path(str(builtin_scene_dir()))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def _default_scenes(builtins) -> list[str]:
    """:data:`DEFAULT_SCENES`, less those whose data folder is absent (one printed line)."""
    from isobench.bench.volumes.sources import KNOWN_VOLUMES, data_root
    out = []
    for name in DEFAULT_SCENES:
        volume = read_toml(builtins[name]).get("volume")
        if volume in KNOWN_VOLUMES:
            try:
                data_root()
            except InputError:
                print(f"isobench run: skipping the default scene {name!r}: its data "
                      f"({KNOWN_VOLUMES[volume].path}) is not found under ../shared/data or "
                      f"$ISOBENCH_DATA")
                continue
        out.append(name)
    return out


def resolve(items, overrides: dict | None = None,
            volume_overrides: dict | None = None) -> list[Scene]:
    """The scenes named by the ``isobench run`` arguments ``items``: each a ``.toml`` file, a
    built-in scene name, or a volume (phantom, known name or file: a scene of its own with the
    CLI's ``overrides`` and ``volume_overrides``, e.g. ``decimate``, ``prefilter``, which apply
    to these only). No items: the default scenes (:data:`DEFAULT_SCENES`; one that needs data
    that are absent is skipped with one printed line). Scene names must be unique."""
    from isobench.bench.volumes.phantoms import PHANTOMS
    from isobench.bench.volumes.sources import KNOWN_VOLUMES

    builtins = builtin_scenes()
    items = list(items) or _default_scenes(builtins)
    scenes: list[Scene] = []
    for item in items:
        if item.lower().endswith(".toml"):
            scenes += load_scenes(item, overrides)
        elif item in builtins:
            scenes += load_scenes(builtins[item], overrides)
        elif item in PHANTOMS or item in KNOWN_VOLUMES or Path(item).expanduser().exists():
            scenes.append(scene_from_dict({"volume": item}, None, None, item,
                                          {**(overrides or {}), **(volume_overrides or {})}))
        else:
            raise InputError(f"scene {item!r}: not a .toml file, a built-in scene "
                             f"({', '.join(builtins)}), a phantom ({', '.join(PHANTOMS)}), a "
                             f"known volume ({', '.join(KNOWN_VOLUMES)}) or an existing file")
    names = [s.name for s in scenes]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise InputError(f"scenes: the name {dup!r} is used twice; give one of them another "
                         f"name (name = ... in its TOML)")
    return scenes
