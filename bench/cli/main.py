"""The ``isobench`` command line.

Each command lives in a module of its own that exposes ``COMMANDS``: a list of ``(name, help,
add_arguments(parser), run(args) -> int)``. Bad input anywhere is an
:class:`methods.errors.InputError` (or an argparse error): one line on stderr, exit code 2, no
traceback, no partial output. An output that cannot be written (a read-only or missing folder, a
full disk, a file size limit: :class:`reports.files.OutputError`, or any ``OSError`` naming a path)
is one line naming the path and the reason, also exit code 2; commands check that their output can
be written before they start the work. Exit codes (README, "Exit codes"): 0 success (``check``:
pass), 1 an internal error (a bug; ``check``: warn), 2 bad input or an unwritable output (``check``:
fail), 130 interrupted. Set ``ISOBENCH_DEBUG=1`` to see tracebacks.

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

COMMAND_MODULES = [f"isobench.bench.cli.{name}" for name in ("render", "score", "run", "stress",
                                                                "history")]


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


#: A number or a comma-separated list of numbers that starts with a minus sign: ``-30,0,0``,
#: ``-1e3``, ``-.5``. argparse takes such a token for an option, not for a value.
_NEGATIVE_NUMBERS = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
                               r"(,\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$")


def join_negative_values(argv: list[str]) -> list[str]:
    """``--opt -30,0,0`` as ``--opt=-30,0,0``: a long option (without ``=``) followed by a
    token that reads as negative numbers takes it as its value, as users type it."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            return out + list(argv[i:])
        if tok.startswith("--") and "=" not in tok and i + 1 < len(argv) and \
                _NEGATIVE_NUMBERS.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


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


#: The commands that render, and so compile the numba kernels on a machine's first run.
RENDERING_COMMANDS = ("render", "score", "animate", "run", "check", "stress")


def first_run_notice(command: str, file=None) -> bool:
    """Say so (one line on stderr) when a rendering command will compile the kernels first:
    the caster's kernel cache holds none yet. Returns whether it said so."""
    from isobench.methods.defaults import kernel_cache_dir
    if command not in RENDERING_COMMANDS or any(kernel_cache_dir().glob("isobench_cast_*.py")):
        return False
    print("isobench: compiling the numba kernels (the first run on this machine: about 20-40 s "
          "on 2 cores; later runs load them from the cache)",
          file=sys.stderr if file is None else file)
    return True


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    return f"isobench: warning: {message}\n"


def main(argv=None) -> int:
    argv = join_negative_values(list(sys.argv[1:] if argv is None else argv))
    args = None
    saved_format = warnings.formatwarning
    warnings.formatwarning = _one_line_warning
    try:
        args = build_parser().parse_args(argv)
        first_run_notice(args.command)
        return int(args._run(args) or 0)
    except InputError as exc:
        msg = flag_message(str(exc), getattr(args, "_flags", ()))
        print(f"isobench: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("isobench: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        if exc.filename is None or os.environ.get("ISOBENCH_DEBUG"):
            return _internal(exc)
        print(f"isobench: error: {_os_error_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("isobench: error: out of memory; use a smaller --size or --factor",
              file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the CLI never shows a traceback by default
        return _internal(exc)
    finally:
        warnings.formatwarning = saved_format


def _os_error_line(exc: OSError) -> str:
    """``output PATH: cannot write (reason)`` for an OutputError; ``PATH: reason`` else."""
    from isobench.reports.files import OutputError
    if isinstance(exc, OutputError):
        return str(exc)
    return f"{exc.filename}: {exc.strerror or type(exc).__name__}"


def _internal(exc: BaseException) -> int:
    if os.environ.get("ISOBENCH_DEBUG"):
        raise exc
    print(f"isobench: internal error: {type(exc).__name__}: {exc} "
          f"(set ISOBENCH_DEBUG=1 for a traceback)", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
