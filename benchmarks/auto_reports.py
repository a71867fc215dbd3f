"""``shref report`` at the defaults (``--spp auto``, ``cv``) on every shared 1K map and scene.

Run: ``.venv/bin/python benchmarks/auto_reports.py [-o reports/auto-spp] [--scenes ...]``.

Each report is one ``python -m shref report SCENE --envmap MAP --no-cache --images none``
process (a fresh process: imports, kernel loads and the map's projection included, as a
user runs it; ``--no-cache`` so that every report renders), timed from outside. Recorded
per report: wall time, the answer (one line per tolerance), whether every row is decided
(met or not met, no open candidate), the sampling record (rounds, spp spent, why it
stopped) and the render and measuring seconds from its ``metrics.json``. Also the default
demo (``shref report`` with no arguments). The target (issue 20): every report ends in a
decided answer within 60 s on 2 cores.

Writes ``auto_reports.json`` and ``auto_reports.md``; docs/reference.md quotes them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

SCENES = ("sphere", "occlusion", "bunny", "room")
TARGET_S = 60.0


def _shared_data() -> Path:
    env = os.environ.get("SHREF_SHARED_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "data"


def _run(scene: str | None, envmap: str | None, out: Path, extra: list[str]) -> dict:
    command = [sys.executable, "-m", "shref", "report"]
    if scene is not None:
        command += [scene, "--envmap", envmap]
    command += ["--no-cache", "--no-progress", "--images", "none", "-o", str(out), *extra]
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    row = {"scene": scene or "sphere (default)", "map": Path(envmap).name if envmap
           else "builtin:sunsky (default)", "exit": proc.returncode, "wall_s": round(wall, 2),
           "load_average_start": load}
    if proc.returncode != 0:
        row["error"] = proc.stderr.strip().splitlines()[-1:] or ["?"]
        return row
    doc = json.loads((out / "metrics.json").read_text())
    answer, sampling = doc["answer"], doc["sampling"]
    row.update({
        "decided": all(r["status"] in ("met", "not_met") and not r["open"]
                       for r in answer["rows"]),
        "answer": {f"{r['tolerance']:g}": (r["choice"] or {}).get("label") or r["status"]
                   for r in answer["rows"]},
        "reference": answer["reference"],
        "spp": sampling["spp"], "rounds": [r["spp"] for r in sampling.get("rounds", [])],
        "stopped": sampling.get("stopped"), "estimator": sampling["estimator"],
        "render_s": round(doc["timing"].get("render_s", 0.0), 2),
        "occlusion_s": round(doc["timing"].get("occlusion_s", 0.0), 2),
        "metrics_s": round(doc["timing"].get("metrics_s", 0.0), 2),
    })
    return row


def _markdown(doc: dict) -> str:
    extra = " ".join(doc["command_extra"]) or "none"
    lines = ["# shref report at the defaults (--spp auto, cv) on the shared 1K maps", "",
             f"{doc['started_utc']}, {doc['cpu']}, {doc['cores']} cores; target: decided "
             f"within {TARGET_S:.0f} s each; extra options: {extra}", "",
             "| scene | map | wall s | decided | spp (rounds) | stopped | render s | "
             "occlusion s | metrics s | answer (1/2/5/10 %) |", "|" + "---|" * 10]
    for r in doc["reports"]:
        if r["exit"] != 0:
            lines.append(f"| {r['scene']} | {r['map']} | {r['wall_s']} | exit {r['exit']}: "
                         f"{' '.join(r.get('error', []))} | | | | | | |")
            continue
        answer = " / ".join(r["answer"].values())
        lines.append(f"| {r['scene']} | {r['map']} | {r['wall_s']} | "
                     f"{'yes' if r['decided'] else '**no**'} | {r['spp']} "
                     f"({' → '.join(map(str, r['rounds']))}) | {r['stopped']} | "
                     f"{r['render_s']} | {r['occlusion_s']} | {r['metrics_s']} | {answer} |")
    s = doc["summary"]
    lines += ["", f"{s['decided']} of {s['reports']} decided; {s['within_target']} within "
              f"{TARGET_S:.0f} s; wall time median {s['median_wall_s']} s, max "
              f"{s['max_wall_s']} s."]
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--output", default="reports/auto-spp")
    p.add_argument("--scenes", default=",".join(SCENES))
    p.add_argument("--maps", default=None, help="comma list of map files (default: the "
                   "*_1k.hdr maps of ../shared/data)")
    p.add_argument("--scene-maps", default=None, help="scene=map1,map2;scene=... : other "
                   "maps for some scenes (names in ../shared/data)")
    p.add_argument("--time-budget", type=float, default=None,
                   help="pass --time-budget to every report (default: none)")
    args = p.parse_args()
    maps = args.maps.split(",") if args.maps else [
        str(m) for m in sorted(_shared_data().glob("*_1k.hdr"))]
    if not maps:
        print(f"no maps: {_shared_data()} has no *_1k.hdr", file=sys.stderr)
        return 2
    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    reports = []
    with tempfile.TemporaryDirectory(prefix="shref-auto-") as tmp:
        chosen = {}
        for item in (args.scene_maps or "").split(";"):
            if "=" in item:
                scene, names = item.split("=", 1)
                chosen[scene] = [str(_shared_data() / n) for n in names.split(",")]
        jobs = [(None, None)] + [(s, m) for s in args.scenes.split(",")
                                 for m in chosen.get(s, maps)]
        extra = [] if args.time_budget is None else ["--time-budget", f"{args.time_budget:g}"]
        for i, (scene, envmap) in enumerate(jobs):
            row = _run(scene, envmap, Path(tmp) / f"r{i}", extra)
            print(json.dumps(row), flush=True)
            reports.append(row)
    ok = [r for r in reports if r["exit"] == 0]
    walls = sorted(r["wall_s"] for r in reports)
    doc = {"script": "benchmarks/auto_reports.py", "started_utc": started,
           "command_extra": extra,
           "cpu": next((line.split(":", 1)[1].strip() for line in
                        Path("/proc/cpuinfo").read_text().splitlines()
                        if line.startswith("model name")), "?"),
           "cores": os.cpu_count(), "target_s": TARGET_S, "reports": reports,
           "summary": {"reports": len(reports), "decided": sum(r["decided"] for r in ok),
                       "within_target": sum(r["wall_s"] <= TARGET_S and r.get("decided", False)
                                            for r in reports),
                       "median_wall_s": walls[len(walls) // 2], "max_wall_s": walls[-1]}}
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    (out / "auto_reports.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "auto_reports.md").write_text(_markdown(doc))
    print(f"wrote {out / 'auto_reports.json'} and {out / 'auto_reports.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
