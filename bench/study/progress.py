"""Progress on stderr: the stage in words, a bar weighted by each task's expected cost, an ETA,
and no silence of more than a few seconds (issue 16, item 7; issue 14, item 4).

*Expected cost* of a task, in seconds (:class:`CostModel`), the first that applies:

1. this run's completed tasks of the same *group* (kind, scene at its image size, method, first
   pass or a later one): their mean seconds per frame times the task's frames;
2. a later pass whose group has none done yet: this run's first pass of that method times the
   median ratio later pass / first pass over the methods that have both, before any the
   task's prior ratio ``1 / first_pass`` (a ray-cast method's first pass also loads the
   kernels and takes T's samples of the resampling error: :data:`FIRST_PASS` times a later
   one, measured; the mesh is built anew in every pass: 1);
3. the last run on this machine: the seconds per frame of the group remembered in
   :func:`costs_path` (``task_costs.json`` in the user's cache), times this run's median ratio
   measured / remembered over the groups done so far (the machine's load today);
4. the prior model :func:`prior_seconds` (volume, T and image sizes, a per-resampler rate),
   times this run's median ratio measured / prior over the tasks of the same kind done so far
   (fewer than :data:`MIN_PRIOR_TASKS` done: the prior itself, since the first render of a
   process also loads its kernels and one task alone misleads; a ratio over other kinds
   misleads too, since the first passes cost several times the later ones).

The ETA is the sum of the remaining tasks' expected costs less the time already spent since the
last task finished (never below zero). A task's measured cost is the time between its end and
the previous task's end in this process: exact for the in-process executor, the throughput of
the pool for the parallel ones (which then learn and predict that throughput).

*Output* (:class:`Progress`): on a terminal one line redrawn every second; elsewhere (a pipe, a
log file) one line per finished task and, while a task or a stage runs longer than
:data:`HEARTBEAT_S`, a line saying what still runs and for how long. Stage lines
(:meth:`Progress.say`, :meth:`Progress.step`) name what runs between the tasks: the reference,
the pictures, the report.
"""

from __future__ import annotations

import contextlib
import json
import os
import statistics
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

#: Seconds between the lines that say a long task or stage still runs (not on a terminal).
HEARTBEAT_S = 5.0
#: Seconds between the redraws of the terminal's line.
REDRAW_S = 1.0
COSTS_FILE = "task_costs.json"

#: The prior model's rates (step 4), from the task costs of runs on the project's 2-core
#: machine under its usual load (a starting point only: the run replaces them by what it
#: measures). Per frame of a ray-cast method: FRAME_S_FIXED + the resampler's seconds per
#: voxel of T (sparse T touches part of it) + TRACE_S_PER_PIXEL per pixel; the first pass
#: costs FIRST_PASS times a later one (it also warms up, loading the kernels, and takes T's
#: samples of the resampling error, whose field side is scored: in the default run of
#: marschner-lobb, skull and cthead the median ratio later / first pass over the methods was
#: 0.48, from 0.11 to 1.2). A scoring task (the metrics, the resampling error's fields, the
#: pictures) took a median 1.46 s for 6 frames of 256 x 256 there (two side by side, under a
#: load of 3).
#: The render rates were re-measured (x 1/4) on the default run after the caster's and the
#: study's speed-ups (the sum of the render tasks' costs was 0.21-0.26 of the earlier prior's),
#: and again (issue 14, session 6) after Hardy's S-side bound, the plain mesh row and the timed
#: renders without tracemalloc: measured / prior was then a median 0.21-0.25 for Hardy's
#: tasks, 0.73-0.88 for the others', 0.29 for the mesh's later passes, 0.36 for the references
#: and 0.62 for the scorings; the rates below are those scaled by it.
RESAMPLE_S_PER_VOXEL = {"trilinear": 10e-9, "catmull-rom": 12e-9, "hardy": 0.09e-6}
RESAMPLE_S_DEFAULT = 25e-9
TRACE_S_PER_PIXEL = 0.32e-6
FRAME_S_FIXED = 0.02
FIRST_PASS = 2.0
#: The mesh competitor's build (scikit-image's marching cubes, Embree) per voxel of the meshed
#: grid; the reference's (with its Newton polish and cap) per voxel of its fine grid. The mesh's
#: first pass also builds it once more, untimed, under tracemalloc (the peak memory, which
#: slows Embree's build 20 times): MESH_FIRST_PASS times a later pass (measured 5.6).
MESH_S_PER_VOXEL = 0.36e-6
MESH_FIRST_PASS = 5.0
REFERENCE_S_PER_VOXEL = 0.36e-6
FINISH_S_PER_PIXEL = 2.2e-6
FINISH_S_FIXED = 0.1
TASK_S_FIXED = 0.1
#: Tasks of a kind done before the prior is scaled by what they took (the first render of a
#: process also loads its kernels: one task alone misleads).
MIN_PRIOR_TASKS = 3


