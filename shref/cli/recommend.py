"""``shref recommend``: the smallest SH order, and the cheapest order or lighting model by
storage, that meet a tolerance, per map and scene."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import ShrefInputError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shref recommend`` and its options on the subcommand parsers ``sub``."""
    from .common import GI_FLAGS, MAP_FLAGS, MEASURE_FLAGS, add_flags

    p = sub.add_parser("recommend", help="recommend the smallest SH order, and the cheapest "
                       "order, lighting model or (order, occlusion treatment), meeting a "
                       "tolerance")
    p.add_argument("scene", nargs="?", default="sphere", help="scene (default: sphere)")
    p.add_argument("--envmap", nargs="+", required=True,
                   help="maps: files, builtin:NAME specs or folders of maps (searched "
                        "recursively, six cube faces one map, as shref sweep)")
    add_flags(p, "tolerance", "metric", *MEASURE_FLAGS, "models")
    p.add_argument("--budget", type=int, default=None, metavar="FLOATS",
                   help="only predictions storing at most this many floats per probe (RGB; "
                        "plus per vertex for an occlusion treatment) compete for the cheapest "
                        "answer")
    p.add_argument("-o", "--output", default=None,
                   help="folder for recommend.json and recommend.md (default: printed only, "
                        "or reports/recommend/ when a folder of maps is given)")
    add_flags(p, *MAP_FLAGS)
    add_flags(p, *GI_FLAGS)

    from .report import add_bake_options

    add_bake_options(p)  # --bake FILE --convention NAME: one map only
    p.set_defaults(handler=run)


def _settings(spec: str, args: argparse.Namespace):
    """The settings of one map: those shref.decide.recommend.recommend uses, with every
    option given."""
    from ..decide.recommend import map_settings
    from ..measure import DEFAULT_TOLERANCE
    from .common import envmap_options, occlusion_fields, sampling_fields

    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    fields = sampling_fields(args)
    return map_settings(spec, scene=args.scene, tolerance=tolerance, metric=args.metric,
                        window=args.window, max_order=max(args.orders), spp=fields.pop("spp"),
                        models=args.models, envmap_options=envmap_options(args),
                        **occlusion_fields(args)).replace(
        orders=tuple(args.orders), resolution=args.resolution, seed=args.seed,
        cache=not args.no_cache, **fields)


def _expand(specs: list[str]) -> tuple[list[str], bool]:
    """The maps named (shref.envmap.expand_maps, the sweep's rule) and whether a folder
    was among them."""
    from ..envmap import expand_maps
    from ..envmap.load import BUILTIN_PREFIX

    folder = any(not s.startswith(BUILTIN_PREFIX) and Path(s).is_dir() for s in specs)
    return expand_maps(specs), folder


def _check_output(out_dir: str | None, args: argparse.Namespace) -> None:
    """The -o folder and its two files may be written (shref.outputs), before any work."""
    from ..outputs import check_output_file, input_paths

    if out_dir is None:
        return
    if Path(out_dir).exists() and not Path(out_dir).is_dir():
        raise ShrefInputError("exists and is not a folder; -o names the folder of "
                              "recommend.json and recommend.md", out_dir)
    inputs = input_paths(*args.envmap, *(args.bake or []))
    for name in ("recommend.json", "recommend.md"):
        check_output_file(Path(out_dir) / name, inputs=inputs)


