"""``reference_estimators``: the ``cv`` reference against the ``plain`` one, same run, same seeds.

For each scene and map both estimators render the same film with the same seeds (so the
same camera rays and direction samples); the figure of merit is the variance of a pixel
mean times the render time per render (lower is better): the gain is the ratio
(variance × time) of ``plain`` over that of ``cv``, i.e. how many times less render time
``cv`` needs for the same noise. The variance is the mean over fully covered pixels (and
channels and both renders) of the per-pixel estimate from per-sample second moments;
``two_seed_variance`` is the same from the two independent renders, mean((a − b)²)/2, as
a cross-check. The reference judged is the one decisions use: unshadowed on the convex
sphere (where it equals shadowed), shadowed on the occluded scenes.

Full run: 128x128, 64 spp, ``builtin:sunsky`` and the 1K maps venice_sunset and
rooitou_park of ``../shared/data`` (``$SHREF_SHARED_DATA``; skipped there when absent), on
the sphere, occlusion and bunny scenes. ``--quick``: 32x32, 8 spp, sunsky only.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from ..harness import BenchContext, CaseResult, register_case
from .sweep import _shared_data

__all__ = ["reference_estimators"]

#: warm calls timed per estimator (each call of render_reference is two renders)
RUNS = 5
ESTIMATORS = ("plain", "cv")
SCENES = {"sphere": "unshadowed", "occlusion": "shadowed", "bunny": "shadowed"}
REAL_MAPS = ("venice_sunset_1k.hdr", "rooitou_park_1k.hdr")


def _maps(quick: bool) -> dict[str, str]:
    maps = {"sunsky": "builtin:sunsky"}
    if not quick:
        for name in REAL_MAPS:
            path = _shared_data() / name
            if path.is_file():
                maps[name.removesuffix(".hdr")] = str(path)
    return maps


@register_case("reference_estimators",
               "Reference estimators: cv vs plain, variance x render time, same seeds")
def reference_estimators(ctx: BenchContext) -> CaseResult:
    """Per scene and map: variance of a pixel mean, render time, and their product's gain."""
    from ...envmap import RenderedMap, load_envmap
    from ...reference.render import render_reference

    side, spp = (32, 8) if ctx.quick else (128, 64)
    runs = min(ctx.repeat, RUNS)
    rows = []
    maps = _maps(ctx.quick)
    for map_name, spec in maps.items():
        rendered = RenderedMap.of(load_envmap(spec))
        for scene, reference in SCENES.items():
            renders = {estimator: functools.partial(
                render_reference, scene, rendered, spp=spp, resolution=(side, side), seed=11,
                estimator=estimator, cache=False, progress=False) for estimator in ESTIMATORS}
            for render in renders.values():
                render()  # compiles the kernel
            times = {estimator: [] for estimator in ESTIMATORS}
            for _ in range(runs):  # alternating, so load from others hits both alike
                for estimator, render in renders.items():
                    t0 = time.perf_counter()
                    render()
                    times[estimator].append((time.perf_counter() - t0) * 1e3 / 2.0)
            out = {}
            for estimator, render in renders.items():
                r = render()
                sel = r.mask >= 1.0
                a, b = getattr(r, reference)
                out[estimator] = {
                    "ms": min(times[estimator]),  # per render (a call makes two)
                    "ms_median": sorted(times[estimator])[len(times[estimator]) // 2],
                    "variance": float(getattr(r, f"{reference}_variance")[:, sel].mean()),
                    "two_seed_variance": float(np.mean((a - b)[sel] ** 2) / 2.0),
                    "mean": float(getattr(r, reference)[:, sel].mean()),
                }
            p, c = out["plain"], out["cv"]
            rows.append({
                "scene": scene, "map": map_name, "reference": reference,
                "spp": spp, "pixels": side * side,
                "plain_ms_per_render": p["ms"], "cv_ms_per_render": c["ms"],
                "plain_ms_per_render_median": p["ms_median"],
                "cv_ms_per_render_median": c["ms_median"],
                "plain_variance": p["variance"], "cv_variance": c["variance"],
                "plain_two_seed_variance": p["two_seed_variance"],
                "cv_two_seed_variance": c["two_seed_variance"],
                "variance_ratio": p["variance"] / c["variance"],
                "time_ratio": c["ms"] / p["ms"],
                "gain_variance_x_time": (p["variance"] * p["ms"]) / (c["variance"] * c["ms"]),
                "cv_relative_noise_per_pixel": math.sqrt(c["variance"]) / c["mean"],
                "plain_relative_noise_per_pixel": math.sqrt(p["variance"]) / p["mean"],
                "mean_difference_in_plain_sd": (c["mean"] - p["mean"])
                / math.sqrt(p["variance"] / sel.sum()),
            })
    notes = [
        f"{side}x{side} px, {spp} spp per render, seed 11, control order 8; times per "
        f"render are the minimum (and median) of {runs} warm calls of render_reference "
        "(two renders each) per estimator, the estimators' calls alternating so that load "
        "from other processes hits both alike; the gain uses the minima",
        "gain = (variance x time per render) of plain / that of cv: how many times less "
        "render time cv needs for the same noise; variance = mean per-pixel variance of "
        "the pixel mean over fully covered pixels (two_seed_* = mean((a-b)^2)/2, a check)",
        "cv_relative_noise_per_pixel: the standard deviation of one pixel's mean relative "
        "to the image mean at this spp (0 = the noise-free limit of a convex object)",
        f"maps: {', '.join(maps)} (real 1K maps from ../shared/data when present)",
    ]
    return CaseResult(rows, notes, parameters={"width": side, "height": side, "spp": spp,
                                               "scenes": list(SCENES), "maps": list(maps)})