@dataclass(frozen=True)
class TaskInfo:
    """One task of a run as the progress sees it: ``kind`` (reference, frames, finish), the
    ``scene`` (its name at its image size), the ``method`` label ("" for a reference), whether
    it is a ``later_pass``, its ``frames`` (the unit its cost is remembered per: 1 for a
    reference, whose cost is its mesh), the ``prior`` seconds, the ``label`` in words and
    the prior ratio of the ``first_pass``'s cost to a later pass's."""

    kind: str
    scene: str
    method: str
    later_pass: bool
    frames: int
    prior: float
    label: str
    first_pass: float = 1.0

    @property
    def group(self) -> str:
        return f"{self.kind}|{self.scene}|{self.method}|{'later' if self.later_pass else 'first'}"


def prior_seconds(kind: str, s_voxels: int, pixels: int, frames: int, *, resample: str = "",
                  factor: float = 2.0, ref_factor: int = 4, mesh: bool = False,
                  later_pass: bool = False) -> float:
    """The prior model of a task's cost (module docstring, step 4): a reference builds a mesh
    of ``s_voxels * ref_factor**3`` voxels and traces ``frames`` images; a frames task
    resamples ``s_voxels * factor**3`` T voxels per frame (or builds a mesh of that many voxels
    once, ``mesh``) and traces its pixels, ``later_pass`` or the first; a finish task scores
    and draws its frames."""
    if kind == "reference":
        return TASK_S_FIXED + REFERENCE_S_PER_VOXEL * s_voxels * ref_factor ** 3 + \
            TRACE_S_PER_PIXEL * pixels * frames
    if kind == "finish":
        return FINISH_S_FIXED + FINISH_S_PER_PIXEL * pixels * frames
    t_voxels = s_voxels * float(factor) ** 3
    first = 1.0 if later_pass else FIRST_PASS
    if mesh:
        return TASK_S_FIXED + (1.0 if later_pass else MESH_FIRST_PASS) * (
            MESH_S_PER_VOXEL * t_voxels + TRACE_S_PER_PIXEL * pixels * frames)
    rate = RESAMPLE_S_PER_VOXEL.get(resample, RESAMPLE_S_DEFAULT)
    return TASK_S_FIXED + first * frames * (FRAME_S_FIXED + rate * t_voxels +
                                            TRACE_S_PER_PIXEL * pixels)


def costs_path() -> Path:
    """``task_costs.json`` in the user's cache (``$XDG_CACHE_HOME/isobench`` or
    ``~/.cache/isobench``): seconds per frame of each task group of the last run."""
    from isobench.methods.defaults import user_cache_dir
    return user_cache_dir() / COSTS_FILE