def run(args: argparse.Namespace) -> int:
    """Run ``shref recommend``; returns the exit code (bad input raises ``ShrefInputError``).

    Per map: one measurement and its answer (:func:`shref.measure.decision.decide_measurement`),
    a row per tolerance. Exit 0 when every map has an answer at the deciding tolerance
    (``--tolerance``, or the loosest of the ladder), 1 when some map has none, 2 on bad
    input (the other maps' answers are still written).
    """
    from tqdm import tqdm

    from .._atomic import atomic_write_text
    from ..decide.recommend import answers_table
    from ..measure.decision import DEFAULT_LADDER, answer_lines, decide_measurement
    from ..measure.names import metric_value
    from ..measure.run import measure
    from ..sh.coefficients import SHREF_CONVENTION
    from .report import bake_pairs

    # the shared options are checked and converted already (shref.cli.common.check_flags)
    args.metric = args.metric or "rel_rmse"  # RunSettings' default
    tolerances = None if args.tolerance is None else [args.tolerance]
    if args.budget is not None and args.budget < 1:
        raise ShrefInputError(f"--budget must be >= 1 float, got {args.budget}")
    maps, folder = _expand(args.envmap)
    _check_output(args.output or ("reports/recommend" if folder else None), args)
    pairs = bake_pairs(args)
    if pairs and len(maps) != 1:
        raise ShrefInputError(f"--bake judges a bake of one map; got {len(maps)} maps")
    deciding = args.tolerance if args.tolerance is not None else max(DEFAULT_LADDER)
    answers, errors, bakes = [], {}, []
    for spec in tqdm(maps, desc="recommend", unit="map", file=sys.stderr,
                     disable=args.no_progress or not sys.stderr.isatty() or len(maps) < 2):
        try:
            settings = _settings(spec, args).replace(bakes=tuple(pairs))
            m = measure(settings, progress=False)
            answer = decide_measurement(m, tolerances=tolerances, budget=args.budget)
        except ShrefInputError as exc:
            if len(maps) == 1:
                raise
            errors[spec] = exc.problem
            continue
        answers.append(answer)
        bakes += _bake_rows(m, answer, args.metric, deciding, metric_value)
    table = answers_table(answers, errors)
    print(table, end="")
    for a in answers:
        print(f"\n{a.envmap} on {a.scene}:")
        print("\n".join(answer_lines(a.to_json())))
    for b in bakes:
        own = b["shref_value_at_order"]
        print(f"bake {b['file']} ({b['convention']}, order {b['order']}): {b['metric']} = "
              f"{b['value']:.4g} ({'meets' if b['meets_tolerance'] else 'does not meet'} "
              f"{b['metric']} <= {deciding:g}"
              + ("" if own is None else f"; shref's order {b['order']}: {own:.4g}")
              + f"); diagnose: {b['diagnosis']}")
    out_dir = args.output or ("reports/recommend" if folder else None)
    if out_dir:
        doc = {"format": "shref.recommend/2", "metric": args.metric,
               "tolerances": [r.tolerance for r in answers[0].rows] if answers else [],
               "deciding_tolerance": deciding, "reference": args.reference,
               "models": list(args.models), "budget": args.budget, "occlusion": args.occlusion,
               "quantity": "E/pi (radiance of a white Lambertian surface)",
               "cost": "floats per probe + floats per vertex",
               "frame": SHREF_CONVENTION["world_frame"], "sh_convention": SHREF_CONVENTION,
               "answers": [a.to_json() for a in answers], "errors": errors,
               **({"bakes": bakes} if bakes else {})}
        atomic_write_text(Path(out_dir) / "recommend.json", json.dumps(doc, indent=1) + "\n")
        atomic_write_text(Path(out_dir) / "recommend.md", table)
        print(f"wrote {out_dir}/recommend.json and recommend.md")
    if errors:  # the other maps' results are kept (recommend.json lists the errors too)
        for spec, problem in errors.items():
            print(f"shref: error: {spec}: {problem}", file=sys.stderr)
        return 2
    met = all(a.row(deciding).choice is not None for a in answers)
    return 0 if met else 1


def _bake_rows(m, answer, metric: str, tolerance: float, metric_value) -> list[dict]:
    """The bakes the answer judged beside its candidates (:attr:`Answer.beside`), with
    their file, convention, diagnosis and shref's own value at the same order."""
    doc = answer.to_json()
    row = [r["tolerance"] for r in doc["rows"]].index(tolerance)
    rows = []
    for b in doc["beside"]:
        prov = m.predictions[b["key"]].coefficients.provenance
        own = m.sh_orders().get(b["order"])
        rows.append({"file": prov["bake_file"], "convention": prov["convention"],
                     "order": b["order"], "metric": metric, "value": b["value"],
                     "reference": answer.reference, "meets_tolerance": b["meets"][row],
                     "shref_value_at_order": None if own is None else metric_value(
                         metric, m.metrics[own.key][answer.reference]),
                     "diagnosis": prov["diagnosis"]})
    return rows
