"""Sweeps on a real Dask LocalCluster: exactly the serial metrics, and kills lose nothing.

* a sweep on Dask stores exactly (bit for bit) the metrics ``shref.measure`` computes in
  this process with the render cache off (so the renders are independent), for built-in
  maps and for real maps of ``../shared/data`` (a 1k Radiance lat-long file,
  an OpenEXR cube) on two scenes, SH orders 0-8 (``shref bench``
  case ``sweep_throughput`` checks the whole library at the default settings the same
  way);
* ``kill -9`` of a worker in the middle of a task: that task alone is retried, once, and
  every task is committed exactly once;
* Ctrl-C (SIGINT) of the ``shref sweep`` client (on an existing cluster, ``tcp://``) and
  ``kill -9`` of the client (with its own ``--scheduler local:2`` cluster): every task
  committed before stays, untouched, the database is intact, the killed client's workers
  go away, and re-running the command (the database does not care where tasks run)
  measures exactly the tasks that were not committed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone

import pytest

from shref.measure import measure
from shref.measure.names import METRICS, metric_value
from shref.sweep import SweepDatabase, run_sweep
from shref.sweep.task import cpu_count

from .conftest import SCENES, lobe_maps, rows_per_task, tiny_settings


def _address(cluster) -> str:
    return cluster.scheduler_address


def _assert_same_as_serial(folder, *, check_tasks=None):
    """Every stored metric equals an in-process measure() with no render cache."""
    db = SweepDatabase(folder, readonly=True)
    tasks = db.tasks(status="done")
    for t in tasks if check_tasks is None else tasks[:check_tasks]:
        settings = tiny_settings().replace(**{k: v for k, v in json.loads(
            t["settings_json"]).items() if k in ("scene", "envmap", "orders")}, cache=False)
        m = measure(settings, progress=False)
        rows = list(db.results(where="task_key = ?", args=(t["task_key"],)))
        assert len(rows) == len(m.predictions) * len(m.references)
        for r in rows:
            metrics = m.metrics[r["prediction"]][r["reference"]]
            for name in METRICS:
                value = metric_value(name, metrics)
                assert r[name] == value or (r[name] is None and value != value), \
                    (t["map"], t["scene"], r["prediction"], name)
            assert json.loads(r["metrics_json"]) == json.loads(json.dumps(metrics))
            assert r["noise_floor"] == m.noise_floor[r["reference"]]["relative_rmse_mean"]
    return tasks


def test_worker_killed_mid_task_loses_nothing(dask_cluster, tmp_path):
    maps = lobe_maps(4)
    killed = []

    def kill_a_busy_worker(result, executor):
        if killed or result.status != "done":
            return
        client = executor.client
        for _ in range(200):  # until a worker is running one of our tasks
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append((pid, datetime.now(timezone.utc)
                               .strftime("%Y-%m-%dT%H:%M:%S.%fZ")))
                return
            time.sleep(0.01)

    out = run_sweep(maps, [tiny_settings(s) for s in SCENES], tmp_path / "s",
                    scheduler=_address(dask_cluster), progress=False, summary=False,
                    on_result=kill_a_busy_worker)
    assert killed, "no worker was busy to kill"
    assert (out.computed, out.failed, out.retried) == (8, 0, 1)
    tasks = _assert_same_as_serial(tmp_path / "s", check_tasks=3)
    assert len(tasks) == 8 and sorted(t["attempts"] for t in tasks) == [1] * 7 + [2]
    db = SweepDatabase(tmp_path / "s", readonly=True)
    assert db.execute("SELECT COUNT(*) FROM rows")[0][0] == 4 * sum(map(rows_per_task, SCENES))
    pid, when = killed[0]
    assert all(t["finished_utc"] < when for t in tasks if t["pid"] == pid)  # none after


#: one map of each kind in ../shared/data
SHARED_KINDS = ("lebombo_1k.hdr", "kerner_env_cube.exr")


@pytest.mark.shared_data
def test_real_maps_equal_the_serial_path(dask_cluster, shared_data, tmp_path):
    """The Done-when check on CI's budget: real maps on two scenes, SH orders 0-8."""
    settings = [tiny_settings(s, orders=tuple(range(9))) for s in SCENES]
    maps = [str(shared_data / name) for name in SHARED_KINDS]
    out = run_sweep(maps, settings, tmp_path / "s", scheduler=_address(dask_cluster),
                    progress=False, summary=False)
    assert out.failed == 0 and out.computed == out.planned == 2 * len(maps)
    tasks = _assert_same_as_serial(tmp_path / "s")
    assert len(tasks) == 4


