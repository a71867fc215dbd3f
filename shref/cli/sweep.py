"""``shref sweep``: every map × scene × prediction on Dask, resumable, into a database.

``shref sweep MAPS... -o DIR`` measures; re-running the same command resumes (finished
tasks are skipped by map content hash and settings). ``shref sweep --summary DIR``
writes the summary of what the database holds, at any time. Exit codes: 0 every task
measured, 1 some tasks failed (recorded with their errors, listed), 2 bad input, 3 no
backend, 130 interrupted (everything finished so far is kept; one line says how to resume).
"""

from __future__ import annotations

import argparse
import sys

from ..errors import ShrefInputError

__all__ = ["add_parser", "run"]

DEFAULT_SCENES = "sphere"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shref sweep`` and its options on the subcommand parsers ``sub``."""
    from ..sweep.runner import DEFAULT_RETRIES, DEFAULT_TASK_TIMEOUT
    from .common import GI_FLAGS, MAP_FLAGS, MEASURE_FLAGS, add_flags

    p = sub.add_parser(
        "sweep", help="measure a library of maps on Dask into a database (resumable)",
        description="Measure every map (files, folders searched recursively, builtin: specs) "
                    "on every scene, each prediction of shref.measure against every "
                    "reference, on Dask distributed; results go to DIR/sweep.sqlite as tasks "
                    "finish. Re-running the same command resumes. See docs/sweep.md.")
    p.add_argument("maps", nargs="*", metavar="MAPS",
                   help="map files, folders of maps, or builtin:NAME specs")
    p.add_argument("-o", "--output", metavar="DIR", help="sweep folder (database, summary)")
    p.add_argument("--summary", metavar="DIR", default=None,
                   help="only write the summary of the sweep in DIR (any time, also during "
                        "a run) and exit")
    p.add_argument("--scenes", default=DEFAULT_SCENES,
                   help=f"comma-separated scenes (names or XML files; default {DEFAULT_SCENES})")
    add_flags(p, *MEASURE_FLAGS, "models", "metric", "tolerance")
    p.add_argument("--scheduler", default="local",
                   help="local (one worker per core, default), local:N, tcp://HOST:PORT (an "
                        "existing Dask scheduler) or serial (in this process)")
    p.add_argument("--retries", type=int, default=DEFAULT_RETRIES,
                   help="extra attempts of a task that failed other than by bad input or a "
                        f"timeout (default {DEFAULT_RETRIES})")
    p.add_argument("--task-timeout", type=float, default=DEFAULT_TASK_TIMEOUT,
                   metavar="SECONDS",
                   help="fail a task that executes longer than this on a Dask worker, and "
                        f"restart the worker (default {DEFAULT_TASK_TIMEOUT:g}; 0 for none; "
                        "not applied by --scheduler serial)")
    p.add_argument("--drjit-threads", type=int, default=None,
                   help="Dr.Jit threads per worker (default: the CPUs of its host shared "
                        "among the Dask threads there; 1 per worker for local)")
    p.add_argument("--dashboard-address", default=":8787",
                   help="where a local cluster serves the Dask dashboard (default :8787; "
                        "'none' for none)")
    p.add_argument("--memory-limit", default=None,
                   help="memory of each local worker, e.g. 12GiB (default: the machine's "
                        "memory / workers; a 16K map needs ~12 GiB, docs/scaling.md)")
    p.add_argument("--export", action="append", default=[], metavar="FILE",
                   help="also export the results to FILE.parquet or FILE.csv (repeatable)")
    p.add_argument("--no-summary", action="store_true", help="do not write the summary")
    p.add_argument("--force", action="store_true",
                   help="write the sweep into a non-empty folder that holds no sweep.sqlite")
    add_flags(p, *GI_FLAGS, "gi")
    add_flags(p, *MAP_FLAGS)
    p.set_defaults(handler=run)


def _list(text: str | None) -> tuple[str, ...]:
    return tuple(x.strip() for x in (text or "").split(",") if x.strip())


def _settings(args: argparse.Namespace) -> list:
    from .common import occlusion_fields, sampling_fields, settings_from_args, wants_gi

    scenes = _list(args.scenes)
    if not scenes:
        raise ShrefInputError("--scenes names no scene")
    fields = dict(orders=args.orders, **sampling_fields(args), resolution=args.resolution,
                  seed=args.seed, window=args.window, cache=not args.no_cache,
                  models=args.models, gi=wants_gi(args), **occlusion_fields(args))
    if args.metric is not None:
        fields["metric"] = args.metric
    if args.tolerance is not None:
        fields["tolerance"] = args.tolerance
    return [settings_from_args(args, scene=scene, **fields) for scene in scenes]


def _check_exports(args: argparse.Namespace) -> None:
    """Every --export target is a .parquet/.csv file shref may write (shref.outputs)."""
    from ..outputs import check_output_file, input_paths

    inputs = input_paths(*args.maps)
    for target in args.export:
        if not target.lower().endswith((".parquet", ".csv")):
            raise ShrefInputError("export format must be .parquet or .csv (by the suffix)",
                                  target)
        check_output_file(target, inputs=inputs, what="export file")


def _summary_only(args: argparse.Namespace) -> int:
    from ..sweep.export import export_results
    from ..sweep.summary import write_summary

    if args.maps:
        raise ShrefInputError("--summary DIR takes no maps (it reads the database in DIR)")
    _check_exports(args)
    files = write_summary(args.summary, metric=args.metric, tolerance=args.tolerance,
                          reference=args.reference, progress=not args.no_progress)
    print(f"summary: {files['html']}\n         {files['markdown']}, {files['json']}")
    for target in args.export:
        n = export_results(args.summary, target)
        print(f"exported {n} rows to {target}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``shref sweep``; returns the exit code (bad input raises ``ShrefInputError``)."""
    from ..sweep.runner import SweepInterrupted, check_task_timeout, run_sweep
    from ..sweep.scheduler import check_memory_limit, parse_scheduler

    if args.summary is not None:
        return _summary_only(args)
    if not args.maps:
        raise ShrefInputError("name the maps to sweep (files, folders or builtin: specs), or "
                              "--summary DIR")
    if not args.output:
        raise ShrefInputError("-o DIR is required: the sweep folder (database and summary)")
    if args.retries < 0:
        raise ShrefInputError(f"--retries must be >= 0, got {args.retries}")
    if args.drjit_threads is not None and args.drjit_threads < 1:
        raise ShrefInputError(f"--drjit-threads must be >= 1, got {args.drjit_threads}")
    from ..sweep.runner import check_sweep_folder

    check_sweep_folder(args.output, force=args.force)
    _check_exports(args)
    spec = parse_scheduler(args.scheduler)
    if args.memory_limit is not None and spec.kind != "local":
        raise ShrefInputError("--memory-limit is for --scheduler local / local:N (an existing "
                              "cluster's workers take dask worker --memory-limit)")
    check_memory_limit(args.memory_limit)
    task_timeout = check_task_timeout(args.task_timeout)
    settings = _settings(args)
    dashboard = None if args.dashboard_address in ("none", "") else args.dashboard_address
    try:
        outcome = run_sweep(args.maps, settings, args.output, scheduler=spec,
                            retries=args.retries, task_timeout=task_timeout,
                            variant=args.variant, drjit_threads=args.drjit_threads,
                            progress=not args.no_progress, summary=not args.no_summary,
                            dashboard_address=dashboard, memory_limit=args.memory_limit)
    except SweepInterrupted as stop:
        o = stop.outcome
        print(f"shref: sweep interrupted: {o.computed + o.skipped} of {o.planned} tasks "
              f"stored in {o.database} ({o.computed} measured in this run); run the same "
              "command again to resume", file=sys.stderr)
        return 130
    if outcome.summary:
        print(f"summary: {outcome.summary['html']}\n         {outcome.summary['markdown']}")
    print(f"database: {outcome.database}")
    for target in args.export:
        from ..sweep.export import export_results

        n = export_results(args.output, target)
        print(f"exported {n} rows to {target}")
    if outcome.failed:
        where = "listed above" + ("" if args.no_summary else " and in the summary")
        print(f"shref: {outcome.failed} of {outcome.planned} tasks failed ({where})",
              file=sys.stderr)
    return outcome.exit_code
