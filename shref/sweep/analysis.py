"""What a finished sweep cost, and whether two sweeps computed the same numbers.

:func:`run_costs` reads the tasks one run computed and returns, in seconds:

* per task: mean and percentiles of the worker's own time (``task_s``: hashing, reading
  and projecting the map, rendering, measuring) and of its parts;
* ``span_s``: first task start to last task end (worker clocks);
* ``dispatch_gap_s``: per worker, the mean idle time between the end of one task and the
  start of its next one: what the scheduler costs per task (sending the result, choosing
  and sending the next task, unpickling it), measured where it is paid;
* ``overhead_fraction``: that gap over the mean task time — the scheduler overhead per
  task;
* ``peak_rss_mib``: the largest resident set of a process that ran tasks.

:func:`compare_results` pairs the rows of two databases by (map, content hash, scene,
settings, prediction, reference) and counts those whose metrics differ in any bit.
"""

from __future__ import annotations

import json
from datetime import datetime
from os import PathLike

import numpy as np

from .database import SweepDatabase
from .rows import metric_columns

__all__ = ["run_costs", "compare_results"]


def _time(text: str) -> float:
    return datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").timestamp()


def run_costs(location: str | PathLike, run_id: int | None = None) -> dict:
    """Costs of the tasks computed by run ``run_id`` (default: the last run)."""
    with SweepDatabase(location, readonly=True) as db:
        runs = db.runs()
        run = runs[-1] if run_id is None else next(r for r in runs if r["run_id"] == run_id)
        tasks = [t for t in db.tasks(current=False, status="done")
                 if t["run_id"] == run["run_id"]]
    if not tasks:
        return {"run_id": run["run_id"], "tasks": 0}
    starts = np.array([_time(t["started_utc"]) for t in tasks])
    ends = np.array([_time(t["finished_utc"]) for t in tasks])
    task_s = np.array([t["task_s"] for t in tasks])
    gaps = []
    for pid in {t["pid"] for t in tasks}:
        mine = sorted((s, e) for s, e, t in zip(starts, ends, tasks, strict=True)
                      if t["pid"] == pid)
        gaps += [b[0] - a[1] for a, b in zip(mine, mine[1:], strict=False)]
    parts = {k: float(np.mean([t[k] for t in tasks if t[k] is not None] or [np.nan]))
             for k in ("hash_s", "project_s", "render_s", "metrics_s", "cpu_s")}
    by_scene = {}
    for scene in sorted({t["scene"] for t in tasks}):
        by_scene[scene] = float(np.mean([t["task_s"] for t in tasks if t["scene"] == scene]))
    gap = float(np.mean(gaps)) if gaps else None
    return {
        "run_id": run["run_id"], "tasks": len(tasks), "wall_s": run["wall_s"],
        "workers": len({t["pid"] for t in tasks}),
        "task_s_mean": float(task_s.mean()), "task_s_median": float(np.median(task_s)),
        "task_s_max": float(task_s.max()), "task_s_sum": float(task_s.sum()),
        "task_s_by_scene": by_scene, **{f"{k}_mean": v for k, v in parts.items()},
        "span_s": float(ends.max() - starts.min()),
        "dispatch_gap_s": gap, "dispatch_gaps": len(gaps),
        "overhead_fraction": None if gap is None else gap / float(task_s.mean()),
        "peak_rss_mib": max((t["peak_rss_mib"] or 0.0) for t in tasks),
    }


def _rows(db: SweepDatabase) -> dict:
    cols = ("map", "map_hash", "scene", "settings_key", "prediction", "reference",
            *metric_columns(), "noise_floor", "corrected_resolution", "metrics_json")
    out = {}
    for r in db.results(columns=cols):
        key = tuple(r[c] for c in cols[:6])
        out[key] = tuple(r[c] for c in cols[6:-1]) + (json.loads(r["metrics_json"]),)
    return out


def compare_results(a: str | PathLike, b: str | PathLike) -> dict:
    """``{"rows": n paired, "only_a": .., "only_b": .., "different": .., "example": key}``:
    rows of the two sweeps' current results compared value by value (exact)."""
    with SweepDatabase(a, readonly=True) as da, SweepDatabase(b, readonly=True) as dbb:
        ra, rb = _rows(da), _rows(dbb)
    both = ra.keys() & rb.keys()
    different = [k for k in both if ra[k] != rb[k]]
    return {"rows": len(both), "only_a": len(ra.keys() - rb.keys()),
            "only_b": len(rb.keys() - ra.keys()), "different": len(different),
            "example": list(different[0]) if different else None}
