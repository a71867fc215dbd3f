"""The live state of a sweep: a tqdm bar on a terminal, a status line now and then in logs.

Shown: tasks finished of planned, and of them measured (``done``), already in the
database (``skipped``), ``failed``; tasks ``running`` now; the ETA. The ETA counts only
the tasks still to *measure* (those the database does not already hold in their current
settings) at the rate measured ones have finished so far in this run, so that the fast
skips at the start of a resumed sweep do not make it look short.
"""

from __future__ import annotations

import sys
import time

__all__ = ["SweepProgress", "format_duration"]


def format_duration(seconds: float | None) -> str:
    """``1h02m``, ``3m05s``, ``12s``, or ``?`` when unknown."""
    if seconds is None or seconds != seconds or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{(s % 3600) // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class SweepProgress:
    """Counts and their display (module docstring).

    Parameters
    ----------
    planned
        Tasks in this run.
    to_measure
        Of them, those not already in the database (the ETA's work).
    workers
        Tasks that can run at once.
    enabled
        Show anything at all.
    stream
        Where to write (default stderr); a terminal gets a bar, anything else a line every
        ``log_interval`` seconds.
    """

    def __init__(self, planned: int, *, to_measure: int, workers: int, enabled: bool = True,
                 stream=None, log_interval: float = 30.0):
        self.planned = planned
        self.to_measure = to_measure
        self.workers = workers
        self.done = self.skipped = self.failed = self.retried = self.running = 0
        self._stream = stream if stream is not None else sys.stderr
        self._start = time.monotonic()
        self._last_log = self._start
        self._log_interval = log_interval
        self._enabled = enabled
        self._bar = None
        self._logged_last = False
        if enabled and getattr(self._stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(total=planned, desc="sweep", unit="task", file=self._stream,
                             dynamic_ncols=True, bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                             "{n_fmt}/{total_fmt} [{elapsed}] {postfix}")

    @property
    def finished(self) -> int:
        return self.done + self.skipped + self.failed

    def eta(self) -> float | None:
        """Seconds left, from the rate of measured tasks (None before the first)."""
        if self.done == 0:
            return None
        elapsed = time.monotonic() - self._start
        left = max(0, self.to_measure - self.done)
        return left * elapsed / self.done

    def status(self) -> str:
        """``done 12 · skipped 3 · running 2 · failed 0 · ETA 4m10s``."""
        text = (f"done {self.done} · skipped {self.skipped} · running {self.running} · "
                f"failed {self.failed}")
        if self.retried:
            text += f" · retried {self.retried}"
        return text + f" · ETA {format_duration(self.eta())}"

    def update(self, *, running: int | None = None) -> None:
        """Redraw after the counts changed (or every few seconds)."""
        if running is not None:
            self.running = running
        if not self._enabled:
            return
        if self._bar is not None:
            self._bar.n = self.finished
            self._bar.set_postfix_str(self.status(), refresh=True)
            return
        now = time.monotonic()
        last = self.finished == self.planned and not self._logged_last
        if now - self._last_log >= self._log_interval or last:
            self._last_log = now
            self._logged_last = self._logged_last or last
            print(f"sweep: {self.finished}/{self.planned} tasks: {self.status()}",
                  file=self._stream, flush=True)

    def message(self, text: str) -> None:
        """A line that does not break the bar."""
        if not self._enabled:
            return
        if self._bar is not None:
            self._bar.write(text, file=self._stream)
        else:
            print(text, file=self._stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
