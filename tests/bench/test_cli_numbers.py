"""Negative numbers as users type them (``--rotate -30,0,0`` as well as ``--rotate=-30,0,0``),
for every option that takes numbers, and a ``.mhd`` whose data file is short (issue 15,
item 6)."""

import numpy as np
import pytest
import SimpleITK as sitk

from isobench.bench.cli.main import build_parser, join_negative_values, main
from isobench.bench.volumes.sources import load_volume
from isobench.methods.errors import InputError

BASE = {"render": ["render", "sphere", "--iso", "0.5", "-o", "x.png"],
        "resample": ["resample", "sphere", "-o", "x.npz"],
        "score": ["score", "sphere"], "animate": ["animate", "sphere", "-o", "d"],
        "run": ["run", "sphere", "-o", "d"]}
#: command -> (option, a negative value); options that take numbers
NUMBER_OPTIONS = [
    *((c, "--rotate", "-30,0,0") for c in BASE),
    *((c, "--rotate", "-30,-1.5e1,-.5") for c in ("render", "score")),
    *((c, "--spacing", "-1,1,1") for c in ("render", "resample", "score", "animate")),
    *((c, "--iso", v) for c in ("render", "score", "animate", "run") for v in ("-5", "-1e3")),
    *((c, "--factor", "-2") for c in BASE),
    ("render", "--r2", "-1"), ("score", "--r2", "-0.5"), ("resample", "--r2", "-1"),
    *((c, "--zoom", "-2") for c in ("score", "animate", "run")),
    *((c, "--step", "-1.5") for c in ("score", "animate", "run")),
    *((c, "--frames", "-3") for c in ("score", "animate", "run")),
    ("score", "--ref-factor", "-2"), ("run", "--ref-factor", "-2"),
    ("render", "--size", "-64"), ("run", "--size", "-64"),
]


def _parse(argv):
    try:
        args = build_parser().parse_args(join_negative_values(argv))
    except InputError as exc:
        return "error", str(exc)
    return "ok", vars(args)


@pytest.mark.parametrize("command, option, value", NUMBER_OPTIONS)
def test_negative_values_either_form(command, option, value):
    """``--opt V`` and ``--opt=V`` parse alike: the same value, or the same message about the
    value (never "expected one argument")."""
    spaced = _parse(BASE[command] + [option, value])
    joined = _parse(BASE[command] + [f"{option}={value}"])
    assert spaced[0] == joined[0] and str(spaced[1]) == str(joined[1])
    assert "expected one argument" not in str(spaced[1])
    dest = option[2:].replace("-", "_")
    if spaced[0] == "ok":
        got = spaced[1].get(dest, spaced[1].get(f"param_{dest}"))   # a method's parameter
        assert got == value if isinstance(got, str) else got == float(value)
    else:                   # rejected for its value, by name
        assert option in spaced[1] or dest in spaced[1], spaced[1]


def test_negative_rotation_is_applied(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert main(["render", "sphere", "--iso", "0.5", "--size", "16", "--rotate", "-30,0,0",
                 "-o", str(out)]) == 0
    assert _parse(BASE["render"] + ["--rotate", "-30,0,0"])[1]["rotate"] == "-30,0,0"


def test_join_leaves_other_tokens_alone():
    argv = ["run", "--methods", "a", "-q", "--iso", "-2", "--", "--x", "-1"]
    assert join_negative_values(argv) == ["run", "--methods", "a", "-q", "--iso=-2", "--",
                                          "--x", "-1"]
    assert join_negative_values(["--rotate", "-x"]) == ["--rotate", "-x"]


@pytest.mark.parametrize("missing", [1, 100, 2 * 12 * 10 * 8 - 1])
def test_short_mhd_data_says_by_how_much(tmp_path, missing):
    arr = np.arange(12 * 10 * 8, dtype=np.int16).reshape(8, 10, 12)
    path = tmp_path / "vol.mhd"
    sitk.WriteImage(sitk.GetImageFromArray(arr), str(path))
    raw = tmp_path / "vol.raw"
    assert raw.stat().st_size == arr.nbytes
    raw.write_bytes(raw.read_bytes()[: arr.nbytes - missing])
    with pytest.raises(InputError) as exc:
        load_volume(str(path))
    msg = str(exc.value)
    assert f"{raw} is short: {arr.nbytes - missing} bytes, expected {arr.nbytes}" in msg
    assert f"{missing} bytes missing" in msg and "No such file" not in msg


def test_missing_mhd_data_file(tmp_path):
    path = tmp_path / "vol.mhd"
    sitk.WriteImage(sitk.GetImageFromArray(np.zeros((4, 4, 4), np.float32)), str(path))
    (tmp_path / "vol.raw").unlink()
    with pytest.raises(InputError, match=r"data file .*vol.raw \(ElementDataFile\) does not"):
        load_volume(str(path))
