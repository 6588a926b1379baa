"""Are two runs' timings and fronts the same within their spread?

``python -m isobench.bench.perf.stability R1 R2 [-o OUT.json]`` compares two ``results.json``
(two ``isobench run``s of the same matrix, :mod:`reports.schema`; R1, R2 may be the files or
their folders). For every (scene, method) in both: each run's median time per frame
(``timings.total_s``) and its min-max (``timings.spread.total_s``), whether each median lies
within the *other* run's min-max, the ratio of the medians and the 1-minute load average each
was measured under (``timings.loadavg``). For every scene and metric: the front with its spread
(:func:`reports.figures.pareto_front`) in each run, whether it is the same set of methods,
whether every method is in the same tier (on the front, within its spread, off it beyond the
spread: :func:`reports.figures.front_status`) and which methods one run puts on the front and
the other off it beyond the spread (a *reversed* verdict). For every pair of methods: whether
the runs claim opposite speed orderings beyond the spread (:func:`orderings`). It prints a
table, the fronts that differ and both runs' load (``run.load``), and writes the comparison as
JSON (default ``isobench-bench/stability.json``). It asserts nothing: timings are data.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from isobench.bench.perf.timing import print_table, write_json
from isobench.reports.figures import OFF_FRONT, ON_FRONT, front_status
from isobench.reports.schema import records_by_scene, validate


def load_results(path) -> dict:
    """A validated results document from a ``results.json`` or the folder holding one."""
    from isobench.methods.errors import InputError
    from isobench.reports.schema import SchemaError
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        return validate(json.loads(p.read_text()))
    except FileNotFoundError:
        raise InputError(f"{path}: no results.json there") from None
    except (json.JSONDecodeError, UnicodeDecodeError, SchemaError) as exc:
        raise InputError(f"{path}: not a valid results.json ({exc})") from None


def _time(rec) -> tuple[float, float, float]:
    sp = rec["timings"]["spread"]["total_s"]
    return rec["timings"]["total_s"], sp["min"], sp["max"]


def fronts(results: dict) -> dict[str, dict[str, list[str]]]:
    """Scene -> metric -> the labels on that metric's front with its spread, sorted."""
    return {scene: {k: sorted(label for label, t in tiers.items() if t == ON_FRONT)
                    for k, tiers in metrics.items()}
            for scene, metrics in front_tiers(results).items()}


def front_tiers(results: dict) -> dict[str, dict[str, dict[str, str]]]:
    """Scene -> metric -> label -> its tier (:func:`reports.figures.front_status`: on the
    front, within its spread, off it beyond the spread); methods without a value are left out."""
    out = {}
    for sc in results["scenes"]:
        recs = records_by_scene(results)[sc["name"]]
        out[sc["name"]] = {}
        for k in sc["metrics"]:
            pts = [(*_time(r), r["metrics"][k], r["label"]) for r in recs]
            status = front_status(pts)
            out[sc["name"]][k] = {p[4]: status[id(p[4])] for p in pts if id(p[4]) in status}
    return out


def reversed_verdicts(ta: dict[str, str], tb: dict[str, str]) -> list[str]:
    """The labels that one run puts on the front and the other off it beyond the spread."""
    return sorted(label for label in ta.keys() & tb.keys()
                  if {ta[label], tb[label]} == {ON_FRONT, OFF_FRONT})


def _claim(x, y) -> int:
    """+1 if time range x is faster than y beyond the spread (x's max below y's min), -1 if
    slower beyond it, 0 if the ranges overlap."""
    return 1 if x[2] < y[1] else -1 if y[2] < x[1] else 0


def orderings(a: dict, b: dict) -> dict:
    """Over every pair of methods of a scene that both runs have: how many speed orderings
    each run claims (ranges that do not overlap), how many both claim alike, how many the two
    claim the opposite way (``reversed``: what the spread must prevent), and how many pairs
    the bare medians order the opposite way."""
    ta = {(r["scene"], r["label"]): _time(r) for r in a["records"]}
    tb = {(r["scene"], r["label"]): _time(r) for r in b["records"]}
    keys = [k for k in ta if k in tb]
    out = {"pairs": 0, "claimed_a": 0, "claimed_b": 0, "claimed_both": 0, "reversed": 0,
           "medians_reversed": 0, "reversed_pairs": []}
    for i, p in enumerate(keys):
        for q in keys[i + 1:]:
            if p[0] != q[0]:
                continue
            ca, cb = _claim(ta[p], ta[q]), _claim(tb[p], tb[q])
            out["pairs"] += 1
            out["claimed_a"] += ca != 0
            out["claimed_b"] += cb != 0
            out["claimed_both"] += ca != 0 and ca == cb
            if ca * cb < 0:
                out["reversed"] += 1
                out["reversed_pairs"].append([p[0], p[1], q[1]])
            out["medians_reversed"] += (ta[p][0] - ta[q][0]) * (tb[p][0] - tb[q][0]) < 0
    return out


