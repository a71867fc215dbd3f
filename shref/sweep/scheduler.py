"""Where sweep tasks run: Dask distributed (a local cluster or an existing one), or in-process.

``--scheduler`` values (:func:`parse_scheduler`):

``local``
    A :class:`distributed.LocalCluster` on this machine: one worker process per CPU
    (:func:`~shref.sweep.task.cpu_count`), one task at a time each, Dr.Jit with one thread
    per worker, so that the workers together use every core once and never oversubscribe.
``local:N``
    The same with N worker processes; Dr.Jit gets ``cpus // N`` threads each. N is at
    most :data:`MAX_WORKERS_PER_CPU` times the CPUs (more is refused: thousands of worker
    processes of ~0.3 GiB each only thrash).
``tcp://HOST:PORT``
    Connect to a running Dask scheduler (``dask scheduler`` / ``dask worker``, see
    ``docs/sweep.md``): the same command runs on a cluster. Dr.Jit threads per worker are
    ``cpus // (Dask threads on that host)`` unless ``--drjit-threads`` says otherwise.
``serial``
    No Dask: the tasks run one after another in this process, with Dr.Jit's default
    threads (the throughput baseline of ``shref bench``, and easy to debug).

Every executor has the same small interface (:class:`Executor`): ``submit`` a
:class:`~shref.sweep.task.SweepTask`, ``wait`` for finished ones, count ``running``
ones, ``close``. The Dask executor asks its workers once a second which of its tasks
they are executing and for how long (:func:`~shref.sweep.task.executing`): that is the
``running`` count (never more than the workers' threads; tasks queued on a worker are
not running), and a task executing longer than ``task_timeout`` is failed with a
:class:`~shref.sweep.task.TaskTimeout` and its worker restarted (Dask cannot stop a
thread; restarting the process is the only way to free it). Dask's own handling of a
dead worker is narrowed for local clusters:
``allowed-failures = 0`` (a task whose worker dies is reported at once, as
:class:`distributed.KilledWorker`, and the sweep's bounded retries decide: every attempt
is then counted in the database) and ``worker-saturation = 1.0`` (a worker holds only the
task it runs, so a dying worker takes no queued task with it); its workers start without
Dask's ``MALLOC_TRIM_THRESHOLD_`` (:data:`WORKER_ENVIRON`), forked from a fork server
that ignores SIGINT, so that a Ctrl-C is the client's alone (:mod:`shref.sweep._interrupts`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import re
import time
from collections import Counter

from ..errors import ShrefInputError
from .task import SweepTask, TaskResult, TaskTimeout, cpu_count, executing, run_task

__all__ = ["SchedulerSpec", "parse_scheduler", "Executor", "SerialExecutor", "DaskExecutor",
           "open_executor", "check_memory_limit", "WORKER_ENVIRON", "MAX_WORKERS_PER_CPU",
           "MIN_WORKER_MEMORY"]

#: Times a task lost with a worker restarted for another task's timeout is run again
#: without an attempt counted (after that its losses count as attempts)
_RERUNS = 3

#: ``local:N`` allows N up to this many workers per CPU (:func:`~shref.sweep.task.cpu_count`):
#: a few more workers than cores can hide I/O, thousands only thrash.
MAX_WORKERS_PER_CPU = 4

#: The smallest ``--memory-limit`` of a local worker (bytes): a worker holds ~0.3 GiB with
#: Mitsuba loaded before its first task, and a task on a 1K map peaks at ~0.47 GiB
#: (docs/scaling.md); Dask's nanny restarts a worker at 95 % of its limit, so below this
#: no task can ever finish (the workers restart forever).
MIN_WORKER_MEMORY = 512 * 2**20

#: Environment of the worker processes of a local cluster: Dask's default less its
#: ``MALLOC_TRIM_THRESHOLD_``, which turns off glibc's adaptive mmap threshold and makes
#: every large numpy temporary a fresh mmap: the metrics of a task took 2-3x longer with it
#: (docs/scaling.md). BLAS stays single-threaded, as Dask sets it.
WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}

_TCP = re.compile(r"^(tcp|tls|ucx|inproc)://[^\s/]+(:\d+)?/?$")


@dataclasses.dataclass(frozen=True)
class SchedulerSpec:
    """A parsed ``--scheduler``: ``kind`` ``serial``, ``local`` or ``address``."""

    kind: str
    workers: int | None = None
    address: str | None = None

    def __str__(self) -> str:
        if self.kind == "local":
            return "local" if self.workers is None else f"local:{self.workers}"
        return self.address if self.kind == "address" else self.kind


def parse_scheduler(text: str) -> SchedulerSpec:
    """``serial``, ``local``, ``local:N`` or ``tcp://HOST:PORT`` (module docstring)."""
    text = str(text).strip()
    if text == "serial":
        return SchedulerSpec("serial")
    if text == "local":
        return SchedulerSpec("local")
    m = re.fullmatch(r"local:(\d+)", text)
    if m:
        n, cpus = int(m.group(1)), cpu_count()
        if not 1 <= n <= MAX_WORKERS_PER_CPU * cpus:
            raise ShrefInputError(f"--scheduler local:{n}: N must be 1 to "
                                  f"{MAX_WORKERS_PER_CPU * cpus} ({MAX_WORKERS_PER_CPU} worker "
                                  f"processes per CPU, {cpus} CPUs here)")
        return SchedulerSpec("local", workers=n)
    if _TCP.match(text):
        return SchedulerSpec("address", address=text.rstrip("/"))
    raise ShrefInputError(f"--scheduler must be local, local:N, tcp://HOST:PORT or serial, "
                          f"got {text!r}")


