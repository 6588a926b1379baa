"""The README's own example command lines (its "Command line" block), run at small sizes into
temporary folders: every image they render must show the surface, i.e. cover between 5 % and
95 % of the pixels (issue 11, item 6: a view straight down an axis showed only a flat face)."""

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.volumes.sources import data_root
from isobench.methods.errors import InputError

README = Path(__file__).resolve().parents[2] / "README.md"
SMALL = "48"
SKIP = {"check": "runs the CI matrix (tests/reports)", "stress": "tests/stress"}


def readme_commands() -> list[list[str]]:
    """The ``isobench ...`` lines of the README's "Command line" block, continuation lines
    joined and trailing comments dropped, as argument lists."""
    text = README.read_text()
    block = text[text.index("## Command line"):]
    block = block[block.index("```sh") + 5:]
    block = block[:block.index("```")]
    block = re.sub(r"\\\n\s*", " ", block)
    out = []
    for line in block.splitlines():
        line = line.split(" #")[0].strip()
        if line.startswith("isobench "):
            out.append(shlex.split(line)[1:])
    return out


def _have_data() -> bool:
    try:
        data_root()
        return True
    except InputError:
        return False


def _small(argv: list[str], tmp: Path) -> list[str]:
    """Sizes and frames made small, outputs into ``tmp``."""
    args = list(argv)
    for opt, value in (("--size", SMALL), ("--frames", "2")):
        if opt in args:
            args[args.index(opt) + 1] = value
        elif args[0] in ("score", "animate", "render", "run") and \
                not (opt == "--frames" and args[0] == "render"):
            args += [opt, value]
    if "-o" in args:
        i = args.index("-o")
        args[i + 1] = str(tmp / Path(args[i + 1]).name)
    if args[0] == "run":           # two methods per scene keep it short
        args += ["--methods", "trilinear/trilinear", "catmull-rom/tricubic", "-q"]
    return args


def coverage(png: Path) -> float:
    """Fraction of the image's pixels that are not the black background."""
    from PIL import Image
    rgb = np.asarray(Image.open(png).convert("RGB"))
    return float((rgb.max(axis=-1) > 0).mean())


COMMANDS = readme_commands()


def test_the_block_is_found():
    names = [c[0] for c in COMMANDS]
    for name in ("run", "score", "animate", "render", "phantoms"):
        assert name in names


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(c[:2]) for c in COMMANDS])
def test_readme_command_renders_the_surface(argv, tmp_path, capsys, monkeypatch):
    if argv[0] in SKIP:
        pytest.skip(SKIP[argv[0]])
    if any(v in argv for v in ("headsq", "cthead", "neghip")) and not _have_data():
        pytest.skip("needs ../shared/data")
    monkeypatch.chdir(tmp_path)
    args = _small(argv, tmp_path)
    assert main(args) == 0, args
    out = capsys.readouterr().out
    images = []
    if args[0] == "score" and "--json" in args:
        doc = json.loads(out)
        n = doc["params"]["frames"] * int(SMALL) ** 2
        cov = doc["details"]["pixels_method"] / n
        assert 0.05 <= cov <= 0.95, (args, cov)
        cov_ref = doc["details"]["pixels_reference"] / n
        assert 0.05 <= cov_ref <= 0.95, (args, cov_ref)
    elif args[0] == "render":
        images = [Path(args[args.index("-o") + 1])]
    elif args[0] == "animate":
        images = sorted(Path(args[args.index("-o") + 1]).glob("*_0*.png"))
        images = [p for p in images if p.name.startswith(("method_", "reference_"))]
    elif args[0] == "run":
        folder = Path(args[args.index("-o") + 1])
        images = [p for p in sorted(folder.rglob("image.png")) + sorted(
            folder.rglob("reference.png")) if ".cache" not in p.parts]
    if args[0] in ("render", "animate", "run"):
        assert images, args
        for png in images:
            cov = coverage(png)
            assert 0.05 <= cov <= 0.95, (args, png.relative_to(tmp_path), cov)
