"""``run_sweep``: every map × scene measured once, results committed as they arrive, resumable.

Plan: the maps (:func:`~shref.envmap.expand_maps`) × the scenes, one
:class:`~shref.sweep.task.SweepTask` each, map by map. For each task the database says
which content hashes of that map are already finished under the task's settings key
(:meth:`~shref.sweep.database.SweepDatabase.known`); the worker hashes the map and skips
a known content, so a re-run of the same command measures only what is new, changed,
or failed with retries left. Tasks likely to be skipped are submitted first (they clear
in milliseconds), then the others by the size of their map files, largest first (the
longest tasks start early instead of running alone at the end).

As each task returns, the client (the only writer) commits it in one transaction; a
failed attempt is committed too, then retried (up to ``retries`` more attempts; bad
input never), so a crash between attempts keeps the count. What can be lost by a crash,
``kill -9`` of the client, or Ctrl-C is the tasks in flight, nothing committed; a worker
killed mid-task costs that task one attempt and the run goes on.

One sweep at a time writes a folder: :func:`run_sweep` holds an exclusive ``flock`` on
``DIR/.sweep.lock`` (released by the kernel if the process dies), and a second writer is
refused with the first one's pid.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from datetime import datetime, timezone
from os import PathLike
from pathlib import Path

from ..envmap.library import expand_maps
from ..envmap.load import BUILTIN_PREFIX
from ..errors import ShrefInputError
from ..measure.settings import RunSettings
from ._interrupts import quiet_io_loop_errors
from .database import SweepDatabase
from .maps import map_content_hash, map_files, map_stat
from .progress import SweepProgress, format_duration
from .scheduler import Executor, SchedulerSpec, open_executor, parse_scheduler
from .task import SweepTask, TaskResult, TaskTimeout, settings_key

__all__ = ["run_sweep", "plan_tasks", "SweepOutcome", "SweepInterrupted", "folder_lock",
           "check_sweep_folder", "check_task_timeout", "DEFAULT_RETRIES",
           "DEFAULT_TASK_TIMEOUT"]

#: Extra attempts after a failure that is not bad input (a dead worker, a transient error).
DEFAULT_RETRIES = 2

#: Seconds one task may execute on a Dask worker before it is failed and its worker
#: restarted: one hour, 40-55x the longest tasks measured at the default settings (66.7 s
#: for a 16K map on the sphere, 89 s for 1K on the occlusion scene, docs/scaling.md), so
#: that only a hang reaches it.
DEFAULT_TASK_TIMEOUT = 3600.0

_LOCK = ".sweep.lock"


@dataclasses.dataclass
class SweepOutcome:
    """What one :func:`run_sweep` did.

    ``computed`` tasks were measured in this run, ``skipped`` were already in the
    database (unchanged content), ``failed`` failed for good (this run or before; see
    ``failures``), ``retried`` attempts were repeated. ``exit_code``: 0 when every task
    is measured, 1 when any failed.
    """

    directory: Path
    database: Path
    run_id: int
    scheduler: str
    dashboard: str | None
    planned: int
    computed: int = 0
    skipped: int = 0
    failed: int = 0
    retried: int = 0
    failures: list[dict] = dataclasses.field(default_factory=list)
    wall_s: float = 0.0
    summary: dict | None = None

    @property
    def exit_code(self) -> int:
        return 0 if self.failed == 0 else 1


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_sweep`, after the run was marked ``interrupted``;
    ``outcome`` holds what this run stored (everything finished is committed)."""

    def __init__(self, outcome: SweepOutcome):
        super().__init__()
        self.outcome = outcome


def check_task_timeout(seconds: float | None) -> float | None:
    """A per-task timeout: seconds > 0, or None (or 0) for none; anything else refused."""
    if seconds is None or (not isinstance(seconds, bool) and seconds == 0):
        return None
    if (isinstance(seconds, bool) or not isinstance(seconds, (int, float))
            or not 0 < seconds < float("inf")):
        raise ShrefInputError(f"--task-timeout must be seconds > 0 (or 0 for none), "
                              f"got {seconds!r}")
    return float(seconds)


def check_sweep_folder(directory: str | PathLike, *, force: bool = False) -> Path:
    """Check that ``directory`` may hold a sweep (before any work); return it.

    Refused (:class:`ShrefInputError`): a path that is not a folder; a non-empty folder
    without ``sweep.sqlite`` (not a sweep folder: its files could be overwritten) unless
    ``force``; a lock, database or summary name there that is a symlink (it could lead
    out of the folder) or not a regular file or folder; an unwritable place.
    """
    from ..outputs import check_inside, check_output_file
    from .database import DATABASE_NAME
    from .summary import SUMMARY_NAMES

    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ShrefInputError("exists and is not a folder; -o names the sweep folder "
                              "(database and summary)", directory)
    if directory.is_dir():
        for name in (_LOCK, DATABASE_NAME, *SUMMARY_NAMES):
            check_inside(directory, name)
        if (not force and not (directory / DATABASE_NAME).is_file()
                and any(os.scandir(directory))):
            raise ShrefInputError(f"is not empty and holds no {DATABASE_NAME} (not a sweep "
                                  "folder); give a new folder, or --force to write the "
                                  "sweep's files into this one", directory)
    check_output_file(directory / _LOCK, what="sweep folder")
    return directory


