"""The sweep database: one SQLite file per sweep folder, written as tasks finish.

Why SQLite (and not DuckDB): a sweep is written by one process (the client) one task at a
time, while others read it at any moment (``shref sweep --summary DIR`` during a run,
``shref gate`` in CI, a notebook). SQLite in write-ahead-log mode lets readers in other
processes read while the writer commits, and its atomic commit survives ``kill -9`` of
the writer at any instant (the database holds every committed task and nothing of an
uncommitted one). DuckDB allows one writing process and no readers beside it, and its
strength, columnar analytics over billions of rows, is not needed at a library's size
(10,000 maps × 3 scenes × ~40 rows is about 10⁶ rows). SQLite is also in Python's
standard library: nothing to install on a cluster's client. Parquet and CSV exports
(:mod:`shref.sweep.export`) serve analytics tools.

Schema (format :data:`FORMAT`; identifiers are quoted, ``order`` and ``window`` being
SQL words):

``meta``
    ``key``/``value`` pairs: format, creation time, the conventions of every number,
    ``results_version`` (a counter raised by every transaction that changes what the
    ``results`` view holds: a summary written at that version is still current).
``runs``
    One row per invocation: command, scheduler, dashboard, workers (NULL when nothing
    was left to measure and no cluster was started), planned/computed/skipped/failed
    counts, status (``running``; ``finished``; ``interrupted``; a ``running`` row whose
    process died stays ``running``), wall time.
``tasks``
    One row per (map path, map content hash, settings key) = :func:`~shref.sweep.task.task_key`:
    ``map_stat`` (the map files' resolved paths, sizes and ``st_mtime_ns`` as JSON,
    :func:`~shref.sweep.maps.map_stat`: a resume recognises an unchanged map by it without
    hashing; NULL in databases made before it was recorded, which then hash once),
    ``status`` ``done`` or ``failed`` (with ``attempts``, ``error``, ``error_kind``,
    ``traceback``), ``current`` (1 for the latest content of each map path under each
    settings key; older content stays as history), the settings JSON, the reference
    decisions judge against (``decision_reference``: the settings' one, ``auto`` resolved
    by the render), the spp each reference render spent (``spent_spp``; with ``spp =
    "auto"`` the total of its rounds) and the whole sampling record (``sampling_json``,
    :func:`shref.measure.sequential.sampling_record`), timings (seconds:
    ``hash_s``, ``project_s``, ``render_s``, ``metrics_s``, ``task_s``; ``cpu_s``, the
    worker process's CPU time during the task), the worker
    (``host``, ``worker``, ``pid``, ``peak_rss_mib``) and versions (shref, Mitsuba,
    Dr.Jit, numpy, Python, variant, Dr.Jit threads).
``rows``
    One row per task × prediction × reference (:mod:`shref.sweep.rows`): every metric.
``floors``
    One row per task × reference: the reference's noise floor and the perfect-prediction
    metrics the recommender needs.
``results`` (view)
    ``rows`` joined with their task and floor, current tasks only: one row per (map,
    content hash, scene, model, treatment, order, reference, settings) with every metric,
    the noise floor, timings and versions. This is what exports write.

Each finished task is written in one transaction (task, rows, floors, superseding the
map's older content), so a crash loses at most the tasks still in flight. A missing
column (a database made before a metric was added to
:data:`~shref.measure.names.METRICS`, or before a timing was recorded) is added on open
(NULL for old rows).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sqlite3
from collections.abc import Iterator
from datetime import datetime, timezone
from os import PathLike
from pathlib import Path

from ..errors import ShrefInputError
from ..sh.coefficients import SHREF_CONVENTION
from .rows import PREDICTION_COLUMNS, metric_columns
from .task import TaskResult

__all__ = ["SweepDatabase", "FORMAT", "DATABASE_NAME", "database_path", "RESULT_COLUMNS"]

FORMAT = "shref.sweep/1"
DATABASE_NAME = "sweep.sqlite"

#: seconds a reader or writer waits for another connection's lock
_BUSY_TIMEOUT_MS = 60_000

_TIMING = ("hash_s", "project_s", "render_s", "metrics_s", "task_s", "cpu_s")
_ENVIRONMENT = {"host": "host", "worker": "worker", "pid": "pid", "peak_rss_mib": "peak_rss_mib",
                "shref_version": "shref", "mitsuba_version": "mitsuba",
                "drjit_version": "drjit", "numpy_version": "numpy",
                "python_version": "python", "variant": "variant",
                "drjit_threads": "drjit_threads"}
_TASK_COLUMNS = ("task_key", "map", "map_hash", "map_stat", "scene", "settings_key",
                 "settings_json", "status", "current", "attempts", "error", "error_kind",
                 "traceback", "run_id",
                 "started_utc", "finished_utc", "decision_reference", "spent_spp",
                 "sampling_json", *_TIMING, *_ENVIRONMENT)
#: columns added after the first release of the schema: added to older databases on open
_ADDED = {"tasks": {**{c: "REAL" for c in _TIMING}, "decision_reference": "TEXT",
                    "map_stat": "TEXT", "spent_spp": "INTEGER", "sampling_json": "TEXT"},
          "rows": {"vertex_floats": "INTEGER"}}


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _utc() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def database_path(location: str | PathLike) -> Path:
    """The database file of a sweep folder (or the file itself when given one)."""
    p = Path(location)
    return p / DATABASE_NAME if p.is_dir() or not p.suffix else p


def _schema() -> list[str]:
    metrics = ", ".join(f"{_q(c)} REAL" if c != "below_noise_floor" else f"{_q(c)} INTEGER"
                        for c in metric_columns())
    return [
        "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
        """CREATE TABLE IF NOT EXISTS runs (
            run_id INTEGER PRIMARY KEY AUTOINCREMENT, started_utc TEXT, finished_utc TEXT,
            status TEXT, command TEXT, scheduler TEXT, dashboard TEXT, workers INTEGER,
            planned INTEGER, computed INTEGER DEFAULT 0, skipped INTEGER DEFAULT 0,
            failed INTEGER DEFAULT 0, retried INTEGER DEFAULT 0, wall_s REAL, host TEXT,
            pid INTEGER)""",
        f"""CREATE TABLE IF NOT EXISTS tasks (
            task_key TEXT PRIMARY KEY, map TEXT NOT NULL, map_hash TEXT, map_stat TEXT,
            scene TEXT NOT NULL,
            settings_key TEXT NOT NULL, settings_json TEXT NOT NULL,
            status TEXT NOT NULL CHECK (status IN ('done', 'failed')),
            "current" INTEGER NOT NULL DEFAULT 1, attempts INTEGER NOT NULL DEFAULT 1,
            error TEXT, error_kind TEXT, traceback TEXT, run_id INTEGER REFERENCES runs(run_id),
            started_utc TEXT, finished_utc TEXT, decision_reference TEXT,
            {", ".join(f"{c} REAL" for c in _TIMING)},
            host TEXT, worker TEXT, pid INTEGER, peak_rss_mib REAL, shref_version TEXT,
            mitsuba_version TEXT, drjit_version TEXT, numpy_version TEXT, python_version TEXT,
            variant TEXT, drjit_threads INTEGER)""",
        "CREATE INDEX IF NOT EXISTS tasks_by_map ON tasks (settings_key, map)",
        f"""CREATE TABLE IF NOT EXISTS rows (
            task_key TEXT NOT NULL REFERENCES tasks(task_key) ON DELETE CASCADE,
            prediction TEXT NOT NULL, label TEXT, model TEXT, family TEXT, treatment TEXT,
            "order" INTEGER, "window" TEXT, floats INTEGER, vertex_floats INTEGER,
            reference TEXT NOT NULL,
            {metrics}, metrics_json TEXT NOT NULL, prediction_json TEXT,
            PRIMARY KEY (task_key, prediction, reference))""",
        """CREATE TABLE IF NOT EXISTS floors (
            task_key TEXT NOT NULL REFERENCES tasks(task_key) ON DELETE CASCADE,
            reference TEXT NOT NULL, noise_floor REAL, corrected_resolution REAL,
            noise_floor_json TEXT NOT NULL, floor_metrics_json TEXT NOT NULL,
            PRIMARY KEY (task_key, reference))""",
    ]


#: columns of the ``results`` view, in order
RESULT_COLUMNS = ("map", "map_hash", "scene", "model", "treatment", "order", "reference",
                  "settings_key", "prediction", "label", "family", "window", "floats",
                  "vertex_floats", "decision_reference",
                  *metric_columns(), "noise_floor", "corrected_resolution", *_TIMING,
                  "shref_version", "mitsuba_version", "drjit_version", "numpy_version",
                  "python_version", "variant", "drjit_threads", "host", "worker",
                  "peak_rss_mib", "finished_utc", "run_id", "task_key", "settings_json",
                  "metrics_json")
_FROM_TASK = {"map", "map_hash", "scene", "settings_key", "decision_reference", *_TIMING,
              "shref_version",
              "mitsuba_version", "drjit_version", "numpy_version", "python_version", "variant",
              "drjit_threads", "host", "worker", "peak_rss_mib", "finished_utc", "run_id",
              "settings_json"}
_FROM_FLOOR = {"noise_floor", "corrected_resolution"}


def _results_view() -> str:
    cols = []
    for c in RESULT_COLUMNS:
        table = "t" if c in _FROM_TASK else "f" if c in _FROM_FLOOR else "r"
        cols.append(f"{table}.{_q(c)}")
    return (f"CREATE VIEW results AS SELECT {', '.join(cols)} FROM rows r "
            "JOIN tasks t ON t.task_key = r.task_key "
            "JOIN floors f ON f.task_key = r.task_key AND f.reference = r.reference "
            'WHERE t."current" = 1')


class SweepDatabase:
    """A sweep's SQLite database (module docstring).

    Parameters
    ----------
    location
        The sweep folder (``DIR/sweep.sqlite``) or the database file.
    readonly
        Open for reading only (summaries, gates, exports); the file must exist.
    """

    def __init__(self, location: str | PathLike, *, readonly: bool = False):
        self.path = database_path(location)
        self.readonly = readonly
        if readonly:
            if not self.path.is_file():
                raise ShrefInputError("no sweep database here (run `shref sweep ... -o DIR` "
                                      "first)", self.path)
            uri = f"file:{self.path.absolute()}?mode=ro"
            self._con = self._connect(uri, uri=True)
            self._check_format()
            self._check_intact(tables=True)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._con = self._connect(str(self.path))
        try:
            self._open_for_writing()
        except sqlite3.DatabaseError as exc:
            self._con.close()
            raise ShrefInputError(f"the sweep database is damaged or not a shref sweep database "
                                  f"({exc}); move it away to start the sweep afresh",
                                  self.path) from None
        self._check_format()

    def _check_intact(self, *, tables: bool) -> None:
        """``PRAGMA quick_check`` (every page and index readable; O(size), about a second
        per few hundred MB) and, read-only, the tables a reader needs: a damaged file is
        refused naming it instead of failing in the middle of a summary or a resume."""
        try:
            problems = [r[0] for r in self._con.execute("PRAGMA quick_check(3)")]
            have = {r[0] for r in self._con.execute(
                "SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        except sqlite3.DatabaseError as exc:
            problems, have = [str(exc)], set()
        if problems != ["ok"]:
            raise ShrefInputError(f"the sweep database is damaged ({'; '.join(problems)}); "
                                  "move it away to start the sweep afresh", self.path)
        missing = sorted({"meta", "runs", "tasks", "rows", "floors", "results"} - have)
        if tables and missing:
            raise ShrefInputError(f"the sweep database lacks {', '.join(missing)}: damaged, "
                                  "or not written by shref sweep", self.path)

    def _open_for_writing(self) -> None:
        self._check_intact(tables=False)
        mode = self._con.execute("PRAGMA journal_mode=WAL").fetchone()[0]
        self.journal_mode = str(mode).lower()  # 'delete' on file systems without WAL
        self._con.execute("PRAGMA synchronous=FULL")
        with self.transaction():
            for statement in _schema():
                self._con.execute(statement)
            self._migrate()
            self._con.execute("INSERT OR IGNORE INTO meta VALUES ('format', ?)", (FORMAT,))
            self._con.execute("INSERT OR IGNORE INTO meta VALUES ('created_utc', ?)", (_utc(),))
            self._con.execute("INSERT OR REPLACE INTO meta VALUES ('conventions', ?)",
                              (json.dumps(_conventions()),))

    def _connect(self, target: str, **kw) -> sqlite3.Connection:
        try:
            con = sqlite3.connect(target, timeout=_BUSY_TIMEOUT_MS / 1000,
                                  isolation_level=None, **kw)
            con.execute(f"PRAGMA busy_timeout={_BUSY_TIMEOUT_MS}")
            con.execute("PRAGMA foreign_keys=ON")
            con.row_factory = sqlite3.Row
            return con
        except sqlite3.DatabaseError as exc:
            raise ShrefInputError(f"cannot open the sweep database ({exc})", self.path) from None

    def _check_format(self) -> None:
        try:
            row = self._con.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise ShrefInputError(f"not a shref sweep database ({exc})", self.path) from None
        if row is None or row[0] != FORMAT:
            raise ShrefInputError(f"not a shref sweep database of format {FORMAT} "
                                  f"(found {None if row is None else row[0]!r})", self.path)

    def _migrate(self) -> None:
        for table, columns in _ADDED.items():
            have = {r[1] for r in self._con.execute(f"PRAGMA table_info({table})")}
            for column, kind in columns.items():
                if column not in have:
                    self._con.execute(f"ALTER TABLE {table} ADD COLUMN {_q(column)} {kind}")
        have = {r[1] for r in self._con.execute("PRAGMA table_info(rows)")}
        for column in metric_columns():
            if column not in have:
                kind = "INTEGER" if column == "below_noise_floor" else "REAL"
                self._con.execute(f"ALTER TABLE rows ADD COLUMN {_q(column)} {kind}")
        self._con.execute("DROP VIEW IF EXISTS results")
        self._con.execute(_results_view())

    def close(self) -> None:
        """Close the connection (committed data is already on disk)."""
        self._con.close()

    def __enter__(self) -> SweepDatabase:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on any exception)."""
        self._con.execute("BEGIN IMMEDIATE")
        try:
            yield self._con
        except BaseException:
            self._con.execute("ROLLBACK")
            raise
        self._con.execute("COMMIT")

    # --- runs ---------------------------------------------------------------------------

    def start_run(self, *, command: str, scheduler: str, planned: int, dashboard: str | None,
                  workers: int | None) -> int:
        """A new ``runs`` row (status ``running``); returns its id."""
        with self.transaction() as con:
            cur = con.execute(
                "INSERT INTO runs (started_utc, status, command, scheduler, dashboard, workers,"
                " planned, host, pid) VALUES (?, 'running', ?, ?, ?, ?, ?, ?, ?)",
                (_utc(), command, scheduler, dashboard, workers, planned,
                 socket.gethostname(), os.getpid()))
            return int(cur.lastrowid)

    def update_run(self, run_id: int, **fields) -> None:
        """Set columns of run ``run_id`` (counts, status, ``finished_utc``, ``wall_s``)."""
        with self.transaction() as con:
            self._update_run(con, run_id, fields)

    def runs(self) -> list[dict]:
        """Every run, oldest first."""
        return [dict(r) for r in self._con.execute("SELECT * FROM runs ORDER BY run_id")]

    # --- tasks --------------------------------------------------------------------------

    def known(self, settings_key: str, *, max_attempts: int) -> dict[str, list[tuple[str, str]]]:
        """map -> ``(content hash, status)`` of its tasks not to run again under
        ``settings_key``: done ones, and failed ones out of retries (bad input, or
        ``max_attempts`` used). A done task is known only if its result rows are there
        (rows deleted by hand, or lost, are measured again: the ``tasks`` table alone is
        not trusted)."""
        out: dict[str, list[tuple[str, str]]] = {}
        for r in self._con.execute(
                "SELECT map, map_hash, status, attempts, error_kind, EXISTS (SELECT 1 FROM "
                "rows WHERE rows.task_key = tasks.task_key) AS has_rows FROM tasks "
                "WHERE settings_key = ? AND map_hash IS NOT NULL", (settings_key,)):
            final = (r["status"] == "done" and r["has_rows"]) or (
                r["status"] != "done"
                and (r["error_kind"] == "input" or r["attempts"] >= max_attempts))
            if final:
                out.setdefault(r["map"], []).append((r["map_hash"], r["status"]))
        return out

    def current(self, settings_key: str) -> dict[str, tuple[str, str | None]]:
        """map -> ``(content hash, map_stat)`` of its current task under ``settings_key``
        (what a resume compares with the map's files now)."""
        return {r["map"]: (r["map_hash"], r["map_stat"]) for r in self._con.execute(
            'SELECT map, map_hash, map_stat FROM tasks WHERE settings_key = ? AND '
            '"current" = 1 AND map_hash IS NOT NULL', (settings_key,))}

    def attempts(self, task_key: str) -> int:
        """Failed attempts recorded for ``task_key`` (0 if none or done)."""
        r = self._con.execute("SELECT status, attempts FROM tasks WHERE task_key = ?",
                              (task_key,)).fetchone()
        return 0 if r is None or r["status"] == "done" else int(r["attempts"])

    def error(self, task_key: str) -> str | None:
        """The recorded error of a failed task (None if none)."""
        r = self._con.execute("SELECT error FROM tasks WHERE task_key = ?", (task_key,)).fetchone()
        return None if r is None else r["error"]

    def record(self, result: TaskResult, *, run_id: int, attempts: int = 1,
               counts: dict | None = None) -> None:
        """Store a finished or failed task in one transaction; it becomes the current
        content of its map (older content of the same map and settings is kept as
        history, ``current = 0``). ``counts`` (``computed``, ``skipped``, ...) update the
        run's row in the same transaction."""
        if result.status not in ("done", "failed"):
            raise ValueError(f"only done or failed tasks are stored, not {result.status!r}")
        task = result.task
        key = result.task_key
        env = result.environment
        values = {"task_key": key, "map": task.map, "map_hash": result.map_hash,
                  "map_stat": result.map_stat,
                  "scene": task.scene, "settings_key": task.settings_key,
                  "settings_json": json.dumps(task.settings.to_json(), sort_keys=True),
                  "status": result.status, "current": 1, "attempts": attempts,
                  "error": result.error, "error_kind": result.error_kind,
                  "traceback": result.traceback, "run_id": run_id,
                  "started_utc": result.started_utc, "finished_utc": result.finished_utc,
                  "decision_reference": result.decision_reference,
                  "spent_spp": (result.sampling or {}).get("spp"),
                  "sampling_json": json.dumps(result.sampling, sort_keys=True)
                  if result.sampling else None,
                  **{c: result.timing.get(c) for c in _TIMING},
                  **{c: env.get(k) for c, k in _ENVIRONMENT.items()}}
        with self.transaction() as con:
            self._supersede(con, task.map, task.settings_key, key)
            con.execute("DELETE FROM rows WHERE task_key = ?", (key,))
            con.execute("DELETE FROM floors WHERE task_key = ?", (key,))
            con.execute(f"INSERT OR REPLACE INTO tasks ({', '.join(map(_q, _TASK_COLUMNS))}) "
                        f"VALUES ({', '.join('?' * len(_TASK_COLUMNS))})",
                        [values[c] for c in _TASK_COLUMNS])
            if result.status == "done":
                row_cols = ("task_key", *PREDICTION_COLUMNS, "reference", *metric_columns(),
                            "metrics_json", "prediction_json")
                con.executemany(
                    f"INSERT INTO rows ({', '.join(map(_q, row_cols))}) "
                    f"VALUES ({', '.join('?' * len(row_cols))})",
                    [[key] + [r[c] for c in row_cols[1:]] for r in result.rows])
                floor_cols = ("task_key", "reference", "noise_floor", "corrected_resolution",
                              "noise_floor_json", "floor_metrics_json")
                con.executemany(
                    f"INSERT INTO floors ({', '.join(floor_cols)}) VALUES "
                    f"({', '.join('?' * len(floor_cols))})",
                    [[key] + [f[c] for c in floor_cols[1:]] for f in result.floors])
            self._bump(con)
            self._update_run(con, run_id, counts)

    def make_current(self, result: TaskResult, *, run_id: int | None = None,
                     counts: dict | None = None) -> None:
        """A skipped task's stored content is the map's current content again (a map
        reverted to an earlier version, or touched: its new ``map_stat`` is stored);
        ``counts`` as for :meth:`record`."""
        self.make_current_many([result], run_id=run_id, counts=counts)

    def make_current_many(self, results: list[TaskResult], *, run_id: int | None = None,
                          counts: dict | None = None) -> None:
        """:meth:`make_current` of many skipped tasks in one transaction (a resume decided
        on the client); a task already current with the same ``map_stat`` is not
        written."""
        with self.transaction() as con:
            changed = 0
            for result in results:
                key = result.task_key
                changed += self._supersede(con, result.task.map, result.task.settings_key, key)
                changed += con.execute('UPDATE tasks SET "current" = 1 WHERE task_key = ? AND '
                                       '"current" = 0', (key,)).rowcount
                if result.map_stat is not None:
                    con.execute("UPDATE tasks SET map_stat = ? WHERE task_key = ? AND "
                                "map_stat IS NOT ?", (result.map_stat, key, result.map_stat))
            if changed:
                self._bump(con)
            self._update_run(con, run_id, counts)

    @staticmethod
    def _update_run(con, run_id: int | None, fields: dict | None) -> None:
        if run_id is not None and fields:
            sets = ", ".join(f"{_q(k)} = ?" for k in fields)
            con.execute(f"UPDATE runs SET {sets} WHERE run_id = ?", (*fields.values(), run_id))

    @staticmethod
    def _supersede(con, map_spec: str, settings_key: str, key: str) -> int:
        return con.execute('UPDATE tasks SET "current" = 0 WHERE map = ? AND settings_key = ? '
                           'AND task_key != ? AND "current" = 1',
                           (map_spec, settings_key, key)).rowcount

    @staticmethod
    def _bump(con) -> None:
        con.execute("INSERT INTO meta VALUES ('results_version', '1') ON CONFLICT (key) DO "
                    "UPDATE SET value = CAST(value AS INTEGER) + 1")

    def results_version(self) -> int:
        """The ``meta`` counter of changes to the results (module docstring); 0 if none."""
        row = self._con.execute("SELECT value FROM meta WHERE key = 'results_version'"
                                ).fetchone()
        return 0 if row is None else int(row[0])

    # --- reading ------------------------------------------------------------------------

    def tasks(self, *, current: bool = True, status: str | None = None) -> list[dict]:
        """Task rows (dicts), oldest first; current content only unless ``current=False``."""
        where, args = [], []
        if current:
            where.append('"current" = 1')
        if status is not None:
            where.append("status = ?")
            args.append(status)
        sql = "SELECT * FROM tasks" + (" WHERE " + " AND ".join(where) if where else "")
        return [dict(r) for r in self._con.execute(sql + " ORDER BY rowid", args)]

    def results(self, *, where: str = "", args: tuple = (),
                columns: tuple[str, ...] = RESULT_COLUMNS) -> Iterator[dict]:
        """Rows of the ``results`` view (current tasks), as dicts; ``where`` is an SQL
        condition over its columns with ``?`` placeholders for ``args``."""
        sql = f"SELECT {', '.join(map(_q, columns))} FROM results"
        if where:
            sql += f" WHERE {where}"
        for r in self._con.execute(sql, args):
            yield dict(r)

    def floors(self, task_key: str) -> dict[str, dict]:
        """reference -> ``{"noise_floor": ..., "floor_metrics": ...}`` of a task."""
        return {r["reference"]: {"noise_floor": json.loads(r["noise_floor_json"]),
                                 "floor_metrics": json.loads(r["floor_metrics_json"])}
                for r in self._con.execute("SELECT * FROM floors WHERE task_key = ?",
                                           (task_key,))}

    def meta(self) -> dict:
        """The ``meta`` table (``conventions`` parsed)."""
        out = {r["key"]: r["value"] for r in self._con.execute("SELECT * FROM meta")}
        if "conventions" in out:
            out["conventions"] = json.loads(out["conventions"])
        return out

    def execute(self, sql: str, args: tuple = ()) -> list[sqlite3.Row]:
        """Run a read query (for tools and tests)."""
        return list(self._con.execute(sql, args))


def _conventions() -> dict:
    return {"quantity": "E/pi (radiance of a white Lambertian surface), linear Rec.709",
            "frame": SHREF_CONVENTION["world_frame"], "sh_convention": SHREF_CONVENTION,
            "metrics": "lower is better; definitions in shref.measure.metrics, short names "
                       "in shref.measure.names.METRICS",
            "timings": "seconds of wall-clock time on the worker"}
