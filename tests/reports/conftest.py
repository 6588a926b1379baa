"""A tiny run shared by the report tests: one baseline (``isobench check --update``) and one
``isobench run`` of the same scene, through one cache (so the run costs only the report)."""

import json
import shutil
from pathlib import Path

import pytest

from isobench.bench.cli.main import main

TINY = """
name = "tiny-torus"
description = "a small torus for the report tests"
volume = "torus"
shape = [24, 24, 24]
size = [48, 48]
methods = ["trilinear/trilinear", "catmull-rom/trilinear", "catmull-rom/tricubic",
           "marching-cubes/embree@factor=1"]
ref_factor = 2
sweeps = false
[camera]
rotate = [20, 30, 0]
frames = 3
step = 1.5
"""


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("reports")
    scene = root / "tiny.toml"
    scene.write_text(TINY)
    cache = root / "cache"
    baseline = root / "baseline.json"
    assert main(["check", "--baseline", str(baseline), "--update", "--scenes", str(scene),
                 "--cache-dir", str(cache), "-q"]) == 0
    out = root / "out"
    assert main(["run", str(scene), "--cache-dir", str(cache), "-q", "-o", str(out)]) == 0
    return {"root": root, "scene": scene, "cache": cache, "baseline": baseline, "out": out,
            "results": json.loads((out / "results.json").read_text())}


PERF_QUICK = Path(__file__).parent / "data" / "perf-quick.json"


@pytest.fixture(scope="session")
def perf_report(tiny, tmp_path_factory):
    """The tiny run again (from the cache) into a folder that already holds ``perf.json``, a
    copy of a real ``python -m isobench.bench.perf --quick`` output: the report has its performance
    section, as a user gets it by running the benchmark into the folder before the run."""
    out = tmp_path_factory.mktemp("perf") / "out"
    out.mkdir()
    shutil.copyfile(PERF_QUICK, out / "perf.json")
    assert main(["run", str(tiny["scene"]), "--cache-dir", str(tiny["cache"]), "-q",
                 "-o", str(out)]) == 0
    return {"out": out, "perf": json.loads(PERF_QUICK.read_text())}