def compare_runs(a: dict, b: dict) -> dict:
    """The comparison of two results documents (module docstring): ``{"methods": [rows],
    "fronts": [rows], "summary": {...}, "orderings": {...} (:func:`orderings`), "load":
    {"a", "b"}}``."""
    recs_b = {(r["scene"], r["label"]): r for r in b["records"]}
    rows = []
    for ra in a["records"]:
        rb = recs_b.get((ra["scene"], ra["label"]))
        if rb is None:
            continue
        (ma, lo_a, hi_a), (mb, lo_b, hi_b) = _time(ra), _time(rb)
        rows.append({"scene": ra["scene"], "method": ra["label"],
                     "a_ms": 1e3 * ma, "a_min_ms": 1e3 * lo_a, "a_max_ms": 1e3 * hi_a,
                     "b_ms": 1e3 * mb, "b_min_ms": 1e3 * lo_b, "b_max_ms": 1e3 * hi_b,
                     "ratio": mb / ma if ma > 0 else None,
                     "a_load": ra["timings"]["loadavg"], "b_load": rb["timings"]["loadavg"],
                     "a_in_b": lo_b <= ma <= hi_b, "b_in_a": lo_a <= mb <= hi_a})
    tiers_a, tiers_b = front_tiers(a), front_tiers(b)
    front_rows = []
    for scene, metrics in tiers_a.items():
        for k, ta in metrics.items():
            tb = tiers_b.get(scene, {}).get(k)
            if tb is None:
                continue
            common = ta.keys() & tb.keys()
            on_a = sorted(x for x in common if ta[x] == ON_FRONT)
            on_b = sorted(x for x in common if tb[x] == ON_FRONT)
            front_rows.append({"scene": scene, "metric": k, "a": on_a, "b": on_b,
                               "same": on_a == on_b,
                               "only_a": sorted(set(on_a) - set(on_b)),
                               "only_b": sorted(set(on_b) - set(on_a)),
                               "tiers_same": all(ta[x] == tb[x] for x in common),
                               "reversed": reversed_verdicts(ta, tb)})
    summary = {"methods": len(rows),
               "within_both": sum(r["a_in_b"] and r["b_in_a"] for r in rows),
               "within_either": sum(r["a_in_b"] or r["b_in_a"] for r in rows),
               "fronts": len(front_rows),
               "fronts_same": sum(r["same"] for r in front_rows),
               "tiers_same": sum(r["tiers_same"] for r in front_rows),
               "fronts_without_reversal": sum(not r["reversed"] for r in front_rows)}
    return {"methods": rows, "fronts": front_rows, "summary": summary,
            "orderings": orderings(a, b),
            "load": {"a": a["run"]["load"], "b": b["run"]["load"]}}


METHOD_COLUMNS = [("scene", "scene", ""), ("method", "method", ""), ("a_ms", "R1 ms", ".1f"),
                  ("a_range", "R1 min-max", ""), ("b_ms", "R2 ms", ".1f"),
                  ("b_range", "R2 min-max", ""), ("ratio", "R2/R1", ".2f"),
                  ("a_in_b", "R1 in R2", ""), ("b_in_a", "R2 in R1", ""),
                  ("a_load", "R1 load", ".1f"), ("b_load", "R2 load", ".1f")]


def print_report(cmp: dict) -> None:
    """The comparison as text: the methods' table, the fronts that differ, the load."""
    rows = [{**r, "a_range": f"{r['a_min_ms']:.1f}-{r['a_max_ms']:.1f}",
             "b_range": f"{r['b_min_ms']:.1f}-{r['b_max_ms']:.1f}",
             "a_in_b": "yes" if r["a_in_b"] else "NO", "b_in_a": "yes" if r["b_in_a"] else "NO"}
            for r in cmp["methods"]]
    print_table(rows, METHOD_COLUMNS)
    s = cmp["summary"]
    print(f"\nmedian within the other run's min-max: {s['within_both']} of {s['methods']} "
          f"methods both ways, {s['within_either']} at least one way")
    print(f"fronts (per scene and metric) the same in both runs: {s['fronts_same']} of "
          f"{s['fronts']}; every method in the same tier (on / within the spread / off): "
          f"{s['tiers_same']}; no method on the front in one run and off it beyond the spread "
          f"in the other: {s['fronts_without_reversal']} of {s['fronts']}")
    o = cmp["orderings"]
    print(f"speed orderings beyond the spread, of {o['pairs']} pairs of methods: R1 claims "
          f"{o['claimed_a']}, R2 {o['claimed_b']}, both alike {o['claimed_both']}, reversed "
          f"{o['reversed']} {o['reversed_pairs'] or ''}(bare medians reversed: "
          f"{o['medians_reversed']})")
    for r in cmp["fronts"]:
        if not r["same"]:
            print(f"  {r['scene']} {r['metric']}: only R1 {r['only_a']}, only R2 {r['only_b']}"
                  + (f"; REVERSED {r['reversed']}" if r["reversed"] else ""))
    for name, load in (("R1", cmp["load"]["a"]), ("R2", cmp["load"]["b"])):
        print(f"{name} load: loadavg {_triple(load['loadavg_start'])} -> "
              f"{_triple(load['loadavg_end'])}, "
              f"{load['cpus']} CPUs, CPU/wall {load['cpu_per_wall']:.2f} over "
              f"{load['wall_s']:.0f} s")


def _triple(v) -> str:
    return "n/a" if v is None else "/".join(f"{x:.2f}" for x in v)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("r1", help="the first run's results.json (or its folder)")
    p.add_argument("r2", help="the second run's results.json (or its folder)")
    p.add_argument("-o", "--output", default="isobench-bench/stability.json")
    args = p.parse_args(argv)
    from isobench.methods.errors import InputError
    try:
        cmp = compare_runs(load_results(args.r1), load_results(args.r2))
    except InputError as exc:
        print(f"stability: error: {exc}", file=sys.stderr)
        return 2
    cmp["inputs"] = [str(args.r1), str(args.r2)]
    print_report(cmp)
    print(f"wrote {write_json(args.output, cmp)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
