"""``sweep_throughput``: a library sweep on ``--scheduler local`` against the same sweep serially.

Each mode is one ``python -m shref sweep`` process over the same maps and scenes, with
its own empty render cache (so every mode renders everything), timed from outside; the
costs inside come from the sweep's own database (:func:`shref.sweep.analysis.run_costs`):
per-task times and CPU, the gap between consecutive tasks of a worker (the scheduler's
cost per task), peak memory, and the storage per task. The databases of the modes are
compared row by row: the metrics must be bit-identical (``compare_results``).

Full run: the ``*_1k.hdr`` maps of ``../shared/data`` (``$SHREF_SHARED_DATA``) on the
sphere and occlusion scenes at shref sweep's default settings; ``--quick``: four built-in
maps, tiny renders (start-up dominated, numbers not meaningful).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..harness import BenchContext, BenchSkipped, CaseResult, register_case

__all__ = ["sweep_throughput"]


def _shared_data() -> Path:
    env = os.environ.get("SHREF_SHARED_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[4] / "shared" / "data"


def _machine_busy_s() -> float | None:
    """CPU seconds all processes of this machine have spent busy (``/proc/stat``)."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _tree_bytes(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


@register_case("sweep_throughput",
               "Library sweep: --scheduler local (Dask) vs the same sweep serially in one process")
