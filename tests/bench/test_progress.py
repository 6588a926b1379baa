"""The progress of a run (bench.study.progress): expected costs from known inputs, the lines it
prints, and the stage lines of a real ``isobench run`` read from its stderr as it runs (issue 16,
item 7; issue 14, item 4)."""

import io
import json
import os
import subprocess
import sys
import threading
import time

import pytest

from isobench.bench.study import progress as P
from isobench.bench.study.progress import CostModel, Progress, TaskInfo, read_costs, write_costs


def _task(kind="frames", method="a/b", later=False, frames=2, prior=1.0, scene="s@8x8"):
    return TaskInfo(kind, scene, method, later, frames, prior, f"{kind} {method}")


def test_expected_cost_by_group_then_later_ratio_then_history_then_prior():
    """Known answers, step by step (the module docstring's order)."""
    tasks = [_task(method="a", frames=2, prior=1.0),            # 0: measured 4 s
             _task(method="a", frames=4, prior=1.0),            # 1: same group: 2 s/frame * 4
             _task(method="a", later=True, frames=2, prior=1.0),  # 2: measured 1 s
             _task(method="b", frames=2, prior=1.0),            # 3: measured 8 s
             _task(method="b", later=True, frames=2, prior=1.0),  # 4: b first * a's ratio
             _task(method="c", frames=3, prior=1.0),            # 5: remembered 0.5 s/frame
             _task(kind="finish", method="d", frames=1, prior=3.0),  # 6: prior * frames ratio
             ]
    remembered = {tasks[5].group: 0.5, tasks[0].group: 1.0}   # a: 1 s/frame last time
    m = CostModel(tasks, remembered)
    for i, s in ((0, 4.0), (2, 1.0), (3, 8.0)):
        m.done(i, s)
    e = m.expected()
    assert e[0] == 4.0 and e[2] == 1.0 and e[3] == 8.0
    assert e[1] == pytest.approx(2.0 * 4)
    # later/first of a: (1/2) / (4/2) = 0.25; b first is 4 s/frame
    assert e[4] == pytest.approx(4.0 * 2 * 0.25)
    # this run / remembered over groups in both: a's 2 s/frame vs 1: x2
    assert e[5] == pytest.approx(0.5 * 3 * 2.0)
    # no finish task done: its prior as it is (other kinds' ratios do not carry over)
    assert e[6] == pytest.approx(3.0)


def test_a_later_pass_before_any_is_measured_is_the_first_over_its_prior_ratio():
    first = _task(method="a", frames=1)
    later = TaskInfo("frames", first.scene, "a", True, 1, 1.0, "x", first_pass=4.0)
    m = CostModel([first, later])
    m.done(0, 8.0)
    assert m.expected()[1] == pytest.approx(2.0)


def test_prior_is_per_kind_once_enough_tasks_of_that_kind_are_done():
    """The prior of a kind is scaled by the median ratio measured / prior of that kind's
    tasks once MIN_PRIOR_TASKS (3) of them are done; before, it is the prior itself (a first
    render also loads its kernels: one task alone misleads)."""
    from isobench.bench.study.progress import MIN_PRIOR_TASKS
    assert MIN_PRIOR_TASKS == 3
    refs = [_task(kind="reference", method="", frames=1, prior=p, scene=f"r{i}@8x8")
            for i, p in enumerate((10.0, 20.0, 40.0, 8.0))]
    tasks = refs + [_task(prior=1.0), _task(prior=2.0, method="z")]
    m = CostModel(tasks)
    m.done(0, 5.0)            # the references: half, a quarter and half their prior
    m.done(1, 5.0)
    e = m.expected()
    assert e[2] == pytest.approx(40.0)      # two done: not yet scaled
    m.done(2, 20.0)
    m.done(4, 3.0)            # one render three times its prior
    e = m.expected()
    assert e[3] == pytest.approx(4.0)       # median of 0.5, 0.25, 0.5
    assert e[5] == pytest.approx(2.0)       # one render done: the prior itself


def test_costs_file_round_trip_and_bad_file(tmp_path):
    path = tmp_path / "c" / "task_costs.json"
    assert read_costs(path) == {}
    write_costs(path, {"x": 1.5})
    write_costs(path, {"y": 2.0})
    assert read_costs(path) == {"x": 1.5, "y": 2.0}
    path.write_text("{not json")
    assert read_costs(path) == {}
    path.write_text(json.dumps({"x": "a", "y": -1, "z": 3}))
    assert read_costs(path) == {"z": 3.0}


