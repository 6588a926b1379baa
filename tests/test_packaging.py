"""The wheel's package list (pyproject.toml) names every package of the source tree: a folder
with an ``__init__.py`` under a floor that the list forgets works in an editable install and
is missing from the wheel (methods/direct was)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_in_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    floors = {name: ROOT / folder for name, folder in config["package-dir"].items()
              if name != "isobench"}
    found = {"isobench"}
    for name, folder in floors.items():
        for init in folder.rglob("__init__.py"):
            if ".venv" in init.parts or "__pycache__" in init.parts:
                continue
            rel = init.parent.relative_to(folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed, (sorted(found - listed), sorted(listed - found))
