"""``shref bench --quick`` runs and writes a valid report (never a timing assertion)."""

from __future__ import annotations

import json
import math

from shref.bench import BENCH_CASES, SCHEMA
from shref.cli import main


def _finite_timings(value) -> bool:
    if isinstance(value, dict) and "median" in value:
        return all(math.isfinite(value[k]) and value[k] >= 0 for k in ("median", "min", "max")) \
            and value["min"] <= value["median"] <= value["max"] and value["runs"] >= 1
    return True


def test_bench_quick_writes_valid_report(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--no-progress", "-o", str(out)]) == 0
    doc = json.loads((out / "bench.json").read_text())
    assert doc["schema"] == SCHEMA
    assert doc["settings"]["quick"] is True and doc["settings"]["threads"] == 2
    assert set(doc["cases"]) == set(BENCH_CASES)
    for name, case in doc["cases"].items():
        assert case["status"] in ("ok", "skipped"), (name, case.get("reason"))
        if case["status"] == "skipped":
            assert case["reason"]
            continue
        assert case["rows"], name
        for row in case["rows"]:
            assert all(_finite_timings(v) for v in row.values()), (name, row)
        for target in case["targets"]:
            assert isinstance(target["met"], bool)
    # the cases that need only this branch's code always run
    for name in ("latlong_exact", "jit_first_call", "memory_large"):
        assert doc["cases"][name]["status"] == "ok"
    exact = doc["cases"]["latlong_exact"]["rows"]
    # the benchmark's own exactness column: Dr.Jit vs the numpy reference (float64 sums)
    assert all(r["max_rel_diff_vs_numpy_reference"] < 1e-12 for r in exact)
    jit = doc["cases"]["jit_first_call"]["rows"]
    assert all(r["compiled_kernels_cold"] >= 1 for r in jit)  # the HOME cache started empty
    assert all(r["disk_loaded_kernels_warm"] >= 1 for r in jit)  # and the second run used it
    assert not any(r["new_map_recompiled"] for r in jit)
    md = (out / "bench.md").read_text()
    assert md.startswith("# shref bench") and "latlong_exact" in md
    assert "wrote" in capsys.readouterr().out


def test_bench_rejects_bad_repeat(tmp_path, capsys):
    assert main(["bench", "--quick", "--repeat", "0", "-o", str(tmp_path / "b")]) == 2
    assert not (tmp_path / "b").exists()
