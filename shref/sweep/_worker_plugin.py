"""The Dask worker plugin of the local clusters a sweep starts: workers ignore Ctrl-C.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group: the ``shref
sweep`` client and every worker process of its local cluster. The client handles it
(commits what finished, marks the run ``interrupted``, closes the cluster, one line);
workers that took it too would each print Dask's tracebacks. Their nannies live in the
client and stop them on close, so the workers can ignore SIGINT. Registered by name, the
plugin is set up again on every worker the cluster (re)starts. :func:`quiet_logging`
runs on the workers before a cluster is closed under tasks still running (after Ctrl-C):
their warnings about the tasks cancelled under them say nothing the sweep does not.
Imported only when a cluster starts (it imports ``distributed``).
"""

from __future__ import annotations

import logging
import signal
import threading

from distributed import WorkerPlugin

__all__ = ["IgnoreInterrupts", "quiet_logging"]


def quiet_logging() -> None:
    """Only critical messages from Dask in this process from now on."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


class IgnoreInterrupts(WorkerPlugin):
    """``SIGINT`` ignored in the worker process (module docstring)."""

    name = "shref-ignore-interrupts"

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
