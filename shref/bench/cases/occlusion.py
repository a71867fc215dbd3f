"""``occlusion_transfer`` and ``gi_reference``: the occlusion pass and the GI reference.

``occlusion_transfer``: the occlusion pass (AO, bent normal and the shadowed transfer
vectors of order 8, :func:`shref.occlusion.render_transfer`) over the samples of a
reference render, against that render (target <= 2x). ``gi_reference``: the GI
integrator (:mod:`shref.reference.gi`) against Mitsuba's ``path`` on the same scene,
depth, spp and seed (goal <= 1.2x per sample).
"""

from __future__ import annotations

import numpy as np

from ..harness import BenchContext, CaseResult, interleaved_timings, register_case, synthetic_map

__all__ = ["occlusion_transfer", "gi_reference"]


@register_case("occlusion_transfer",
               "Occlusion pass: transfer vectors of order 8 vs the reference render")
def occlusion_transfer(ctx: BenchContext) -> CaseResult:
    """The occlusion pass (AO, bent normal, shadowed transfer of order 8) over the samples
    of a reference render, against that render: target <= 2x."""
    from ...envmap.latlong import LatLongEnvMap
    from ...occlusion import render_transfer
    from ...reference import render_reference

    side = 64 if ctx.quick else 256
    spp = 4 if ctx.quick else 16
    order = 8
    env = LatLongEnvMap(synthetic_map(128, 256))

    def reference(basis_order):
        return render_reference("occlusion", env, None, basis_order=basis_order, spp=spp,
                                resolution=(side, side), cache=False, progress=False)

    render = reference(order)
    runs = min(ctx.repeat, 3)
    t = interleaved_timings({
        "reference_basis8": lambda: reference(order),
        "reference_no_basis": lambda: reference(-1),
        "transfer8": lambda: render_transfer(render, order=order),
        "transfer8_interreflected4": lambda: render_transfer(render, order=order, bounces=4,
                                                             shadowed=False),
    }, runs, rounds=min(runs, 3))
    row = {"scene": "occlusion", "pixels": side * side, "spp": spp, "order": order,
           **{f"{k}_ms": v for k, v in t.items()},
           "transfer8_over_reference_basis8": t["transfer8"]["median"]
           / t["reference_basis8"]["median"],
           "transfer8_over_reference_no_basis": t["transfer8"]["median"]
           / t["reference_no_basis"]["median"],
           "interreflected_over_reference_basis8": t["transfer8_interreflected4"]["median"]
           / t["reference_basis8"]["median"]}
    ratio = row["transfer8_over_reference_basis8"]
    notes = [
        f"scene 'occlusion', {side}x{side} px, {spp} spp x 2 seeds; reference = "
        "render_reference (two renders: shadowed, unshadowed, AO, normals, and the basis "
        "moments of order 8 as a report at order 8 renders them, or none); transfer = "
        "render_transfer over that render's passes and seeds (AO, bent normal and 81 "
        "transfer vectors per sample, one shadow ray each); interreflected: 81 x 3 "
        "vectors, up to 4 bounces",
        f"times: medians of {runs} warm calls, interleaved",
    ]
    targets = [{"target": "transfer vectors of order 8 <= 2x the reference render (basis 8)",
                "value": ratio, "met": bool(ratio <= 2.0)}]
    return CaseResult([row], notes, targets,
                      parameters={"scene": "occlusion", "width": side, "height": side,
                                  "spp": spp, "order": order, "interreflected_bounces": 4})


@register_case("gi_reference", "GI reference: cost per sample vs Mitsuba path")
def gi_reference(ctx: BenchContext) -> CaseResult:
    """shref_gi against Mitsuba's path, same scene, depth, spp and seed: goal <= 1.2x."""
    import mitsuba as mi

    from ...envmap.latlong import LatLongEnvMap
    from ...reference import load_scene
    from ...reference.gi import GISettings, make_gi_integrator

    side = 48 if ctx.quick else 160
    spp = 4 if ctx.quick else 32
    env = LatLongEnvMap(synthetic_map(128, 256))
    rows, targets = [], []
    for scene_name in ("occlusion", "room"):
        scene = load_scene(scene_name, env, resolution=(side, side * 3 // 4), albedo=0.8)
        for depth in ((4,) if ctx.quick else (4, 8)):
            ours = make_gi_integrator(GISettings(depth))
            path = mi.load_dict({"type": "path", "max_depth": depth, "rr_depth": depth,
                                 "hide_emitters": True})
            runs = min(ctx.repeat, 5)
            t = interleaved_timings({
                "shref_gi": lambda i=ours, s=scene: np.asarray(
                    mi.render(s, integrator=i, spp=spp, seed=0)),
                "path": lambda i=path, s=scene: np.asarray(
                    mi.render(s, integrator=i, spp=spp, seed=0)),
            }, runs, rounds=min(runs, 3))
            samples = side * (side * 3 // 4) * spp
            ratio = t["shref_gi"]["median"] / t["path"]["median"]
            rows.append({"scene": scene_name, "max_depth": depth, "pixels": samples // spp,
                         "spp": spp, "shref_gi_ms": t["shref_gi"], "path_ms": t["path"],
                         "shref_gi_ns_per_sample": t["shref_gi"]["median"] / samples * 1e6,
                         "path_ns_per_sample": t["path"]["median"] / samples * 1e6,
                         "shref_gi_over_path": ratio})
            targets.append({"target": f"{scene_name}, max_depth {depth}: shref_gi <= 1.2x "
                            "path (goal)", "value": ratio, "met": bool(ratio <= 1.2)})
    notes = ["one mi.render each (one seed), albedo 0.8, no Russian roulette in either; "
             "shref_gi adds the per-sample second moment (one AOV) and the unbounded shadow "
             "ray; the same estimator otherwise (equal images at the same seed on scenes "
             "whose bounding box is right)", f"medians of {min(ctx.repeat, 5)} warm calls"]
    return CaseResult(rows, notes, targets,
                      parameters={"scenes": ["occlusion", "room"], "width": side,
                                  "height": side * 3 // 4, "spp": spp, "albedo": 0.8,
                                  "max_depths": [4] if ctx.quick else [4, 8]})
