"""A sweep never hangs and never floods: FIFOs, timeouts, limits, Ctrl-C, a resume with
nothing to do (issue 21, "no hang, no traceback"; docs/hardening.md lists each case).

* a FIFO named ``*.exr`` in a library (or named directly) is refused up front, never
  opened (opening it blocks until a writer comes), and the worker's hash refuses one too;
* ``--task-timeout``: a task executing longer is failed with the reason, its worker
  restarted, the sweep goes on; a later run tries it again while it has retries;
* ``--scheduler local:N`` beyond 4 workers per CPU and a ``--memory-limit`` that cannot
  hold one task are refused (exit 2) before anything starts;
* ``running`` counts the tasks executing on a worker thread, never those queued;
* Ctrl-C of a sweep on its own local cluster (SIGINT to the whole process group, as a
  terminal sends it): exit 130, one line (what is stored, how to resume), no traceback,
  the run marked ``interrupted``;
* a resumed sweep of an unchanged library decides on the client from the recorded
  (resolved path, size, mtime_ns) of each map: no cluster, no hashing, the summary kept;
  a touched map is hashed (only it), an edited one measured; a database without the
  stat column (older shref) is migrated and hashes each map once.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from shref.cli import main
from shref.sweep import SweepDatabase

from .conftest import lobe_maps, write_map

SERIAL = ["--spp", "2", "--resolution", "8x8", "--orders", "0-2", "--models", "none",
          "--occlusion", "none", "--no-progress"]


def test_a_fifo_in_a_library_is_refused_never_opened(tmp_path, capsys, make_fifo):
    from shref.errors import ShrefInputError
    from shref.sweep.maps import map_content_hash

    lib = tmp_path / "lib"
    lib.mkdir()
    write_map(lib / "a.exr", 1)
    fifo = make_fifo(lib / "b.exr")
    for named in (lib, fifo):
        t0 = time.monotonic()
        assert main(["sweep", str(named), "-o", str(tmp_path / "s"), "--scheduler",
                     "serial", *SERIAL]) == 2
        assert time.monotonic() - t0 < 5  # refused, not unblocked by the timer
        err = capsys.readouterr().err
        assert f"{fifo}: is not a regular file (a FIFO" in err, err
        assert not (tmp_path / "s").exists()  # before any work
    with pytest.raises(ShrefInputError, match="not a regular file"):  # the worker's
        map_content_hash(str(fifo))                                  # own guard


@pytest.mark.parametrize("argv, message", [
    (["--scheduler", "local:4096"], "--scheduler local:4096: N must be 1 to "),
    (["--memory-limit", "1MiB"], "--memory-limit 1MiB (1.00 MiB) cannot hold one task"),
    (["--memory-limit", "lots"], "--memory-limit 'lots' is not a memory size"),
    (["--task-timeout", "-1"], "--task-timeout must be seconds > 0"),
    (["--task-timeout", "nan"], "--task-timeout must be seconds > 0"),
])
def test_limits_refused_up_front(tmp_path, capsys, argv, message):
    """Refused (exit 2) before the sweep folder is made or a cluster started: local:4096
    on a few cores; a memory limit under which a worker restarts forever (the issue:
    1MiB never finished); a timeout that is not a positive number of seconds."""
    from shref.sweep.scheduler import MAX_WORKERS_PER_CPU, parse_scheduler
    from shref.sweep.task import cpu_count

    out = tmp_path / "s"
    assert main(["sweep", "builtin:constant", "-o", str(out), *SERIAL, *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not out.exists()
    cap = MAX_WORKERS_PER_CPU * cpu_count()
    assert parse_scheduler(f"local:{cap}").workers == cap  # the documented allowance
    if argv[0] == "--scheduler":
        assert f"N must be 1 to {cap} (4 worker processes per CPU" in err
    if argv[0] == "--task-timeout":
        from shref.sweep.runner import check_task_timeout

        assert check_task_timeout(0) is None and check_task_timeout(2) == 2.0  # 0: none
    if argv[0] == "--memory-limit":
        from shref.sweep.scheduler import MIN_WORKER_MEMORY, check_memory_limit

        assert check_memory_limit(str(MIN_WORKER_MEMORY)) == str(MIN_WORKER_MEMORY)
        assert check_memory_limit("0") == "0"  # Dask's "no limit"


def test_running_counts_tasks_executing_not_queued(dask_cluster):
    """Six tasks submitted one by one land on the two one-thread workers at once (Dask
    queues only large groups on the scheduler): ``running`` is what executes, at most 2
    (the count of tasks assigned said up to 6; the issue saw "running 3" on 2 workers)."""
    from shref.sweep.scheduler import open_executor
    from shref.sweep.task import SweepTask, settings_key

    from .conftest import tiny_settings

    base = tiny_settings(models=(), cache=False)
    key = settings_key(base)
    seen, assigned = [], []
    with open_executor(dask_cluster.scheduler_address) as ex:
        assert ex.workers == 2
        for m in lobe_maps(6):
            ex.submit(SweepTask(settings=base.replace(envmap=m), settings_key=key))
        results = []
        deadline = time.monotonic() + 240
        while ex.pending():
            assert time.monotonic() < deadline
            results += ex.wait(timeout=0.2)
            seen.append(ex.running())
            assigned.append(sum(map(len, ex.client.processing().values())))
    assert [r.status for _, r in results] == ["done"] * 6
    assert max(seen) <= 2 and max(seen) >= 1, seen
    assert max(assigned) > 2, assigned  # what the old count counted: this case trips it


def test_a_task_past_its_timeout_fails_and_the_sweep_goes_on(tmp_path, capsys):
    """Two tasks each far longer than ``--task-timeout 1`` (32768 spp on one Dr.Jit
    thread: 67 M samples, several seconds on any CPU besides the worker's start-up): each
    is failed with the reason after about a second, its worker restarted, the next one
    runs; not retried in the run (a hang would cost the timeout again), counted as an
    attempt, so a later run with ``--retries 0`` takes it as failed for good (without a
    cluster)."""
    out = tmp_path / "s"
    argv = ["sweep", *lobe_maps(2), "-o", str(out), "--scheduler", "local:1",
            "--dashboard-address", "none", "--no-summary", "--no-progress", "--spp", "32768",
            "--drjit-threads", "1",
            "--resolution", "32x32", "--orders", "0-2", "--models", "none", "--occlusion",
            "none", "--task-timeout", "1"]
    t0 = time.monotonic()
    assert main(argv) == 1
    wall = time.monotonic() - t0
    err = capsys.readouterr().err
    db = SweepDatabase(out, readonly=True)
    tasks = db.tasks()
    assert [(t["status"], t["error_kind"], t["attempts"]) for t in tasks] == [
        ("failed", "timeout", 1)] * 2
    for t in tasks:
        assert t["error"].startswith("timed out: the task ran ")
        assert t["error"].endswith("longer than --task-timeout 1 s (its worker was "
                                   "restarted; not retried in this run)")
        assert f"sweep: failed: sphere <- {t['map']}: timed out" in err
    run = db.runs()[-1]
    assert (run["status"], run["failed"], run["retried"]) == ("finished", 2, 0)
    assert wall < 120, wall  # two restarts, not two 32768-spp renders
    assert main([*argv, "--retries", "0"]) == 1
    assert "failed in an earlier run, content unchanged: timed out" in capsys.readouterr().err
    assert SweepDatabase(out, readonly=True).runs()[-1]["workers"] is None  # no cluster


def test_ctrl_c_of_a_local_sweep_is_one_line(tmp_path):
    """SIGINT to the process group (a terminal's Ctrl-C reaches the client and every
    worker): exit 130, one line naming what is stored and how to resume, no traceback
    (the issue: about 119 lines of Dask tracebacks), the run marked interrupted."""
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "shref", "sweep", *lobe_maps(8), "-o", str(out),
           "--scheduler", "local:2", "--dashboard-address", "none", "--no-summary",
           "--no-progress", "--spp", "2", "--resolution", "8x8", "--orders", "0-2",
           "--models", "none", "--occlusion", "none"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)

    def stored() -> int:
        try:
            con = sqlite3.connect(f"file:{out / 'sweep.sqlite'}?mode=ro", uri=True)
            try:
                return con.execute("SELECT COUNT(*) FROM tasks WHERE status = 'done'"
                                   ).fetchone()[0]
            finally:
                con.close()
        except sqlite3.Error:
            return 0
    try:
        deadline = time.monotonic() + 240
        while stored() < 1 and proc.poll() is None:
            assert time.monotonic() < deadline, "the sweep made no progress"
            time.sleep(0.05)
        assert proc.poll() is None, proc.stdout.read()
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = proc.stdout.read()
    assert rc == 130, text
    assert "Traceback" not in text and "distributed." not in text, text
    # a worker caught mid-render by the group's SIGINT logs Mitsuba's own one warning
    # ("Received interrupt signal, winding down..", in ANSI colour; measured about once in
    # four runs): colour codes removed, that line is not shref's
    lines = [re.sub(r"\x1b\[[0-9;]*m", "", x) for x in text.splitlines()]
    assert all(x.startswith("shref") or "Received interrupt signal" in x
               for x in lines if x), text
    [line] = [x for x in lines if x.startswith("shref")]
    db = SweepDatabase(out, readonly=True)
    n = len(db.tasks(status="done"))
    assert line == (f"shref: sweep interrupted: {n} of 8 tasks stored in {out / 'sweep.sqlite'}"
                    f" ({n} measured in this run); run the same command again to resume")
    assert db.runs()[-1]["status"] == "interrupted"


def test_resume_of_an_unchanged_library_starts_no_cluster(tmp_path, capsys, monkeypatch):
    import shref.sweep.runner as runner

    lib = tmp_path / "lib"
    maps = [write_map(lib / f"m{i}.exr", seed=i) for i in range(4)]
    out = tmp_path / "s"
    argv = ["sweep", str(lib), "-o", str(out), *SERIAL]
    assert main([*argv, "--scheduler", "serial"]) == 0
    hashed, executors = [], []
    real_hash, real_open = runner.map_content_hash, runner.open_executor
    monkeypatch.setattr(runner, "map_content_hash",
                        lambda spec: hashed.append(spec) or real_hash(spec))
    monkeypatch.setattr(runner, "open_executor",
                        lambda spec, **kw: executors.append(spec) or real_open(spec, **kw))
    summary = out / "summary.html"

    def resume(scheduler="local:2") -> dict:
        hashed.clear()
        executors.clear()
        before = summary.stat().st_mtime_ns
        assert main([*argv, "--scheduler", scheduler]) == 0, capsys.readouterr().err
        capsys.readouterr()
        run = SweepDatabase(out, readonly=True).runs()[-1]
        return {"hashed": sorted(hashed), "cluster": bool(executors),
                "computed": run["computed"], "skipped": run["skipped"],
                "summary_rewritten": summary.stat().st_mtime_ns != before}

    nothing = {"hashed": [], "cluster": False, "computed": 0, "skipped": 4,
               "summary_rewritten": False}
    assert resume() == nothing
    st = os.stat(maps[1])  # touched, same content: hashed once, still the same map
    os.utime(maps[1], ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert resume() == {**nothing, "hashed": [str(maps[1])]}
    assert resume() == nothing  # its new stat was recorded
    con = sqlite3.connect(out / "sweep.sqlite")  # a database of an older shref
    con.execute("DROP VIEW results")
    con.execute("ALTER TABLE tasks DROP COLUMN map_stat")
    con.commit()
    con.close()
    assert resume() == {**nothing, "hashed": sorted(map(str, maps))}
    assert resume() == nothing
    write_map(maps[2], seed=99)  # edited: hashed here, then measured
    assert resume("serial") == {"hashed": [str(maps[2])], "cluster": True, "computed": 1,
                                "skipped": 3, "summary_rewritten": True}
    stats = {t["map"]: json.loads(t["map_stat"]) for t in
             SweepDatabase(out, readonly=True).tasks()}
    for m in maps:
        s = os.stat(m)
        assert stats[str(m)] == [[os.path.realpath(m), s.st_size, s.st_mtime_ns]]


def test_ctrl_c_while_a_local_cluster_starts_waits_for_it():
    """The workers of a local cluster are forked from a fork server that ignores SIGINT
    (a disposition ``exec`` keeps, unlike a handler or a blocked mask), so even a worker
    still importing never takes a terminal's Ctrl-C; a Ctrl-C of the client while the
    cluster starts is raised once it is up (closing it under workers still being forked
    printed one traceback per worker)."""
    import multiprocessing.forkserver

    from shref.sweep._interrupts import sigint_deferred
    from shref.sweep.scheduler import open_executor

    with pytest.raises(KeyboardInterrupt):
        with sigint_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            reached = True  # the signal did not interrupt the block
    assert reached
    with open_executor("local:1", dashboard_address=None) as ex:
        [(ignored, parent)] = ex.client.run(
            lambda: (signal.getsignal(signal.SIGINT) == signal.SIG_IGN, os.getppid())
        ).values()
        server = multiprocessing.forkserver._forkserver._forkserver_pid
        assert ignored and parent == server
        with open(f"/proc/{server}/status") as fh:
            mask = int(next(x for x in fh if x.startswith("SigIgn:")).split()[1], 16)
        assert mask & (1 << (signal.SIGINT - 1))  # inherited by every fork, from birth