@contextlib.contextmanager
def folder_lock(directory: str | PathLike):
    """Hold the exclusive writer lock of a sweep folder (module docstring)."""
    import fcntl

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    from ..outputs import check_inside

    path = check_inside(directory, _LOCK)
    try:  # O_NOFOLLOW: a link planted after the check is refused too
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as exc:
        raise ShrefInputError(f"cannot open the sweep lock: {exc.strerror or exc}",
                              path) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            raise ShrefInputError(f"another sweep is writing this folder ({holder}); wait for "
                                  "it or use another -o", directory) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} since "
                      f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M:%S} UTC\n".encode(), 0)
        yield path
    finally:
        os.close(fd)


def plan_tasks(maps: Sequence[str], settings: Sequence[RunSettings]) -> list[SweepTask]:
    """One task per map × settings (scene), map by map; ``known`` left empty."""
    keys = {s: settings_key(s) for s in settings}
    return [SweepTask(settings=s.replace(envmap=m), settings_key=keys[s])
            for m in maps for s in settings]


def _failure(task: SweepTask, exc: BaseException) -> TaskResult:
    """The result of a task that never returned (its worker died, it was cancelled).

    The worker's content hash is lost with it, so the client hashes the map itself when
    it can read it (a local cluster always can): the failed attempt then counts against
    the same task as the worker's own results do.
    """
    name = type(exc).__name__
    kind = "timeout" if isinstance(exc, TaskTimeout) else "error"
    if kind == "timeout":
        text = str(exc)
    elif name == "KilledWorker":
        text = ("KilledWorker: the worker process died while running this task (killed, or "
                "out of memory: see docs/scaling.md for the memory a map needs)")
    else:
        text = f"{name}: {exc}"
    try:
        map_hash = map_content_hash(task.map)
    except ShrefInputError:  # not readable here (a cluster's file system): unknown
        map_hash = None
    now = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    return TaskResult(task=task, status="failed", map_hash=map_hash,
                      map_stat=map_stat(task.map), error=text, error_kind=kind,
                      started_utc=now, finished_utc=now)


