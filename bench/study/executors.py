"""Executors: how the matrix runner's independent tasks are run.

The runner (:mod:`bench.study.matrix`) expresses its work as *stages* of independent tasks: a task
is a module-level function and a tuple of picklable arguments, its result is picklable too. One
interface runs a stage:

``executor.map(fn, args_list, on_done=None) -> list``
    Run ``fn(*args)`` for every tuple in ``args_list`` (in any order, possibly in parallel) and
    return the results in the order of ``args_list``. ``on_done(index, result)`` is called in
    the caller's process as each task finishes (the runner's progress bar). An exception in a
    task propagates to the caller.

Implementations: :class:`InProcessExecutor` (the default: one after the other in this
process, so timings are not disturbed by other tasks; the untimed stages side by side on one
process per CPU, forked from this one, or where processes cannot be forked one thread per CPU:
threads share the GIL, which much of the scoring's Python and numpy holds, and FLIP spreads
each evaluation over every CPU with OpenMP, so on this 2-core machine two FLIP evaluations on
two threads took as long as one after the other; the default run's scoring took 25.1 s on
threads, 22.8 s on two processes of one OpenMP thread each), :class:`ProcessExecutor`
(``concurrent.futures.ProcessPoolExecutor``; numba kernels load from the on-disk cache in every
worker) and :class:`bench.study.dask_executor.DaskExecutor` (Dask distributed: an existing
scheduler, or a ``LocalCluster`` started for the run; ``dask[distributed]`` is the optional
``dask`` extra and is imported only when this executor is made).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Sequence

from isobench.methods.errors import InputError

#: Seconds to wait for a Dask scheduler to answer, and for its first worker.
SCHEDULER_TIMEOUT = 10.0


class TaskError(RuntimeError):
    """A task of the run failed (its message names the task); no results were written."""


class Executor:
    """The executor interface (module docstring)."""

    name = "executor"

    def map(self, fn: Callable, args_list: Sequence[tuple],
            on_done: Callable[[int, object], None] | None = None) -> list:
        raise NotImplementedError

    def map_untimed(self, fn: Callable, args_list: Sequence[tuple],
                    on_done: Callable[[int, object], None] | None = None) -> list:
        """:meth:`map` for a stage without method timings (module docstring)."""
        return self.map(fn, args_list, on_done)

    def describe(self) -> str:
        return self.name

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class InProcessExecutor(Executor):
    """Run every task in this process, in order; the untimed stages (:meth:`map_untimed`) on
    ``untimed_threads`` workers (default: one per CPU), forked processes where the system
    forks, else threads."""

    name = "in-process"

    def __init__(self, untimed_threads: int | None = None):
        self.untimed_threads = untimed_threads

    def map(self, fn, args_list, on_done=None):
        out = []
        for i, args in enumerate(args_list):
            r = fn(*args)
            out.append(r)
            if on_done is not None:
                on_done(i, r)
        return out

    def map_untimed(self, fn, args_list, on_done=None):
        """The tasks on a pool of forked processes (:func:`_init_untimed_worker`), or of
        threads where the system cannot fork; an exception in one cancels those not started
        and propagates (after the running ones end). A forked worker starts at once with what
        this process has loaded and made."""
        workers = min(getattr(self, "untimed_threads", None) or available_cpus(),
                      len(args_list))
        if workers <= 1:
            return self.map(fn, args_list, on_done)
        if "fork" in mp.get_all_start_methods():
            sys.stdout.flush()          # a child would write this process's buffer again
            sys.stderr.flush()
            pool = cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("fork"),
                                          initializer=_init_untimed_worker,
                                          initargs=(max(1, available_cpus() // workers),))
        else:
            pool = cf.ThreadPoolExecutor(workers, thread_name_prefix="isobench-task")
        try:
            return _run_on(pool, fn, args_list, on_done)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _run_on(pool, fn, args_list, on_done=None) -> list:
    """Every task ``fn(*args)`` on a ``concurrent.futures`` pool: the results in the tasks'
    order, ``on_done(i, result)`` as each ends; an exception cancels the tasks not started
    and propagates."""
    futures = {pool.submit(fn, *args): i for i, args in enumerate(args_list)}
    out = [None] * len(futures)
    try:
        for fut in cf.as_completed(futures):
            i = futures[fut]
            out[i] = fut.result()
            if on_done is not None:
                on_done(i, out[i])
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return out


class ProcessExecutor(Executor):
    """Run tasks in a pool of ``workers`` processes (``concurrent.futures``).

    Each worker is told to use ``threads`` numba threads (default: the CPUs divided among the
    workers), so the pool does not oversubscribe the machine. Timings measured in a worker
    include the contention with the other workers.
    """

    name = "process-pool"

    def __init__(self, workers: int | None = None, threads: int | None = None):
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
            (os.cpu_count() or 1)
        self.workers = int(workers or cpus)
        if self.workers < 1:
            raise InputError(f"--jobs: expected a positive integer, got {workers!r}")
        self.threads = int(threads or max(1, cpus // self.workers))
        self._pool = None

    def _get_pool(self):
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.workers, initializer=_init_worker,
                                                initargs=(self.threads,))
        return self._pool

    def map(self, fn, args_list, on_done=None):
        return _run_on(self._get_pool(), fn, args_list, on_done)

    def describe(self) -> str:
        return f"{self.name} ({self.workers} workers x {self.threads} threads)"

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


def _init_untimed_worker(share: int) -> None:
    """A worker of the untimed stages (forked): its kernels on a row pool of every CPU (the
    workers' tasks are of unequal length, and a row pool's idle threads block, so a worker
    left alone at the end of a stage has the machine), OpenMP (FLIP's) on ``share`` threads
    where it loads in the worker (its idle threads spin: with a team per CPU in each of two
    workers, FLIP took 2.3 times as long) and on one where it was loaded before the fork
    (:func:`_single_threaded_openmp`)."""
    _limit_openmp(share)
    _single_threaded_openmp()
    from isobench.methods.parallel import set_threads
    set_threads(available_cpus())


#: the OpenMP runtimes' file names (GNU, LLVM, Intel)
OPENMP_RUNTIMES = ("libgomp", "libomp", "libiomp")


def _single_threaded_openmp() -> None:
    # In a forked child an OpenMP runtime the parent loaded may hold a thread pool whose
    # threads are not there: a parallel region of more than one thread then waits for them
    # forever (FLIP in a worker forked after FLIP ran here hung so). A team of one needs
    # none; a runtime loaded after the fork reads OMP_NUM_THREADS as usual.
    import ctypes
    try:
        with open("/proc/self/maps") as fh:             # the mapping's path: 6th field
            paths = {f[5].strip() for f in (line.split(None, 5) for line in fh) if len(f) == 6}
    except OSError:
        return
    for path in sorted(paths):
        if any(os.path.basename(path).startswith(n) for n in OPENMP_RUNTIMES):
            try:
                ctypes.CDLL(path).omp_set_num_threads(1)
            except (OSError, AttributeError):
                pass


def _limit_openmp(threads: int) -> None:
    # OMP_NUM_THREADS is read when the OpenMP runtime loads: before FLIP's first use
    try:
        given = int(os.environ.get("OMP_NUM_THREADS", ""))
    except ValueError:
        given = threads
    os.environ["OMP_NUM_THREADS"] = str(max(1, min(given, threads)))


def _init_worker(threads: int) -> None:
    # the kernels run on methods.parallel's row pool (numba's own threads are not used);
    # the pool's workers are forked too
    _limit_openmp(threads)
    _single_threaded_openmp()
    from isobench.methods.parallel import set_threads
    set_threads(threads)
    try:
        import numba
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    except (ImportError, ValueError):
        pass


def available_cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)


#: The executors by name (:func:`get_executor`).
EXECUTORS = ("in-process", "process", "dask")


def get_executor(name: str = "in-process", jobs: int | None = None, *,
                 scheduler: str | None = None, local: int | None = None,
                 timeout: float = SCHEDULER_TIMEOUT) -> Executor:
    """An executor by name (:data:`EXECUTORS`): ``jobs`` workers for the process pool;
    ``scheduler`` or ``local`` (and the connect ``timeout``) for Dask
    (:class:`bench.study.dask_executor.DaskExecutor`)."""
    if name not in EXECUTORS:
        raise InputError(f"--executor: expected one of {', '.join(EXECUTORS)}, "
                         f"got {name!r}")
    if name == "process":
        return ProcessExecutor(jobs)
    if name == "dask":
        from isobench.bench.study.dask_executor import DaskExecutor
        return DaskExecutor(scheduler=scheduler, local=local, timeout=timeout)
    return InProcessExecutor()
