"""``isobench run`` end to end on a tiny matrix: files, schema, CSV/JSON agreement, the cache,
bad input; and the scene parser, the executors and the task interface."""

import csv
import dataclasses
import json
import os
import pickle
import time

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.study.executors import InProcessExecutor, ProcessExecutor, get_executor
from isobench.bench.study.scene_files import load_scenes, resolve
from isobench.bench.study.scenes import (
    MethodSpec,
    expand_methods,
    parse_method,
    scene_from_dict,
    scene_to_dict,
)
from isobench.methods.errors import InputError
from isobench.reports.schema import (
    CSV_COLUMNS,
    METRIC_KEYS,
    SPREAD_STAGES,
    TIMING_KEYS,
    validate,
)

TINY = """
name = "tiny-torus"
description = "a small torus for the tests"
volume = "torus"
shape = [24, 24, 24]
size = [48, 48]
methods = ["trilinear/trilinear", "catmull-rom/tricubic", "catmull-rom/tricubic@factor=1",
           "marching-cubes/embree@factor=1"]
ref_factor = 2
sweeps = false
[camera]
rotate = [20, 30, 0]
frames = 2
step = 1.5
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Two runs of the same tiny scene into the same folder: computed, then from the cache."""
    root = tmp_path_factory.mktemp("matrix")
    scene = root / "tiny.toml"
    scene.write_text(TINY)
    out = root / "out"
    argv = ["run", str(scene), "-q", "-o", str(out)]
    assert main(argv) == 0
    first = json.loads((out / "results.json").read_text())
    assert main(argv) == 0
    second = json.loads((out / "results.json").read_text())
    return {"out": out, "first": first, "second": second, "scene": scene}


