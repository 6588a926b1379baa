"""The results history: every ``run`` and ``check`` appended to an embedded SQLite database.

One row per run (``runs``: when, which code — the code version of :mod:`bench.study.cache` and
the git commit of the source tree when there is one — on which machine, under which load, by
which command) and one row per (run, scene, method, quantity) (``points``: every number of a
record's ``metrics`` and ``timings``; a timing with a spread stores its median and min–max). The
trend of one quantity across commits is then one query (:meth:`History.series`), and
:mod:`reports.trend` decides whether it stepped beyond its run-to-run spread.

The file is SQLite (stdlib :mod:`sqlite3`) in WAL mode, so concurrent runs append safely (each
append is one ``BEGIN IMMEDIATE`` transaction; readers never block writers); ``busy_timeout``
waits for a writer instead of failing. The schema is versioned (``PRAGMA user_version``) and
migrated forward on open (:data:`MIGRATIONS`); a file written by a newer isobench, or one that is
not an isobench history (or not SQLite at all), is rejected with one line and never touched.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import socket
import sqlite3
import subprocess
from dataclasses import dataclass
from pathlib import Path

from isobench.methods.errors import InputError

HISTORY_FILE = "history.sqlite"
APPLICATION_ID = 0x69736F62          # "isob": marks the file as an isobench history
#: MIGRATIONS[v] takes a database from schema version v to v + 1.
MIGRATIONS = (
    """
    CREATE TABLE runs (
        id INTEGER PRIMARY KEY,
        kind TEXT NOT NULL,              -- 'run' or 'check'
        time TEXT NOT NULL,              -- UTC, ISO 8601
        code_version TEXT NOT NULL,
        git_commit TEXT,                 -- NULL outside a git checkout
        git_dirty INTEGER,
        machine TEXT NOT NULL,
        cpus INTEGER,
        load1 REAL,
        command TEXT
    );
    CREATE TABLE points (
        run_id INTEGER NOT NULL REFERENCES runs(id),
        scene TEXT NOT NULL,
        method TEXT NOT NULL,
        quantity TEXT NOT NULL,          -- a metric key, or 'timings.<key>'
        value REAL,
        lo REAL,
        hi REAL
    );
    CREATE INDEX points_by_series ON points (scene, method, quantity, run_id);
    """,
)
SCHEMA_VERSION = len(MIGRATIONS)


def default_path(cache_root) -> Path:
    """The default history file: in the cache folder of the run, else the user's cache."""
    if cache_root:
        return Path(cache_root) / HISTORY_FILE
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "isobench" / HISTORY_FILE


def git_commit(folder: Path) -> tuple[str | None, bool | None]:
    """(HEAD's SHA-1, whether the tree has uncommitted changes) of the git checkout holding
    ``folder``, or (None, None) where there is none (or no git)."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True,
                             text=True, timeout=10)
        if sha.returncode != 0:
            return None, None
        st = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                            cwd=folder, capture_output=True, text=True, timeout=10)
        return sha.stdout.strip(), bool(st.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, None


def machine_name(environment: dict) -> str:
    """Host name, processor and CPU count: which machine a timing belongs to."""
    return (f"{socket.gethostname()} | {environment.get('processor') or platform.machine()} | "
            f"{environment.get('cpus')} cpus")


def record_points(rec: dict):
    """(quantity, value, lo, hi) of every number of a record (module docstring): its metrics,
    and its timings with the min–max of their repeats (``timings.spread``, bench.study.spread)."""
    for k, v in rec.get("metrics", {}).items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            yield k, _finite(v), None, None
    timings = rec.get("timings", {})
    spreads = timings.get("spread") or {}
    for k, v in timings.items():
        if k in ("spread", "repeats") or isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        sp = spreads.get(k) or {}
        yield f"timings.{k}", _finite(v), _finite(sp.get("min")), _finite(sp.get("max"))


def _finite(v):
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None


@dataclass(frozen=True)
class Point:
    """One recorded value of a series, with the run it came from."""

    run_id: int
    time: str
    commit: str | None
    machine: str
    value: float | None
    lo: float | None
    hi: float | None

    @property
    def label(self) -> str:
        """The commit (short) or, outside git, the code version's run id."""
        return self.commit[:10] if self.commit else f"run {self.run_id}"


