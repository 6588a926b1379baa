"""The ``isobench`` command line.

Each command lives in a module of its own that exposes ``COMMANDS``: a list of
``(name, help, add_arguments(parser), run(args) -> int)``. Bad input anywhere is an
:class:`methods.errors.InputError` (or an argparse error): one line on stderr, exit code 2, no
traceback, no partial output. Set ``ISOBENCH_DEBUG=1`` to see tracebacks.

The numerics name what is wrong by its parameter (``iso: ...``, ``r2: ...``); only here is that
name mapped to the command's flag (:func:`flag_message`). Warnings (a refused plugin, a method
that falls back to dense T) print as one line each.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import warnings

from isobench.methods.errors import InputError

COMMAND_MODULES = [f"isobench.bench.cli.{name}" for name in ("render", "score", "run", "stress")]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="isobench", description="Benchmark and validate isosurface "
                     "interpolation schemes (LaMar, Hamann & Joy 1999).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        for cmd, help_, add_arguments, run in module.COMMANDS:
            p = sub.add_parser(cmd, help=help_, description=help_)
            add_arguments(p)
            flags = {o for a in p._actions for o in a.option_strings if o.startswith("--")}
            p.set_defaults(_run=run, _flags=frozenset(flags))
    return parser


def flag_message(message: str, flags) -> str:
    """``message`` with a leading parameter name (``"iso: ..."``, ``"factor, size: ..."``)
    written as the command's flags (``"--iso: ..."``) where the command has them."""
    m = re.match(r"([a-z][a-z0-9_]*(?:, [a-z][a-z0-9_]*)*)(?=: )", message)
    if not m:
        return message
    names = m.group(1).split(", ")
    as_flags = [f"--{n.replace('_', '-')}" for n in names]
    if not all(f in flags for f in as_flags):
        return message
    return ", ".join(as_flags) + message[m.end():]


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    return f"isobench: warning: {message}\n"


def main(argv=None) -> int:
    args = None
    saved_format = warnings.formatwarning
    warnings.formatwarning = _one_line_warning
    try:
        args = build_parser().parse_args(argv)
        return int(args._run(args) or 0)
    except InputError as exc:
        msg = flag_message(str(exc), getattr(args, "_flags", ()))
        print(f"isobench: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("isobench: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("isobench: error: out of memory; use a smaller --size or --factor",
              file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a traceback by default
        if os.environ.get("ISOBENCH_DEBUG"):
            raise
        print(f"isobench: internal error: {type(exc).__name__}: {exc} "
              f"(set ISOBENCH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
    finally:
        warnings.formatwarning = saved_format


if __name__ == "__main__":
    sys.exit(main())
