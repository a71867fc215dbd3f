"""``shref render``: ground-truth reference channels of a scene under a map, as EXR."""

from __future__ import annotations

import argparse

from ..errors import ShrefInputError
from .common import MAP_FLAGS, add_flags, add_force_option, envmap_from_args, scene_inputs, wants_gi

#: spp per render of ``shref render`` unless given: the fixed count of the measuring
#: commands before ``--spp auto`` (a render alone makes no decision to stop on).
FIXED_SPP = 256

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shref render`` and its options on the subcommand parsers ``sub``."""
    p = sub.add_parser("render", help="render reference E/pi channels (Mitsuba) to EXR",
                       description="Render SCENE (built-in name: sphere, occlusion, torus; or "
                       "a Mitsuba XML file, whose BSDFs become white diffuse and whose "
                       "emitters are replaced by the map) under --envmap: two independent "
                       "renders of the shadowed and unshadowed E/pi, the shading normal, "
                       "coverage, ambient occlusion and bent normal, the SH reconstruction "
                       "of each order, and with --gi the GI reference.")
    p.add_argument("scene", help="built-in scene name or Mitsuba XML file")
    p.add_argument("--envmap", required=True, help="image file or builtin:NAME")
    add_flags(p, "orders", "estimator", "resolution", "seed", "no-cache", "no-progress")
    # a render decides nothing, so it has no rounds to stop: a number, not the shared
    # --spp N|auto of the measuring commands
    p.add_argument("--spp", default=str(FIXED_SPP), metavar="N",
                   help=f"samples per pixel of each of the two independent reference renders "
                        f"(default: {FIXED_SPP})")
    p.add_argument("--coefficients", default=None, help="SH coefficients JSON to reconstruct "
                   "(default: exact projection of the map to max(orders))")
    p.add_argument("-o", "--output", required=True, help="output directory (render.exr, "
                   "metadata.json)")
    add_flags(p, "gi", "bounces", "albedo")  # --gi: the GI reference, channels gi_a/b, gi_var_a/b
    add_flags(p, *MAP_FLAGS)
    add_force_option(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``shref render``; returns the exit code (bad input raises ``ShrefInputError``)."""
    from ..envmap.rendered import RenderedMap
    from ..outputs import check_output_dir, input_paths
    from ..reference import render_reference
    from ..reference.gi import GISettings
    from ..reference.render import attach_sh_images
    from ..sh import load_coefficients, project
    from .common import gi_fields

    if str(args.spp).strip().lower() == "auto":
        raise ShrefInputError("--spp auto stops when a run's decisions are resolved, and "
                              "shref render makes none: give --spp N (default "
                              f"{FIXED_SPP})")
    from .common import check_spp_option

    args.spp = check_spp_option(args.spp)
    check_output_dir(args.output, command="render", force=args.force,
                     inputs=[*input_paths(args.envmap, args.coefficients),
                             *scene_inputs(args.scene)])
    resolution = args.resolution
    orders = args.orders
    rendered = RenderedMap.of(envmap_from_args(args.envmap, args))
    sh = None if args.coefficients is None else load_coefficients(args.coefficients)
    if sh is not None and orders and sh.order < max(orders):
        raise ShrefInputError(f"coefficients of order {sh.order} cannot give order "
                              f"{max(orders)}; pass --orders up to {sh.order}",
                              args.coefficients)
    # render first: its size limits are checked before any work, and the projection
    # (of the lat-long Mitsuba renders, as the reference sees it) needs no render
    gi = None
    if wants_gi(args):
        fields = gi_fields(args)
        gi = GISettings(fields["gi_max_depth"], fields["gi_albedo"])
    render = render_reference(args.scene, rendered, basis_order=max(orders, default=-1),
                              spp=args.spp, resolution=resolution, seed=args.seed,
                              cache=not args.no_cache, progress=not args.no_progress, gi=gi,
                              estimator=args.estimator)
    if orders:
        sh = sh if sh is not None else project(rendered, max(orders))
        render = attach_sh_images(render, sh, orders)
    path = render.save(args.output)
    w, h = render.resolution
    how = "from cache" if render.metadata.get("cache", {}).get("hit") else (
        f"in {render.metadata['render_seconds']:.2f} s")
    print(f"wrote {path} ({w}x{h}, {render.metadata['spp']} spp x 2, orders "
          f"{render.orders}, {how})")
    return 0
