"""The sweep database: transactions, history, resume bookkeeping, migration, exports."""

from __future__ import annotations

import csv
import dataclasses
import sqlite3

import pytest

from shref.errors import ShrefInputError
from shref.measure.names import METRICS
from shref.sweep.database import RESULT_COLUMNS, SweepDatabase
from shref.sweep.export import export_results
from shref.sweep.task import SweepTask, TaskResult, settings_key

from .conftest import tiny_settings


def _result(map_spec="m.exr", map_hash="h1", status="done", rows=2, **kw) -> TaskResult:
    settings = tiny_settings(envmap=map_spec)
    task = SweepTask(settings=settings, settings_key=settings_key(settings))
    metric_row = {name: 0.1 * (i + 1) for i, name in enumerate(METRICS)}
    made = [{"prediction": f"sh:{i}", "label": f"SH order {i}", "model": "sh", "family": "sh",
             "treatment": "none", "order": i, "window": None, "floats": 3 * (i + 1) ** 2,
             "vertex_floats": 0,
             "reference": "unshadowed", **metric_row, "rel_rmse_lower": 0.0,
             "below_noise_floor": 0, "metrics_json": "{}", "prediction_json": "{}"}
            for i in range(rows)]
    floors = [{"reference": "unshadowed", "noise_floor": 0.01, "corrected_resolution": 0.02,
               "noise_floor_json": "{}", "floor_metrics_json": "{}"}]
    return TaskResult(task=task, status=status, map_hash=map_hash,
                      rows=made if status == "done" else [],
                      floors=floors if status == "done" else [],
                      timing={"task_s": 1.5, "render_s": 1.0}, **kw)


def test_a_task_is_committed_whole_or_not_at_all(tmp_path):
    db = SweepDatabase(tmp_path)
    run = db.start_run(command="test", scheduler="serial", planned=2, dashboard=None,
                       workers=1)
    broken = _result()
    broken.rows[1].pop("p99_rel")  # the second row cannot be written
    with pytest.raises(KeyError):
        db.record(broken, run_id=run)
    assert db.tasks(current=False) == [] and db.execute("SELECT COUNT(*) FROM rows")[0][0] == 0
    db.record(_result(), run_id=run)
    assert [t["status"] for t in db.tasks()] == ["done"]
    assert db.execute("SELECT COUNT(*) FROM rows")[0][0] == 2
    assert db.execute("PRAGMA integrity_check")[0][0] == "ok"


def test_new_content_supersedes_and_old_content_can_return(tmp_path):
    db = SweepDatabase(tmp_path)
    run = db.start_run(command="t", scheduler="serial", planned=1, dashboard=None, workers=1)
    old, new = _result(map_hash="old"), _result(map_hash="new")
    db.record(old, run_id=run)
    db.record(new, run_id=run)
    rows = {t["map_hash"]: t["current"] for t in db.tasks(current=False)}
    assert rows == {"old": 0, "new": 1}
    assert {r["map_hash"] for r in db.results()} == {"new"}
    key = old.task.settings_key
    assert sorted(db.known(key, max_attempts=3)["m.exr"]) == [("new", "done"), ("old", "done")]
    db.make_current(dataclasses.replace(old, status="skipped"))
    assert {t["map_hash"] for t in db.tasks()} == {"old"}


def test_failures_count_attempts_and_become_final(tmp_path):
    db = SweepDatabase(tmp_path)
    run = db.start_run(command="t", scheduler="serial", planned=1, dashboard=None, workers=1)
    failed = _result(status="failed", error="RuntimeError: flaky", error_kind="error")
    key = failed.task.settings_key
    db.record(failed, run_id=run, attempts=1)
    assert db.attempts(failed.task_key) == 1
    assert db.known(key, max_attempts=3) == {}  # retries left: not final
    db.record(failed, run_id=run, attempts=3)
    assert db.known(key, max_attempts=3) == {"m.exr": [("h1", "failed")]}
    assert db.error(failed.task_key) == "RuntimeError: flaky"
    bad = _result(map_spec="bad.exr", status="failed", error="bad", error_kind="input")
    db.record(bad, run_id=run, attempts=1)
    assert db.known(key, max_attempts=3)["bad.exr"] == [("h1", "failed")]  # input: final
    db.record(_result(), run_id=run, attempts=db.attempts(failed.task_key) + 1)
    assert db.attempts(failed.task_key) == 0  # done now
    assert {t["status"] for t in db.tasks() if t["map"] == "m.exr"} == {"done"}


def test_readers_read_while_the_writer_holds_the_database(tmp_path):
    db = SweepDatabase(tmp_path)
    run = db.start_run(command="t", scheduler="serial", planned=1, dashboard=None, workers=1)
    db.record(_result(), run_id=run)
    with db.transaction() as con:  # a write in progress
        con.execute("UPDATE runs SET computed = 99")
        with SweepDatabase(tmp_path, readonly=True) as reader:
            assert len(list(reader.results())) == 2
            assert reader.runs()[0]["computed"] == 0  # the uncommitted write is invisible
    assert SweepDatabase(tmp_path, readonly=True).runs()[0]["computed"] == 99


def test_not_a_sweep_database_is_an_input_error(tmp_path):
    with pytest.raises(ShrefInputError, match="no sweep database"):
        SweepDatabase(tmp_path, readonly=True)
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE meta (key TEXT, value TEXT)").connection \
        .commit()
    with pytest.raises(ShrefInputError, match="not a shref sweep database"):
        SweepDatabase(other, readonly=True)
    (tmp_path / "junk.sqlite").write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(ShrefInputError):
        SweepDatabase(tmp_path / "junk.sqlite", readonly=True)


def test_a_metric_added_later_becomes_a_column(tmp_path):
    db = SweepDatabase(tmp_path)
    db.execute("DROP VIEW results")
    db.execute('ALTER TABLE rows DROP COLUMN "ringing"')
    db.execute('ALTER TABLE tasks DROP COLUMN "cpu_s"')
    db.close()
    db = SweepDatabase(tmp_path)  # reopened by a shref that knows "ringing" and "cpu_s"
    assert "ringing" in {r[1] for r in db.execute("PRAGMA table_info(rows)")}
    assert "cpu_s" in {r[1] for r in db.execute("PRAGMA table_info(tasks)")}
    assert "ringing" in {r[1] for r in db.execute("PRAGMA table_info(results)")}


def test_exports_hold_the_results_view(tmp_path):
    db = SweepDatabase(tmp_path / "s")
    run = db.start_run(command="t", scheduler="serial", planned=1, dashboard=None, workers=1)
    db.record(_result(rows=3), run_id=run)
    db.close()
    assert export_results(tmp_path / "s", tmp_path / "r.csv") == 3
    with open(tmp_path / "r.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(RESULT_COLUMNS)
    p99 = 0.1 * (list(METRICS).index("p99_rel") + 1)
    assert [float(r["p99_rel"]) for r in rows] == [p99] * 3  # repr round trip: exact
    import pyarrow.parquet as pq

    assert export_results(tmp_path / "s", tmp_path / "r.parquet") == 3
    table = pq.read_table(tmp_path / "r.parquet")
    assert table.column_names == list(RESULT_COLUMNS)
    assert table.column("order").to_pylist() == [0, 1, 2]
    assert table.column("rel_rmse").to_pylist() == [0.1] * 3
    with pytest.raises(ShrefInputError, match="export format"):
        export_results(tmp_path / "s", tmp_path / "r.xlsx")
