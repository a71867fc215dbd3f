"""What the sweep client spends per finished task: the database commit (and the run count).

Run: ``.venv/bin/python benchmarks/sweep_client_cost.py [-o reports/sweep-client-cost]``.

The client is the only writer of a sweep database and handles every result itself, so
its time per result bounds how many workers one client can feed: ``workers <= task time /
client time``. This measures it with a real result: one tiny task is measured
(:func:`shref.sweep.task.run_task`, sphere, SH orders 0–8 and the default lighting
models × 2 references: the row count of the default settings), then committed ``N``
times under different map names into a fresh database on this disk, exactly as the
runner does: the attempts lookup, then :meth:`~shref.sweep.database.SweepDatabase.record`
with the run's counts, one fsync'ed transaction (``synchronous=FULL``).
Also timed: :meth:`~shref.sweep.database.SweepDatabase.known` over the whole database
(what a resumed run reads first) and the summary of the filled database.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

N = 2000


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="reports/sweep-client-cost")
    ap.add_argument("-n", type=int, default=N)
    args = ap.parse_args()
    import shref  # noqa: F401  (libLLVM before drjit)
    from shref._backend import select_variant
    from shref.measure import RunSettings
    from shref.sweep.database import SweepDatabase
    from shref.sweep.summary import library_summary
    from shref.sweep.task import SweepTask, run_task, settings_key

    select_variant("llvm_ad_rgb")
    s = RunSettings(envmap="builtin:lobe?power=3&width=64", spp=2, resolution=(8, 8),
                    cache=False)
    result = run_task(SweepTask(settings=s, settings_key=settings_key(s)))
    assert result.status == "done", result.error
    record = []
    with tempfile.TemporaryDirectory(prefix="shref-client-cost-", dir=".") as tmp:
        db = SweepDatabase(tmp)
        run = db.start_run(command="bench", scheduler="-", planned=args.n, dashboard=None,
                           workers=1)
        for i in range(args.n):
            task = dataclasses.replace(result.task, settings=s.replace(envmap=f"map{i}.exr"))
            r = dataclasses.replace(result, task=task, map_hash=f"{i:064x}")
            t0 = time.perf_counter()
            db.record(r, run_id=run, attempts=db.attempts(r.task_key) + 1,
                      counts={"computed": i + 1})
            record.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        known = db.known(result.task.settings_key, max_attempts=3)
        known_s = time.perf_counter() - t0
        db.close()
        size = sum(p.stat().st_size for p in Path(tmp).glob("sweep.sqlite*"))
        t0 = time.perf_counter()
        summary = library_summary(tmp)
        summary_s = time.perf_counter() - t0
        assert len(known) == args.n and len(summary.groups[0].verdicts) == args.n
    doc = {"script": "benchmarks/sweep_client_cost.py", "tasks": args.n,
           "rows_per_task": len(result.rows),
           "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "record_ms_median": 1e3 * statistics.median(record),
           "record_ms_p95": 1e3 * sorted(record)[int(0.95 * len(record))],
           "client_ms_per_task": 1e3 * statistics.mean(record),
           "database_kib_per_task": size / 1024 / args.n,
           "known_s_for_all_tasks": known_s, "summary_s_for_all_tasks": summary_s}
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    (out / "client_cost.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