class History:
    """An open history file (module docstring). Use as a context manager."""

    def __init__(self, path, create: bool = True):
        self.path = Path(path)
        if not self.path.exists() and not create:
            raise InputError(f"--history {self.path}: no such file")
        if not self.path.parent.is_dir():
            raise InputError(f"--history {self.path}: folder {self.path.parent} does not exist")
        try:
            self.db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.db.execute("PRAGMA busy_timeout = 30000")
            self._open()
        except sqlite3.DatabaseError as exc:
            raise InputError(f"--history {self.path}: not an isobench history ({exc}); "
                             f"left as it is") from None

    def _open(self) -> None:
        app = self.db.execute("PRAGMA application_id").fetchone()[0]
        version = self.db.execute("PRAGMA user_version").fetchone()[0]
        tables = self.db.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
        if app != APPLICATION_ID and (tables or version):
            self.db.close()
            raise InputError(f"--history {self.path}: an SQLite file that is not an isobench "
                             f"history; left as it is")
        if version > SCHEMA_VERSION:
            self.db.close()
            raise InputError(f"--history {self.path}: written by a newer isobench (schema "
                             f"{version}, this one reads up to {SCHEMA_VERSION})")
        self.db.execute("PRAGMA journal_mode = WAL")
        if version < SCHEMA_VERSION:
            self.db.execute("BEGIN IMMEDIATE")
            try:
                version = self.db.execute("PRAGMA user_version").fetchone()[0]
                for v in range(version, SCHEMA_VERSION):
                    for stmt in MIGRATIONS[v].split(";"):
                        if stmt.strip():
                            self.db.execute(stmt)
                self.db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                self.db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
                self.db.execute("COMMIT")
            except BaseException:
                self.db.execute("ROLLBACK")
                raise

    def __enter__(self) -> History:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    def append(self, results: dict, kind: str = "run", source_dir: Path | None = None,
               when: str | None = None, commit: tuple[str | None, bool | None] | None = None
               ) -> int:
        """Append one run's records (a results document, :mod:`reports.schema`); returns the
        run's id. ``commit`` overrides the git look-up of ``source_dir`` (tests, imports)."""
        env = results.get("environment", {})
        sha, dirty = commit if commit is not None else git_commit(
            source_dir or Path(__file__).resolve().parents[2])
        load = env.get("load_before", env.get("loadavg"))
        load1 = load[0] if isinstance(load, (list, tuple)) and load else None
        when = when or _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
        rows = [(r["scene"], r["label"], *p) for r in results["records"]
                for p in record_points(r)]
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cur = self.db.execute(
                "INSERT INTO runs (kind, time, code_version, git_commit, git_dirty, machine, "
                "cpus, load1, command) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (kind, when, results.get("code_version", ""), sha,
                 None if dirty is None else int(dirty), machine_name(env), env.get("cpus"),
                 load1, results.get("run", {}).get("command")))
            run_id = cur.lastrowid
            self.db.executemany(
                "INSERT INTO points (run_id, scene, method, quantity, value, lo, hi) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)", [(run_id, *r) for r in rows])
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return run_id

    def series(self, scene: str, method: str, quantity: str,
               machine: str | None = None) -> list[Point]:
        """Every recorded value of one quantity, oldest first."""
        sql = ("SELECT r.id, r.time, r.git_commit, r.machine, p.value, p.lo, p.hi FROM points p "
               "JOIN runs r ON r.id = p.run_id WHERE p.scene = ? AND p.method = ? AND "
               "p.quantity = ?" + (" AND r.machine = ?" if machine else "") +
               " ORDER BY r.time, r.id")
        args = (scene, method, quantity) + ((machine,) if machine else ())
        return [Point(*row) for row in self.db.execute(sql, args)]

    def keys(self, scene: str | None = None, method: str | None = None,
             quantity: str | None = None) -> list[tuple[str, str, str]]:
        """The (scene, method, quantity) series recorded, filtered by any given part."""
        where, args = [], []
        for col, v in (("scene", scene), ("method", method), ("quantity", quantity)):
            if v is not None:
                where.append(f"{col} = ?")
                args.append(v)
        sql = ("SELECT DISTINCT scene, method, quantity FROM points" +
               (" WHERE " + " AND ".join(where) if where else "") +
               " ORDER BY scene, method, quantity")
        return [tuple(r) for r in self.db.execute(sql, args)]

    def runs(self) -> list[dict]:
        cols = ("id", "kind", "time", "code_version", "git_commit", "git_dirty", "machine",
                "cpus", "load1", "command")
        return [dict(zip(cols, r)) for r in
                self.db.execute(f"SELECT {', '.join(cols)} FROM runs ORDER BY time, id")]


#: The quantities the report's history section shows.
REPORT_QUANTITIES = ("sobel_energy", "flicker", "depth_err_mean", "timings.total_s")


def record_and_series(results: dict, path: Path, kind: str = "run",
                      quantities=REPORT_QUANTITIES, last: int = 20) -> dict:
    """Append ``results`` to the history at ``path`` and return, for the report, the series of
    its records' ``quantities`` over the last ``last`` recorded runs (plain data: (scene,
    method, quantity) -> points, :func:`plain`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with History(path) as h:
        h.append(results, kind)
        ids = {r["id"] for r in h.runs()[-last:]}
        series = {}
        for rec in results["records"]:
            for q in quantities:
                pts = [p for p in h.series(rec["scene"], rec["label"], q) if p.run_id in ids]
                if pts:
                    series[(rec["scene"], rec["label"], q)] = plain(pts)
    return series


def plain(points: list[Point]) -> list[dict]:
    """Points as plain dicts (for the report, which takes plain data)."""
    return [json.loads(json.dumps(p.__dict__)) | {"label": p.label} for p in points]
