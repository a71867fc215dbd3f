"""Render cost of shref's reference renders (spp vs seconds), llvm_ad_rgb, warm kernels.

Run: ``PYTHONPATH=$PWD python benchmarks/reference_render_cost.py [ENVMAP]``. Prints one
line per configuration: median wall seconds of ``render_reference`` (two seeds, cache off)
over 3 repeats, and Mitsuba's ``direct`` integrator for one render of the same scene.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

import shref
from shref._backend import select_variant


def median_seconds(fn, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    select_variant("llvm_ad_rgb")
    import mitsuba as mi

    from shref.reference import load_scene, render_reference

    env = shref.load_envmap(sys.argv[1] if len(sys.argv) > 1 else "builtin:polynomial")
    sh = shref.project(env, 8)
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cpus, map {env.name}")
    configs = [("sphere", s) for s in (16, 64, 256, 1024)]
    configs += [(name, s) for name in ("occlusion", "torus") for s in (64, 256)]
    for scene, spp in configs:
        def run(orders=range(9), scene=scene, spp=spp):
            return render_reference(scene, env, sh, orders=orders, spp=spp, cache=False,
                                    progress=False)

        r = run()  # warm: compiles (or loads from ~/.drjit) the kernels
        full = r.mask == 1
        noise = np.sqrt(np.mean((r.shadowed[0] - r.shadowed[1])[full] ** 2) / 2)
        rel = noise / r.shadowed.mean(0)[full].mean()
        t_sh = median_seconds(run)
        t_plain = median_seconds(lambda: run(orders=()))
        mi_scene = load_scene(scene, env)
        direct = mi.load_dict({"type": "direct", "hide_emitters": True})
        mi.render(mi_scene, integrator=direct, spp=spp)
        t_direct = median_seconds(
            lambda s=mi_scene, d=direct, n=spp: np.array(mi.render(s, integrator=d, spp=n)))
        w, h = r.resolution
        print(f"{scene:9s} {w}x{h} spp {spp:5d} x2: orders 0-8 {t_sh:6.2f} s, no SH "
              f"{t_plain:6.2f} s | direct x1 {t_direct:6.2f} s | pixel noise "
              f"{rel:.4f} of mean")


if __name__ == "__main__":
    main()
