"""Repeated renders for the timings' spread: the task renders every frame ``repeats`` times,
the images are bit-identical to a single render, the samples are frames x repeats; the scene
key and the command-line option; the stability comparison of two runs."""

import copy
import json
import math

import numpy as np
import pytest

from isobench.bench.cli.main import main
from isobench.bench.perf.stability import compare_runs
from isobench.bench.study.scenes import scene_from_dict
from isobench.bench.study.spread import FRAME_STAGES
from isobench.bench.study.tasks import merge_passes, task_frames
from isobench.methods.errors import InputError

SCENE = {"name": "rep", "volume": "torus", "shape": [20, 20, 20], "size": [32, 32],
         "methods": ["catmull-rom/tricubic", "marching-cubes/embree@factor=1"],
         "ref_factor": 2, "sweeps": False,
         "camera": {"rotate": [20, 30, 0], "frames": 2, "step": 2.0}}


@pytest.mark.parametrize("label", ["catmull-rom/tricubic", "marching-cubes/embree@factor=1"])
def test_repeated_renders_are_bit_identical_to_one_render(label):
    three = scene_from_dict({**SCENE, "repeats": 3})
    one = scene_from_dict({**SCENE, "repeats": 1})
    passes = [task_frames(three, three.method(label), (0, 1), "", rep) for rep in range(3)]
    single = task_frames(one, one.method(label), (0, 1), "", 0)
    first, per_frame, builds, load = merge_passes(passes)
    assert first == [passes[0]] and first[0]["stats"]["repeat_mismatches"] == 0
    assert all(p["digests"] == single["digests"] for p in passes)
    assert passes[1]["mask"] is None and passes[2]["rgb"] is None     # pass 0 keeps the images
    for k in ("mask", "depth", "normal", "rgb"):
        assert passes[0][k].shape[0] == 2
        assert passes[0][k].tobytes() == single[k].tobytes(), k       # bit for bit
    assert passes[0]["mask"].any()
    assert len(per_frame) == 2
    for frame in per_frame:
        assert all(len(frame[k]) == 3 for k in ("resample_s", "trace_s", "total_s"))
    assert (builds is None) == (not label.startswith("marching"))
    if builds is not None:
        assert builds == [p["build_s"] for p in passes]


def _batch(frames, rep, base, digest="d", build=None):
    t = [{**{k: base + 10 * f for k in FRAME_STAGES}, "peak_mem_mb": float(rep + f)}
         for f in frames]
    return {"frames": list(frames), "repeat": rep, "timings": t, "build_s": build,
            "digests": [f"{digest}{f}" for f in frames], "stats": {}, "loadavg": 1.0 + rep}


def test_merge_passes_orders_samples_by_frame_then_pass():
    """Two batches of frames x three passes, handed over in any order."""
    batches = [_batch((2, 3), 1, 100.0, build=5.0), _batch((0, 1), 0, 0.0, build=4.0),
               _batch((2, 3), 0, 0.0, build=4.5), _batch((0, 1), 2, 200.0, "x", build=6.0),
               _batch((0, 1), 1, 100.0, build=5.0), _batch((2, 3), 2, 200.0, build=6.0)]
    first, per_frame, builds, load = merge_passes(batches)
    assert [b["frames"] for b in first] == [[0, 1], [2, 3]]
    assert [f["resample_s"] for f in per_frame] == [[0, 100, 200], [10, 110, 210],
                                                    [20, 120, 220], [30, 130, 230]]
    assert [f["peak_mem_mb"] for f in per_frame] == [2.0, 3.0, 4.0, 5.0]
    assert builds == [4.0, 5.0, 6.0] and load == 2.0
    assert first[0]["stats"]["repeat_mismatches"] == 2      # pass 2 of frames 0, 1 differs


def test_repeats_scene_key():
    assert scene_from_dict(dict(SCENE)).repeats == 3
    assert scene_from_dict({**SCENE, "repeats": 5}).repeats == 5
    for bad in (0, 2.5, "3", 51):
        with pytest.raises(InputError, match="repeats"):
            scene_from_dict({**SCENE, "repeats": bad})


