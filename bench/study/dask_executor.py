"""The Dask executor: the matrix runner's tasks on Dask distributed workers (the executor
interface: :mod:`bench.study.executors`), an existing scheduler or a ``LocalCluster`` started for
the run. ``dask[distributed]`` is the optional ``dask`` extra, imported only when a
:class:`DaskExecutor` is made.

*Dask: what travels.* A task's arguments are declarative and small: the scene (a dataclass
naming its volume: a phantom, rebuilt from its name on the worker, or an absolute file path),
the method, frame indices and file paths. A worker loads a scene's volume once per process
(:func:`bench.study.tasks.scene_volume` is memoised) and the reference is computed once per scene
(stage 1) into the cache folder, which later tasks read by path. So no volume array travels
with the tasks, but the output and cache folders (and the volume files) must be visible to
every worker under the same path: one machine, or a shared file system.
:meth:`DaskExecutor.check_workers` checks that (and that the workers run the same isobench
code) before a run on a remote scheduler.

*Dask: failures.* A task that raises is not retried (it would fail again): the run stops with
one :class:`TaskError` (an :class:`InputError` if the task's error was one) naming the task's
stage, scene, method and frames, and the remaining tasks are cancelled; the runner then writes
no results.json. A task whose *worker died* under it (killed, out of memory, a crash in native
code) is rescheduled on another worker by the scheduler: once for a ``--dask-local`` cluster
(the scheduler's ``allowed_failures = 1``), per the scheduler's
``distributed.scheduler.allowed-failures`` (Dask's default: 3) on a remote one; a task that
outlives that is a :class:`TaskError` as above.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Callable
from pathlib import Path

from isobench.bench.study.executors import (
    SCHEDULER_TIMEOUT,
    Executor,
    TaskError,
    available_cpus,
)
from isobench.methods.errors import InputError

DASK_HINT = "install the dask extra: pip install 'isobench[dask]'"
_ADDRESS = re.compile(r"^(?:tcp://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>\d{1,5})$")


def _import_distributed(option: str):
    try:
        import distributed
    except ImportError as exc:
        raise InputError(f"{option}: needs dask distributed, which is not installed "
                         f"({DASK_HINT}; {exc})") from None
    return distributed


def check_scheduler_address(text: str) -> str:
    """``tcp://HOST:PORT`` (or ``HOST:PORT``) as ``tcp://HOST:PORT``; else InputError."""
    m = _ADDRESS.match(text.strip()) if isinstance(text, str) else None
    if m is None or not 0 < int(m["port"]) < 65536:
        raise InputError(f"--scheduler {text}: expected a Dask scheduler address "
                         f"tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786")
    return f"tcp://{m['host']}:{int(m['port'])}"


def task_label(fn: Callable, args: tuple) -> str:
    """``stage (scene 'S', method 'M', frames a-b)`` for a runner task, from its arguments (a
    :class:`bench.study.scenes.Scene`, a :class:`bench.study.scenes.MethodSpec`, a tuple of frame
    indices; recognised by their attributes, so this module needs no runner import)."""
    parts = []
    for a in args:
        if hasattr(a, "volume") and hasattr(a, "methods"):
            parts.append(f"scene {a.name!r}")
        elif hasattr(a, "label") and hasattr(a, "resample"):
            parts.append(f"method {a.label!r}")
        elif isinstance(a, tuple) and a and all(isinstance(x, int) for x in a):
            parts.append(f"frame {a[0]}" if len(a) == 1 else f"frames {a[0]}-{a[-1]}")
    name = getattr(fn, "__name__", str(fn))
    return f"{name} ({', '.join(parts)})" if parts else name


class _Call:
    """A task and its arguments as one object that Dask does not look inside (it would
    otherwise traverse tuples and dataclasses for futures and rebuild them)."""

    __slots__ = ("fn", "args")

    def __init__(self, fn, args):
        self.fn, self.args = fn, tuple(args)

    def __reduce__(self):
        return (_Call, (self.fn, self.args))


def _run_call(call: _Call):
    """Run a task on a Dask worker."""
    return call.fn(*call.args)


def _probe(path: str, token: str) -> dict:
    """On a worker: does it see the client's probe file, and which code does it run?"""
    try:
        seen = Path(path).read_text() == token
    except OSError:
        seen = False
    try:
        from isobench.bench.study.cache import code_version
        version = code_version()
    except ImportError as exc:
        version = f"none: {exc}"
    return {"sees_folder": seen, "code_version": version}


