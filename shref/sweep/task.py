"""One sweep task: one (map, scene, settings) measured on a worker, and its identity.

A task is one :class:`~shref.measure.settings.RunSettings` (its ``envmap`` is the map, its
``scene`` the scene) handed to :func:`shref.measure.measure`: one reference render, and
every prediction ``measure`` adds (SH orders, windows, and the lighting models and
occlusion treatments the settings ask for), each against every reference. What travels
to the worker is the :class:`SweepTask` (a map *path* and the settings, a few hundred
bytes); the worker reads the map itself, so pixels never pass through the scheduler, and
sends back a :class:`TaskResult` of rows (:mod:`shref.sweep.rows`), a few tens of KiB.

Identity (:func:`settings_key`, :func:`task_key`): a task is the map path, the SHA-256 of
the map's content (:func:`shref.sweep.maps.map_content_hash`, computed on the worker) and
the settings key: the SHA-256 of the settings' JSON without the fields that do not change
what is computed (:data:`DECISION_FIELDS`: the metric and tolerance decisions are made
from the stored rows, and the render cache only saves time), plus the content of a
user's scene file and the shref version. A worker given the hashes already finished for
its (map, settings) (:attr:`SweepTask.known`) hashes the map and returns ``skipped``
without measuring when the content is unchanged.

Failures: every exception inside the task is caught and returned as a ``failed`` result
with its message and traceback. Bad input (:class:`~shref.errors.ShrefInputError`: an
unreadable map, a map lighting the scene black) is ``kind="input"``, deterministic, and
never retried; anything else (``kind="error"``) may be transient and is retried by the
runner a bounded number of times.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import socket
import time
import traceback
from datetime import datetime, timezone

from .._version import __version__
from ..errors import ShrefInputError
from ..measure.settings import RunSettings
from .maps import map_content_hash, map_stat
from .rows import floor_rows, measurement_rows

__all__ = ["SweepTask", "TaskResult", "TaskTimeout", "DECISION_FIELDS", "settings_key",
           "task_key", "run_task", "executing", "scene_content_hash", "cpu_count"]

#: Dask key -> ``time.monotonic()`` at its start, of the tasks executing in this process
#: now (a Dask worker): what the client's executor reads with ``Client.run(executing)``
#: to count running tasks and to time them out.
_EXECUTING: dict[str, float] = {}


class TaskTimeout(Exception):
    """A task ran past its sweep's ``--task-timeout`` (raised on the client)."""


def executing() -> dict[str, float]:
    """Dask key -> seconds it has been executing, of this worker process's sweep tasks."""
    now = time.monotonic()
    return {k: now - t for k, t in list(_EXECUTING.items())}

#: RunSettings fields left out of the settings key: they change decisions, not the rows
#: (``envmap`` is the map, identified by path and content hash instead)
DECISION_FIELDS = ("envmap", "metric", "tolerance", "cache")