def read_costs(path) -> dict[str, float]:
    """The remembered costs (group -> seconds per frame); {} where the file is absent or bad."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict):
        return {}
    return {k: float(v) for k, v in data.items()
            if isinstance(k, str) and isinstance(v, (int, float)) and v >= 0}


def write_costs(path, measured: dict[str, float]) -> None:
    """Merge this run's costs (group -> seconds per frame) into the file, atomically; a file
    that cannot be written is left alone (the costs are only a hint)."""
    from isobench.bench.imageio import atomic_path
    path = Path(path)
    data = read_costs(path)
    data.update(measured)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(data, indent=0, sort_keys=True))
    except OSError:
        pass


def _median_ratio(pairs) -> float | None:
    ratios = [a / b for a, b in pairs if b > 0 and a >= 0]
    return statistics.median(ratios) if ratios else None


class CostModel:
    """Expected seconds of each task (module docstring) from what is done and what was
    remembered."""

    def __init__(self, tasks: list[TaskInfo], remembered: dict[str, float] | None = None):
        self.tasks = tasks
        self.remembered = remembered or {}
        self.measured: dict[int, float] = {}

    def done(self, index: int, seconds: float) -> None:
        self.measured[index] = max(0.0, float(seconds))

    def per_frame(self) -> dict[str, float]:
        """This run's mean seconds per frame by group."""
        acc: dict[str, list[float]] = {}
        for i, s in self.measured.items():
            t = self.tasks[i]
            acc.setdefault(t.group, []).append(s / max(1, t.frames))
        return {g: sum(v) / len(v) for g, v in acc.items()}

    def expected(self) -> list[float]:
        """The expected seconds of every task (the measured ones: what they took)."""
        per = self.per_frame()
        later = _median_ratio((per[g], per[g.replace("|later", "|first")])
                              for g in per if g.endswith("|later")
                              and g.replace("|later", "|first") in per)
        hist = _median_ratio((per[g], self.remembered[g]) for g in per if g in self.remembered)
        prior = {}
        for k in ("reference", "frames", "finish"):
            pairs = [(s, self.tasks[i].prior) for i, s in self.measured.items()
                     if self.tasks[i].kind == k]
            prior[k] = _median_ratio(pairs) if len(pairs) >= MIN_PRIOR_TASKS else None
        out = []
        for i, t in enumerate(self.tasks):
            if i in self.measured:
                out.append(self.measured[i])
            elif t.group in per:
                out.append(per[t.group] * t.frames)
            elif t.later_pass and t.group.replace("|later", "|first") in per:
                out.append(per[t.group.replace("|later", "|first")] * t.frames *
                           (later if later is not None else 1.0 / t.first_pass))
            elif t.group in self.remembered:
                out.append(self.remembered[t.group] * t.frames * (hist or 1.0))
            else:
                out.append(t.prior * (prior.get(t.kind) or 1.0))
        return out