def run_sweep(maps: Iterable[str], settings: RunSettings | Sequence[RunSettings],
              output_dir: str | PathLike, *, scheduler: str | SchedulerSpec = "local",
              retries: int = DEFAULT_RETRIES,
              task_timeout: float | None = DEFAULT_TASK_TIMEOUT, variant: str | None = None,
              drjit_threads: int | None = None, progress: bool = True,
              command: str | None = None, summary: bool = True,
              dashboard_address: str | None = ":8787", memory_limit: str | None = None,
              on_result: Callable[[TaskResult, Executor], None] | None = None,
              log=None) -> SweepOutcome:
    """Measure every map under every settings (one per scene) into ``output_dir``.

    Parameters
    ----------
    maps
        Map files, folders (searched recursively; cube-face sets grouped) and
        ``builtin:`` specs (:func:`~shref.envmap.expand_maps`).
    settings
        One :class:`~shref.measure.settings.RunSettings` per scene (their ``envmap`` is
        replaced by each map).
    output_dir
        The sweep folder: ``sweep.sqlite``, the summary, the lock.
    scheduler
        ``local``, ``local:N``, ``tcp://HOST:PORT`` or ``serial``
        (:mod:`shref.sweep.scheduler`).
    retries
        Extra attempts of a task that failed for a reason other than bad input or a
        timeout (a timed-out task is tried again by a later run, while it has retries).
    task_timeout
        Seconds a task may execute on a Dask worker; past them it fails (``timeout``)
        and its worker is restarted. None: no limit. Not applied by ``serial``.
    variant, drjit_threads
        Mitsuba variant and Dr.Jit threads on the workers (None: the executor's rule).
    dashboard_address, memory_limit
        Of a local cluster (:class:`~shref.sweep.scheduler.DaskExecutor`).
    progress
        Show the live bar (or status lines off a terminal) on stderr.
    command
        The command line to record (default ``sys.argv``).
    summary
        Write ``summary.html`` and ``summary.md`` at the end (:mod:`shref.sweep.summary`),
        unless nothing was stored since they were written
        (:func:`~shref.sweep.summary.summary_is_current`).
    on_result
        Called with each result and the executor after it is committed (tests, tools).
    log
        Where to print the dashboard line and failures (default stderr).

    Raises
    ------
    ShrefInputError
        No maps, a path that does not exist, bad settings, a folder another sweep holds.
    SweepInterrupted
        After Ctrl-C (a :class:`KeyboardInterrupt`), with everything finished so far
        committed and the run marked ``interrupted``.
    """
    log = sys.stderr if log is None else log
    if isinstance(settings, RunSettings):
        settings = [settings]
    settings = list(dict.fromkeys(settings))
    if not settings:
        raise ShrefInputError("no settings (scenes) to sweep")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ShrefInputError(f"retries must be a non-negative integer, got {retries!r}")
    task_timeout = check_task_timeout(task_timeout)
    spec = parse_scheduler(scheduler) if isinstance(scheduler, str) else scheduler
    maps = expand_maps(maps)
    tasks = plan_tasks(maps, settings)
    max_attempts = 1 + retries
    out = Path(output_dir)
    t_start = time.perf_counter()
    with folder_lock(out), SweepDatabase(out) as db:
        decided, to_run = _decide_on_client(tasks, db, max_attempts=max_attempts)
        sizes = {t.map: _map_bytes(t.map) for t in to_run}
        # likely skips first (they clear at once), then the largest maps (the longest
        # tasks: started early, they do not leave the other workers idle at the end)
        to_run.sort(key=lambda t: (bool(not t.known), -sizes[t.map]))
        likely_new = sum(1 for t in to_run if not t.known)
        executor = (open_executor(spec, variant=variant, drjit_threads=drjit_threads,
                                  dashboard_address=dashboard_address,
                                  memory_limit=memory_limit, task_timeout=task_timeout)
                    if to_run else None)  # nothing to measure: no cluster at all
        with executor if executor is not None else contextlib.nullcontext():
            run_id = db.start_run(command=command or shlex.join(sys.argv),
                                  scheduler=str(spec), planned=len(tasks),
                                  dashboard=executor and executor.dashboard,
                                  workers=executor and executor.workers)
            outcome = SweepOutcome(
                directory=out, database=db.path, run_id=run_id,
                scheduler=executor.description if executor else "none (nothing to measure)",
                dashboard=executor and executor.dashboard, planned=len(tasks))
            if progress:
                where = (f"on {executor.description}" if executor else
                         "all in the database already (map files unchanged), nothing to "
                         "measure")
                print(f"sweep: {len(tasks)} tasks ({len(maps)} maps × {len(settings)} "
                      f"scene settings) {where}; database {db.path}", file=log, flush=True)
                if executor and executor.dashboard:
                    print(f"sweep: Dask dashboard {executor.dashboard}", file=log, flush=True)
            bar = SweepProgress(len(tasks), to_measure=likely_new,
                                workers=executor.workers if executor else 0,
                                enabled=progress and executor is not None)
            stack = contextlib.ExitStack()
            stack.enter_context(quiet_io_loop_errors())
            try:
                for result in decided:
                    _count_skip(result, db, outcome, bar)
                db.make_current_many(decided, run_id=run_id, counts=_counts(outcome))
                if executor is not None:
                    executor.submit_all(to_run)
                    while executor.pending():
                        for task, result in executor.wait(timeout=1.0):
                            if isinstance(result, BaseException):
                                result = _failure(task, result)
                            _handle(result, db, executor, outcome, bar, run_id, max_attempts)
                            if on_result is not None:
                                on_result(result, executor)
                        bar.update(running=executor.running())
            except KeyboardInterrupt:
                outcome.wall_s = time.perf_counter() - t_start
                bar.close()
                db.update_run(run_id, status="interrupted", finished_utc=_utc(),
                              wall_s=outcome.wall_s, **_counts(outcome))
                raise SweepInterrupted(outcome) from None
            finally:
                bar.close()
                stack.close()
        outcome.wall_s = time.perf_counter() - t_start
        db.update_run(run_id, status="finished", finished_utc=_utc(), wall_s=outcome.wall_s,
                      **_counts(outcome))
    if progress:
        print(f"sweep: {outcome.computed} measured, {outcome.skipped} already in the "
              f"database, {outcome.failed} failed, in {format_duration(outcome.wall_s)}",
              file=log, flush=True)
    if outcome.failures:  # errors, not progress: listed with --no-progress too
        for f in outcome.failures[:20]:
            print(f"sweep: failed: {f['scene']} <- {f['map']}: {f['error']}", file=log)
        if len(outcome.failures) > 20:
            print(f"sweep: ... and {len(outcome.failures) - 20} more failures (see the "
                  "summary)", file=log)
    if summary:
        from .summary import summary_is_current, write_summary

        if not to_run and summary_is_current(out):
            # nothing stored since the summary was written: it is the same summary
            outcome.summary = {"html": out / "summary.html", "markdown": out / "summary.md",
                               "json": out / "summary.json"}
        else:
            outcome.summary = write_summary(out, progress=progress)
    return outcome


