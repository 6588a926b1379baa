"""Bad input, everywhere: every command, every kind of bad input, through the real CLI.

DESIGN.md, "Errors": a bad input is rejected at the boundary with one message naming the input;
the CLI prints it as one line and exits with code 2; no traceback, no partial output. Each case
below runs ``bench.cli.main`` (and a few run a real subprocess) and checks: exit code 2, exactly
one stderr line ``isobench: error: ...`` that names the input, no traceback, and that the
output file or folder was not created (or, if it existed, was left as it was).

Commands that do not exist yet are skipped with the reason. Heavy work must not start before
validation: a guard makes the reference renderer refuse images over 4096^2 pixels and the
renderer refuse a third frame, so a command that validates too late fails here quickly (with an
internal error) instead of exhausting memory. Known gaps in commands owned elsewhere are
``xfail`` with the reason.
"""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from isobench.bench.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
VOLUME_COMMANDS = ("render", "resample", "score", "animate", "run")
ALL_COMMANDS = VOLUME_COMMANDS + ("stress", "check")


def _available() -> set[str]:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return set(sub.choices)


AVAILABLE = _available()


# --- input files -----------------------------------------------------------------------------

def _npy(path, arr, **kw):
    np.save(path, arr, **kw)


def _make_inputs(d: Path) -> None:
    rng = np.random.default_rng(0)
    good = rng.uniform(0, 1, (8, 8, 8)).astype(np.float32)
    _npy(d / "good.npy", good)
    (d / "corrupt.npy").write_bytes(bytes(rng.integers(0, 256, 300, dtype=np.uint8)))
    _npy(d / "full.npy", good)
    raw = (d / "full.npy").read_bytes()
    (d / "truncated.npy").write_bytes(raw[: len(raw) // 2])
    (d / "empty.npy").write_bytes(b"")
    (d / "dir.npy").mkdir()
    (d / "volume.txt").write_text("1 2 3\n")
    _npy(d / "flat2d.npy", good[0])
    _npy(d / "four_d.npy", good[None])
    _npy(d / "zero_axis.npy", np.zeros((0, 8, 8), np.float32))
    _npy(d / "one_axis.npy", np.zeros((1, 8, 8), np.float32))
    bad = good.copy()
    bad[3, 3, 3] = np.nan
    _npy(d / "nan.npy", bad)
    bad[3, 3, 3] = np.inf
    _npy(d / "inf.npy", bad)
    bad[3, 3, 3] = -np.inf
    _npy(d / "neginf.npy", bad)
    _npy(d / "strings.npy", np.full((4, 4, 4), "abc"))
    _npy(d / "complex.npy", good.astype(np.complex64))
    _npy(d / "struct.npy", np.zeros((4, 4, 4), dtype=[("a", "f4"), ("b", "i4")]))
    _npy(d / "object.npy", np.full((4, 4, 4), None, dtype=object), allow_pickle=True)
    _npy(d / "overflow.npy", np.full((4, 4, 4), 1e300))
    header = ("NRRD0004\ntype: float\ndimension: 3\nsizes: 8 8 8\nencoding: raw\n"
              "endian: little\n")
    (d / "truncated.nrrd").write_bytes((header + "\n").encode() + good.tobytes()[:100])
    (d / "corrupt.nrrd").write_bytes(b"NRRD0004\ntype: banana\ndimension: 3\n\n")
    (d / "zero_spacing.nrrd").write_bytes((header + "spacings: 0 1 1\n\n").encode()
                                          + good.tobytes())
    (d / "negative_spacing.nrrd").write_bytes((header + "spacings: 1 -1 1\n\n").encode()
                                              + good.tobytes())
    import nibabel as nib
    nib.save(nib.Nifti1Image(good, np.eye(4)), str(d / "good.nii.gz"))
    (d / "truncated.nii.gz").write_bytes((d / "good.nii.gz").read_bytes()[:200])
    (d / "corrupt.nii.gz").write_bytes(gzip.compress(b"not a nifti header" * 30))
    mha = (b"ObjectType = Image\nNDims = 3\nDimSize = 8 8 8\nElementType = MET_FLOAT\n"
           b"ElementSpacing = 1 1 1\nElementDataFile = LOCAL\n")
    (d / "truncated.mha").write_bytes(mha + good.tobytes()[:64])
    (d / "bad.json").write_text("{ this is not json")
    (d / "truncated.json").write_text('{"schema": "isobench.baseline", "records": [')
    (d / "other.json").write_text(json.dumps({"schema": "something.else"}))
    (d / "nonempty").mkdir()
    (d / "nonempty" / "keep.txt").write_text("keep")
    (d / "a_file").write_text("a file")
    (d / "existing.png").write_bytes(b"an earlier render")
    (d / "existing.npz").write_bytes(b"an earlier resample")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    _make_inputs(d)
    return d


# --- the cases -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A bad input: ``volume`` (a phantom name or a file under the inputs folder, None: the
    command's default), ``iso``, extra ``args`` ({inputs} and {out} are filled in), the
    ``needle`` the message must contain, the ``commands`` it applies to, and ``output``:
    replace the command's output argument (e.g. a bad -o)."""

    name: str
    commands: tuple
    args: tuple = ()
    needle: str = ""
    volume: str | None = None
    iso: str | None = None
    output: str | None = None


SPHERE = ("render", "resample", "score", "animate", "run")
ISO_CMDS = ("render", "score", "animate", "run")
FILE_CMDS = VOLUME_COMMANDS

CASES = [
    # volume files
    Case("missing-file", FILE_CMDS, volume="missing.npy", needle="missing.npy"),
    Case("corrupt-npy", FILE_CMDS, volume="corrupt.npy", needle="corrupt.npy"),
    Case("truncated-npy", FILE_CMDS, volume="truncated.npy", needle="truncated.npy"),
    Case("empty-file", FILE_CMDS, volume="empty.npy", needle="empty.npy"),
    Case("directory", FILE_CMDS, volume="dir.npy", needle="dir.npy"),
    Case("unknown-extension", FILE_CMDS, volume="volume.txt", needle="volume.txt"),
    Case("truncated-nrrd", FILE_CMDS, volume="truncated.nrrd", needle="truncated.nrrd"),
    Case("corrupt-nrrd", FILE_CMDS, volume="corrupt.nrrd", needle="corrupt.nrrd"),
    Case("truncated-nifti", FILE_CMDS, volume="truncated.nii.gz", needle="truncated.nii.gz"),
    Case("corrupt-nifti", FILE_CMDS, volume="corrupt.nii.gz", needle="corrupt.nii.gz"),
    Case("truncated-metaimage", FILE_CMDS, volume="truncated.mha", needle="truncated.mha"),
    Case("2-d", FILE_CMDS, volume="flat2d.npy", needle="flat2d.npy"),
    Case("4-d", FILE_CMDS, volume="four_d.npy", needle="four_d.npy"),
    Case("axis-length-0", FILE_CMDS, volume="zero_axis.npy", needle="zero_axis.npy"),
    Case("axis-length-1", FILE_CMDS, volume="one_axis.npy", needle="one_axis.npy"),
    Case("nan-values", FILE_CMDS, volume="nan.npy", needle="nan.npy"),
    Case("inf-values", FILE_CMDS, volume="inf.npy", needle="inf.npy"),
    Case("minus-inf-values", FILE_CMDS, volume="neginf.npy", needle="neginf.npy"),
    Case("string-dtype", FILE_CMDS, volume="strings.npy", needle="strings.npy"),
    Case("complex-dtype", FILE_CMDS, volume="complex.npy", needle="complex.npy"),
    Case("structured-dtype", FILE_CMDS, volume="struct.npy", needle="struct.npy"),
    Case("object-dtype", FILE_CMDS, volume="object.npy", needle="object.npy"),
    Case("float32-overflow", FILE_CMDS, volume="overflow.npy", needle="overflow.npy"),
    Case("header-spacing-zero", FILE_CMDS, volume="zero_spacing.nrrd",
         needle="zero_spacing.nrrd"),
    Case("header-spacing-negative", FILE_CMDS, volume="negative_spacing.nrrd",
         needle="negative_spacing.nrrd"),
    # spacing on the command line
    Case("spacing-zero", ("render", "resample", "score", "animate"), ("--spacing", "0,1,1"),
         "--spacing", volume="good.npy"),
    Case("spacing-negative", ("render", "resample", "score", "animate"),
         ("--spacing", "1,-1,1"), "--spacing", volume="good.npy"),
    Case("spacing-two-numbers", ("render", "resample", "score", "animate"),
         ("--spacing", "1,1"), "--spacing", volume="good.npy"),
    Case("spacing-not-numbers", ("render", "resample", "score", "animate"),
         ("--spacing", "a,b,c"), "--spacing", volume="good.npy"),
    Case("spacing-nan", ("render", "resample", "score", "animate"),
         ("--spacing", "nan,1,1"), "--spacing", volume="good.npy"),
    Case("spacing-on-a-phantom", ("render", "resample", "score", "animate"),
         ("--spacing", "2,1,1"), "spacing"),
    # isovalue
    Case("iso-above-range", ISO_CMDS, volume="good.npy", iso="1e9", needle="iso"),
    Case("iso-below-range", ISO_CMDS, volume="good.npy", iso="-5", needle="iso"),
    Case("iso-nan", ISO_CMDS, iso="nan", needle="--iso"),
    Case("iso-inf", ISO_CMDS, iso="inf", needle="--iso"),
    Case("iso-not-a-number", ISO_CMDS, iso="abc", needle="--iso"),
    Case("iso-missing-for-a-file", ("score", "animate", "run"), volume="good.npy",
         iso="", needle="iso"),
    # unknown names and options
    Case("unknown-volume-name", FILE_CMDS, volume="no-such-phantom", needle="no-such-phantom"),
    Case("unknown-resampler", ("render", "score", "animate"), ("--resample", "bogus"), "bogus"),
    Case("unknown-resampler-resample", ("resample",), ("--method", "bogus"), "bogus"),
    Case("unknown-tracer", ("render", "score", "animate"), ("--trace", "bogus"), "bogus"),
    Case("unknown-method-run", ("run",), ("--methods", "bogus/tricubic"), "bogus"),
    Case("unknown-solver", ("render", "score", "animate", "run"), ("--solver", "newton"),
         "--solver"),
    Case("unknown-precision", ("render", "resample", "score", "animate", "run"),
         ("--precision", "float16"), "--precision"),
    Case("unknown-option", ALL_COMMANDS, ("--bogus-option", "1"), "--bogus-option"),
    Case("unknown-axis", ("score", "animate"), ("--axis", "sideways"), "--axis"),
    Case("unknown-section", ("stress",), ("--sections", "roots,bogus"), "--sections"),
    Case("unknown-executor", ("run",), ("--executor", "bogus"), "--executor"),
    # malformed option values
    Case("rotate-two-numbers", SPHERE, ("--rotate", "1,2"), "--rotate"),
    Case("rotate-four-numbers", SPHERE, ("--rotate", "1,2,3,4"), "--rotate"),
    Case("rotate-not-numbers", SPHERE, ("--rotate", "a,b,c"), "--rotate"),
    Case("rotate-nan", SPHERE, ("--rotate", "nan,0,0"), "--rotate"),
    Case("rotate-inf", SPHERE, ("--rotate", "0,inf,0"), "--rotate"),
    Case("size-not-integer", ISO_CMDS, ("--size", "abc"), "--size"),
    Case("size-fraction", ISO_CMDS, ("--size", "12.5"), "--size"),
    Case("size-zero", ISO_CMDS, ("--size", "0"), "--size"),
    Case("size-negative", ISO_CMDS, ("--size", "-5"), "--size"),
    Case("size-half", ISO_CMDS, ("--size", "64x"), "--size"),
    Case("size-stress-not-integer", ("stress",), ("--size", "abc"), "--size"),
    Case("size-stress-zero", ("stress",), ("--size", "0"), "--size"),
    Case("factor-not-number", SPHERE, ("--factor", "abc"), "--factor"),
    Case("factor-zero", SPHERE, ("--factor", "0"), "--factor"),
    Case("factor-negative", SPHERE, ("--factor", "-1"), "--factor"),
    Case("factor-nan", SPHERE, ("--factor", "nan"), "--factor"),
    Case("factor-inf", SPHERE, ("--factor", "inf"), "--factor"),
    Case("factor-degenerate", ("render", "resample", "score", "animate"),
         ("--factor", "1e-9"), "factor"),
    Case("r2-zero", ("render", "score", "animate"), ("--resample", "hardy", "--r2", "0"),
         "--r2"),
    Case("r2-negative", ("render", "score", "animate"), ("--resample", "hardy", "--r2", "-1"),
         "--r2"),
    Case("r2-not-number", ("render", "score", "animate"),
         ("--resample", "hardy", "--r2", "abc"), "--r2"),
    Case("r2-singular", ("render", "score", "animate"),
         ("--resample", "hardy", "--r2", "1e20"), "r2"),
    Case("r2-singular-resample", ("resample",), ("--method", "hardy", "--r2", "1e20"), "r2"),
    Case("frames-zero", ("score", "animate", "run"), ("--frames", "0"), "--frames"),
    Case("frames-negative", ("score", "animate", "run"), ("--frames", "-3"), "--frames"),
    Case("frames-not-integer", ("score", "animate", "run"), ("--frames", "abc"), "--frames"),
    Case("frames-too-many", ("score", "animate"), ("--frames", "100001"), "--frames"),
    Case("step-nan", ("score", "animate", "run"), ("--step", "nan"), "--step"),
    Case("zoom-zero", ("score", "animate", "run"), ("--zoom", "0"), "--zoom"),
    Case("zoom-negative", ("score", "animate", "run"), ("--zoom", "-2"), "--zoom"),
    Case("ref-factor-zero", ("score", "animate", "run"), ("--ref-factor", "0"), "--ref-factor"),
    Case("ref-factor-huge", ("score", "animate"), ("--ref-factor", "1000"), "--ref-factor"),
    Case("ref-factor-not-integer", ("score", "animate", "run"), ("--ref-factor", "abc"),
         "--ref-factor"),
    Case("jobs-zero", ("run",), ("--jobs", "0"), "--jobs"),
    # sizes and factors that would exhaust memory: rejected before allocating
    Case("factor-exhausts-memory", SPHERE, ("--factor", "1000"), "factor"),
    Case("size-exceeds-limit", ISO_CMDS, ("--size", "100000"), "--size"),
    Case("size-exhausts-memory", ISO_CMDS, ("--size", "16384"), "size"),
    Case("frames-times-size-exhausts-memory", ("score", "animate"),
         ("--frames", "10000", "--size", "1024"), "--frames"),
    # outputs
    Case("output-wrong-suffix", ("render",), needle="-o", output="{out}/x.jpg"),
    Case("output-wrong-suffix-resample", ("resample",), needle="-o", output="{out}/t.png"),
    Case("output-folder-missing", ("render", "resample", "animate", "run", "stress"),
         needle="-o", output="{out}/no/such/folder/x.png"),
    Case("output-dir-not-empty", ("animate", "stress"), needle="-o",
         output="{inputs}/nonempty"),
    Case("output-is-a-file", ("animate", "run", "stress"), needle="-o", output="{inputs}/a_file"),
    Case("existing-output-kept", ("render",), ("--rotate", "1,2"), "--rotate",
         output="{inputs}/existing.png"),
    Case("existing-output-kept-resample", ("resample",), ("--factor", "1000"), "factor",
         output="{inputs}/existing.npz"),
    # check's baseline
    Case("baseline-missing", ("check",), needle="--baseline", output="{inputs}/missing.json"),
    Case("baseline-not-json", ("check",), needle="--baseline", output="{inputs}/bad.json"),
    Case("baseline-truncated", ("check",), needle="--baseline",
         output="{inputs}/truncated.json"),
    Case("baseline-wrong-schema", ("check",), needle="--baseline", output="{inputs}/other.json"),
]

#: (case, command) pairs that fail for reasons in code owned elsewhere (reported to the lead).
KNOWN_GAPS = {
}


def _argv(case: Case, command: str, inputs: Path, out: Path) -> list[str]:
    fill = {"inputs": str(inputs), "out": str(out)}
    vol = case.volume or "sphere"
    vol = vol if vol in ("sphere", "no-such-phantom") else str(inputs / vol)
    iso = case.iso if case.iso is not None else ("0.5" if case.volume else "0")
    iso_args = ["--iso", iso] if iso != "" else []
    extra = [a.format(**fill) for a in case.args]
    target = case.output.format(**fill) if case.output else None
    if command == "render":
        return ["render", vol, *iso_args, "--size", "16", *extra, "-o",
                target or str(out / "x.png")]
    if command == "resample":
        return ["resample", vol, *extra, "-o", target or str(out / "t.npz")]
    if command == "score":
        return ["score", vol, *iso_args, "--size", "16", "--ref-factor", "2", *extra]
    if command == "animate":
        return ["animate", vol, *iso_args, "--size", "16", "--frames", "2", "--ref-factor", "2",
                *extra, "-o", target or str(out / "anim")]
    if command == "run":
        return ["run", vol, *iso_args, "--size", "16", "--frames", "1", "--methods",
                "trilinear/trilinear", "--no-cache", "-q", *extra, "-o",
                target or str(out / "run")]
    if command == "stress":
        return ["stress", "--quick", *extra, "-o", target or str(out / "stress")]
    if command == "check":
        return ["check", "--baseline", target or str(inputs / "missing.json"), *extra]
    raise AssertionError(command)


class Sentinel(Exception):
    """Raised by the guard when heavy work starts before validation (see module docstring)."""


@pytest.fixture
def guard(monkeypatch):
    import isobench.methods.render as render_mod
    from isobench.methods.view import ImagePlane

    rays = ImagePlane.rays_world

    def guarded_rays(self):
        if self.view.width * self.view.height > 4096 * 4096:
            raise Sentinel(f"reference tracing {self.view.width}x{self.view.height} pixels "
                           f"before validation")
        return rays(self)

    calls = {"n": 0}
    make_tgrid = render_mod.make_tgrid

    def guarded_tgrid(*a, **k):
        calls["n"] += 1
        if calls["n"] > 2:
            raise Sentinel("a third frame rendered: the command did not reject the input first")
        return make_tgrid(*a, **k)

    monkeypatch.setattr(ImagePlane, "rays_world", guarded_rays)
    monkeypatch.setattr(render_mod, "make_tgrid", guarded_tgrid)


def _snapshot(*folders: Path) -> dict:
    return {str(p): p.read_bytes() if p.is_file() else None
            for f in folders for p in sorted(f.rglob("*"))}


def _params():
    for case in CASES:
        for command in case.commands:
            marks = []
            if command not in AVAILABLE:
                marks.append(pytest.mark.skip(reason=f"isobench {command} does not exist yet"))
            elif (case.name, command) in KNOWN_GAPS:
                marks.append(pytest.mark.xfail(strict=True,
                                               reason=KNOWN_GAPS[case.name, command]))
            yield pytest.param(case, command, id=f"{command}-{case.name}", marks=marks)


@pytest.mark.parametrize("case,command", list(_params()))
def test_bad_input(case, command, inputs, tmp_path, capsys, guard):
    out = tmp_path / "out"
    out.mkdir()
    before = _snapshot(inputs, out)
    rc = main(_argv(case, command, inputs, out))
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("isobench: error: "), err
    assert case.needle in lines[0], err
    assert "Traceback" not in err
    assert _snapshot(inputs, out) == before              # nothing created, nothing changed
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_every_command_is_covered():
    covered = {c for case in CASES for c in case.commands}
    assert covered == set(ALL_COMMANDS)
    missing = set(ALL_COMMANDS) - AVAILABLE
    assert not missing or missing <= {"run", "check"}, missing


# --- the same through a real process ---------------------------------------------------------

@pytest.mark.parametrize("name,command", [("missing-file", "render"),
                                          ("rotate-two-numbers", "resample"),
                                          ("iso-above-range", "score"),
                                          ("float32-overflow", "render"),
                                          ("output-dir-not-empty", "stress")])
def test_bad_input_subprocess(name, command, inputs, tmp_path):
    if command not in AVAILABLE:
        pytest.skip(f"isobench {command} does not exist yet")
    case = next(c for c in CASES if c.name == name)
    out = tmp_path / "out"
    out.mkdir()
    before = _snapshot(inputs, out)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("ISOBENCH_DEBUG", None)
    argv = _argv(case, command, inputs, out)
    p = subprocess.run([sys.executable, "-m", "isobench.bench.cli", *argv],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and lines[0].startswith("isobench: error: ") and \
        case.needle in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert _snapshot(inputs, out) == before
