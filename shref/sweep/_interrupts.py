"""Ctrl-C belongs to the ``shref sweep`` client, not to the workers of its local cluster.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group: the client and
every worker process of its local cluster. The client handles it (commits what finished,
marks the run ``interrupted``, closes the cluster, prints one line); workers that took it
too would each print Dask's tracebacks. Their nannies live in the client and stop them on
close, so the workers need never see SIGINT:

* :func:`start_forkserver` starts multiprocessing's fork server with SIGINT ignored (the
  client ignores it for those milliseconds only): the cluster's workers are forked from
  it (``distributed.worker.multiprocessing-method = forkserver``) and inherit the
  ignored disposition from their first instruction on, through their imports (a signal
  blocked or handled instead would be reset: ``exec`` keeps only an ignored one). The
  fork server is started in the workers' environment (:data:`WORKER_ENVIRON` of
  :mod:`shref.sweep.scheduler`, as Dask's ``pre-spawn-environ`` would give them) and
  preloads Dask's imports, so workers start faster than spawned ones;
* :func:`sigint_deferred` holds a Ctrl-C of the client while the cluster starts and
  raises it once the cluster is up (closing a cluster whose workers are still being
  forked makes each of them fail with a traceback);
  The executor keeps that method for its lifetime, so the workers the nannies restart
  (a timeout, out of memory) are forked from it too;
* :class:`IgnoreInterrupts`, a worker plugin, ignores SIGINT in workers started any other
  way (a fork server this program had already started without SIGINT ignored);
  registered by name, it is set up again on every worker the cluster (re)starts;
* :func:`quiet_logging` runs on the workers before a cluster is closed under tasks still
  running: their warnings about the tasks cancelled under them say nothing the sweep
  does not.

Imported only when a cluster starts (it imports ``distributed``).
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

from distributed import WorkerPlugin

__all__ = ["IgnoreInterrupts", "quiet_io_loop_errors", "quiet_logging", "sigint_deferred",
           "start_forkserver"]


@contextlib.contextmanager
def sigint_deferred():
    """A SIGINT inside the block is raised (KeyboardInterrupt) when the block ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: pressed.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if pressed:
        raise KeyboardInterrupt


def start_forkserver(environ: dict) -> None:
    """Start the fork server of the local cluster's workers (module docstring) with
    ``environ`` set and SIGINT ignored; nothing if it runs already."""
    import multiprocessing.forkserver
    import os

    from distributed.utils import get_mp_context

    get_mp_context()  # under multiprocessing-method = forkserver: Dask's preload list
    os.environ.update({k: str(v) for k, v in environ.items()})  # as the nanny does
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def quiet_io_loop_errors():
    """Within the block, the client's ``tornado.application`` logger (Dask's IO loop)
    shows only critical messages: a Ctrl-C that lands inside one of Dask's synchronous
    calls leaves a callback that fails on the loop thread and logs a traceback there
    (``NameError ... 'future'`` in ``distributed.utils.sync``, seen about once in four
    interrupts), after the sweep has already said in one line that it was interrupted."""
    logger = logging.getLogger("tornado.application")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(level)


def quiet_logging() -> None:
    """Only critical messages from Dask in this process from now on."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


class IgnoreInterrupts(WorkerPlugin):
    """``SIGINT`` ignored in the worker process (module docstring)."""

    name = "shref-ignore-interrupts"

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