def _decide_on_client(tasks: list[SweepTask], db: SweepDatabase, *, max_attempts: int
                      ) -> tuple[list[TaskResult], list[SweepTask]]:
    """Split ``tasks`` into those the client decides from the database (``skipped``
    results: their content is finished under their settings, as done or failed for good)
    and those to run (``known`` filled).

    A map is unchanged without reading it when its :func:`~shref.sweep.maps.map_stat`
    equals the one recorded with its current task; a map whose stat changed but that has
    a record under the settings is hashed here (only those: a touched but unedited map is
    still the same content); a built-in map's hash costs nothing. A map the client cannot
    read, and a map never recorded, go to the workers, which hash them.
    """
    keys = {t.settings_key for t in tasks}
    known = {k: db.known(k, max_attempts=max_attempts) for k in keys}
    current = {k: db.current(k) for k in keys}
    stats: dict[str, str | None] = {}
    hashes: dict[str, str | None] = {}

    def content(spec: str) -> str | None:
        if spec not in hashes:
            try:
                hashes[spec] = map_content_hash(spec)
            except ShrefInputError:  # unreadable here: the worker will say why
                hashes[spec] = None
        return hashes[spec]

    decided, to_run = [], []
    for t in tasks:
        final = dict(known[t.settings_key].get(t.map, ()))
        if t.map not in stats:
            stats[t.map] = map_stat(t.map)
        stat = stats[t.map]
        recorded = current[t.settings_key].get(t.map)
        found = None
        if final:
            if t.map.startswith(BUILTIN_PREFIX):
                found = content(t.map)
            elif stat is not None and recorded is not None and recorded[1] == stat:
                found = recorded[0]
            else:
                found = content(t.map)
        if found is not None and found in final:
            decided.append(TaskResult(task=t, status="skipped", map_hash=found, map_stat=stat,
                                      previous=final[found]))
        else:
            to_run.append(dataclasses.replace(t, known=tuple(final.items())))
    return decided, to_run


def _map_bytes(spec: str) -> int:
    """Bytes of a map's files as the client sees them (0 where it cannot: built-ins, a
    cluster's file system); only orders the tasks."""
    try:
        return sum(p.stat().st_size for p in map_files(spec))
    except (OSError, ShrefInputError):
        return 0


def _utc() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _counts(o: SweepOutcome) -> dict:
    return {"computed": o.computed, "skipped": o.skipped, "failed": o.failed,
            "retried": o.retried}


def _count_skip(result: TaskResult, db: SweepDatabase, outcome: SweepOutcome,
                bar: SweepProgress) -> None:
    """Count a skipped task: done before, or failed for good before (still failed)."""
    if result.previous == "done":
        outcome.skipped += 1
        bar.skipped += 1
    else:  # unchanged content that failed for good before: still failed
        outcome.failed += 1
        bar.failed += 1
        outcome.failures.append({"map": result.task.map, "scene": result.task.scene,
                                 "error": "failed in an earlier run, content unchanged: "
                                          + (db.error(result.task_key) or "?")})


def _handle(result: TaskResult, db: SweepDatabase, executor: Executor, outcome: SweepOutcome,
            bar: SweepProgress, run_id: int, max_attempts: int) -> None:
    """Commit one result with the run's counts (one transaction); resubmit a failed
    attempt that has retries left."""
    task = result.task
    if result.status == "skipped":
        _count_skip(result, db, outcome, bar)
        db.make_current(result, run_id=run_id, counts=_counts(outcome))
    elif result.status == "done":
        attempts = db.attempts(result.task_key) + 1
        outcome.computed += 1
        bar.done += 1
        db.record(result, run_id=run_id, attempts=attempts, counts=_counts(outcome))
    else:
        attempts = db.attempts(result.task_key) + 1
        retry = result.error_kind == "error" and attempts < max_attempts
        if retry:
            outcome.retried += 1
            bar.retried += 1
        else:
            outcome.failed += 1
            bar.failed += 1
            outcome.failures.append({"map": task.map, "scene": task.scene,
                                     "error": result.error})
        db.record(result, run_id=run_id, attempts=attempts, counts=_counts(outcome))
        if retry:
            bar.message(f"sweep: retrying ({attempts}/{max_attempts - 1} failed) "
                        f"{task.name}: {result.error}")
            executor.submit(dataclasses.replace(task, attempt=attempts + 1))
    bar.update()
