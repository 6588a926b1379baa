"""An output that cannot be written (a path under /proc, a read-only mount, a full disk via
RLIMIT_FSIZE) is one line naming the path and the reason, exit 2, before any work, with no
half-written file (issue 15, item 4). Tests run as root here, so ``chmod`` would not stop
them: a read-only bind mount in a private mount namespace (``unshare -m``) stands in."""

import os
import resource
import shutil
import subprocess
import sys

import pytest

from isobench.bench.cli import score as score_cli
from isobench.bench.cli.main import main

RENDER = ["render", "sphere", "--iso", "0.5", "--size", "48", "--factor", "1"]


class WorkStarted(AssertionError):
    pass


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a command starts rendering (the output check must come first)."""
    def guard(*a, **k):
        raise WorkStarted("the command started its work before checking the output")
    monkeypatch.setattr("isobench.methods.render.render", guard)   # imported when used
    monkeypatch.setattr(score_cli, "_run", guard)


@pytest.mark.parametrize("argv, path", [
    (RENDER + ["-o", "/proc/x.png"], "/proc"),
    (["animate", "sphere", "--frames", "2", "-o", "/proc/anim"], "/proc"),
    (["stress", "--quick", "-o", "/proc/st"], "/proc"),
    (["resample", "sphere", "-o", "/proc/t.npz"], "/proc"),
    (["run", "sphere", "--iso", "0.5", "-q", "-o", "/proc/run"], "/proc/run"),
    (["check", "--update", "--baseline", "/proc/b.json", "-q"], "/proc"),
])
def test_unwritable_output_is_one_line_exit_2(argv, path, no_work, capsys):
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("isobench: error: "), err
    assert f" {path}: cannot write (" in lines[0] and "internal error" not in err, err


def _run(argv, cwd, **kw):
    env = dict(os.environ)
    env.pop("ISOBENCH_DEBUG", None)
    return subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd,
                          timeout=300, **kw)


def _isobench(*argv):
    return [sys.executable, "-m", "isobench.bench.cli", *map(str, argv)]


def test_full_disk_leaves_no_half_written_file(tmp_path):
    """RLIMIT_FSIZE of 4 KiB: the PNG cannot be written (EFBIG, "File too large")."""
    out = tmp_path / "out"
    out.mkdir()

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    p = _run(_isobench(*RENDER[:-2], "--size", "96", "-o", out / "a.png"), tmp_path,
             preexec_fn=limit)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert lines and lines[-1].startswith("isobench: error: output "), p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    assert lines[-1].startswith(f"isobench: error: output {out / 'a.'}"), p.stderr
    assert f"{out}/." not in lines[-1], p.stderr     # the file's name, not the temporary's
    assert list(out.iterdir()) == []                     # nothing, not half a file


def _can_mount_ro(folder) -> bool:
    if shutil.which("unshare") is None:
        return False
    p = subprocess.run(["unshare", "-m", "sh", "-c", f"mount --bind {folder} {folder} && "
                        f"mount -o remount,bind,ro {folder}"], capture_output=True)
    return p.returncode == 0


def test_read_only_folder(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    if not _can_mount_ro(out):
        pytest.skip("no private mount namespace here (unshare -m / mount need CAP_SYS_ADMIN)")
    cmd = " ".join(_isobench(*RENDER, "-o", out / "a.png"))
    p = _run(["unshare", "-m", "sh", "-c", f"mount --bind {out} {out} && "
              f"mount -o remount,bind,ro {out} && exec {cmd}"], tmp_path)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1, p.stderr
    assert f"-o {out}: cannot write (" in lines[0] and "Read-only file system" in lines[0]
    assert list(out.iterdir()) == []