def _sweep_command(maps, out, scheduler) -> list[str]:
    return [sys.executable, "-m", "shref", "sweep", *maps, "--scenes", ",".join(SCENES),
            "--spp", "2", "--resolution", "8x8", "--orders", "0-2", "--scheduler", scheduler,
            "--dashboard-address", "none", "--no-summary", "--no-progress", "-o", str(out)]


def _done(out) -> list[dict]:
    try:
        return SweepDatabase(out, readonly=True).tasks(status="done")
    except Exception:  # noqa: BLE001  (not created yet)
        return []


def _start_and_stop(command, out, *, after: int, sig) -> tuple[int, list[dict]]:
    """Run ``command``; once ``after`` more tasks are committed, send ``sig``."""
    before = len(_done(out))
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    deadline = time.monotonic() + 240
    while len(_done(out)) < before + after and proc.poll() is None:
        assert time.monotonic() < deadline, "the sweep made no progress"
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be stopped:\n" + \
        proc.stdout.read()
    proc.send_signal(sig)
    try:
        rc = proc.wait(timeout=60)
    finally:
        proc.kill()
    return rc, _done(out)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _intact(out, done_before: list[dict]) -> SweepDatabase:
    db = SweepDatabase(out, readonly=True)
    assert db.execute("PRAGMA integrity_check")[0][0] == "ok"
    now = {t["task_key"]: t for t in db.tasks(status="done")}
    for t in done_before:  # committed tasks are all there, untouched
        assert now[t["task_key"]]["finished_utc"] == t["finished_utc"]
        occlusion = json.loads(t["settings_json"])["occlusion"]  # "auto" from the CLI
        assert len(list(db.results(where="task_key = ?", args=(t["task_key"],)))) == \
            rows_per_task(t["scene"], occlusion if isinstance(occlusion, str) else
                          tuple(occlusion))
    return db


def test_ctrl_c_and_kill_9_of_the_client_lose_nothing(dask_cluster, tmp_path):
    maps = lobe_maps(10)
    out = tmp_path / "s"
    on_cluster = _sweep_command(maps, out, _address(dask_cluster))
    planned = len(maps) * len(SCENES)

    rc, after_int = _start_and_stop(on_cluster, out, after=3, sig=signal.SIGINT)
    assert rc == 130
    db = _intact(out, after_int)
    assert db.runs()[-1]["status"] == "interrupted"
    assert 3 <= len(after_int) < planned

    rc, after_kill = _start_and_stop(_sweep_command(maps, out, "local:2"), out, after=3,
                                     sig=signal.SIGKILL)
    assert rc == -signal.SIGKILL
    db = _intact(out, after_kill)
    assert {t["task_key"] for t in after_int} <= {t["task_key"] for t in after_kill}
    assert db.runs()[-1]["status"] == "running"  # it never finished
    assert len(after_kill) < planned
    killed_run = [t for t in after_kill if t["run_id"] == db.runs()[-1]["run_id"]]
    assert {t["drjit_threads"] for t in killed_run} == {max(1, cpu_count() // 2)}  # local:2
    workers = {t["pid"] for t in killed_run}
    deadline = time.monotonic() + 30
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers), "workers outlived their killed client"

    done = subprocess.run(on_cluster, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    db = _intact(out, after_kill)
    last = db.runs()[-1]
    assert (last["status"], last["computed"], last["skipped"], last["failed"]) == (
        "finished", planned - len(after_kill), len(after_kill), 0)
    assert len(db.tasks(status="done")) == planned
    assert db.execute("SELECT COUNT(*) FROM rows")[0][0] == \
        len(maps) * sum(rows_per_task(scene, "auto") for scene in SCENES)  # the CLI's default
