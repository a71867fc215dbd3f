"""What a run cost and whether two sweeps agree (the bench's sweep_throughput uses both)."""

from __future__ import annotations

import shutil
import sqlite3

from shref.sweep.analysis import compare_results, run_costs

from .conftest import rows_per_task


def test_costs_of_a_run(built_sweep):
    folder, _ = built_sweep
    c = run_costs(folder)
    assert (c["run_id"], c["tasks"], c["workers"], c["dispatch_gaps"]) == (1, 6, 1, 5)
    assert 0 < c["task_s_mean"] <= c["task_s_max"] and c["span_s"] >= c["task_s_sum"]
    assert c["dispatch_gap_s"] >= 0 and c["overhead_fraction"] == (
        c["dispatch_gap_s"] / c["task_s_mean"])
    assert set(c["task_s_by_scene"]) == {"sphere", "occlusion"} and c["cpu_s_mean"] > 0


def test_comparison_finds_a_single_changed_bit(built_sweep, tmp_path):
    folder, _ = built_sweep
    same = compare_results(folder, folder)
    rows = 3 * (rows_per_task("sphere") + rows_per_task("occlusion"))
    assert same == {"rows": rows, "only_a": 0, "only_b": 0, "different": 0, "example": None}
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns(".sweep.lock"))
    con = sqlite3.connect(copy / "sweep.sqlite")
    (value,) = con.execute("SELECT p99_rel FROM rows WHERE prediction = 'sh:1' "
                           "LIMIT 1").fetchone()
    import numpy as np

    con.execute("UPDATE rows SET p99_rel = ? WHERE rowid = (SELECT rowid FROM rows WHERE "
                "prediction = 'sh:1' LIMIT 1)", (float(np.nextafter(value, 1.0)),))
    con.commit()
    con.close()
    changed = compare_results(folder, copy)
    assert changed["different"] == 1 and changed["example"][4] == "sh:1"
