"""The runner in one process (``scheduler="serial"``): resume, changed maps, retries, the lock.

The same bookkeeping runs for Dask executors; ``test_robustness.py`` kills real Dask
workers and clients.
"""

from __future__ import annotations

import pytest

import shref.measure.run as measure_run
from shref.errors import ShrefInputError
from shref.sweep import SweepDatabase, run_sweep
from shref.sweep.runner import folder_lock

from .conftest import SCENES, lobe_maps, tiny_settings, write_map


def _sweep(maps, out, **kw):
    return run_sweep(maps, [tiny_settings(s) for s in SCENES], out, scheduler="serial",
                     progress=False, summary=False, **kw)


def test_rerun_skips_everything_and_a_changed_map_is_measured_again(tmp_path):
    a = write_map(tmp_path / "a.exr", seed=1)
    b = write_map(tmp_path / "b.exr", seed=2)
    maps = [str(a), str(b), lobe_maps(1)[0]]
    first = _sweep(maps, tmp_path / "s")
    assert (first.computed, first.skipped, first.failed) == (6, 0, 0)
    again = _sweep(maps, tmp_path / "s")
    assert (again.computed, again.skipped, again.failed) == (0, 6, 0)

    old = {t["task_key"]: t for t in SweepDatabase(tmp_path / "s", readonly=True).tasks()}
    write_map(a, seed=3)  # the artist edited a.exr
    edited = _sweep(maps, tmp_path / "s")
    assert (edited.computed, edited.skipped) == (2, 4)
    db = SweepDatabase(tmp_path / "s", readonly=True)
    current = db.tasks()
    assert len(current) == 6 and {t["task_key"] for t in current} - set(old) == {
        t["task_key"] for t in current if t["map"] == str(a)}
    history = [t for t in db.tasks(current=False) if t["current"] == 0]
    assert sorted(t["map"] for t in history) == [str(a)] * 2  # the old content is kept
    unchanged = [t for t in current if t["map"] != str(a)]
    assert all(t["run_id"] == 1 and t["finished_utc"] == old[t["task_key"]]["finished_utc"]
               for t in unchanged)  # not recomputed
    runs = db.runs()
    assert [(r["status"], r["computed"], r["skipped"]) for r in runs] == [
        ("finished", 6, 0), ("finished", 0, 6), ("finished", 2, 4)]


def test_transient_failures_are_retried_then_recorded(tmp_path, monkeypatch):
    real = measure_run.measure
    calls = {"n": 0}

    def flaky(settings, **kw):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("transient trouble")
        return real(settings, **kw)

    monkeypatch.setattr(measure_run, "measure", flaky)
    out = run_sweep(lobe_maps(2), tiny_settings(), tmp_path / "s", scheduler="serial",
                    progress=False, summary=False)
    assert (out.computed, out.retried, out.failed) == (2, 1, 0)
    tasks = SweepDatabase(tmp_path / "s", readonly=True).tasks()
    assert sorted(t["attempts"] for t in tasks) == [1, 2]
    assert all(t["status"] == "done" and t["error"] is None for t in tasks)

    def broken(settings, **kw):
        raise RuntimeError("always broken")

    monkeypatch.setattr(measure_run, "measure", broken)
    out = run_sweep(lobe_maps(1), tiny_settings("occlusion"), tmp_path / "s2",
                    scheduler="serial", progress=False, summary=False, retries=2)
    assert (out.computed, out.retried, out.failed, out.exit_code) == (0, 2, 1, 1)
    [task] = SweepDatabase(tmp_path / "s2", readonly=True).tasks()
    assert (task["status"], task["attempts"]) == ("failed", 3)
    assert "always broken" in task["error"] and "RuntimeError" in task["traceback"]
    again = run_sweep(lobe_maps(1), tiny_settings("occlusion"), tmp_path / "s2",
                      scheduler="serial", progress=False, summary=False, retries=2)
    assert (again.computed, again.retried, again.failed) == (0, 0, 1)  # out of retries
    assert "always broken" in again.failures[0]["error"]


def test_bad_maps_fail_once_and_the_others_are_measured(tmp_path):
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"v/1\x01" + b"\0" * 64)
    out = _sweep([str(bad), lobe_maps(1)[0]], tmp_path / "s")
    assert (out.computed, out.failed, out.retried) == (2, 2, 0)
    assert all("bad.exr" in f["error"] for f in out.failures)
    failed = SweepDatabase(tmp_path / "s", readonly=True).tasks(status="failed")
    assert {(t["error_kind"], t["attempts"]) for t in failed} == {("input", 1)}


def test_one_writer_per_folder(tmp_path):
    with folder_lock(tmp_path / "s"):
        with pytest.raises(ShrefInputError, match=r"another sweep is writing.*pid"):
            _sweep(lobe_maps(1), tmp_path / "s")
    assert _sweep(lobe_maps(1), tmp_path / "s").computed == 2  # released
