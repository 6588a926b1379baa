"""Start-up time of the command line: ``python -m isobench.bench.perf.startup``.

Each command is run as a fresh ``isobench`` process (the console script of the active
environment, else ``python -m isobench.bench.cli``), ``--repeat`` times after one warm-up run
(warm OS file cache and ``__pycache__``); the table gives the wall-clock seconds, min-max and
median, against the targets of issue 12 (``isobench --help`` < 0.5 s, ``isobench methods``
< 1 s). It also lists the heavy libraries each command imports before parsing its arguments
(``python -X importtime``), which should be none. Writes JSON (``-o``, default
``isobench-bench/startup.json``: outside the installed package).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time

from isobench.bench.perf.timing import environment, print_table, write_json

#: (the command's arguments, target seconds or None)
COMMANDS = ((("--help",), 0.5), (("methods",), 1.0), (("render", "--help"), 0.5),
            (("run", "--help"), 0.5), (("phantoms",), None))
HEAVY = ("numba", "matplotlib", "colour", "scipy", "OpenImageIO", "embreex", "skimage", "vtk")


def isobench_command() -> list[str]:
    """The ``isobench`` console script beside this Python, or ``python -m`` the CLI."""
    script = shutil.which("isobench", path=os.path.dirname(sys.executable))
    return [script] if script else [sys.executable, "-m", "isobench.bench.cli"]


def time_command(args, repeat: int) -> list[float]:
    """Wall-clock seconds of ``repeat`` fresh runs of ``isobench ARGS`` (one warm-up first)."""
    cmd = isobench_command() + list(args)
    times = []
    for n in range(repeat + 1):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        if n:
            times.append(time.perf_counter() - t0)
    return times


def heavy_imports(args) -> list[str]:
    """The top-level packages of :data:`HEAVY` that ``isobench ARGS`` imports (importtime)."""
    code = ("import sys; from isobench.bench.cli.main import main; "
            f"sys.argv = ['isobench', *{list(args)!r}]; main(sys.argv[1:])")
    p = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True,
                       text=True)
    seen = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in p.stderr.splitlines()
            if line.startswith("import time:")}
    return [m for m in HEAVY if m in seen]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default="isobench-bench/startup.json")
    p.add_argument("--repeat", type=int, default=7, help="runs per command (default 7)")
    args = p.parse_args(argv)
    rows = []
    for cmd, target in COMMANDS:
        t = time_command(cmd, max(1, args.repeat))
        rows.append({"command": "isobench " + " ".join(cmd), "min_s": min(t),
                     "median_s": statistics.median(t), "max_s": max(t),
                     "target_s": target if target is not None else "",
                     "meets": "" if target is None else ("yes" if min(t) < target else "NO"),
                     "heavy_imports": " ".join(heavy_imports(cmd)) or "none", "runs": t})
    print(f"isobench start-up, {args.repeat} runs each after a warm-up "
          f"({' '.join(isobench_command())})")
    print_table(rows, [("command", "command", ""), ("min_s", "min s", ".3f"),
                       ("median_s", "median s", ".3f"), ("max_s", "max s", ".3f"),
                       ("target_s", "target s", ".1f"), ("meets", "min<target", ""),
                       ("heavy_imports", "heavy imports", "")])
    out = {"benchmark": "startup", "repeat": args.repeat, "command": isobench_command(),
           "environment": environment(), "rows": rows}
    print(f"\nwrote {write_json(args.output, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
