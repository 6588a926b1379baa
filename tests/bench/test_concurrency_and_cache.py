"""Two runs into one output folder, two runs sharing one cache, and a cache that heals (issue
15, items 2 and 3): real processes, real files, real corruption."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from isobench.bench.cli.main import main
from isobench.bench.study.cache import read_json_entry

TINY = """
name = "tiny-torus"
description = "a small torus for the tests"
volume = "torus"
shape = [24, 24, 24]
size = [40, 40]
methods = ["trilinear/trilinear", "catmull-rom/tricubic"]
ref_factor = 2
sweeps = false
[camera]
rotate = [20, 30, 0]
frames = 2
step = 1.5
"""

HOLD_LOCK = """
import sys, time
from isobench.bench.study.lock import folder_lock
with folder_lock(sys.argv[1]):
    print("held", flush=True)
    time.sleep(60)
"""


def _env():
    env = dict(os.environ)
    env.pop("ISOBENCH_DEBUG", None)
    return env


def _isobench(*argv):
    return [sys.executable, "-m", "isobench.bench.cli", *map(str, argv)]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "tiny.toml"
    path.write_text(TINY)
    return path


def test_second_run_into_a_locked_folder_exits_2(scene, tmp_path):
    """A run into a folder another process holds exits 2 with one line naming the folder and
    the holder's pid; nothing of the holder's is touched."""
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(out)],
                              stdout=subprocess.PIPE, text=True, env=_env())
    try:
        assert holder.stdout.readline().strip() == "held"
        p = subprocess.run(_isobench("run", scene, "-q", "--no-report", "--iso", "0.3", "-o",
                                     out), capture_output=True, text=True, env=_env(),
                           timeout=300)
    finally:
        holder.kill()
        holder.wait()
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and str(out) in lines[0] and f"process {holder.pid}" in lines[0]
    assert sorted(x.name for x in out.iterdir()) == [".isobench.lock"]
    # the holder is gone (SIGKILL): the kernel released its lock, a run goes through
    assert main(["run", str(scene), "-q", "--no-report", "-o", str(out)]) == 0
    assert (out / "results.json").is_file()


# long enough (about 15 s here) that the second run's start (about 2 s of Python and imports)
# and its refusal fit well inside the first's run, also on a loaded machine
SLOW = TINY.replace("size = [40, 40]", "size = [256, 256]").replace("frames = 2", "frames = 24")


def test_two_isobench_runs_into_one_folder(tmp_path):
    """The issue's case: ``run`` at one iso and at another into the same ``-o``. While the
    first holds the folder, the second exits 2 naming it and the first's pid; the first's
    results survive."""
    scene = tmp_path / "slow.toml"
    scene.write_text(SLOW)
    out = tmp_path / "out"
    first = subprocess.Popen(_isobench("run", scene, "-q", "--no-report", "--iso", "0.3",
                                       "-o", out), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=_env())
    lock = out / ".isobench.lock"
    deadline = time.monotonic() + 240
    while not (lock.is_file() and lock.read_text().strip() == str(first.pid)):
        assert first.poll() is None, first.communicate()
        assert time.monotonic() < deadline, "the first run never took the lock"
        time.sleep(0.05)
    second = subprocess.run(_isobench("run", scene, "-q", "--no-report", "--iso", "0.5",
                                      "-o", out), capture_output=True, text=True, env=_env(),
                            timeout=300)
    still_running = first.poll() is None
    _, err1 = first.communicate(timeout=600)
    assert still_running, "the first run ended before the second: make SLOW slower"
    assert first.returncode == 0, err1
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 2, second.stderr
    assert len(lines) == 1 and f"-o {out}: in use" in lines[0] and \
        f"process {first.pid}" in lines[0], second.stderr
    res = json.loads((out / "results.json").read_text())
    assert res["scenes"][0]["iso"] == 0.3


def test_two_concurrent_runs_share_one_cache(scene, tmp_path):
    """Two processes at once, one cache: both exit 0, with the same metrics and no warning;
    every entry they left verifies."""
    cache = tmp_path / "cache"
    procs = [subprocess.Popen(_isobench("run", scene, "-q", "--no-report", "--cache-dir", cache,
                                        "-o", tmp_path / f"out{i}"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=_env()) for i in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert "warning" not in err, err
    res = [json.loads((tmp_path / f"out{i}" / "results.json").read_text()) for i in range(2)]
    assert [r["metrics"] for r in res[0]["records"]] == [r["metrics"] for r in res[1]["records"]]
    entries = list(cache.rglob("record.json")) + list(cache.rglob("meta.json"))
    assert len(entries) == 3
    assert all(read_json_entry(e) is not None for e in entries)


def _truncate(path: Path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip(path: Path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x5A
    path.write_bytes(bytes(data))


@pytest.fixture(scope="module")
def cached(scene, tmp_path_factory):
    root = tmp_path_factory.mktemp("heal")
    out, cache = root / "out", root / "cache"
    assert main(["run", str(scene), "-q", "--no-report", "--cache-dir", str(cache), "-o",
                 str(out)]) == 0
    return {"out": out, "cache": cache, "scene": scene,
            "results": json.loads((out / "results.json").read_text())}


ENTRIES = {"record": "records/*/record.json", "mesh": "reference/*.npz",
           "meta": "refframes/*/meta.json", "frames": "refframes/*/frames.npz"}


@pytest.mark.parametrize("damage", [_truncate, _flip], ids=["truncated", "flipped"])
@pytest.mark.parametrize("kind", list(ENTRIES))
def test_corrupted_cache_entry_heals(cached, capsys, kind, damage):
    """A damaged entry of each kind: one warning line naming it, recomputed, same metrics."""
    cache = cached["cache"]
    target = sorted(cache.glob(ENTRIES[kind]))[0]
    damage(target)
    if kind == "mesh":           # the mesh is read only when the reference frames are rebuilt
        for p in cache.glob("refframes/*/meta.json*"):
            p.unlink()
    capsys.readouterr()
    rc = main(["run", str(cached["scene"]), "-q", "--no-report", "--cache-dir", str(cache),
               "-o", str(cached["out"])])
    err = capsys.readouterr().err
    warnings = [x for x in err.splitlines() if x.startswith("isobench: warning:")]
    assert rc == 0, err
    assert len(warnings) == 1 and str(target) in warnings[0] and "recomputing" in warnings[0]
    assert "error" not in err
    res = json.loads((cached["out"] / "results.json").read_text())
    for a, b in zip(res["records"], cached["results"]["records"], strict=True):
        for k, v in b["metrics"].items():
            assert (a["metrics"][k] is None) == (v is None), k
            assert v is None or a["metrics"][k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
    assert target.exists()                                   # rewritten, and it verifies
    # a third run finds everything intact: no warning
    assert main(["run", str(cached["scene"]), "-q", "--no-report", "--cache-dir", str(cache),
                 "-o", str(cached["out"])]) == 0
    assert "warning" not in capsys.readouterr().err