def test_run_writes_results_csv_report_and_pictures(tiny):
    out = tiny["out"]
    for name in ("results.json", "results.csv", "index.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    res = validate(tiny["first"])
    assert [r["label"] for r in res["records"]] == [
        "trilinear/trilinear", "catmull-rom/tricubic", "catmull-rom/tricubic@factor=1",
        "marching-cubes/embree@factor=1"]
    for rec in res["records"]:
        assert set(rec["metrics"]) == set(METRIC_KEYS)
        assert set(rec["timings"]) == set(TIMING_KEYS) | {"spread"}
        assert rec["timings"]["repeats"] == 3
        for k in SPREAD_STAGES:            # frames x repeats samples (the build: repeats)
            sp = rec["timings"]["spread"][k]
            assert len(sp["samples"]) == (3 if k == "build_s" else 2 * 3)
            assert (sp["median"], sp["min"], sp["max"]) == (
                rec["timings"][k], min(sp["samples"]), max(sp["samples"]))
        assert rec["details"]["repeat_mismatches"] == 0     # repeats are bit-identical
        assert rec["frames"] == 2
        assert rec["metrics"]["flicker_free"] > 0              # 2 frames: one pair
        assert rec["metrics"]["sobel_energy"] >= 0
        assert rec["timings"]["total_s"] > 0 and rec["timings"]["peak_mem_mb"] >= 0
        folder = out / "images" / "tiny-torus"
        assert any(folder.iterdir())
    # the resampling error: measured for every ray-cast record, null for the mesh (no T)
    tl, cr, cr1, mesh = res["records"]
    resample_keys = [k for k in METRIC_KEYS if k.startswith("resample_")]
    for rec in (tl, cr, cr1):
        assert all(isinstance(rec["metrics"][k], float) for k in resample_keys), rec["label"]
        assert rec["details"]["resample_hit_residual_max"] < 1e-6
    assert all(mesh["metrics"][k] is None for k in resample_keys)
    # the torus is not a quadratic: trilinear's T is farther from the truth than Catmull-Rom's
    assert tl["metrics"]["resample_rms_vs_truth"] > 3 * cr["metrics"]["resample_rms_vs_truth"]
    assert cr["metrics"]["resample_rms_rel_vs_scheme"] < 1e-6      # T = S's interpolant at
    assert tl["metrics"]["resample_rms_rel_vs_scheme"] < 1e-6      # its vertices (float32)
    assert mesh["kind"] == "mesh" and mesh["series"] == ["mesh"]
    assert mesh["timings"]["build_s"] > 0 and mesh["timings"]["bounds_s"] == 0
    assert mesh["details"]["triangles"] > 0
    sc = res["scenes"][0]
    assert sc["shape"] == [24, 24, 24] and sc["size"] == [48, 48]
    assert sc["reference_stats"]["triangles"] > 0
    assert "NaN" not in (out / "results.json").read_text()
    pics = sorted(p.name for p in (out / "images" / "tiny-torus" / "trilinear_trilinear")
                  .iterdir())
    assert pics == ["anim.gif", "delta_e.png", "error.gif", "image.png", "sobel.png",
                    "sobel_diff.png"]
    env = res["environment"]
    assert env["packages"]["numpy"] and env["numba_threads"] >= 1


def test_csv_agrees_with_json(tiny):
    res = tiny["first"]
    with open(tiny["out"] / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 1 + len(res["records"])
    for row, rec in zip(rows[1:], res["records"], strict=True):
        cells = dict(zip(CSV_COLUMNS, row, strict=True))
        assert cells["scene"] == rec["scene"] and cells["label"] == rec["label"]
        flat = {f"metrics.{k}": v for k, v in rec["metrics"].items()}
        flat.update({f"timings.{k}": v for k, v in rec["timings"].items() if k != "spread"})
        flat.update({f"timings.spread.{k}.{s}": sp[s]
                     for k, sp in rec["timings"]["spread"].items() for s in ("min", "max")})
        assert set(flat) <= set(CSV_COLUMNS)
        for key, v in flat.items():
            if v is None:
                assert cells[key] == ""
            else:
                assert float(cells[key]) == v, key


def test_rerun_reuses_the_cache(tiny):
    a, b = tiny["first"], tiny["second"]
    assert a["run"]["computed_records"] == 4 and a["run"]["cached_records"] == 0
    assert b["run"]["computed_records"] == 0 and b["run"]["cached_records"] == 4
    assert a["records"] == b["records"]      # no timing asserted: the counts say it was reused
    # a changed parameter recomputes only what it touches
    out = tiny["out"]
    assert main(["run", str(tiny["scene"]), "-q", "--no-report", "--methods",
                 "trilinear/trilinear", "trilinear/tricubic", "-o", str(out)]) == 0
    c = json.loads((out / "results.json").read_text())
    assert c["run"]["cached_records"] == 1 and c["run"]["computed_records"] == 1
    assert c["records"][0] == a["records"][0]


@pytest.mark.parametrize("argv, needle", [
    (["run", "no-such-scene"], "no-such-scene"),
    (["run", "torus", "--methods", "trilinear/nope"], "tracer 'nope'"),
    (["run", "torus", "--iso", "7"], "iso"),
    (["run", "torus", "--size", "0"], "--size"),
    (["run", "headsq.npy"], "headsq.npy"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert main(argv + ["-q", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("isobench: error:") and needle in err
    assert not (out / "results.json").exists()


def test_bad_toml_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('volume = "torus"\nsize = [48, \n')
    out = tmp_path / "out"
    assert main(["run", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "invalid TOML" in err
    assert not out.exists()
    unknown = tmp_path / "unknown.toml"
    unknown.write_text('volume = "torus"\ncolour = "red"\n')
    assert main(["run", str(unknown), "-o", str(out)]) == 2
    assert "unknown key 'colour'" in capsys.readouterr().err


def test_output_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["run", "torus", "-o", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err


# -- scenes --------------------------------------------------------------------------------

def test_default_scenes_and_all_methods(monkeypatch, capsys, tmp_path):
    scenes = resolve([])
    names = [s.name for s in scenes]
    assert names[:2] == ["marschner-lobb", "skull"]
    from isobench.bench.volumes.sources import data_root
    try:
        data_root()
        assert names[2:] == ["cthead"]
        ct = scenes[2]
        assert (ct.decimate, ct.reference, ct.ref_factor) == (2, "decimated", 2)
        assert len(ct.methods) == 7 and ct.frames == 2
    except InputError:
        assert names[2:] == []
    # without the data folder the default run skips cthead with one printed line
    monkeypatch.setenv("ISOBENCH_DATA", str(tmp_path / "absent"))
    capsys.readouterr()
    assert [s.name for s in resolve([])] == ["marschner-lobb", "skull"]
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "skipping the default scene 'cthead'" in out[0]
    for s in scenes[:2]:
        labels = [m.label for m in s.methods]
        for r in ("trilinear", "catmull-rom", "hardy"):
            for t in ("trilinear", "tricubic"):
                assert f"{r}/{t}" in labels
        # the series (T factor, R^2, the mesh's factor) on marschner-lobb only (skull.toml
        # says why)
        swept = s.name == "marschner-lobb"
        assert "marching-cubes/embree@factor=1" in labels
        assert ("marching-cubes/embree@factor=2" in labels) == swept
        assert ("catmull-rom/tricubic@factor=3" in labels) == swept
        assert any(lbl.startswith("hardy/tricubic@r2=") for lbl in labels) == swept
        cr = s.method("catmull-rom/tricubic")
        assert set(cr.series) == ({"matrix", "factor"} if swept else {"matrix"})
        assert len(set(labels)) == len(labels)
        assert s.frames >= 4 and s.size == (256, 256)          # methods.defaults.DEFAULT_SIZE


def test_parse_method_strings():
    m = parse_method("hardy/tricubic@factor=3,r2=0.5")
    assert (m.resample, m.trace, m.factor, m.params) == ("hardy", "tricubic", 3.0,
                                                         (("r2", 0.5),))
    assert m.label == "hardy/tricubic@factor=3,r2=0.5"
    assert parse_method("catmull-rom/trilinear").label == "catmull-rom/trilinear"
    assert parse_method("marching-cubes/embree").label == "marching-cubes/embree@factor=1"
    for bad in ("trilinear", "trilinear/tricubic@factor=-1", "trilinear/tricubic@r2=1",
                "trilinear/tricubic@foo=1", "marching-cubes/embree@factor=1.5", "mc/embree",
                "hardy/tricubic@r2=0", "hardy/tricubic@r2=abc", "marching-cubes/embree@r2=1"):
        with pytest.raises(InputError):
            parse_method(bad)


def test_sweeps_expand_and_deduplicate():
    sweeps = {"factor": [1.0, 2.0], "factor_method": "catmull-rom/tricubic", "r2": [1.0],
              "r2_method": "hardy/tricubic", "mesh": [1.0]}
    specs = expand_methods(["catmull-rom/tricubic", "mesh"], 2.0, sweeps)
    labels = {m.label: m.series for m in specs}
    assert labels["catmull-rom/tricubic"] == ("matrix", "factor")
    assert labels["catmull-rom/tricubic@factor=1"] == ("factor",)
    assert labels["hardy/tricubic"] == ("r2",) and labels["hardy/tricubic@r2=1"] == ("r2",)
    assert labels["marching-cubes/embree@factor=1"] == ("mesh",)


def test_scene_round_trip_and_errors(tmp_path):
    (tmp_path / "s.toml").write_text(TINY)
    [s] = load_scenes(tmp_path / "s.toml")
    again = scene_from_dict(scene_to_dict(s))
    assert [m.identity() for m in again.methods] == [m.identity() for m in s.methods]
    assert (again.size, again.frames, again.rotate, again.iso) == (s.size, s.frames,
                                                                   s.rotate, s.iso)
    pickle.loads(pickle.dumps(s))
    for d, needle in [({"volume": "torus", "size": [0, 3]}, "size"),
                      ({"volume": "torus", "camera": {"axis": "z"}}, "camera.axis"),
                      ({"volume": "torus", "camera": {"frames": 0}}, "camera.frames"),
                      ({"volume": "torus", "metrics": ["nope"]}, "metrics"),
                      ({"volume": "torus", "spacing": [1, 1, 1]}, "spacing"),
                      ({"volume": "torus", "reference": "exact"}, "reference"),
                      ({"volume": str(tmp_path / "s.toml"), "shape": [8, 8, 8]}, "shape"),
                      ({"volume": str(tmp_path / "s.toml"), "iso": None}, "iso"),
                      ({"volume": "headsq", "reference": "analytic"}, "reference"),
                      ({}, "volume")]:
        with pytest.raises(InputError, match=needle):
            scene_from_dict(d, src="t")
    with pytest.raises(InputError, match="used twice"):
        resolve(["torus", "torus"])


# -- executors and tasks -------------------------------------------------------------------

def _square(x):
    return x * x


def test_executors_map_in_order_and_report_progress():
    seen = []
    assert InProcessExecutor().map(_square, [(1,), (2,), (3,)], lambda i, r: seen.append(i)) \
        == [1, 4, 9]
    assert seen == [0, 1, 2]
    with ProcessExecutor(workers=2, threads=1) as ex:
        got = []
        assert ex.map(_square, [(i,) for i in range(5)], lambda i, r: got.append(r)) == \
            [0, 1, 4, 9, 16]
        assert sorted(got) == [0, 1, 4, 9, 16]
    with pytest.raises(InputError):
        get_executor("dask")


def _timed_square(x, pause):
    t0 = time.time()
    time.sleep(pause)
    return x * x, os.getpid(), t0, time.time()


def _fail_on_two(x):
    if x == 2:
        raise ValueError("two")
    return x


def _kernel_rows(n):
    # methods.parallel's row pool, in whichever process runs the task
    from isobench.methods.parallel import run_rows
    rows = np.zeros(n, np.int64)

    def mark(r0, r1, out):
        out[r0:r1] += 1
    run_rows(mark, n, rows)
    return int(rows.sum()), int(rows.max())


def test_untimed_stage_runs_tasks_side_by_side_in_order():
    """The in-process executor's untimed stages (the references, the scoring) run on a
    worker per CPU, forked processes here: two tasks of 1 s each overlap in time, in other
    processes than this one; the results come back in the order of the arguments, every
    task is reported once, a task's exception propagates, and a forked worker runs kernels
    on its own row pool (this process's pool, made before the fork, has no threads there)."""
    _kernel_rows(64)                       # this process's row pool exists before the fork
    seen = []
    ex = InProcessExecutor(untimed_threads=2)
    out = ex.map_untimed(_timed_square, [(3, 1.0), (4, 1.0)], lambda i, r: seen.append(i))
    assert [o[0] for o in out] == [9, 16] and sorted(seen) == [0, 1]
    (_, pid_a, a0, a1), (_, pid_b, b0, b1) = out
    assert os.getpid() not in (pid_a, pid_b)
    assert max(a0, b0) < min(a1, b1)       # side by side
    assert [o[0] for o in ex.map_untimed(_timed_square, [(i, 0.0) for i in range(7)])] == \
        [i * i for i in range(7)]
    with pytest.raises(ValueError, match="two"):
        ex.map_untimed(_fail_on_two, [(i,) for i in range(5)])
    assert ex.map_untimed(_kernel_rows, [(1000,), (999,)]) == [(1000, 1), (999, 1)]
    assert InProcessExecutor(untimed_threads=1).map_untimed(_fail_on_two, [(5,)]) == [5]


FLIP_AFTER_FLIP = """
import numpy as np
from isobench.bench.study.executors import InProcessExecutor
from isobench.metrics.image import flip_map
a = np.random.default_rng(0).random((2, 32, 32, 3))
def job(i):
    return float(flip_map(a[i], a[i] * 0.9).mean())
here = [job(0), job(1)]                       # OpenMP's pool starts in this process
there = InProcessExecutor(untimed_threads=2).map_untimed(job, [(0,), (1,)])
assert there == here, (there, here)
"""


def test_a_forked_worker_runs_flip_after_this_process_did():
    """FLIP's OpenMP pool, started here, is not in a forked worker: the worker runs OpenMP
    on one thread (executors._single_threaded_openmp) instead of waiting for the pool's
    threads forever; the same values as here (a subprocess, so that a hang times out)."""
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-c", FLIP_AFTER_FLIP], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_tasks_take_and_give_picklable_data(tmp_path):
    from isobench.bench.study import tasks as matrix
    [s] = load_scenes(_write(tmp_path, TINY.replace('"catmull-rom/tricubic", ', '')))
    ref = matrix.task_reference(s, str(tmp_path / "c"))
    pickle.loads(pickle.dumps(ref))
    m = s.methods[0]
    assert isinstance(m, MethodSpec)
    parts = [matrix.task_frames(s, m, (0,), ref["path"]),
             matrix.task_frames(s, m, (1,), ref["path"])]
    pickle.loads(pickle.dumps(parts))
    rec = matrix.task_finish(s, m, parts[::-1], ref["path"], str(tmp_path / "r"))
    whole = matrix.task_finish(s, m, [matrix.task_frames(s, m, (0, 1), ref["path"])],
                               ref["path"], str(tmp_path / "r2"))
    assert rec["metrics"] == whole["metrics"]          # batches reassemble in frame order
    json.dumps(rec)


def _write(tmp_path, text):
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def test_warm_up_once_per_process_and_method(tmp_path):
    """The warm-up render loads a method's kernels once per process: the first pass of a
    method on a scene warms up, a later pass (or frame batch) of the same pair does not,
    another method or scene does."""
    from isobench.bench.study.tasks import _needs_warmup
    tiny = load_scenes(_write(tmp_path, TINY))[0]      # names no other test's scene has:
    a = dataclasses.replace(tiny, name=f"warm-a-{tmp_path.name}")   # one process runs them all
    b = dataclasses.replace(tiny, name=f"warm-b-{tmp_path.name}")
    m0, m1 = a.methods[0], a.methods[1]
    assert _needs_warmup(a, m0) and not _needs_warmup(a, m0)
    assert _needs_warmup(a, m1) and _needs_warmup(b, m0) and not _needs_warmup(b, m0)
