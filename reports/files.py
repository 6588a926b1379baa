"""The one atomic file writer of the project, and the check that an output can be written.

Every output file is written to a temporary name in its target folder and renamed into place
(POSIX ``rename`` is atomic within a file system), so a failure (an exception, a full disk, a
signal) never leaves a half-written file under the final name (DESIGN.md, "Errors"). Files get
the mode any file the user creates gets: ``0o666 & ~umask`` (``mkstemp`` alone makes 0600).

An operating-system error on an output (a read-only or unwritable folder, a full disk, a file
size limit) is an :class:`OutputError`: an ``OSError`` naming the path and the reason, which the
command line reports as one line with exit code 2 (README, "Exit codes").

This module lives in ``reports/`` because ``reports`` may import only its own modules;
:mod:`bench.imageio` and the rest of the project use it from here.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from pathlib import Path


class OutputError(OSError):
    """An output cannot be written: ``filename`` is the path, ``strerror`` the reason."""

    def __init__(self, path, reason: str, err: int | None = None, what: str = "output"):
        super().__init__(err if err is not None else errno.EIO, reason, str(path))
        self.what = what

    def __str__(self) -> str:
        return f"{self.what} {self.filename}: cannot write ({self.strerror})"


def umask() -> int:
    """The process's umask (read without changing it for longer than two calls)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file: ``0o666 & ~umask``."""
    return 0o666 & ~umask()


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


@contextlib.contextmanager
def output_errors(path, tmp=None):
    """Turn an ``OSError`` raised inside into an :class:`OutputError` naming ``path`` (also
    where it names ``tmp``, the temporary file that stands for ``path``)."""
    try:
        yield
    except OSError as exc:
        name = exc.filename
        if isinstance(exc, OutputError) and (tmp is None or name != str(tmp)):
            raise
        reason = _reason(exc)
        if tmp is not None:
            reason = reason.replace(str(tmp), str(path))
        if name is None or (tmp is not None and name == str(tmp)):
            name = path
        raise OutputError(name, reason, exc.errno) from exc


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same suffix); on success give it the user's
    file mode and rename it to ``path``; on any failure remove it. An ``OSError`` (also one
    raised by the caller while writing the temporary file) becomes an :class:`OutputError`."""
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(path, f"folder {path.parent} does not exist", errno.ENOENT)
    with output_errors(path):
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.",
                                   suffix="".join(path.suffixes) or ".tmp", dir=path.parent)
        os.close(fd)
    try:
        with output_errors(path, tmp):
            yield Path(tmp)
            os.chmod(tmp, file_mode())
            os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write(path, data: bytes | str) -> Path:
    """Write ``data`` (text is UTF-8) to ``path`` atomically (:func:`atomic_path`)."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(raw)
    return Path(path)


@contextlib.contextmanager
def atomic_dir(out):
    """Yield a temporary folder beside ``out`` (which must be new or empty); on success it is
    renamed to ``out`` with the user's folder mode, on failure removed, so no half-written
    folder is left."""
    out = Path(out)
    with output_errors(out):
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        with output_errors(out):         # also an OSError while the caller writes into it
            yield tmp
            os.chmod(tmp, 0o777 & ~umask())   # mkdtemp's folder is private (0700)
            if out.exists():
                out.rmdir()
            os.rename(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def check_writable(folder, what: str = "output") -> Path:
    """Check, before any work, that files can be created in ``folder`` (created if missing,
    its parent must exist): a temporary file is made and removed. Raises
    :class:`OutputError` naming ``what`` and the folder, with the reason."""
    folder = Path(folder)
    try:
        if not folder.exists():
            if not folder.parent.is_dir():
                raise OutputError(folder, f"folder {folder.parent} does not exist",
                                  errno.ENOENT, what)
            folder.mkdir()
        fd, tmp = tempfile.mkstemp(prefix=".isobench-probe-", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(folder, f"cannot create files in it: {_reason(exc)}", exc.errno,
                          what) from exc
    return folder