def sweep_throughput(ctx: BenchContext) -> CaseResult:
    """serial (Dr.Jit ``ctx.threads`` and 1 thread) vs local: throughput, overhead, equality."""
    from ...sweep.analysis import compare_results, run_costs
    from ...sweep.task import cpu_count

    if ctx.quick:  # a smoke test on built-in maps: start-up dominated, numbers not meaningful
        maps = [f"builtin:lobe?power=3&azimuth={20 * i}&width=64" for i in range(4)]
        scenes, options = ["sphere"], ["--spp", "2", "--resolution", "8x8", "--orders", "0-2"]
    else:
        maps = [str(p) for p in sorted(_shared_data().glob("*_1k.hdr"))]
        if not maps:
            raise BenchSkipped(f"the 1k maps of ../shared/data are absent ({_shared_data()})")
        scenes, options = ["sphere", "occlusion"], []  # shref sweep's defaults otherwise
    rows, runs = [], {}
    with tempfile.TemporaryDirectory(prefix="shref-bench-sweep-") as tmp:
        modes = [("serial", "serial", ctx.threads), ("local", "local", None)]
        if not ctx.quick and ctx.threads != 1:  # also the one-core baseline
            modes.insert(1, ("serial_1_thread", "serial", 1))
        for mode, scheduler, threads in modes:
            out = Path(tmp) / mode
            cache = Path(tmp) / f"cache-{mode}"  # each run renders everything itself
            command = [sys.executable, "-m", "shref", "sweep", *maps, "--scenes",
                       ",".join(scenes), *options, "--scheduler", scheduler, "-o", str(out),
                       "--no-summary", "--no-progress", "--dashboard-address", "none"]
            if threads is not None:
                command += ["--drjit-threads", str(threads)]
            load = os.getloadavg()[0]
            cpu0, busy0 = resource.getrusage(resource.RUSAGE_CHILDREN), _machine_busy_s()
            t0 = time.perf_counter()
            proc = subprocess.run(command, env={**os.environ, "SHREF_CACHE_DIR": str(cache)},
                                  capture_output=True, text=True, timeout=7200)
            wall = time.perf_counter() - t0
            cpu1, busy1 = resource.getrusage(resource.RUSAGE_CHILDREN), _machine_busy_s()
            ours = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
            others = None if busy0 is None else max(0.0, busy1 - busy0 - ours) / wall
            if proc.returncode != 0:
                raise RuntimeError(f"shref sweep --scheduler {scheduler} exited "
                                   f"{proc.returncode}: {proc.stderr[-2000:]}")
            c = run_costs(out)
            runs[mode] = (out, wall, c)
            gap = c["dispatch_gap_s"]
            rows.append({
                "mode": mode, "scheduler": scheduler, "workers": c["workers"],
                "tasks": c["tasks"], "command_wall_s": wall,
                "tasks_per_minute": 60.0 * c["tasks"] / wall,
                "task_span_s": c["span_s"], "startup_and_teardown_s": wall - c["span_s"],
                "task_s_mean": c["task_s_mean"], "task_s_max": c["task_s_max"],
                **{f"task_s_{scene}": v for scene, v in c["task_s_by_scene"].items()},
                "render_s_mean": c["render_s_mean"], "project_s_mean": c["project_s_mean"],
                "metrics_s_mean": c["metrics_s_mean"], "hash_s_mean": c["hash_s_mean"],
                "task_cpu_s_mean": c["cpu_s_mean"],
                "dispatch_gap_ms": None if gap is None else 1e3 * gap,
                "overhead_fraction": c["overhead_fraction"],
                "peak_rss_mib": c["peak_rss_mib"],
                "database_kib_per_task": sum(p.stat().st_size for p in out.glob("sweep.sqlite*"))
                / 1024 / c["tasks"],
                "render_cache_mib_per_task": _tree_bytes(cache) / 2**20 / c["tasks"],
                "load_average_at_start": load,
                "cpu_s_per_task": ours / c["tasks"], "cores_used": ours / wall,
                "cores_busy_with_other_work": others,
            })
            rows[-1].update({"drjit_threads": threads or 1, "throughput_ratio_command": None,
                             "throughput_ratio_span": None})
        comparisons = {mode: compare_results(runs[mode][0], runs["local"][0])
                       for mode in runs if mode != "local"}
    same = {k: sum(c[k] for c in comparisons.values())
            for k in ("rows", "different", "only_a", "only_b")}
    local_wall, local_costs = runs["local"][1], runs["local"][2]
    for row in rows[:-1]:  # each serial run against local
        row["throughput_ratio_command"] = row["command_wall_s"] / local_wall
        row["throughput_ratio_span"] = row["task_span_s"] / local_costs["span_s"]
    ratio = runs["serial"][1] / local_wall
    one_core = runs["serial_1_thread"][1] / local_wall if "serial_1_thread" in runs else None
    overhead = local_costs["overhead_fraction"]
    identical = same["different"] == 0 and same["only_a"] == same["only_b"] == 0 \
        and same["rows"] > 0
    rows[-1].update({"throughput_ratio_command": 1.0, "throughput_ratio_span": 1.0})
    settings = " ".join(options) or "defaults (spp 256 x 2 seeds, 256x256, orders 0-8)"
    notes = [
        f"{len(maps)} maps x {len(scenes)} scenes ({', '.join(scenes)}) = "
        f"{len(maps) * len(scenes)} tasks, settings: {settings}; maps: "
        + ", ".join(Path(m).name for m in maps),
        "each mode is one `python -m shref sweep` process with its own empty render cache; "
        f"serial = --scheduler serial (one process, Dr.Jit {ctx.threads} threads); local = "
        f"--scheduler local (Dask LocalCluster, {cpu_count()} worker processes, Dr.Jit 1 "
        "thread each); command_wall_s includes Python start-up, imports, cluster start-up "
        "and teardown",
        "dispatch_gap_ms: per worker, mean time between the end of a task and the start of "
        "its next (the scheduler's cost per task, worker clocks); overhead_fraction = that "
        "gap / mean task time",
        "cpu_s_per_task: CPU time (user + system) of the sweep process and all its "
        "children (the Dask workers) per task; cores_used = that CPU time / wall; "
        "cores_busy_with_other_work: the machine's other busy CPU time (/proc/stat) / wall, "
        "what other users of this shared machine took meanwhile",
        "throughput_ratio_command (on each serial row) = its command_wall_s / local's: how "
        "much more throughput local gives than that serial run (what users get); "
        "throughput_ratio_span the same over the task spans (start-up excluded); "
        "serial_1_thread is the one-core baseline (Dr.Jit 1 thread)",
        f"metrics: {same['rows']} rows (map, scene, prediction, reference) of the serial "
        f"databases compared with local's, {same['different']} differ (bit-identical "
        "metrics, noise floors and metric JSON required), "
        f"{same['only_a'] + same['only_b']} unpaired",
    ]
    targets = [
        {"target": f"local throughput >= 1.7x serial with Dr.Jit {ctx.threads} threads "
                   "(whole command)", "value": ratio, "met": ratio >= 1.7},
        {"target": "scheduler overhead per task <= 5 % of the task time",
         "value": overhead if overhead is not None else float("nan"),
         "met": overhead is not None and overhead <= 0.05},
        {"target": "local and serial metrics identical", "value": identical,
         "met": identical},
    ]
    if "serial_1_thread" in runs:
        targets.insert(1, {"target": "local throughput >= 1.7x serial with Dr.Jit 1 thread "
                                     "(whole command)", "value": one_core,
                           "met": one_core >= 1.7})
    parameters = {"maps": [Path(m).name for m in maps], "scenes": scenes,
                  "settings": options or "defaults", "workers_local": cpu_count(),
                  "serial_threads": [ctx.threads] + ([1] if "serial_1_thread" in runs else [])}
    return CaseResult(rows, notes, targets, parameters)
