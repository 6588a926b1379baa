"""``isobench run`` (the method matrix, its results and report) and ``isobench check`` (the
regression check against a committed baseline)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tempfile
import time
from pathlib import Path

from isobench.bench.cli.history import (
    add_history_arguments,
    format_trend,
    history_path,
    record,
    trend_rows,
)
from isobench.bench.cli.render import (
    INVERT_HELP,
    SPACING_HELP,
    add_image_arguments,
    add_path_arguments,
    add_view_arguments,
    finite_float,
    parse_spacing,
    positive_float,
)
from isobench.bench.cli.score import add_external_arguments
from isobench.bench.study.animation import check_frames
from isobench.methods import registry
from isobench.methods.errors import InputError


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _matrix_arguments(p) -> None:
    p.add_argument("--iso", type=finite_float, help="isovalue (overrides every scene's)")
    add_view_arguments(p)                      # --rotate, --factor
    add_image_arguments(p, scene=True)         # --zoom, --size
    add_path_arguments(p, None)                # --frames, --step, --axis
    p.set_defaults(rotate=None, factor=None)  # "not given" must not override a scene
    p.add_argument("--methods", nargs="+", metavar="METHOD",
                   help="'all', 'mesh' or RESAMPLE/TRACE[@factor=F,NAME=V] ... (default: the "
                        "scene's; giving methods turns the sweeps off unless --sweeps)")
    p.add_argument("--sweeps", action=argparse.BooleanOptionalAction, default=None,
                   help="add (or drop) the T-factor and Hardy R^2 sweeps (default: the "
                        "scene's; on in the default scenes)")
    p.add_argument("--solver", choices=list(registry.solver_names()),
                   help="cubic root solver (isobench methods)")
    p.add_argument("--precision", choices=["float32", "float64"], help="storage of T")
    p.add_argument("--ref-factor", type=_positive_int, help="reference mesh refinement")
    p.add_argument("--decimate", type=_positive_int, metavar="D",
                   help="volumes on the command line: the methods see every D-th sample, the "
                        "reference is built from the volume at full resolution (default 2 for "
                        "data, 1 = off; phantoms keep their analytic truth)")
    p.add_argument("--prefilter", metavar="gaussian:SIGMA",
                   help="volumes on the command line: antialiasing Gaussian before decimating")
    p.add_argument("--spacing", metavar="DZ,DY,DX",
                   help=f"volumes on the command line: {SPACING_HELP} (a scene file: its "
                        f"'spacing' key)")
    p.add_argument("--invert", action="store_true", default=None,
                   help=f"{INVERT_HELP} (every scene; a scene file: its 'invert' key)")
    p.add_argument("--cache-dir", help="cache folder (default: DIR/.cache)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor fill the cache")
    p.add_argument("--executor", choices=["in-process", "process", "dask"],
                   help="how tasks run (default in-process; 'process': a process pool; "
                        "'dask': implied by --scheduler / --dask-local)")
    p.add_argument("--jobs", type=_positive_int, help="workers of the process pool")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the tasks on the workers of this running Dask scheduler (the "
                        "dask extra; the output and cache folders must be on a file system "
                        "the workers share)")
    p.add_argument("--dask-local", type=_positive_int, metavar="N",
                   help="run the tasks on a local Dask cluster of N worker processes, 1 "
                        "thread each, started for this run (the dask extra)")
    p.add_argument("--scheduler-timeout", type=positive_float, default=10.0, metavar="S",
                   help="seconds to wait for the --scheduler to answer and for a worker "
                        "(default 10)")
    p.add_argument("--repeats", type=_positive_int,
                   help="renders of every frame (and builds of the mesh), for the timings' "
                        "median and min-max (default: the scene's; 3)")
    p.add_argument("--frame-batch", type=_positive_int,
                   help="frames per render task (default: all frames of a method)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def _run_args(p) -> None:
    p.add_argument("scenes", nargs="*", metavar="SCENE_OR_VOLUME",
                   help="a scene .toml, a built-in scene (marschner-lobb, skull, cthead, "
                        "headsq, ci), or a volume (phantom, known name or file; with --iso). "
                        "Default: marschner-lobb, skull and, where the data folder is, cthead")
    _matrix_arguments(p)
    p.add_argument("--no-report", action="store_true", help="skip index.html")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder: results.json, results.csv, index.html, images/")
    add_history_arguments(p, "default: history.sqlite in the cache folder")
    add_external_arguments(p, many=True)


def external_table(args) -> dict | None:
    """``--external`` / ``--external-name`` (paired in order) as a scene's ``[external]``
    table ``{NAME: COMMAND}``, added to every scene; None where none is given."""
    from isobench.bench.study.external import parse_external
    commands, names = args.external or [], args.external_name or []
    if len(names) > len(commands):
        raise InputError(f"--external-name: {len(names)} names for {len(commands)} "
                         f"--external programs")
    table = {}
    for i, cmd in enumerate(commands):
        prog = parse_external(cmd, names[i] if i < len(names) else None)
        if prog.name in table:
            raise InputError(f"--external-name: the name {prog.name!r} is used twice")
        table[prog.name] = cmd
    return table or None


def overrides(args) -> dict:
    """The scene keys the command line sets (None: the scene's own)."""
    from isobench.methods.view import parse_size, parse_triplet
    size = parse_size(args.size) if args.size else None
    if args.frames is not None:
        check_frames(args.frames)
    sweeps = args.sweeps
    if args.methods and sweeps is None:
        sweeps = False
    return {"iso": args.iso, "frames": args.frames, "step": args.step, "axis": args.axis,
            "size": list(size) if size else None, "zoom": args.zoom,
            "rotate": list(parse_triplet(args.rotate)) if args.rotate else None,
            "factor": args.factor, "methods": args.methods, "sweeps": sweeps,
            "solver": args.solver, "precision": args.precision, "ref_factor": args.ref_factor,
            "repeats": args.repeats, "invert": args.invert,
            "external": getattr(args, "external", None) and external_table(args)}


def _executor(args):
    from isobench.bench.study.executors import get_executor
    if args.jobs and args.executor != "process":
        raise InputError("--jobs: applies to --executor process")
    if args.scheduler is None and args.dask_local is None:
        if args.executor == "dask":
            raise InputError("--executor dask: needs --scheduler tcp://HOST:PORT or "
                             "--dask-local N")
        return get_executor(args.executor or "in-process", args.jobs)
    if args.scheduler is not None and args.dask_local is not None:
        raise InputError("--scheduler, --dask-local: give one or the other")
    if args.executor not in (None, "dask"):
        raise InputError(f"--executor {args.executor}: does not go with --scheduler or "
                         f"--dask-local (they run the tasks on Dask)")
    ex = get_executor("dask", scheduler=args.scheduler, local=args.dask_local,
                      timeout=args.scheduler_timeout)
    if args.scheduler is not None:
        try:                     # the workers must see the output and cache folders
            folders = [Path(args.output)] + ([Path(args.cache_dir)] if args.cache_dir else [])
            ex.check_workers(folders, args.scheduler_timeout)
        except BaseException:
            ex.close()
            raise
    return ex


def _print_summary(results: dict, file=None) -> None:
    file = sys.stdout if file is None else file
    from isobench.bench.study.matrix import SUMMARY_COLUMNS, summary_rows
    rows = summary_rows(results)
    cells = [[h for _, h, _ in SUMMARY_COLUMNS]]
    for r in rows:
        cells.append(["-" if r.get(k) is None else (format(r[k], f) if f else str(r[k]))
                      for k, _, f in SUMMARY_COLUMNS])
    widths = [max(len(c[i]) for c in cells) for i in range(len(SUMMARY_COLUMNS))]
    for c in cells:
        print("  ".join(v.ljust(w) for v, w in zip(c, widths)).rstrip(), file=file)


def _output_dir(text: str) -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise InputError(f"-o {text}: exists and is not a folder")
    if not out.parent.exists():
        raise InputError(f"-o {text}: folder {out.parent} does not exist")
    return out


def run_run(args) -> int:
    from isobench.bench.study.matrix import run_matrix
    from isobench.bench.study.scene_files import resolve
    t0 = time.perf_counter()
    out = _output_dir(args.output)
    spacing = parse_spacing(args)
    scenes = resolve(args.scenes, overrides(args),
                     {"decimate": getattr(args, "decimate", None),
                      "prefilter": getattr(args, "prefilter", None),
                      "spacing": None if spacing is None else list(spacing)})
    hist = history_path(args, None if args.no_cache else (args.cache_dir or out / ".cache"))
    with _executor(args) as ex:
        results = run_matrix(scenes, out, ex, cache_dir=args.cache_dir,
                             use_cache=not args.no_cache, progress=not args.quiet,
                             frame_batch=args.frame_batch, report=not args.no_report,
                             command=shlex.join(["isobench", *sys.argv[1:]]), history=hist)
    _print_summary(results)
    run = results["run"]
    if hist is not None:
        print(f"appended to the history {hist}")
    print(f"{len(results['records'])} records ({run['computed_records']} computed, "
          f"{run['cached_records']} from cache) in {time.perf_counter() - t0:.1f} s; wrote "
          f"{out / 'results.json'}, {out / 'results.csv'}"
          + ("" if args.no_report else f", {out / 'index.html'}"))
    return 0


# -- check ---------------------------------------------------------------------------------

def _check_args(p) -> None:
    p.add_argument("--baseline", required=True, help="the baseline JSON (reports/baselines/)")
    p.add_argument("--update", action="store_true",
                   help="run the fixed matrix and (re)write the baseline instead of checking")
    p.add_argument("--scenes", nargs="+", metavar="TOML",
                   help="with --update: the matrix to run (default: bench/scenes/ci.toml)")
    p.add_argument("--cache-dir", help="reuse / fill this cache (default: none, fresh run)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="keep the run's results and report here (default: a temporary folder)")
    p.add_argument("--all", action="store_true", help="list every comparison, not only moves")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    add_history_arguments(p, "default: history.sqlite in --cache-dir, else in the user's "
                             "cache; given explicitly, each metric is also checked against "
                             "its recorded spread there")
    p.add_argument("--window", type=_positive_int, default=10, metavar="N",
                   help="with --history: the last N recorded runs define the spread (10)")


def _load_baseline(path: Path) -> dict:
    from isobench.reports.check import validate_baseline
    from isobench.reports.schema import SchemaError
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"--baseline {path}: no such file (make it with --update)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--baseline {path}: not a JSON baseline ({exc})") from None
    try:
        return validate_baseline(data)
    except SchemaError as exc:
        raise InputError(f"--baseline {path}: {exc}") from None


def run_check(args) -> int:
    from isobench.bench.imageio import atomic_path
    from isobench.bench.study.matrix import run_matrix
    from isobench.bench.study.scene_files import builtin_scenes, load_scenes
    from isobench.bench.study.scenes import scene_from_dict, scene_to_dict
    from isobench.reports.check import compare, format_table, make_baseline, provenance
    from isobench.reports.files import check_writable
    path = Path(args.baseline)
    if args.update:
        if not path.parent.exists():
            raise InputError(f"--baseline {path}: folder {path.parent} does not exist")
        check_writable(path.parent, "--baseline")
        files = args.scenes or [builtin_scenes()["ci"]]
        scenes = [s for f in files for s in load_scenes(f)]
    else:
        if args.scenes:
            raise InputError("--scenes: applies to --update (a check runs the baseline's own "
                             "scenes)")
        baseline = _load_baseline(path)
        scenes = [scene_from_dict(d, None, None, f"{path} scenes[{i}]")
                  for i, d in enumerate(baseline["scenes"])]
    out = _output_dir(args.output) if args.output else None
    with tempfile.TemporaryDirectory(prefix="isobench-check-") as tmp:
        results = run_matrix(scenes, out or Path(tmp) / "run", cache_dir=args.cache_dir,
                             use_cache=args.cache_dir is not None, progress=not args.quiet,
                             report=out is not None,
                             command=shlex.join(["isobench", *sys.argv[1:]]))
    if args.update:
        base = make_baseline(results, [scene_to_dict(s) for s in scenes])
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(base, indent=1, allow_nan=False) + "\n")
        _print_summary(results)
        chk = compare(results, base)
        print(format_table(chk))
        print(f"wrote {path} ({len(base['records'])} records)")
        return 0
    chk = compare(results, baseline)
    print(provenance(baseline, results))
    print(format_table(chk, all_rows=args.all))
    code = chk.exit_code
    hist = history_path(args, args.cache_dir)
    if args.history and hist.exists():
        rows = trend_rows(results, hist, args.window, threshold=5.0)
        print(format_trend(rows, all_rows=args.all))
        if any(r["status"] == "worse" for r in rows):
            code = max(code, 2)
        elif any(r["status"] == "better" for r in rows):
            code = max(code, 1)
    record(results, hist, "check")
    return code


COMMANDS = [
    ("run", "run the method matrix on scenes (default: marschner-lobb, skull and, with the "
            "data, cthead): results.json, results.csv and an HTML report", _run_args,
     run_run),
    ("check", "regression check: run a baseline's matrix and compare every metric (exit 0 "
              "pass, 1 warn, 2 fail)", _check_args, run_check),
]
