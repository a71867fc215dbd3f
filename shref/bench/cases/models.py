"""``models_fit``: fitting every model of the default set against the order-8 projection."""

from __future__ import annotations

import time

from ..harness import BenchContext, CaseResult, interleaved_timings, register_case, synthetic_map

__all__ = ["models_fit"]


@register_case("models_fit", "Fit every lighting model of the default set vs the exact "
                             "order-8 SH projection (RGB float32 lat-long)")
def models_fit(ctx: BenchContext) -> CaseResult:
    """``shref.models.fit_models`` of :data:`~shref.models.DEFAULT_MODELS` (one shared
    projection at the highest band they need, then every fit) against
    ``shref.sh.project`` of the same map at order 8, timed side by side; then each fit
    alone from that shared projection, and the first call of the set in this process."""
    from ...envmap.latlong import LatLongEnvMap
    from ...envmap.rendered import RenderedMap
    from ...models import DEFAULT_MODELS, FitSource, fit_models, parse_model
    from ...sh.projection import project

    h, w = (128, 256) if ctx.quick else (1024, 2048)
    env = RenderedMap.of(LatLongEnvMap(synthetic_map(h, w)))
    band = max(parse_model(s).required_order for s in DEFAULT_MODELS)
    t0 = time.perf_counter()
    fit_models(env, DEFAULT_MODELS)
    first_ms = (time.perf_counter() - t0) * 1e3
    t = interleaved_timings({"project_8": lambda: project(env, 8),
                             "fit_all": lambda: fit_models(env, DEFAULT_MODELS),
                             "project_band": lambda: project(env, band)}, ctx.repeat)
    ratio = t["fit_all"]["median"] / t["project_8"]["median"]
    rows = [{"what": "SH projection, order 8 (exact)", "ms": t["project_8"],
             "ratio_over_order_8": 1.0},
            {"what": f"every default model: {', '.join(DEFAULT_MODELS)}", "ms": t["fit_all"],
             "ratio_over_order_8": ratio},
            {"what": f"of which the shared projection, band {band}", "ms": t["project_band"],
             "ratio_over_order_8": t["project_band"]["median"] / t["project_8"]["median"]}]
    source = FitSource.of(env)
    source.radiance_sh(band)
    each = interleaved_timings({s: (lambda s=s: fit_models(source, [s])) for s in DEFAULT_MODELS},
                               ctx.repeat)
    rows += [{"what": f"fit {s} from the shared projection", "ms": each[s],
              "ratio_over_order_8": each[s]["median"] / t["project_8"]["median"]}
             for s in DEFAULT_MODELS]
    notes = [
        f"map {w}x{h}x3 float32 (seeded sky + noise) as a RenderedMap; the default set needs "
        f"the radiance SH to band {band} (spherical Gaussians: the band bounding the truncation "
        "of every lobe integral by 1e-7, shref.models.spherical_gaussians); the other fits "
        "read bands <= 4 of it",
        "fit_all = fit_models(map, DEFAULT_MODELS): the projection to that band plus every "
        "fit; timed in 3 interleaved rounds of warm series with the order-8 projection "
        "(interleaved_timings)",
        f"first call of the set in this process (imports of scipy.special, the Gram series "
        f"of the hemisphere bases): {first_ms:.0f} ms, not included above",
    ]
    targets = [{"target": "every default model / order-8 projection <= 3.0", "value": ratio,
                "met": bool(ratio <= 3.0)}]
    return CaseResult(rows, notes, targets, {"width": w, "height": h, "channels": 3,
                                             "models": list(DEFAULT_MODELS), "band": band})