def check_memory_limit(memory_limit: str | None) -> str | None:
    """A local worker's memory limit as Dask reads it (``12GiB``, a byte count, a fraction
    of the machine, ``auto``; ``0`` none), refused when Dask cannot parse it or it is below
    :data:`MIN_WORKER_MEMORY`; returns it unchanged."""
    if memory_limit is None:
        return None
    import logging

    from dask.utils import format_bytes
    from distributed.worker_memory import parse_memory_limit

    try:
        limit = parse_memory_limit(memory_limit, 1, logger=logging.getLogger(__name__))
    except (ValueError, TypeError) as exc:
        raise ShrefInputError(f"--memory-limit {memory_limit!r} is not a memory size "
                              f"({exc})") from None
    if limit is not None and limit < MIN_WORKER_MEMORY:
        raise ShrefInputError(
            f"--memory-limit {memory_limit} ({format_bytes(limit)}) cannot hold one task: a "
            f"worker needs at least {format_bytes(MIN_WORKER_MEMORY)} (about 0.45 GiB plus "
            "85 bytes per texel of the map, docs/scaling.md)")
    return memory_limit


class Executor:
    """Runs tasks somewhere; results come back through :meth:`wait`."""

    description = ""
    dashboard: str | None = None
    workers = 1

    def submit(self, task: SweepTask) -> object:
        """Queue ``task``; returns a handle that :meth:`wait` gives back with its result."""
        raise NotImplementedError

    def submit_all(self, tasks: list[SweepTask]) -> None:
        """Queue many tasks at once (in order)."""
        for task in tasks:
            self.submit(task)

    def wait(self, timeout: float) -> list[tuple[object, TaskResult | BaseException]]:
        """Finished tasks ``(handle, result)``, waiting up to ``timeout`` s for the first;
        the result is an exception when the task could not run at all (a dead worker)."""
        raise NotImplementedError

    def running(self) -> int:
        """Tasks being computed now."""
        raise NotImplementedError

    def pending(self) -> int:
        """Tasks submitted and not yet returned by :meth:`wait`."""
        raise NotImplementedError

    def close(self) -> None:
        """Stop everything (cancel what is queued)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(Executor):
    """Tasks run in this process, one per :meth:`wait` call, in submission order."""

    description = "serial (this process)"

    def __init__(self, *, variant: str | None = None, drjit_threads: int | None = None):
        self._queue: list[SweepTask] = []
        self._variant = variant
        self._threads = drjit_threads
        self._busy = False

    def submit(self, task: SweepTask) -> object:
        self._queue.append(task)
        return task

    def wait(self, timeout: float) -> list[tuple[object, TaskResult | BaseException]]:
        if not self._queue:
            return []
        task = self._queue.pop(0)
        self._busy = True
        try:
            return [(task, run_task(task, variant=self._variant, drjit_threads=self._threads))]
        finally:
            self._busy = False

    def running(self) -> int:
        return int(self._busy)

    def pending(self) -> int:
        return len(self._queue) + int(self._busy)


class DaskExecutor(Executor):
    """Tasks run on Dask distributed (module docstring).

    Parameters
    ----------
    spec
        ``local`` / ``local:N`` (a :class:`distributed.LocalCluster` is started and closed
        with this executor) or an address (an existing scheduler; only this client's
        tasks are cancelled on close).
    variant, drjit_threads
        Passed to :func:`~shref.sweep.task.run_task` on the workers.
    dashboard_address
        Where a local cluster serves its dashboard (``":8787"``, ``":0"`` for any free
        port, None for none).
    memory_limit
        Memory of each local worker (``"12GiB"``; Dask's nanny restarts a worker that
        passes 95 % of it); default Dask's: the machine's memory / workers.
    task_timeout
        Seconds a task may execute before it is failed and its worker restarted (module
        docstring); None: no limit.
    """

    #: seconds between two polls of what the workers execute
    POLL_S = 1.0

    def __init__(self, spec: SchedulerSpec, *, variant: str | None = None,
                 drjit_threads: int | None = None, dashboard_address: str | None = ":8787",
                 memory_limit: str | None = None, task_timeout: float | None = None):
        import dask
        from distributed import Client, LocalCluster

        self._cluster = None
        self._config = None
        self._futures: dict = {}
        self._variant = variant
        self._threads = drjit_threads
        self._polled = 0.0
        self._running = 0
        self._timeout = task_timeout
        self._expired: list[tuple[object, TaskResult | BaseException]] = []
        # tasks lost with a worker restarted for another task's timeout: their keys as
        # seen on it, the workers restarted, and how often each task was run again
        self._bystanders: set = set()
        self._restarted: set = set()
        self._reruns: Counter = Counter()
        try:
            if spec.kind == "local":
                n = spec.workers or cpu_count()
                if drjit_threads is None:
                    self._threads = max(1, cpu_count() // n)
                # read by the nannies at every worker (re)start: set while this
                # executor lives (close() restores Dask's)
                self._config = dask.config.set({
                    "distributed.nanny.pre-spawn-environ": WORKER_ENVIRON,
                    "distributed.worker.multiprocessing-method": "forkserver"})
                with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                      "distributed.scheduler.worker-saturation": 1.0}):
                    # dashboard_address=None alone still serves the dashboard on :8787
                    # (distributed 2026.11: None means the default port); no dashboard
                    # takes dashboard=False, and ":0" keeps the scheduler's remaining HTTP
                    # routes (/health) off the fixed port
                    off = {} if dashboard_address is not None else {
                        "scheduler_kwargs": {"dashboard": False}}
                    from . import _interrupts

                    try:  # Ctrl-C is the client's to handle (shref.sweep._interrupts)
                        with _interrupts.sigint_deferred():
                            _interrupts.start_forkserver(WORKER_ENVIRON)
                            self._cluster = LocalCluster(
                                n_workers=n, threads_per_worker=1, processes=True,
                                dashboard_address=dashboard_address or ":0",
                                memory_limit=memory_limit or "auto", **off)
                            self.client = Client(self._cluster)
                            self.client.register_plugin(_interrupts.IgnoreInterrupts())
                    except KeyboardInterrupt:  # pressed while the cluster started
                        self.close()
                        raise
                self.description = f"local Dask cluster, {n} worker processes"
            else:
                if memory_limit is not None:
                    raise ShrefInputError("--memory-limit is for local clusters; give an "
                                          "existing cluster's workers --memory-limit")
                self.client = Client(spec.address, timeout="30s")
                self.description = f"Dask scheduler {spec.address}"
        except OSError as exc:
            self.close()
            raise ShrefInputError(f"cannot reach the Dask scheduler {spec}: {exc}") from None
        except ValueError as exc:  # a memory limit Dask cannot parse
            self.close()
            raise ShrefInputError(f"bad local cluster setting: {exc}") from None
        info = self.client.scheduler_info()
        workers = info.get("workers", {})
        self.workers = sum(w.get("nthreads", 1) for w in workers.values()) or 1
        hosts: Counter = Counter()
        for w in workers.values():
            hosts[w.get("host", "")] += w.get("nthreads", 1)
        self._threads_by_host = dict(hosts)
        # a local cluster started with dashboard_address=None serves none; Dask's
        # dashboard_link would still format a link from its config template
        self.dashboard = (None if spec.kind == "local" and dashboard_address is None
                          else self._dashboard_link())

    def _dashboard_link(self) -> str | None:
        try:
            import bokeh  # noqa: F401  (the dashboard needs it)
        except ImportError:
            return None
        try:
            return self.client.dashboard_link
        except (KeyError, AttributeError):
            return None

    def submit(self, task: SweepTask) -> object:
        import uuid

        future = self.client.submit(run_task, task, variant=self._variant,
                                    drjit_threads=self._threads,
                                    threads_by_host=self._threads_by_host, pure=False,
                                    key=f"shref-sweep-{uuid.uuid4().hex}")
        self._futures[future] = task
        return task

    def submit_all(self, tasks: list[SweepTask]) -> None:
        """All tasks in one graph update: Dask then sees one large group of independent
        ("root-ish") tasks and queues them on the scheduler, handing each worker a task
        only when it has a free thread (with ``worker-saturation = 1.0``), so a worker
        that dies holds only the task it runs."""
        import uuid

        if not tasks:
            return
        futures = self.client.map(run_task, tasks, variant=self._variant,
                                  drjit_threads=self._threads,
                                  threads_by_host=self._threads_by_host, pure=False,
                                  key=[f"shref-sweep-{uuid.uuid4().hex}" for _ in tasks])
        self._futures.update(zip(futures, tasks, strict=True))

    def wait(self, timeout: float) -> list[tuple[object, TaskResult | BaseException]]:
        from distributed import wait

        self._poll()
        out, self._expired = self._expired, []
        if not self._futures:
            return out
        try:
            done, _ = wait(list(self._futures), timeout=0 if out else timeout,
                           return_when="FIRST_COMPLETED")
        except TimeoutError:
            return out
        for future in done:
            task = self._futures.pop(future)
            try:
                out.append((task, future.result()))
            except Exception as exc:  # noqa: BLE001  (a dead worker, a cancelled task)
                if self._lost_to_a_restart(future.key, exc, task):
                    self.submit(task)  # again, no attempt counted
                else:
                    out.append((task, exc))
            future.release()
        return out

    def _lost_to_a_restart(self, key, exc: BaseException, task: SweepTask) -> bool:
        """True when ``exc`` is the task's loss with a worker restarted for another
        task's timeout (seen on it then, or a KilledWorker naming it as the last worker:
        a task assigned to it between the look and the restart); at most
        :data:`_RERUNS` times a task, so that no loss repeats without end."""
        last = getattr(getattr(exc, "last_worker", None), "address", None)
        ours = key in self._bystanders or (type(exc).__name__ == "KilledWorker"
                                           and last in self._restarted)
        self._bystanders.discard(key)
        ident = (task.map, task.settings_key)
        if not ours or self._reruns[ident] >= _RERUNS:
            return False
        self._reruns[ident] += 1
        return True

    def _poll(self) -> None:
        """Once per :attr:`POLL_S`: which of our tasks execute where, and for how long
        (:func:`~shref.sweep.task.executing` on every worker); time out the overdue."""
        now = time.monotonic()
        if now - self._polled < self.POLL_S or not self._futures:
            return
        self._polled = now
        by_key = {f.key: f for f in self._futures}
        try:
            ages = self.client.run(executing, on_error="ignore")
        except Exception:  # noqa: BLE001  (a worker gone mid-poll: the next poll sees)
            return
        self._running = sum(1 for a in ages.values() for k in a if k in by_key)
        if self._timeout is None:
            return
        overdue = [(by_key[k], worker, age) for worker, running in ages.items()
                   for k, age in running.items() if k in by_key and age > self._timeout]
        if not overdue:
            return
        tasks = {f.key: self._futures.pop(f) for f, _, _ in overdue}
        restart = sorted({worker for _, worker, _ in overdue})
        self._restarted.update(restart)
        # the other tasks of ours on those workers (queued there, or running beside the
        # overdue one) are lost with the restart through no fault of theirs: run again
        # without counting an attempt (wait())
        with contextlib.suppress(Exception):
            processing = self.client.processing(workers=restart)
            self._bystanders |= {k for keys in processing.values() for k in keys
                                 if k in by_key and k not in tasks}
        with _quiet():  # Dask's warnings about the cancel and the restart it asked for
            from ._interrupts import quiet_logging

            with contextlib.suppress(Exception):
                self.client.run(quiet_logging, workers=restart, on_error="ignore")
            self.client.cancel([f for f, _, _ in overdue], force=True)
            try:
                status = self.client.restart_workers(restart, timeout=120,
                                                     raise_for_error=False)
            except Exception as exc:  # noqa: BLE001  (no nanny: the thread stays stuck)
                status = {w: f"not restarted ({type(exc).__name__})" for w in restart}
        for future, worker, age in overdue:
            how = ("its worker was restarted" if status.get(worker) == "OK" else
                   f"its worker could not be restarted: {status.get(worker)}")
            self._expired.append((tasks[future.key], TaskTimeout(
                f"timed out: the task ran {age:.1f} s, longer than --task-timeout "
                f"{self._timeout:g} s ({how}; not retried in this run)")))
        self._running = max(0, self._running - len(overdue))

    def running(self) -> int:
        """Tasks executing on a worker thread now (at the last poll; none once none is
        pending)."""
        return min(self._running, len(self._futures))

    def pending(self) -> int:
        return len(self._futures)

    def close(self) -> None:
        """Cancel what is left and close; tasks left (Ctrl-C, an error) are cancelled with
        Dask's logging quietened (its warnings about the cancelled tasks and the workers
        stopped under them say nothing the sweep does not)."""
        futures = list(getattr(self, "_futures", {}))
        client = getattr(self, "client", None)
        if futures and self._cluster is not None and client is not None:
            from ._interrupts import quiet_logging

            with contextlib.suppress(Exception):
                client.run(quiet_logging, on_error="ignore")
        with _quiet() if futures else contextlib.nullcontext():
            if client is not None:
                try:
                    if futures:
                        client.cancel(futures, force=True)
                finally:
                    client.close()
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None
            if self._config is not None:
                self._config.__exit__(None, None, None)
                self._config = None


@contextlib.contextmanager
def _quiet():
    """Only critical messages from Dask's loggers in this process (its scheduler and
    nannies, for a local cluster) while the sweep stops what it asked Dask to stop."""
    import logging

    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(level)


def open_executor(spec: SchedulerSpec | str, *, variant: str | None = None,
                  drjit_threads: int | None = None, dashboard_address: str | None = ":8787",
                  memory_limit: str | None = None,
                  task_timeout: float | None = None) -> Executor:
    """The executor of ``spec`` (a :class:`SchedulerSpec` or its text); ``task_timeout``
    applies to Dask executors only (a task of ``serial`` runs in this process, where a
    hang cannot be cut off)."""
    if isinstance(spec, str):
        spec = parse_scheduler(spec)
    if spec.kind == "serial":
        if memory_limit is not None:
            raise ShrefInputError("--memory-limit is for local Dask clusters, not serial")
        return SerialExecutor(variant=variant, drjit_threads=drjit_threads)
    return DaskExecutor(spec, variant=variant, drjit_threads=drjit_threads,
                        dashboard_address=dashboard_address,
                        memory_limit=check_memory_limit(memory_limit),
                        task_timeout=task_timeout)
