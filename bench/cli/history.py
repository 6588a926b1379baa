"""``isobench history``: the trend of each metric across the recorded runs, and the history
options that ``run`` and ``check`` share (:mod:`bench.study.history`, :mod:`reports.trend`)."""

from __future__ import annotations

import sys
from pathlib import Path

from isobench.methods.errors import InputError

#: The quantities ``history`` shows when none is named.
DEFAULT_QUANTITIES = ("sobel_energy", "flicker", "depth_err_mean", "timings.total_s")


def add_history_arguments(p, default_help: str) -> None:
    p.add_argument("--history", metavar="FILE",
                   help=f"append this run to the SQLite results history FILE ({default_help})")
    p.add_argument("--no-history", action="store_true", help="do not record this run")


def history_path(args, cache_root) -> Path | None:
    """The history file ``args`` ask for: None with ``--no-history``."""
    from isobench.bench.study.history import default_path
    if getattr(args, "no_history", False):
        if args.history:
            raise InputError("--history, --no-history: give one or the other")
        return None
    return Path(args.history) if args.history else default_path(cache_root)


def record(results: dict, path: Path | None, kind: str) -> int | None:
    """Append ``results`` to the history at ``path`` (None: nothing); returns the run id."""
    if path is None:
        return None
    from isobench.bench.study.history import History
    path.parent.mkdir(parents=True, exist_ok=True)
    with History(path) as h:
        return h.append(results, kind)


def trend_rows(results: dict, path: Path, window: int, threshold: float) -> list[dict]:
    """Every metric and timing of ``results`` against the last ``window`` recorded values of
    the same scene, method and quantity (:func:`reports.trend.check_latest`): status ``worse`` /
    ``better`` (metrics) or ``slower`` / ``faster`` (timings, compared only with runs of the same
    machine, and reported, not gated: they depend on the machine's load), else ``steady``."""
    from isobench.bench.study.history import History, machine_name, record_points
    from isobench.reports.trend import check_latest
    rows = []
    machine = machine_name(results.get("environment", {}))
    with History(path, create=False) as h:
        for rec in results["records"]:
            for quantity, value, _, _ in record_points(rec):
                timing = quantity.startswith("timings.")
                pts = h.series(rec["scene"], rec["label"], quantity,
                               machine if timing else None)
                res = check_latest([p.value for p in pts], value, window, threshold)
                if res is None:
                    continue
                up = value > res.median                       # every quantity: lower is better
                moved = (("slower" if up else "faster") if timing else
                         ("worse" if up else "better"))
                rows.append({"scene": rec["scene"], "method": rec["label"],
                             "quantity": quantity, "value": value, "median": res.median,
                             "sigma": res.sigma, "runs": res.n, "z": res.z,
                             "status": moved if res.flagged else "steady"})
    return rows


def format_trend(rows: list[dict], all_rows: bool = False) -> str:
    shown = [r for r in rows if all_rows or r["status"] != "steady"]
    lines = [f"history: {len(rows)} values against their recorded spread, "
             f"{sum(r['status'] == 'worse' for r in rows)} worse, "
             f"{sum(r['status'] == 'better' for r in rows)} better beyond it; timings: "
             f"{sum(r['status'] == 'slower' for r in rows)} slower, "
             f"{sum(r['status'] == 'faster' for r in rows)} faster (not gated)"]
    for r in shown:
        lines.append(f"  {r['status']:6}  {r['scene']}  {r['method']}  {r['quantity']}: "
                     f"{r['value']:.6g} against median {r['median']:.6g} of {r['runs']} runs "
                     f"(sigma {r['sigma']:.3g}, z {r['z']:+.1f})")
    return "\n".join(lines)


def _args(p) -> None:
    p.add_argument("--history", metavar="FILE", required=True, help="the SQLite history")
    p.add_argument("--scene", help="only this scene")
    p.add_argument("--method", help="only this method label (e.g. catmull-rom/tricubic)")
    p.add_argument("--metric", action="append", metavar="KEY",
                   help="a metric key or timings.KEY (repeatable; default: "
                        f"{', '.join(DEFAULT_QUANTITIES)})")
    p.add_argument("--last", type=int, default=20, metavar="N", help="the last N runs (20)")
    p.add_argument("--chart", metavar="FILE.svg", help="also draw the trends into this file")


def run_history(args, file=None) -> int:
    from isobench.bench.study.history import History
    from isobench.reports.trend import detect_step
    file = sys.stdout if file is None else file
    quantities = args.metric or list(DEFAULT_QUANTITIES)
    series = {}
    with History(args.history, create=False) as h:
        runs = h.runs()[-args.last:]
        for q in quantities:
            for key in h.keys(args.scene, args.method, q):
                series[key] = [p for p in h.series(*key) if p.run_id in {r["id"] for r in runs}]
    if not series:
        raise InputError(f"--history {args.history}: no recorded values for "
                         f"{args.scene or 'any scene'}, {args.method or 'any method'}, "
                         f"{', '.join(quantities)}")
    labels = [(r["git_commit"] or "")[:10] or f"run {r['id']}" for r in runs]
    print(f"{len(runs)} runs in {args.history}: " + ", ".join(
        f"{lab} ({r['time'][:19]})" for lab, r in zip(labels, runs)), file=file)
    for (scene, method, q), pts in series.items():
        by_run = {p.run_id: p for p in pts}
        cells = []
        for r in runs:
            p = by_run.get(r["id"])
            cells.append("-" if p is None or p.value is None else
                         f"{p.value:.4g}" + (f" [{p.lo:.3g}-{p.hi:.3g}]" if p.lo is not None
                                              else ""))
        step = detect_step([p.value for p in pts])
        note = "" if step is None or not step.flagged else (
            f"  STEP at {pts[step.index].label}: {step.before:.4g} -> {step.after:.4g} "
            f"({step.score:.0f} sigma)")
        print(f"{scene}  {method}  {q}: " + "  ".join(cells) + note, file=file)
    if args.chart:
        from isobench.bench.study.history import plain
        from isobench.reports.history import history_figure
        history_figure({k: plain(v) for k, v in series.items()}, Path(args.chart))
        print(f"wrote {args.chart}", file=file)
    return 0


COMMANDS = [
    ("history", "the results history: each metric of each method across the recorded runs, "
                "with steps beyond the run-to-run spread", _args, run_history),
]