def _clock(seconds: float) -> str:
    s = int(round(max(0.0, seconds)))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """The run's progress on ``file`` (stderr): see the module docstring. ``tasks`` in the
    order they are submitted; ``enabled=False`` prints nothing at all (``--quiet``);
    ``remember`` (a path or None) reads and, at :meth:`end_tasks`, writes the costs. Stage
    lines may come before the tasks and after :meth:`end_tasks`; :meth:`close` at the end."""

    def __init__(self, tasks: list[TaskInfo], enabled: bool = True, file=None,
                 remember=None, prefix: str = "isobench run"):
        self.file = sys.stderr if file is None else file
        self.enabled = enabled
        self.prefix = prefix
        self.tasks = tasks
        self.remember = Path(remember) if remember is not None else None
        self.model = CostModel(tasks, read_costs(self.remember) if self.remember else {})
        self.tty = bool(getattr(self.file, "isatty", lambda: False)())
        self.t0 = self.t_last = time.perf_counter()
        self.done_n = 0
        self.tasks_over = not tasks
        self.current: str | None = None      # the stage that runs now, in words
        self.started = self.t0               # when the stage or task that runs now began
        self.last_line = self.t0             # when the last line was printed
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._bar_open = False
        self._thread = None
        if enabled:
            self._thread = threading.Thread(target=self._beat, daemon=True)
            self._thread.start()

    # -- what the runner calls --------------------------------------------------------
    def say(self, text: str, stage: bool = False) -> None:
        """One line (``PREFIX: text``); ``stage``: it names what runs now, and the heartbeat
        repeats it while that runs (until the next stage or task)."""
        with self._lock:
            if stage:
                self.current = text
                self.started = time.perf_counter()
            if not self.enabled:
                return
            self._clear()
            self._line(text)
            self._draw()

    @contextlib.contextmanager
    def step(self, text: str):
        """A stage line before a block of work; the heartbeat names it while it runs."""
        self.say(text, stage=True)
        try:
            yield
        finally:
            with self._lock:
                self.current = None

    def callback(self, offset: int):
        """``on_done(i, result)`` for an executor stage whose tasks start at ``offset``."""
        return lambda i, _result=None: self.done(offset + i)

    def done(self, index: int) -> None:
        now = time.perf_counter()
        with self._lock:
            self.model.done(index, now - self.t_last)
            self.t_last = self.started = now
            self.current = None
            self.done_n += 1
            if self.enabled and not self.tty:
                self._line(self._status(now))
            self._draw()

    def eta(self, now: float | None = None) -> tuple[float, float]:
        """``(fraction of the expected cost done, seconds left)``."""
        now = time.perf_counter() if now is None else now
        exp = self.model.expected()
        total = sum(exp) or 1.0
        done = sum(exp[i] for i in self.model.measured)
        left = total - done - (now - self.t_last) if self.done_n < len(self.tasks) else 0.0
        return done / total, max(0.0, left)

    def end_tasks(self) -> None:
        """The tasks are over (or aborted): end the bar's line, remember the costs."""
        with self._lock:
            if self.tasks_over:
                return
            self.tasks_over = True
            if self._bar_open:
                self._clear()
                self._line(self._status(time.perf_counter()))
        if self.remember is not None and self.model.measured:
            write_costs(self.remember, self.model.per_frame())

    def close(self) -> None:
        """:meth:`end_tasks` and stop the heartbeat."""
        self.end_tasks()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2 * REDRAW_S)
        with self._lock:
            self._clear()

    # -- drawing ------------------------------------------------------------------------
    def _line(self, text: str) -> None:
        print(f"{self.prefix}: {text}", file=self.file, flush=True)
        self.last_line = time.perf_counter()

    def _running(self) -> str:
        if self.current is not None:
            return self.current
        if self.tasks_over:
            return ""
        pending = [i for i in range(len(self.tasks)) if i not in self.model.measured]
        if not pending:
            return ""
        return f"{self.tasks[pending[0]].label} (~{_clock(self.model.expected()[pending[0]])})"

    def _status(self, now: float) -> str:
        frac, left = self.eta(now)
        n = len(self.tasks)
        text = (f"{self.done_n}/{n} tasks ({100 * frac:.0f} % of the expected work), "
                f"{_clock(now - self.t0)} elapsed, ETA {_clock(left)}")
        nxt = self._running() if self.done_n < n else ""
        return text + (f"; {nxt}" if nxt else "")

    def _draw(self) -> None:
        if not (self.enabled and self.tty) or self.tasks_over or self._stop.is_set():
            return
        now = time.perf_counter()
        frac, _ = self.eta(now)
        width = 20
        bar = "#" * int(round(width * frac))
        line = f"{self.prefix} [{bar:<{width}}] {self._status(now)}"
        print("\r\x1b[K" + line[:_columns() - 1], end="", file=self.file, flush=True)
        self._bar_open = True

    def _clear(self) -> None:
        if self._bar_open:
            print("\r\x1b[K", end="", file=self.file, flush=True)
            self._bar_open = False

    def _beat(self) -> None:
        while not self._stop.wait(REDRAW_S):
            with self._lock:
                now = time.perf_counter()
                if self.tty and not self.tasks_over:
                    self._draw()
                    continue
                what = self._running()
                if not what:
                    continue
                eta = "" if self.tasks_over else f", ETA {_clock(self.eta(now)[1])}"
                text = f"... {what} ({_clock(now - self.started)} so far{eta})"
                if self.tty:                   # one line, redrawn in place
                    line = f"{self.prefix}: {text}"
                    print("\r\x1b[K" + line[:_columns() - 1], end="", file=self.file,
                          flush=True)
                    self._bar_open = True
                elif now - self.last_line >= HEARTBEAT_S:
                    self._clear()
                    self._line(text)


def _columns() -> int:
    try:
        return os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError):
        return 120
