"""``shref report``: the accuracy report of SH diffuse lighting against a Mitsuba reference."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from ..errors import ShrefInputError
from .common import (
    GI_FLAGS,
    MAP_FLAGS,
    MEASURE_FLAGS,
    add_flags,
    add_force_option,
    occlusion_fields,
    sampling_fields,
    settings_from_args,
)

__all__ = ["add_parser", "run", "add_bake_options", "bake_pairs"]

#: Scene of a bare ``shref report`` (the other defaults, shared by every command, are
#: those of shref.cli.common: sized to finish in well under a minute on 2 cores, measured
#: in docs/report.md).
DEFAULT_SCENE = "sphere"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "report"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shref report`` and its options on the subcommand parsers ``sub``."""
    p = sub.add_parser(
        "report", help="accuracy report: SH and lighting models versus a Mitsuba reference",
        description="Project an environment map onto SH, fit the lighting models engines ship "
                    "(L1 Geomerics, ZH3, ambient cube, spherical Gaussians, ambient dice), "
                    "render the reference with Mitsuba (two seeds, shadowed and unshadowed; "
                    "with interreflections when occlusion treatments are measured) and write "
                    "an HTML/Markdown/JSON report of the error and storage of every order and "
                    "model, and of every occlusion treatment (AO, bent normal, cone, PRT). With "
                    "no arguments: the built-in default map on a sphere.")
    p.add_argument("scene", nargs="?", default=DEFAULT_SCENE,
                   help=f"scene name or file (default: {DEFAULT_SCENE})")
    p.add_argument("--envmap", default=None,
                   help="environment map file or builtin:NAME (default: the built-in sky)")
    add_flags(p, *MEASURE_FLAGS, "models", "tolerance")
    p.add_argument("-o", "--output", default=None,
                   help="report directory (default: reports/SCENE-ENVMAP/)")
    p.add_argument("--images", default="key", metavar="all|key|none",
                   help="which predictions get images (previews, error maps): all, key "
                        "(default: the answer's and recommendations' choices and each "
                        "family's best) or none (checked by shref.report before any work)")
    add_force_option(p)
    add_bake_options(p)
    from ..conventions.materials import ENGINE_MATERIALS

    p.add_argument("--engine-material", default=None, metavar="NAME",
                   help="also predict what this engine's standard material shows for "
                        "shref's export (a row beside the orders, judged like a bake): "
                        f"{', '.join(ENGINE_MATERIALS)}")
    add_flags(p, *MAP_FLAGS)
    add_flags(p, *GI_FLAGS)
    p.set_defaults(handler=run)


def add_bake_options(p: argparse.ArgumentParser) -> None:
    """``--bake FILE`` (repeatable) and ``--convention NAME``: judge third-party bakes."""
    p.add_argument("--bake", action="append", default=[], metavar="FILE",
                   help="also judge this bake of the map (an engine's own SH file), shown as "
                        "its own row beside shref's orders; repeatable")
    p.add_argument("--convention", action="append", default=[], metavar="NAME",
                   help="convention of each --bake, in order (one for all, or one per "
                        "bake; default shref): the bake is judged in that engine's frame")


def bake_pairs(args: argparse.Namespace) -> list[tuple[str, str]]:
    """(file, convention) per ``--bake``; ``ShrefInputError`` if the counts do not match."""
    from ..conventions import get_convention

    bakes, convs = list(args.bake or []), list(args.convention or [])
    if convs and not bakes:
        raise ShrefInputError("--convention needs --bake (the convention of a bake file)")
    if len(convs) not in (0, 1, len(bakes)):
        raise ShrefInputError(f"give one --convention for all bakes or one per --bake; got "
                              f"{len(convs)} for {len(bakes)} bakes")
    convs = convs * len(bakes) if len(convs) == 1 else (convs or ["shref"] * len(bakes))
    for conv in convs:
        get_convention(conv)  # unknown names fail before anything renders
    return list(zip(bakes, convs, strict=True))


def _check_output(args: argparse.Namespace, output: str, pairs) -> None:
    """The report folder may be replaced (shref.outputs), checked before any work."""
    from ..outputs import check_output_dir, input_paths
    from .common import scene_inputs

    check_output_dir(output, command="report", force=args.force,
                     inputs=[*input_paths(args.envmap, *(f for f, _ in pairs)),
                             *scene_inputs(args.scene)])


def run(args: argparse.Namespace) -> int:
    """Run ``shref report``; returns the exit code (bad input raises ``ShrefInputError``)."""
    from ..envmap.builtin import DEFAULT_ENVMAP
    from ..measure import DEFAULT_TOLERANCE
    from ..measure.decision import answer_lines
    from ..measure.sequential import spent_words
    from ..report import build_report
    from ..report.images import IMAGES

    if args.images not in IMAGES:
        raise ShrefInputError(f"--images must be one of {', '.join(IMAGES)}, got "
                              f"{args.images!r}")
    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    settings = settings_from_args(args, scene=args.scene, envmap=args.envmap or DEFAULT_ENVMAP,
                                  orders=args.orders, **sampling_fields(args),
                                  resolution=args.resolution,
                                  window=args.window, tolerance=tolerance, seed=args.seed,
                                  cache=not args.no_cache, models=args.models,
                                  bakes=tuple(bake_pairs(args)),
                                  engine_material=args.engine_material, **occlusion_fields(args))
    env = settings.load_envmap()
    scene_name = Path(args.scene).stem if args.scene else DEFAULT_SCENE
    output = args.output or str(Path("reports") / _slug(f"{scene_name}-{env.name}"))
    _check_output(args, output, bake_pairs(args))
    report = build_report(settings, env, output_dir=output, progress=not args.no_progress,
                          images=args.images)
    print(f"report: {report.files['html']}")
    print(f"        {report.files['markdown']}, {report.files['metrics']}")
    print()
    print("\n".join(answer_lines(report.metrics["answer"])))
    print(spent_words(report.metrics["sampling"]))
    print()
    print(report.summary)
    return 0