@pytest.fixture(scope="module")
def run_twice(tmp_path_factory):
    root = tmp_path_factory.mktemp("repeats")
    scene = root / "rep.toml"
    scene.write_text('name = "rep"\nvolume = "torus"\nshape = [20, 20, 20]\nsize = [32, 32]\n'
                     'methods = ["trilinear/trilinear", "catmull-rom/tricubic"]\n'
                     'ref_factor = 2\nsweeps = false\n[camera]\nframes = 2\n')
    out = root / "out"
    assert main(["run", str(scene), "-q", "--no-report", "--repeats", "2", "-o",
                 str(out)]) == 0
    return json.loads((out / "results.json").read_text())


def test_repeats_option_sets_the_samples(run_twice):
    for rec in run_twice["records"]:
        assert rec["timings"]["repeats"] == 2
        assert len(rec["timings"]["spread"]["total_s"]["samples"]) == 2 * 2
        assert rec["details"]["repeat_mismatches"] == 0
    load = run_twice["run"]["load"]
    assert len(load["loadavg_start"]) == 3 and load["cpus"] >= 1 and load["cpu_s"] > 0
    assert load["cpu_affinity"] and load["cpu_per_wall"] > 0


def test_stability_of_a_run_against_itself_and_a_slower_copy(run_twice):
    same = compare_runs(run_twice, run_twice)
    assert same["summary"]["within_both"] == same["summary"]["methods"] == 2
    assert same["summary"]["fronts_same"] == same["summary"]["fronts"] > 0
    assert same["summary"]["tiers_same"] == same["summary"]["fronts"]
    assert same["summary"]["fronts_without_reversal"] == same["summary"]["fronts"]
    # every time times a power of two (exact in floating point) above every max / min: no
    # median lies within the other run's range, and every ordering of the times is kept
    ratios = [t["spread"]["total_s"]["max"] / t["spread"]["total_s"]["min"]
              for t in (r["timings"] for r in run_twice["records"])]
    scale = 2.0 ** math.ceil(math.log2(2 * max(ratios)))
    slow = copy.deepcopy(run_twice)
    for rec in slow["records"]:
        t = rec["timings"]
        for k, sp in t["spread"].items():
            sp.update(median=scale * sp["median"], min=scale * sp["min"],
                      max=scale * sp["max"], samples=[scale * x for x in sp["samples"]])
            t[k] = sp["median"]
    cmp = compare_runs(run_twice, slow)
    assert cmp["summary"]["within_either"] == 0
    assert all(np.isclose(r["ratio"], scale) for r in cmp["methods"])
    assert cmp["summary"]["fronts_same"] == cmp["summary"]["fronts"]
    assert cmp["summary"]["tiers_same"] == cmp["summary"]["fronts"]
    assert cmp["orderings"]["reversed"] == 0 and cmp["orderings"]["medians_reversed"] == 0
    assert cmp["orderings"]["claimed_a"] == cmp["orderings"]["claimed_b"]


def test_score_repeats_json(capsys):
    assert main(["score", "sphere", "--size", "32", "--repeats", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    t = doc["timings"]
    assert t["repeats"] == 2 and len(t["spread"]["render_s"]["samples"]) == 2
    assert t["spread"]["trace_s"]["median"] == t["trace_s"]
    assert doc["details"]["repeat_mismatches"] == 0


def test_orderings_on_hand_made_ranges():
    from isobench.bench.perf.stability import orderings

    def doc(times):
        return {"records": [{"scene": "s", "label": k, "timings": {
            "total_s": m, "spread": {"total_s": {"min": lo, "max": hi}}}}
            for k, (m, lo, hi) in times.items()]}
    a = doc({"x": (1, 0.9, 1.1), "y": (2, 1.9, 2.1), "z": (3, 1.0, 5.0)})
    b = doc({"x": (3, 2.9, 3.1), "y": (2, 1.9, 2.1), "z": (1, 0.5, 1.5)})
    o = orderings(a, b)
    # x<y claimed by a, x>y by b: reversed; x,z overlap in a; z<y in b only; y,z overlap in a
    assert o["pairs"] == 3 and o["claimed_a"] == 1 and o["claimed_b"] == 3
    assert o["reversed"] == 1 and o["reversed_pairs"] == [["s", "x", "y"]]
    assert o["claimed_both"] == 0 and o["medians_reversed"] == 3


def test_reversed_front_verdicts_on_hand_made_tiers():
    from isobench.bench.perf.stability import reversed_verdicts
    a = {"x": "on", "y": "off", "z": "within", "w": "on"}
    b = {"x": "off", "y": "on", "z": "off", "v": "off"}
    assert reversed_verdicts(a, b) == ["x", "y"]       # z moved from undecided; w, v unshared