class DaskExecutor(Executor):
    """Run tasks on Dask distributed workers (module docstring: what travels, failures).

    ``scheduler``: the address of a running scheduler (``tcp://HOST:PORT``), connected to
    within ``timeout`` seconds. ``local``: start a ``distributed.LocalCluster`` of that many
    worker processes, 1 thread each, no dashboard, each worker's kernel threads
    (:mod:`methods.parallel`) limited to its share of this machine's CPUs
    (``ISOBENCH_THREADS`` = CPUs // N); closed by :meth:`close`. Exactly one of the two.
    The workers of a remote cluster use ``ISOBENCH_THREADS`` as their environment sets it
    (default: all CPUs of their machine, right for one worker process per machine). Timings
    measured in a worker include the contention with the other workers.
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, local: int | None = None,
                 timeout: float = SCHEDULER_TIMEOUT):
        if (scheduler is None) == (local is None):
            raise InputError("dask executor: expected --scheduler tcp://HOST:PORT or "
                             "--dask-local N (one of them)")
        option = "--scheduler" if scheduler is not None else "--dask-local"
        if scheduler is not None:
            address = check_scheduler_address(scheduler)
        elif isinstance(local, bool) or not isinstance(local, int) or local < 1:
            raise InputError(f"--dask-local: expected a positive number of workers, "
                             f"got {local!r}")
        distributed = _import_distributed(option)
        self.cluster = None
        self.client = None
        if scheduler is not None:
            try:
                self.client = distributed.Client(address, timeout=timeout,
                                                 set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: no Dask scheduler answered "
                                 f"within {timeout:g} s ({type(exc).__name__})") from None
            self.where = address
        else:
            import logging

            import dask
            threads = max(1, available_cpus() // local)       # kernel threads per worker process
            # The nannies copy this config now, for the workers they start and restart:
            # - no dashboard, so no statistical profiler in the workers either (it samples
            #   every thread's stack every 10 ms: some 10 % of a small run's time here);
            # - no MALLOC_TRIM_THRESHOLD_ (Dask's default sets it to 64 KiB, which also fixes
            #   glibc's mmap threshold at 128 KiB, so every larger numpy temporary is mapped
            #   and faulted in afresh: 14x the page faults, ~30 % more wall time here).
            with dask.config.set({"distributed.worker.profile.enabled": False,
                                  "distributed.nanny.pre-spawn-environ."
                                  "MALLOC_TRIM_THRESHOLD_": None}):
                self.cluster = distributed.LocalCluster(
                    n_workers=local, threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR,
                    # the scheduler's plain HTTP server (health, metrics) on a free local
                    # port, not 8787, which another user of the machine may hold
                    scheduler_kwargs={"allowed_failures": 1,
                                      "dashboard_address": "127.0.0.1:0"},
                    env={"ISOBENCH_THREADS": str(threads)})
            try:
                self.client = distributed.Client(self.cluster, set_as_default=False)
            except BaseException:
                self.cluster.close()
                raise
            self.where = f"LocalCluster, {local} worker{'s' if local > 1 else ''} x 1 " \
                         f"thread, {threads} kernel thread{'s' if threads > 1 else ''} each"

    def check_workers(self, folders, timeout: float = SCHEDULER_TIMEOUT) -> None:
        """Wait (``timeout`` s) for at least one worker; check that every worker sees each of
        ``folders`` (the output and cache folders; a folder not made yet: its nearest
        existing parent) and runs this process's isobench code
        (:func:`bench.study.cache.code_version`). InputError otherwise."""
        from isobench.bench.study.cache import code_version
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            raise InputError(f"--scheduler {self.where}: no worker joined the scheduler "
                             f"within {timeout:g} s (start some: dask worker "
                             f"{self.where})") from None
        mine = code_version()
        for folder in folders:
            folder = Path(folder).resolve()
            while not folder.is_dir() and folder != folder.parent:
                folder = folder.parent
            token = uuid.uuid4().hex
            probe = folder / f".isobench-probe-{token}"
            try:
                probe.write_text(token)
            except OSError as exc:
                raise InputError(f"{folder}: cannot write here ({exc.strerror})") from None
            try:
                answers = self.client.run(_probe, str(probe), token)
            finally:
                probe.unlink(missing_ok=True)
            blind = sorted(w for w, a in answers.items() if not a["sees_folder"])
            if blind:
                raise InputError(f"--scheduler {self.where}: worker(s) {', '.join(blind)} do "
                                 f"not see {folder} (the output and cache folders must be on "
                                 f"a file system shared with the workers, under the same "
                                 f"path)")
            other = sorted(w for w, a in answers.items() if a["code_version"] != mine)
            if other:
                raise InputError(f"--scheduler {self.where}: worker(s) {', '.join(other)} "
                                 f"run different isobench code (code version "
                                 f"{answers[other[0]]['code_version']}, here {mine}); "
                                 f"install the same isobench on the workers")

    def map(self, fn, args_list, on_done=None):
        from distributed import CancelledError, as_completed
        from distributed.scheduler import KilledWorker
        token = uuid.uuid4().hex[:8]
        name = getattr(fn, "__name__", "task")
        futures = [self.client.submit(_run_call, _Call(fn, args), key=f"{name}-{i}-{token}")
                   for i, args in enumerate(args_list)]
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(futures)
        try:
            for fut in as_completed(futures, loop=self.client.loop):
                i = index[fut.key]
                try:
                    out[i] = fut.result()
                except KilledWorker as exc:
                    raise TaskError(
                        f"{task_label(fn, args_list[i])} failed: every worker that ran it "
                        f"died ({exc.allowed_failures + 1} tries, the last on "
                        f"{exc.last_worker.address}); see the worker logs") from None
                except CancelledError:
                    raise TaskError(f"{task_label(fn, args_list[i])} was cancelled (the "
                                    f"scheduler {self.where} lost it)") from None
                except InputError as exc:
                    raise InputError(f"{task_label(fn, args_list[i])}: {exc}") from None
                except Exception as exc:  # noqa: BLE001 - named once, then re-raised
                    raise TaskError(f"{task_label(fn, args_list[i])} failed: "
                                    f"{type(exc).__name__}: {exc}") from exc
                if on_done is not None:
                    on_done(i, out[i])
        except BaseException:
            self.client.cancel(futures)
            raise
        return out

    def describe(self) -> str:
        if self.cluster is not None or self.client is None:
            return f"{self.name} ({self.where})"
        nthreads = self.client.nthreads()
        return f"{self.name} ({self.where}, {len(nthreads)} workers, " \
               f"{sum(nthreads.values())} threads)"

    def close(self):
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
