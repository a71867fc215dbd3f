"""The options several subcommands share, each defined once: one name, meaning and default.

:func:`flags` holds every shared option as a :class:`Flag`: its option string, help text,
default and the check that turns the text typed into the value a command reads. A
command's ``add_parser`` names the flags it takes (:func:`add_flags`); :func:`check_flags`
runs every check after parsing, before any work (``ShrefInputError``: exit 2, one line), so
``--spp 0`` or ``--tolerance 5`` is refused the same way by every command.

Defaults are :class:`~shref.measure.RunSettings`' (those of ``shref report``: ``--spp
auto`` with the ``cv`` estimator, 2 seeds at 256x256, SH orders 0-8, no window;
:func:`measurement_defaults`), so every
command measures the same thing unless told otherwise, and shares the render cache.

Values that begin with '-' (``--frame -x,y,z``) are accepted after the option as a separate
word: argparse would take them for an option, so :func:`join_dash_values` rewrites them as
``--frame=-x,y,z`` before parsing (for the options of :func:`dash_value_options`).

Renamed options keep their old spelling for one release (:class:`Deprecated`): it is
accepted, prints one warning line on stderr and sets the new option (README, "Renamed
options").
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..errors import ShrefInputError

if TYPE_CHECKING:
    from ..envmap.base import EnvMap
    from ..measure.settings import RunSettings

__all__ = ["Flag", "Deprecated", "flags", "add_flags", "add_deprecated", "check_flags",
           "dash_value_options", "join_dash_values", "MAP_FLAGS", "MEASURE_FLAGS",
           "GI_FLAGS", "envmap_options", "envmap_from_args", "settings_from_args",
           "occlusion_fields", "sampling_fields", "check_spp_option", "gi_fields", "wants_gi",
           "measurement_defaults",
           "default_bounces", "add_force_option", "scene_inputs"]

#: The map-reader flags (every command that reads a map takes all of them).
MAP_FLAGS = ("layout", "force-layout", "rows", "frame", "rotate", "colour-space",
             "nonfinite", "negative")
#: What a measurement against a reference render takes (report, recommend, sweep).
MEASURE_FLAGS = ("orders", "spp", "max-spp", "time-budget", "estimator", "resolution", "window",
                 "seed", "no-cache", "no-progress")
#: Occlusion treatments and the GI reference (report, recommend, sweep).
GI_FLAGS = ("occlusion", "reference", "bounces", "albedo")

_MAP_GROUP = "environment map"
_GI_GROUP = "occlusion and global illumination"


@dataclasses.dataclass(frozen=True)
class Deprecated:
    """An old spelling of a flag, accepted for one release with a warning on stderr.

    ``convert`` maps the old option's value text to the new option's value (as argparse
    would store it); it raises ``ValueError`` with the reason for a value that has no new
    spelling. ``replacement`` says how to write it now, e.g. ``"--orders 0-N"``;
    ``commands``: the subcommands that took the old spelling (None: all that take the flag).
    """

    option: str
    replacement: str
    convert: Callable[[str], Any] = str
    metavar: str | None = None
    commands: tuple[str, ...] | None = None


@dataclasses.dataclass(frozen=True)
class Flag:
    """One shared option: what ``parser.add_argument`` is given, and its check.

    ``check(value, args)`` returns the value the command reads (e.g. ``"0-8"`` ->
    ``[0, ..., 8]``) or raises ``ShrefInputError``; None is passed through unchecked.
    ``dash_value``: values may begin with '-' (:func:`join_dash_values`).
    """

    option: str
    help: str
    default: Any = None
    kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    check: Callable[[Any, argparse.Namespace], Any] | None = None
    group: str | None = None
    dash_value: bool = False
    deprecated: tuple[Deprecated, ...] = ()

    @property
    def name(self) -> str:
        """The option without its dashes: the key of :func:`flags`."""
        return self.option.lstrip("-")

    @property
    def argparse_help(self) -> str:
        """:attr:`help` as argparse takes it (which formats it with %: "5 %" -> "5 %%")."""
        return self.help.replace("%", "%%")

    @property
    def dest(self) -> str:
        """The attribute of the parsed arguments."""
        return self.kwargs.get("dest", self.name.replace("-", "_"))


def _named(what: str, check: Callable[[Any], Any]) -> Callable[[Any, argparse.Namespace], Any]:
    """A check that names the option in its error (``--spp must be >= 1, got 0``)."""
    def run(value, args):
        try:
            return check(value)
        except ShrefInputError as exc:
            if exc.problem.startswith(what):
                raise
            raise ShrefInputError(f"{what}: {exc.problem}", exc.path) from None
    return run


def _orders(text: str) -> list[int]:
    from .._parse import parse_orders
    from ..sh.orders import check_orders

    return list(check_orders(parse_orders(text)))


def _resolution(text: str) -> tuple[int, int] | None:
    from .._parse import parse_resolution

    return None if text.strip().lower() == "scene" else parse_resolution(text)


def _spp(value: str) -> int | str:
    """``auto`` or a whole number of samples per pixel (>= 1, within the spp limit)."""
    from .._parse import check_int
    from ..limits import check_spp

    if str(value).strip().lower() == "auto":
        return "auto"
    try:
        number = int(str(value).strip())
    except ValueError:
        raise ShrefInputError(f"--spp must be a whole number or 'auto', got {value!r}") \
            from None
    return check_spp(check_int("--spp", number, 1), what="--spp")


def check_spp_option(value: str) -> int:
    """``--spp N`` of a command that takes a number only (``shref render``)."""
    number = _spp(value)
    if number == "auto":
        raise ShrefInputError("--spp must be a whole number here, got 'auto'")
    return number


def _max_spp(value: int) -> int:
    from .._parse import check_int
    from ..limits import check_spp

    return check_spp(check_int("--max-spp", value, 1), what="--max-spp")


def _time_budget(value: float | None) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ShrefInputError(f"--time-budget must be a positive number of seconds, got "
                              f"{value}")
    return value


def _seed(value: int) -> int:
    from .._parse import check_int
    from ..reference.render import MAX_SEED

    return check_int("--seed", value, 0, MAX_SEED)


def _window(text: str) -> str | None:
    from ..sh.windows import split_window

    if text.strip().lower() in ("none", ""):
        return None
    split_window(text)
    return text


def _layout(text: str) -> str:
    from ..envmap.load import LAYOUTS

    return text if text == "auto" else LAYOUTS.validate(text)


def _frame(text: str) -> str:
    from ..envmap.frames import parse_frame

    parse_frame(text)  # names, signed axis permutations: refused here, before any work
    return text


def _rotate(value: float) -> float:
    if not math.isfinite(value):
        raise ShrefInputError(f"--rotate must be a finite number of degrees, got {value}")
    return value


def _metric(text: str) -> str:
    from ..measure.names import METRICS

    return METRICS.validate(text)


def _tolerance(value: float, args: argparse.Namespace) -> float:
    from ..measure.names import check_tolerance

    return check_tolerance(value, getattr(args, "metric", None) or "rel_rmse",
                           what="--tolerance")


def _reference(text: str) -> str:
    from ..errors import UnknownNameError
    from ..reference.result import REFERENCES

    if text != "auto" and text not in REFERENCES:
        raise UnknownNameError("reference", text, [*REFERENCES, "auto"])
    return text


def _occlusion(text: str) -> str:
    from ..occlusion import parse_treatments

    parse_treatments(text)  # RunSettings reads the text ("auto" is resolved per scene)
    return text


def _models(text: str) -> tuple[str, ...]:
    from ..models import canonical_model_spec

    if text.strip().lower() in ("none", ""):
        return ()
    return tuple(dict.fromkeys(canonical_model_spec(s) for s in text.split(",") if s.strip()))


def _bounces(value: int) -> int:
    from ..reference.gi import MAX_DEPTH_LIMIT

    if not 0 <= value <= MAX_DEPTH_LIMIT - 2:
        raise ShrefInputError(f"--bounces must be in [0, {MAX_DEPTH_LIMIT - 2}] (0 = direct "
                              f"light only), got {value}")
    return value


def measurement_defaults() -> dict[str, Any]:
    """``orders``, ``spp``, ``resolution`` and ``seed`` of a bare
    :class:`~shref.measure.RunSettings`, as typed on the command line (``"0-8"``,
    ``256``, ``"256x256"``, ``0``)."""
    from ..measure.settings import RunSettings

    base = {f.name: f.default for f in dataclasses.fields(RunSettings)}
    orders = list(base["orders"])
    contiguous = orders == list(range(orders[0], orders[-1] + 1))
    return {"orders": f"{orders[0]}-{orders[-1]}" if contiguous else ",".join(map(str, orders)),
            "spp": base["spp"], "resolution": "x".join(map(str, base["resolution"])),
            "seed": base["seed"], "max_spp": base["max_spp"], "estimator": base["estimator"]}


def default_bounces() -> int:
    """Diffuse interreflection bounces of the GI reference and the interreflected PRT
    transfer by default: Mitsuba's ``max_depth`` (:data:`~shref.reference.gi.DEFAULT_MAX_DEPTH`)
    less the camera ray and the direct-light segment."""
    from ..reference.gi import DEFAULT_MAX_DEPTH

    return DEFAULT_MAX_DEPTH - 2


def _max_order_as_orders(text: str) -> str:
    top = int(text)
    if top < 0:
        raise ValueError(f"must be >= 0, got {top}")
    return f"0-{top}"


def _max_depth_as_bounces(text: str) -> int:
    depth = int(text)
    if depth < 2:
        raise ValueError(f"Mitsuba max_depth {depth} holds no light reflected by the "
                         "surface (2 = direct light only, --bounces 0)")
    return depth - 2


@functools.lru_cache(maxsize=1)
def flags() -> dict[str, Flag]:
    """Every shared flag by name (without dashes), in the order :func:`check_flags` runs
    them (``--metric`` before ``--tolerance``, which depends on it)."""
    from ..envmap.frames import FRAMES
    from ..envmap.load import LAYOUTS
    from ..measure.metrics import DEFAULT_TOLERANCE
    from ..measure.names import METRICS, UNITS
    from ..models import DEFAULT_MODELS, MODELS
    from ..occlusion import TREATMENTS
    from ..reference.result import REFERENCES
    from ..reference.scenes import DEFAULT_GI_ALBEDO
    from ..sh.windows import WINDOWS

    non_fractions = ", ".join(UNITS)
    base = measurement_defaults()
    table = [
        # the map reader (shref.envmap.load_envmap)
        Flag("--layout", f"map layout: auto (default) or one of {', '.join(LAYOUTS)}",
             default="auto", check=_named("--layout", _layout), group=_MAP_GROUP),
        Flag("--force-layout", "read the map in --layout even where its OpenEXR envmap "
                               "attribute says otherwise (refused without this)",
             default=False, kwargs={"action": "store_true"}, group=_MAP_GROUP),
        Flag("--rows", "lat-long row placement: poles (Mitsuba, default) or pixel centres",
             kwargs={"choices": ("poles", "centres")}, group=_MAP_GROUP),
        Flag("--frame", f"the map's native frame -> Mitsuba world: one of "
                        f"{', '.join(sorted(FRAMES))}, or a signed axis permutation such as "
                        "x,-z,y or -x,y,z (default: identity; 'probe' for probes)",
             check=_named("--frame", _frame), group=_MAP_GROUP, dash_value=True),
        Flag("--rotate", "rotate the map about world +Y by this many degrees (after --frame)",
             kwargs={"type": float, "metavar": "DEGREES"}, check=_named("--rotate", _rotate),
             group=_MAP_GROUP, dash_value=True),
        Flag("--colour-space", "linear RGB space of the file: linear-rec709 (default unless "
                               "an OpenEXR chromaticities attribute says otherwise), acescg, "
                               "aces2065-1, rec2020, display-p3-linear, ...",
             group=_MAP_GROUP),
        Flag("--nonfinite", "NaN/Inf texels: error (default) or replace by zero",
             kwargs={"choices": ("error", "zero")}, group=_MAP_GROUP),
        Flag("--negative", "negative texels: error (default), clamp to zero, or keep",
             kwargs={"choices": ("error", "clamp", "keep")}, group=_MAP_GROUP),
        # what is measured, and how well the reference is rendered
        Flag("--orders", f"SH orders, e.g. 0-8, 2 or 0,2,4 (default: {base['orders']})",
             default=base["orders"], check=_named("--orders", _orders),
             deprecated=(Deprecated("--max-order", "--orders 0-N", _max_order_as_orders, "N",
                                    commands=("recommend",)),)),
        Flag("--window", f"window against ringing: none (default) or one of "
                         f"{', '.join(WINDOWS)}, with an argument after ':' (hann:4, "
                         "lanczos:4, laplacian:0.1, dering:irradiance)",
             default="none", check=_named("--window", _window)),
        Flag("--models", "lighting models compared with the SH orders, comma separated specs "
                         f"(models: {MODELS.choices()}; e.g. 'zh3,sg?lobes=12&fit=nnls'), or "
                         f"'none' (default: {','.join(DEFAULT_MODELS)})",
             default=",".join(DEFAULT_MODELS), kwargs={"metavar": "SPECS"},
             check=_named("--models", _models)),
        Flag("--spp", f"samples per pixel of each of the two independent reference renders, "
                      f"or auto: render in rounds until every decision of the run is "
                      f"resolved, within --max-spp and --time-budget (default: {base['spp']})",
             default=base["spp"], kwargs={"metavar": "N|auto"}, check=_named("--spp", _spp)),
        Flag("--max-spp", f"with --spp auto: most samples per pixel per render (default: "
                          f"{base['max_spp']})",
             default=base["max_spp"], kwargs={"type": int, "metavar": "N"},
             check=_named("--max-spp", _max_spp)),
        Flag("--time-budget", "with --spp auto: no new round of samples that would end past "
                              "this many seconds of measuring (default: none)",
             kwargs={"type": float, "metavar": "SECONDS"},
             check=_named("--time-budget", _time_budget)),
        Flag("--estimator", f"the reference's estimator: cv (the control variate, unbiased, "
                            f"far less noise) or plain (Mitsuba's direct) (default: "
                            f"{base['estimator']})",
             default=base["estimator"], kwargs={"choices": ("cv", "plain")}),
        Flag("--resolution", f"render size WxH, or 'scene' for a scene file's own film "
                             f"(default: {base['resolution']})",
             default=base["resolution"], check=_named("--resolution", _resolution)),
        Flag("--seed", "seed of the random numbers; the two independent reference renders "
                       f"use SEED and SEED+1 (default: {base['seed']})",
             default=base["seed"], kwargs={"type": int}, check=_named("--seed", _seed)),
        Flag("--no-cache", "neither read nor write the render cache ($SHREF_CACHE_DIR or "
                           "~/.cache/shref/renders)", default=False,
             kwargs={"action": "store_true"}),
        Flag("--no-progress", "no progress display", default=False,
             kwargs={"action": "store_true"}),
        # the decision
        Flag("--metric", f"metric compared with --tolerance: {', '.join(METRICS)} (default: "
                         "rel_rmse, the noise-corrected relative RMSE, judged by its upper "
                         "confidence bound; a sweep's summary: the metric it was run with)",
             check=_named("--metric", _metric)),
        Flag("--tolerance", f"largest accepted error, in the metric's unit: a fraction (5 % is "
                            f"0.05; above 1 is refused) for every metric but {non_fractions}; "
                            f"the answer gives this one row (default: the ladder 0.01, 0.02, "
                            f"0.05, 0.10; a report's recommendation uses {DEFAULT_TOLERANCE})",
             kwargs={"type": float}, check=_tolerance),
        # occlusion treatments and the GI reference
        Flag("--occlusion", "occlusion treatments on top of SH: auto (default: all when the "
                            "scene shows occlusion, none on a convex view), all, none, or a "
                            f"comma list of {', '.join(TREATMENTS)}",
             default="auto", check=_named("--occlusion", _occlusion), group=_GI_GROUP),
        Flag("--reference", "reference decisions judge against: auto (default: shadowed when "
                            "the scene shows occlusion, else unshadowed) or one of "
                            f"{', '.join(REFERENCES)}",
             default="auto", check=_named("--reference", _reference), group=_GI_GROUP),
        Flag("--gi", "also compute the interreflected light: the GI reference render, and in "
                     "shref transfer the interreflected transfer (implied by --bounces and "
                     "--albedo)", default=False, kwargs={"action": "store_true"},
             group=_GI_GROUP),
        Flag("--bounces", "diffuse interreflection bounces of the GI reference and of the "
                          "interreflected PRT transfer: 0 = direct light only; the GI "
                          "reference is Mitsuba's path tracer with max_depth = BOUNCES + 2 "
                          f"(default: {default_bounces()})",
             kwargs={"type": int}, check=_named("--bounces", _bounces), group=_GI_GROUP,
             deprecated=(Deprecated("--gi-max-depth", "--bounces N-2", _max_depth_as_bounces,
                                    "N", commands=("render", "report", "recommend", "sweep")),
                         )),
        Flag("--albedo", "albedo of every surface of a built-in scene for interreflections "
                         f"(user scenes keep their own; default: {DEFAULT_GI_ALBEDO})",
             kwargs={"type": float, "dest": "gi_albedo", "metavar": "ALBEDO"}, group=_GI_GROUP),
    ]
    return {f.name: f for f in table}


class _DeprecatedOption(argparse.Action):
    """The old spelling of a flag: warn on stderr, store the converted value in its dest."""

    def __init__(self, option_strings, dest, *, alias: Deprecated, new_dest: str, **kwargs):
        super().__init__(option_strings, dest, **kwargs)
        self.alias = alias
        self.new_dest = new_dest

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            value = self.alias.convert(values)
        except ValueError as exc:
            raise argparse.ArgumentError(self, f"{exc} (now written {self.alias.replacement})"
                                         ) from None
        print(f"shref: warning: {self.alias.option} is deprecated and will be removed in the "
              f"next release; write {self.alias.replacement}", file=sys.stderr)
        setattr(namespace, self.new_dest, value)


def add_deprecated(parser: Any, alias: Deprecated, dest: str) -> None:
    """Accept ``alias.option`` (hidden from ``--help``) as the old spelling of the option
    whose value is stored in ``dest``."""
    parser.add_argument(alias.option, action=_DeprecatedOption, alias=alias, new_dest=dest,
                        dest=f"deprecated_{alias.option.lstrip('-').replace('-', '_')}",
                        metavar=alias.metavar, default=argparse.SUPPRESS,
                        help=argparse.SUPPRESS)


def add_flags(parser: argparse.ArgumentParser, *names: str) -> None:
    """Add the shared flags ``names`` (keys of :func:`flags`, or the tuples
    :data:`MAP_FLAGS`, ... spread) to ``parser``, each in its group, with its deprecated
    spellings (hidden from ``--help``)."""
    table = flags()
    command = parser.prog.rsplit(" ", 1)[-1]  # "shref recommend" -> "recommend"
    groups: dict[str, Any] = {g.title: g for g in parser._action_groups}
    for name in names:
        flag = table[name]
        target: Any = parser
        if flag.group is not None:
            target = groups.get(flag.group) or parser.add_argument_group(flag.group)
            groups[flag.group] = target
        target.add_argument(flag.option, help=flag.argparse_help, default=flag.default,
                            **flag.kwargs)
        for alias in flag.deprecated:
            if alias.commands is None or command in alias.commands:
                add_deprecated(target, alias, flag.dest)


def check_flags(args: argparse.Namespace) -> None:
    """Run the check of every shared flag the command took, replacing the typed value by
    the one the command reads; ``ShrefInputError`` for the first bad one."""
    for flag in flags().values():
        if flag.check is not None and hasattr(args, flag.dest):
            value = getattr(args, flag.dest)
            if value is not None:
                setattr(args, flag.dest, flag.check(value, args))


@functools.lru_cache(maxsize=1)
def dash_value_options() -> frozenset[str]:
    """The option strings whose value may begin with '-'."""
    return frozenset(f.option for f in flags().values() if f.dash_value)


def join_dash_values(argv: Sequence[str], options: frozenset[str],
                     known: Mapping[str, Any]) -> list[str]:
    """``argv`` with ``OPTION VALUE`` written ``OPTION=VALUE`` where OPTION is in ``options``
    and VALUE begins with a single '-' and is not an option of ``known`` (a parser's
    option strings): argparse would read ``--frame -x,y,z`` as two options. Words after
    ``--`` are left alone; a value such as ``--spp`` (a forgotten value) is never joined."""
    out: list[str] = []
    words = list(argv)
    i = 0
    while i < len(words):
        word = words[i]
        if word == "--":
            out += words[i:]
            break
        nxt = words[i + 1] if i + 1 < len(words) else None
        if word in options and nxt is not None and nxt.startswith("-") \
                and not nxt.startswith("--") and nxt not in known:
            out.append(f"{word}={nxt}")
            i += 2
            continue
        out.append(word)
        i += 1
    return out


def envmap_options(args: argparse.Namespace) -> dict:
    """The map reader options given on the command line (those not left at their default)."""
    options = {k: getattr(args, k)
               for k in ("rows", "nonfinite", "negative", "frame", "rotate", "colour_space")
               if getattr(args, k, None) is not None}
    if getattr(args, "layout", "auto") != "auto":
        options["layout"] = args.layout
    if getattr(args, "force_layout", False):
        options["force_layout"] = True
    return options


def envmap_from_args(spec: str, args: argparse.Namespace) -> EnvMap:
    """Load ``spec`` with the options given on the command line."""
    from ..envmap import load_envmap

    options = envmap_options(args)
    return load_envmap(spec, layout=options.pop("layout", "auto"), **options)


def settings_from_args(args: argparse.Namespace, **fields) -> RunSettings:
    """:class:`~shref.measure.RunSettings` of ``fields`` with the map options of ``args``."""
    from ..measure.settings import RunSettings

    return RunSettings(envmap_options=envmap_options(args), **fields)


def wants_gi(args: argparse.Namespace) -> bool:
    """Whether the interreflected light was asked for: ``--gi``, ``--bounces`` or
    ``--albedo`` given."""
    return bool(getattr(args, "gi", False)) or getattr(args, "bounces", None) is not None \
        or getattr(args, "gi_albedo", None) is not None


def gi_fields(args: argparse.Namespace) -> dict:
    """RunSettings fields (``gi_max_depth``, ``gi_albedo``) of ``--bounces`` and ``--albedo``
    (:class:`~shref.reference.gi.GISettings` arguments)."""
    from ..reference.scenes import DEFAULT_GI_ALBEDO

    bounces = default_bounces() if args.bounces is None else args.bounces
    return {"gi_max_depth": bounces + 2,
            "gi_albedo": DEFAULT_GI_ALBEDO if args.gi_albedo is None else args.gi_albedo}


def sampling_fields(args: argparse.Namespace) -> dict:
    """RunSettings fields of the reference's sampling: ``--spp``, ``--max-spp``,
    ``--time-budget`` and ``--estimator``."""
    return {"spp": args.spp, "max_spp": args.max_spp, "time_budget": args.time_budget,
            "estimator": args.estimator}


def occlusion_fields(args: argparse.Namespace) -> dict:
    """RunSettings fields of the occlusion and GI flags (:data:`GI_FLAGS`)."""
    return {"occlusion": args.occlusion, "reference": args.reference, **gi_fields(args)}


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """--force: replace a non-empty output folder that is not an earlier output."""
    parser.add_argument("--force", action="store_true",
                        help="replace the -o folder whole even if it is not empty and not an "
                             "earlier output of this command (never one holding an input)")


def scene_inputs(scene: str | None) -> list:
    """Resolved paths of a scene file and every file it references (none for built-ins)."""
    from pathlib import Path

    from ..outputs import input_paths

    if scene is None or not Path(scene).is_file():
        return []
    from ..reference.scenes import referenced_files

    return input_paths(scene, *referenced_files(scene))
