"""A lock on an output folder, so two runs into one folder cannot lose each other's results.

``fcntl.flock`` (exclusive, non-blocking) on ``DIR/.isobench.lock``, with the holder's process id
written into it. The kernel drops the lock when its holder exits, however it exits (also SIGKILL),
so a stale lock file never blocks a later run. A second run into a locked folder raises
:class:`methods.errors.InputError` (one line, exit 2) naming the folder and the process that holds
it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from isobench.methods.errors import InputError

LOCK_NAME = ".isobench.lock"


@contextlib.contextmanager
def folder_lock(folder):
    """Hold the lock on ``folder`` (which must exist) for the block (module docstring)."""
    path = Path(folder) / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            raise InputError(f"-o {folder}: in use by another isobench run (process {holder} "
                             f"holds {path}); wait for it or choose another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield path
        finally:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