def cpu_count() -> int:
    """CPUs this process may run on (the affinity mask, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def scene_content_hash(scene: str) -> str | None:
    """SHA-256 of a scene file and the files it references; None for a built-in scene
    (the shref version pins those)."""
    from ..reference.scenes import BUILTIN_SCENES, referenced_files, resolve_scene

    if scene in BUILTIN_SCENES:
        return None
    path = resolve_scene(scene)
    h = hashlib.sha256()
    for p in [path, *referenced_files(path)]:
        try:
            h.update(p.name.encode() + b"\0" + p.read_bytes())
        except OSError as exc:
            raise ShrefInputError(f"cannot read a scene file ({exc.strerror})", p) from None
    return h.hexdigest()


def settings_key(settings: RunSettings) -> str:
    """The SHA-256 (hex) identifying what a task computes, map aside (module docstring)."""
    doc = {k: v for k, v in settings.to_json().items() if k not in DECISION_FIELDS}
    doc["scene_content"] = scene_content_hash(settings.scene)
    doc["shref_version"] = __version__
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def task_key(map_spec: str, map_hash: str | None, key: str) -> str:
    """The SHA-256 (hex) of (map path, map content hash, settings key): a task's identity."""
    return hashlib.sha256(f"{map_spec}\0{map_hash or ''}\0{key}".encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class SweepTask:
    """What a worker needs to measure one (map, scene, settings).

    Attributes
    ----------
    settings
        The measurement; ``settings.envmap`` is the map (a path or ``builtin:`` spec).
    settings_key
        :func:`settings_key` of ``settings``.
    known
        ``(map content hash, status)`` pairs already in the database for this map and
        settings (``done``, or ``failed`` with no retries left): unchanged content is
        skipped.
    attempt
        1 for the first try, then 2, 3, ... (retries).
    """

    settings: RunSettings
    settings_key: str
    known: tuple[tuple[str, str], ...] = ()
    attempt: int = 1

    @property
    def map(self) -> str:
        return self.settings.envmap

    @property
    def scene(self) -> str:
        return self.settings.scene

    @property
    def name(self) -> str:
        """A short label for logs: ``scene <- map``."""
        return f"{self.scene} <- {self.map}"


@dataclasses.dataclass
class TaskResult:
    """What a worker sends back for one task.

    ``status`` is ``done`` (``rows`` and ``floors`` filled, ``decision_reference`` the
    reference the settings' decisions judge against, ``auto`` resolved), ``skipped``
    (the content hash was in ``known``; ``previous`` says whether as done or failed) or
    ``failed`` (``error``, ``error_kind`` ``"input"`` or ``"error"``, ``traceback``).
    ``map_stat`` is :func:`~shref.sweep.maps.map_stat` of the map taken before it was
    hashed (what the next resume compares).
    """

    task: SweepTask
    status: str
    map_hash: str | None = None
    map_stat: str | None = None
    rows: list = dataclasses.field(default_factory=list)
    floors: list = dataclasses.field(default_factory=list)
    timing: dict = dataclasses.field(default_factory=dict)
    #: how the reference was sampled (the measurement's ``sampling`` record)
    sampling: dict = dataclasses.field(default_factory=dict)
    environment: dict = dataclasses.field(default_factory=dict)
    started_utc: str = ""
    finished_utc: str = ""
    error: str | None = None
    error_kind: str | None = None
    traceback: str | None = None
    previous: str | None = None
    decision_reference: str | None = None

    @property
    def task_key(self) -> str:
        return task_key(self.task.map, self.map_hash, self.task.settings_key)


def _utc() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _peak_rss_mib() -> float | None:
    try:
        import resource
    except ImportError:  # not POSIX
        return None
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _dask_key() -> str | None:
    """The Dask key of the task running in this thread (None outside Dask)."""
    try:
        from distributed import get_worker

        return str(get_worker().get_current_task())
    except (ImportError, ValueError, KeyError):
        return None


def _dask_host() -> str | None:
    """The address host of the Dask worker running this task (None outside Dask)."""
    try:
        from distributed import get_worker

        return get_worker().address.split("://")[-1].rsplit(":", 1)[0]
    except (ImportError, ValueError):
        return None


def _configure(variant: str | None, drjit_threads: int | None,
               threads_by_host: dict | None) -> None:
    """Select the Mitsuba variant and Dr.Jit's thread count for this process."""
    from .._backend import select_variant

    select_variant(variant)
    import drjit as dr

    threads = drjit_threads
    if threads is None and threads_by_host is not None:
        # share this host's CPUs among the Dask threads running on it
        busy = threads_by_host.get(_dask_host() or "", 1)
        threads = max(1, cpu_count() // max(1, busy))
    if threads is not None and dr.thread_count() != threads:
        dr.set_thread_count(threads)


def _environment() -> dict:
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    return {"host": socket.gethostname(), "pid": os.getpid(), "worker": _dask_host(),
            "shref": __version__, "mitsuba": mi.__version__, "drjit": dr.__version__,
            "numpy": np.__version__, "python": platform.python_version(),
            "variant": mi.variant(), "drjit_threads": dr.thread_count(),
            "peak_rss_mib": _peak_rss_mib()}


def run_task(task: SweepTask, *, variant: str | None = None, drjit_threads: int | None = None,
             threads_by_host: dict | None = None) -> TaskResult:
    """Measure ``task`` here (on a Dask worker, or in-process for the serial runner).

    Parameters
    ----------
    task
        The task.
    variant
        Mitsuba variant (None: the fastest usable on this worker).
    drjit_threads
        Dr.Jit threads for this process; None: ``threads_by_host`` decides, or Dr.Jit's
        own default when that is None too.
    threads_by_host
        Worker host -> Dask threads on it: Dr.Jit gets ``cpus // threads`` so that
        concurrent tasks on one machine do not oversubscribe it.

    Never raises for a failing measurement: the result says ``failed``. On a Dask worker
    the task is listed in :func:`executing` while it runs.
    """
    key = _dask_key()
    if key is not None:
        _EXECUTING[key] = time.monotonic()
    try:
        return _run(task, variant=variant, drjit_threads=drjit_threads,
                    threads_by_host=threads_by_host)
    finally:
        if key is not None:
            _EXECUTING.pop(key, None)


def _run(task: SweepTask, *, variant: str | None, drjit_threads: int | None,
         threads_by_host: dict | None) -> TaskResult:
    from ..measure.run import measure

    started = _utc()
    t0, cpu0 = time.perf_counter(), time.process_time()
    result = TaskResult(task=task, status="failed", started_utc=started)
    try:
        before = result.map_stat = map_stat(task.map)  # before hashing: a change after
        result.map_hash = map_content_hash(task.map)    # it shows on the next resume
        t1 = time.perf_counter()
        result.timing["hash_s"] = t1 - t0
        previous = dict(task.known).get(result.map_hash)
        if previous is not None:
            result.status, result.previous = "skipped", previous
        else:
            _configure(variant, drjit_threads, threads_by_host)
            m = measure(task.settings, progress=False)
            if map_stat(task.map) != before:
                raise RuntimeError("the map file changed while it was measured; measure it "
                                   "again")
            result.rows = measurement_rows(m)
            result.floors = floor_rows(m)
            result.decision_reference = getattr(m, "decision_reference",
                                                task.settings.reference)
            result.timing.update({k: float(v) for k, v in m.timing.items()})
            result.sampling = dict(getattr(m, "sampling", {}) or {})
            result.status = "done"
            result.environment = _environment()
    except ShrefInputError as exc:
        result.error, result.error_kind = str(exc), "input"
        result.traceback = traceback.format_exc()
    except Exception as exc:  # noqa: BLE001  (any failure is recorded, then retried)
        result.error, result.error_kind = f"{type(exc).__name__}: {exc}", "error"
        result.traceback = traceback.format_exc()
    result.timing["task_s"] = time.perf_counter() - t0
    result.timing["cpu_s"] = time.process_time() - cpu0  # every thread of this process
    result.finished_utc = _utc()
    if not result.environment:
        result.environment = {"host": socket.gethostname(), "pid": os.getpid(),
                              "worker": _dask_host(), "shref": __version__,
                              "peak_rss_mib": _peak_rss_mib()}
    return result
