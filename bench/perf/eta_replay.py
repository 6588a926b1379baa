"""Replay a run's log through the ETA's cost model: how far off was (or would be) the ETA?

``isobench run SCENES -o OUT 2>&1 | while read l; do echo "$(date +%s.%N) $l"; done > LOG``
keeps the progress lines with timestamps (off a terminal: one line per finished task). This
reads the task durations from LOG, rebuilds the run's task list from the same scenes
(:func:`bench.study.matrix.task_infos`, nothing cached) and, after 3, 10, 25 and 50 % of the
tasks, prints the ETA that :class:`bench.study.progress.CostModel` gives from the tasks done
so far, against the time the remaining tasks actually took: without remembered costs (a first
run on the machine) and with the costs of ``--remember`` (a ``task_costs.json``)::

    python -m isobench.bench.perf.eta_replay LOG marschner-lobb skull [--remember FILE]
"""

from __future__ import annotations

import argparse
import re

from isobench.bench.study.progress import CostModel, read_costs

DONE = re.compile(r"^(\d+\.\d+) isobench run: (\d+)/(\d+) tasks")
PLAN = re.compile(r"^(\d+\.\d+) isobench run: \d+ of \d+ records cached")


def task_times(log: str) -> tuple[float, list[float]]:
    """(start, [end time of task 1, 2, ...]) from a timestamped log."""
    start, ends = None, []
    for line in open(log):
        m = PLAN.match(line)
        if m and start is None:
            start = float(m.group(1))
        m = DONE.match(line)
        if m:
            ends.append(float(m.group(1)))
    return start, ends


def infos_for(scene_names: list[str]):
    from isobench.bench.study.matrix import _batches, task_infos
    from isobench.bench.study.scene_files import resolve
    scenes = resolve(scene_names)
    todo = [(sc, m, None, None) for sc in scenes for m in sc.methods]
    passes = max(sc.repeats for sc in scenes)
    frame_tasks = [(sc, m, b, rep) for rep in range(passes) for sc, m, _, _ in todo
                   if rep < sc.repeats for b in _batches(sc.frames, None)]
    return task_infos({sc.name: sc for sc in scenes}, frame_tasks, todo)


def replay(log: str, scene_names: list[str], remembered: dict | None = None,
           points=(0.03, 0.10, 0.25, 0.50)) -> list[dict]:
    start, ends = task_times(log)
    infos = infos_for(scene_names)
    if len(infos) != len(ends):
        raise SystemExit(f"{log}: {len(ends)} finished tasks, the scenes make {len(infos)}")
    rows = []
    for frac in points:
        k = max(1, round(frac * len(ends)))
        model = CostModel(infos, remembered)
        prev = start
        for i in range(k):
            model.done(i, ends[i] - prev)
            prev = ends[i]
        eta = sum(model.expected()[k:])
        actual = ends[-1] - ends[k - 1]
        rows.append({"done": f"{k}/{len(ends)}", "elapsed_s": ends[k - 1] - start,
                     "eta_s": eta, "actual_s": actual, "ratio": eta / actual})
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--remember", help="a task_costs.json of an earlier run")
    a = ap.parse_args(argv)
    remembered = read_costs(a.remember) if a.remember else {}
    print(f"{'tasks done':>10} {'elapsed s':>10} {'ETA s':>8} {'actual s':>9} {'ETA/actual':>10}")
    for r in replay(a.log, a.scenes, remembered):
        print(f"{r['done']:>10} {r['elapsed_s']:>10.0f} {r['eta_s']:>8.0f} "
              f"{r['actual_s']:>9.0f} {r['ratio']:>10.2f}")


if __name__ == "__main__":
    main()
