"""Cost and memory of one sweep task as the map grows from 1K to 16K (llvm_ad_rgb).

Run: ``.venv/bin/python benchmarks/sweep_task_cost.py [-o reports/sweep-task-cost]``.

For each lat-long size (1024×512 ... 16384×8192) a synthetic map (a smooth sky with a
small sun and texel noise, so that it neither compresses to nothing nor is band-limited)
is written as an OpenEXR file (float32 RGB, ZIP), then measured by one sweep task
(:func:`shref.sweep.task.run_task`: hash, read, project, render, measure) at shref
sweep's default settings (``--scene``, default sphere; ``--spp auto`` with the ``cv``
estimator, the spp each task spent recorded, 256×256, SH
orders 0–8, the default lighting models, ``--occlusion auto``: the occlusion treatments
where the render shows occlusion, none on the convex sphere; render cache off) in a
**fresh process** with one Dr.Jit thread, as one worker of ``--scheduler local`` runs
it. Reported per size: the file size, the task's parts (seconds) and the process's peak
resident memory (``ru_maxrss``, which includes the ~0.3 GiB of Python, Mitsuba and
Dr.Jit themselves). Sizes whose peak would not fit next to the machine's other work
(available memory < 3× the map's float32 size + 2 GiB) are skipped, said so.

Writes ``task_cost.json`` and ``task_cost.md`` (``task_cost_SCENE.*`` for another
scene); ``docs/scaling.md`` quotes them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SIZES = [(1024, 512), (4096, 2048), (8192, 4096), (16384, 8192)]

_PROBE = r"""
import json, resource, sys, time
import shref
from shref._backend import select_variant
select_variant("llvm_ad_rgb")
from shref.measure import RunSettings
from shref.sweep.task import SweepTask, run_task, settings_key
s = RunSettings(scene=sys.argv[2], envmap=sys.argv[1], cache=False, occlusion="auto")
t0 = time.perf_counter()
r = run_task(SweepTask(settings=s, settings_key=settings_key(s)), drjit_threads=1)
wall = time.perf_counter() - t0
print(json.dumps({"status": r.status, "error": r.error, "timing": r.timing, "wall_s": wall,
                  "rows": len(r.rows), "sampling": r.sampling,
                  "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _write_map(path: Path, width: int, height: int) -> None:
    import numpy as np

    from shref.envmap.imageio import write_exr

    rng = np.random.default_rng(width)
    theta = (np.arange(height, dtype=np.float32) + 0.5) / height * np.float32(np.pi)
    phi = (np.arange(width, dtype=np.float32) + 0.5) / width * np.float32(2 * np.pi)
    sky = 0.3 + 0.7 * np.clip(np.cos(theta), 0, None)[:, None] * (1 + 0.2 * np.sin(phi))[None]
    px = np.empty((height, width, 3), np.float32)
    for c, tint in enumerate((0.8, 0.9, 1.1)):
        px[..., c] = sky * tint
    px *= rng.uniform(0.9, 1.1, size=(height, width, 1)).astype(np.float32)
    sun = (slice(height // 4, height // 4 + max(1, height // 256)),
           slice(width // 3, width // 3 + max(1, width // 256)))
    px[sun] = 5e3
    write_exr(path, px)


def _available_gib() -> float:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) / 2**20
    return float("inf")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="reports/sweep-task-cost")
    ap.add_argument("--scene", default="sphere", help="scene of the task (default sphere)")
    ap.add_argument("--sizes", default=",".join(f"{w}x{h}" for w, h in SIZES),
                    help="map sizes WxH, comma-separated (default: 1K to 16K)")
    args = ap.parse_args()
    sizes = [tuple(int(v) for v in size.split("x")) for size in args.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory(prefix="shref-task-cost-") as tmp:
        for width, height in sizes:
            need = 3 * width * height * 12 / 2**30 + 2
            if _available_gib() < need:
                rows.append({"map": f"{width}x{height}", "skipped":
                             f"needs ~{need:.1f} GiB, {_available_gib():.1f} GiB available"})
                continue
            path = Path(tmp) / f"sky_{width}x{height}.exr"
            t0 = time.perf_counter()
            _write_map(path, width, height)
            written = time.perf_counter() - t0
            load = os.getloadavg()[0]
            proc = subprocess.run([sys.executable, "-c", _PROBE, str(path), args.scene],
                                  capture_output=True, text=True, timeout=3600)
            if proc.returncode != 0:
                rows.append({"map": f"{width}x{height}", "skipped": proc.stderr[-500:]})
                continue
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            rows.append({"map": f"{width}x{height}", "file_mib": path.stat().st_size / 2**20,
                         "write_s": written, "status": r["status"], "rows": r["rows"],
                         **{k: r["timing"].get(k) for k in
                            ("hash_s", "project_s", "render_s", "metrics_s", "task_s",
                             "cpu_s")},
                         "peak_rss_mib": r["peak_rss_mib"], "load_average": load,
                         "spent_spp": (r.get("sampling") or {}).get("spp"),
                         "sampling": r.get("sampling")})
            path.unlink()
            print(json.dumps(rows[-1]), flush=True)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"script": "benchmarks/sweep_task_cost.py", "variant": "llvm_ad_rgb",
           "drjit_threads": 1, "cpu": os.cpu_count(),
           "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "settings": f"{args.scene}, spp auto (cv estimator; spent spp per row), 256x256, "
                       "orders 0-8, occlusion auto, cache off",
           "rows": rows}
    stem = "task_cost" if args.scene == "sphere" else f"task_cost_{args.scene}"
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=1) + "\n")
    cols = ["map", "file_mib", "spent_spp", "hash_s", "project_s", "render_s", "metrics_s",
            "task_s", "cpu_s", "peak_rss_mib", "load_average"]
    lines = [f"# One sweep task by map size ({doc['started_utc']}, {doc['settings']}, "
             "Dr.Jit 1 thread, fresh process)", "", "| " + " | ".join(cols) + " |",
             "|" + "---|" * len(cols)]
    for r in rows:
        if "skipped" in r:
            lines.append(f"| {r['map']} | skipped: {r['skipped']} |" + " |" * (len(cols) - 2))
            continue
        lines.append("| " + " | ".join(
            r[c] if isinstance(r[c], str) else f"{r[c]:.3g}" for c in cols) + " |")
    (out / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
