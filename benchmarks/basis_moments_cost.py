"""Cost of basis-moment channels vs the former per-order SH channels (llvm_ad_rgb).

Run: ``PYTHONPATH=$PWD python benchmarks/basis_moments_cost.py``. With a shref whose
``render_reference`` has ``basis_order`` it times the basis moments of order L ((L+1)²
AOVs), alone and with the images of orders 0..L attached (``sh_image``); with an older
shref (per-order channels, 3 AOVs per order) it times ``orders=0..L``. Both time the
reference without SH. Sphere, 128x128, polynomial map, two seeds per render, cache off;
``first`` is the first call in the process (tracing + LLVM compile, or a load from
Dr.Jit's kernel cache ``~/.drjit``), ``warm`` the median of 3 further calls.
"""

from __future__ import annotations

import inspect
import os
import statistics
import time

import shref
from shref._backend import select_variant


def timed(fn, repeats=3):
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return first, statistics.median(times)


def main():
    select_variant("llvm_ad_rgb")
    from shref.reference import render_reference

    moments = "basis_order" in inspect.signature(render_reference).parameters
    env = shref.load_envmap("builtin:polynomial")
    sh = shref.project(env, 16)
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cpus, "
          f"{'basis moments' if moments else 'per-order channels'} ({shref.__file__})")

    def run(spp, **kw):
        return lambda: render_reference("sphere", env, sh if kw.get("orders") else None,
                                        spp=spp, resolution=(128, 128), cache=False,
                                        progress=False, **kw)

    for spp in (64, 256):
        cases = [("no SH", {})]
        for L in (8, 16):
            if moments:
                cases += [(f"basis {L} ({(L + 1) ** 2} AOVs)", {"basis_order": L}),
                          (f"basis {L} + images 0-{L}", {"orders": range(L + 1)})]
            else:
                cases += [(f"orders 0-{L} ({3 * (L + 1)} AOVs)", {"orders": range(L + 1)})]
        for label, kw in cases:
            first, warm = timed(run(spp, **kw))
            print(f"spp {spp:3d} x2  {label:28s} first {first:6.2f} s  warm {warm:6.2f} s",
                  flush=True)


if __name__ == "__main__":
    main()
