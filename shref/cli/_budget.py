"""Every command's :class:`~shref._cost.Workload`, from its arguments and map headers only.

:func:`check_budget` runs in :func:`shref.cli.main` after the shared flags are checked and
before the command's handler, so every command estimates its peak memory (and, for a
long run, its time) before it reads, projects or renders anything: one builder per
command in :data:`BUILDERS`. Maps are sized from their headers
(:func:`shref.envmap.size.map_size`); a folder or list of maps by its largest map (the
:data:`LIBRARY_HEADERS` largest files by size are opened, so a library of 10^4 maps costs
a few header reads). What cannot be told before loading is stated where it is assumed: a
scene's own film (``--resolution scene``) counts as :data:`SCENE_FILM_PIXELS`.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from collections.abc import Callable, Iterable

from .._cost import FIXED_CHANNELS, Workload, check

__all__ = ["check_budget", "BUILDERS", "LIBRARY_HEADERS", "SCENE_FILM_PIXELS"]

#: headers opened per library (its largest files by size; built-in specs are sized exactly)
LIBRARY_HEADERS = 8
#: pixels assumed for ``--resolution scene`` (a user scene's film is read only when loaded)
SCENE_FILM_PIXELS = 512 * 512


def _largest(specs: Iterable[str], args: argparse.Namespace):
    """(spec, MapSize) of the largest of ``specs`` by rendered texels, or (None, None)."""
    from ..envmap.size import map_size

    specs = list(specs)
    files = [s for s in specs if not s.startswith("builtin:") and os.path.isfile(s)]
    files.sort(key=lambda s: os.stat(s).st_size, reverse=True)
    others = [s for s in specs if s not in set(files)]
    best = (None, None)
    for spec in files[:LIBRARY_HEADERS] + others[:LIBRARY_HEADERS]:
        size = _quiet(map_size, spec, layout=getattr(args, "layout", "auto") or "auto",
                      rows=getattr(args, "rows", None))
        if size is not None and (best[1] is None or size.rendered > best[1].rendered):
            best = (spec, size)
    return best


def _quiet(read: Callable, *args, **kwargs):
    """``read(...)``, or None where it refuses an input: a bad header, folder or gate file
    is the command's to report, in its own order (output targets first), before any work
    there too; only the limits are refused here."""
    from ..errors import ShrefInputError

    try:
        return read(*args, **kwargs)
    except ShrefInputError:
        return None


def _library(specs: Iterable[str]) -> list[str] | None:
    from ..envmap.library import expand_maps

    return _quiet(expand_maps, specs)


def _map_fields(spec: str | None, size) -> dict:
    if size is None:
        return {}
    return {"map": spec, "map_texels": size.decoded, "rendered_texels": size.rendered,
            "rendered_rows": size.height}


def _auto_spp(max_spp: int | None) -> int:
    """What ``--spp auto`` is estimated at: two rounds, 16 then at most 8x (128 spp,
    :mod:`shref.measure.sequential`), which decides most runs (the occlusion scene under
    the shared 1K maps; the sphere decides at 16), within ``--max-spp``. A run that needs
    more rounds takes longer than announced; memory does not grow with spp."""
    from ..measure.sequential import GROWTH, START_SPP

    typical = START_SPP * GROWTH[1]
    return min(typical, max_spp) if isinstance(max_spp, int) and max_spp > 0 else typical


def _spp(args: argparse.Namespace) -> int:
    """Samples per pixel as an int (``--spp auto``: :func:`_auto_spp`)."""
    spp = getattr(args, "spp", None)
    if spp == "auto":
        return _auto_spp(getattr(args, "max_spp", None))
    return spp if isinstance(spp, int) and spp > 0 else 0


def _pixels(resolution) -> int:
    return SCENE_FILM_PIXELS if resolution is None else int(resolution[0]) * int(resolution[1])


def _measurement(command: str, args: argparse.Namespace, specs: list[str], *,
                 runs: int = 1) -> Workload | None:
    """A render-and-measure workload (render, report, recommend, sweep tasks)."""
    from .. import limits
    from .common import wants_gi

    if specs is None:
        return None
    spec, size = _largest(specs, args)
    orders = list(getattr(args, "orders", None) or [])
    top = max(orders, default=-1)
    # a measurement's fits read order-2 moments (ZH3); render projects max(orders) unless
    # given --coefficients
    basis = top if command == "render" else max(top, 2)
    if args.resolution is not None:  # the renderer's own limits, with its messages, now
        limits.check_render_pixels(*args.resolution)
        limits.check_render_values(*args.resolution, FIXED_CHANNELS + (basis + 1) ** 2)
    project = -1 if getattr(args, "coefficients", None) else basis
    return Workload(command, **_map_fields(spec, size), project_order=project,
                    render_pixels=_pixels(args.resolution), spp=_spp(args),
                    renders=4 if wants_gi(args) else 2, basis_order=basis, runs=runs)


def _project(args: argparse.Namespace) -> Workload | None:
    from .. import limits
    from ..sh.montecarlo import DEFAULT_SAMPLES

    if not isinstance(args.order, int) or args.order < 0:
        return None  # refused by the command with its own message
    if isinstance(args.samples, int):
        if args.samples < 1:
            return None  # refused by the command with its own message
        limits.check_samples(args.samples)  # the command's own limit, now
    spec, size = _largest([args.envmap], args)
    mc = args.method.startswith("montecarlo")
    samples = args.samples if isinstance(args.samples, int) else DEFAULT_SAMPLES
    return Workload("project", **_map_fields(spec, size),
                    project_order=-1 if mc else args.order,
                    mc_samples=samples if mc else 0, mc_order=args.order if mc else -1)


def _map_only(command: str) -> Callable[[argparse.Namespace], Workload]:
    def build(args):
        spec, size = _largest([args.envmap], args)
        return Workload(command, **_map_fields(spec, size), project_order=2 if size else -1)
    return build


def _render(args: argparse.Namespace) -> Workload | None:
    return _measurement("render", args, [args.envmap])


def _report(args: argparse.Namespace) -> Workload | None:
    from ..envmap.builtin import DEFAULT_ENVMAP

    return _measurement("report", args, [args.envmap or DEFAULT_ENVMAP])


def _recommend(args: argparse.Namespace) -> Workload | None:
    maps = _library(args.envmap)
    return _measurement("recommend", args, maps, runs=len(maps or ()))


def _sweep(args: argparse.Namespace) -> Workload | None:
    if not args.maps:
        return None  # --summary or a resume from the database: nothing new is rendered
    from ..sweep.scheduler import parse_scheduler
    from ..sweep.task import cpu_count

    maps = _library(args.maps)
    spec = _quiet(parse_scheduler, args.scheduler)
    if maps is None or spec is None:
        return None
    scenes = [s for s in (args.scenes or "").split(",") if s.strip()]
    runs = len(maps) * max(1, len(scenes))
    # a local cluster's workers run here at once (default: one per CPU); serial and a
    # remote scheduler hold one run here (the remote workers' memory is theirs)
    workers = (spec.workers or cpu_count()) if spec.kind == "local" else 1
    w = _measurement("sweep", args, maps, runs=runs)
    return None if w is None else dataclasses.replace(w, parallel=max(1, min(workers, runs)),
                               worker_processes=workers if spec.kind == "local" else 0)


def _transfer(args: argparse.Namespace) -> Workload:
    """Per-vertex transfer: batches of rays, each summing (L+1)² coefficients (its time
    depends on the mesh's vertex count, known only once the scene is loaded: not
    estimated)."""
    import inspect

    from ..occlusion.vertex import vertex_occlusion

    order = args.order if isinstance(args.order, int) else -1
    batch = inspect.signature(vertex_occlusion).parameters["batch"].default
    return Workload("transfer", basis_order=order, ray_batch=batch)


def _gate(args: argparse.Namespace) -> Workload | None:
    """The largest check of the gate file (a sweep check renders nothing)."""
    from .._cost import estimate
    from ..decide.gate_file import read_gate_file

    best, runs = None, 0
    for c in _quiet(read_gate_file, args.gates) or ():
        if c.library == "sweep":
            continue
        maps = _library([c.envmap]) if c.library == "folder" else [c.envmap]
        if maps is None:
            return None
        spec, size = _largest(maps, args)
        top = max(c.order if c.order is not None else 8, 2)
        w = Workload("gate", **_map_fields(spec, size), project_order=top,
                     render_pixels=_pixels(c.resolution),
                     spp=_auto_spp(None) if c.spp == "auto" else c.spp, renders=2,
                     basis_order=top)
        runs += len(maps)
        if best is None or estimate(w).bytes > estimate(best).bytes:
            best = w
    return None if best is None else dataclasses.replace(best, runs=max(1, runs))


def _floor(command: str) -> Callable[[argparse.Namespace], Workload]:
    return lambda args: Workload(command)


#: command -> its workload builder (None: nothing to estimate beyond the floor)
BUILDERS: dict[str, Callable[[argparse.Namespace], Workload | None]] = {
    "project": _project,
    "fit": _map_only("fit"),
    "diagnose": _map_only("diagnose"),
    "export": _floor("export"),
    "import": _floor("import"),
    "render": _render,
    "transfer": _transfer,
    "report": _report,
    "recommend": _recommend,
    "gate": _gate,
    "sweep": _sweep,
    "bench": _floor("bench"),  # fixed cases, sized and measured in reports/bench
}


def check_budget(args: argparse.Namespace) -> None:
    """Estimate the command's peak memory (refused above ``SHREF_MAX_MEMORY``: exit 2) and
    announce a long run on stderr, before any work (:func:`shref._cost.check`); the
    renderer's and the Monte Carlo sampler's own limits (render pixels, film values,
    samples) are checked here too, with their messages, so they also refuse before any
    work. Inputs that cannot be read are left to the command (:func:`_quiet`)."""
    build = BUILDERS.get(getattr(args, "command", None) or "")
    workload = None if build is None else build(args)
    if workload is not None:
        check(workload)