def test_lines_off_a_terminal_and_the_heartbeat(monkeypatch, tmp_path):
    """One line per finished task (with the ETA), the stage lines, and a line while a stage
    runs long (HEARTBEAT_S made short here); the costs are remembered at the end."""
    monkeypatch.setattr(P, "HEARTBEAT_S", 0.2)
    monkeypatch.setattr(P, "REDRAW_S", 0.05)
    out = io.StringIO()
    tasks = [_task(method="a", frames=1), _task(method="a", frames=1)]
    prog = Progress(tasks, file=out, remember=tmp_path / "costs.json", prefix="t")
    prog.say("planning")
    prog.done(0)
    prog.done(1)
    prog.end_tasks()
    with prog.step("writing the report"):
        time.sleep(1.0)
    prog.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "t: planning"
    assert lines[1].startswith("t: 1/2 tasks") and "ETA" in lines[1]
    assert lines[2].startswith("t: 2/2 tasks") and "ETA 0:00" in lines[2]
    assert "t: writing the report" in lines
    assert any(x.startswith("t: ... writing the report (") for x in lines)
    assert list(read_costs(tmp_path / "costs.json")) == [tasks[0].group]


def test_quiet_prints_nothing():
    out = io.StringIO()
    prog = Progress([_task()], enabled=False, file=out)
    prog.say("x")
    prog.done(0)
    prog.close()
    assert out.getvalue() == ""


# -- the real command line ----------------------------------------------------------------

def _env(tmp_path):
    return dict(os.environ, ISOBENCH_CACHE=str(tmp_path / "user-cache"))


def timed_stderr(argv, env, timeout=600):
    """Run ``isobench ARGV``; returns (return code, [(seconds since start, stderr line)]),
    read by a thread as the lines come."""
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-m", "isobench.bench.cli", *argv], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []

    def read():
        for line in p.stderr:
            lines.append((time.perf_counter() - t0, line.rstrip("\n")))

    reader = threading.Thread(target=read)
    reader.start()
    p.stdout.read()
    rc = p.wait(timeout=timeout)
    reader.join()
    return rc, lines


RUN = ["run", "sphere", "--methods", "trilinear/trilinear", "catmull-rom/tricubic",
       "--size", "48", "--frames", "2", "--repeats", "2"]


def test_run_says_every_stage_and_a_cached_rerun_says_so(tmp_path):
    out = tmp_path / "out"
    rc, lines = timed_stderr(RUN + ["-o", str(out)], _env(tmp_path))
    text = [t for _, t in lines]
    assert rc == 0, text
    want = ["0 of 2 records cached; 7 tasks to run (1 references, 4 renders in 2 passes, "
            "2 scorings)",
            "1/7 tasks", "7/7 tasks", "rendering catmull-rom/tricubic on sphere (pass 2/2)",
            "scoring trilinear/trilinear on sphere and drawing its pictures",
            "writing 2 records into the cache and copying the pictures of 2 methods",
            "redrawing the difference maps of sphere",
            "writing results.json and results.csv",
            "appending the run to the history",
            "writing the report: the charts and tables of sphere (scene 1/1",
            "writing the report: the trade chart across scenes and the page index.html"]
    for w in want:
        assert any(w in t for t in text), (w, text)
    assert all(t.startswith("isobench") for t in text), text
    assert [t for t in text if "tasks (" in t][-1].split(", ETA ")[1] == "0:00"
    assert read_costs(tmp_path / "user-cache" / "task_costs.json")   # remembered

    rc, lines = timed_stderr(RUN + ["-o", str(out)], _env(tmp_path))
    text = [t for _, t in lines]
    assert rc == 0, text
    assert any("all 2 records cached" in t for t in text), text
    assert any("writing the report: the charts and tables of sphere" in t for t in text)
    assert not any("tasks (" in t for t in text), text          # no task ran


def test_quiet_run_prints_no_progress(tmp_path):
    rc, lines = timed_stderr(RUN + ["-q", "-o", str(tmp_path / "q")], _env(tmp_path))
    assert rc == 0 and not [t for _, t in lines if t.startswith("isobench run:")], lines
