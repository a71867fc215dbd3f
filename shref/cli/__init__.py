"""The ``shref`` command: argument parsing and exit codes only.

Exit codes: 0 success, 1 a check failed (gates, recommendations), 2 bad input or usage,
3 no usable compute backend. Each subcommand lives in its own module with
``add_parser(subparsers)`` and ``run(args) -> int`` and calls the Python API. Options
several commands take are defined once, in :mod:`shref.cli.common`, and checked there
before any command runs; then every command's peak memory (and a long run's time) is
estimated from its arguments and map headers (:mod:`shref.cli._budget`), refused above
``SHREF_MAX_MEMORY``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "COMMANDS"]

#: subcommand name -> module (relative to shref.cli)
COMMANDS = {
    "project": ".project",
    "fit": ".fit",
    "export": ".export",
    "import": ".import_",
    "diagnose": ".diagnose",
    "render": ".render",
    "transfer": ".transfer",
    "report": ".report",
    "recommend": ".recommend",
    "gate": ".gate",
    "sweep": ".sweep",
    "bench": ".bench",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors: exit 2 with one clear line
        self.exit(2, f"shref: error: {message} (see '{self.prog} --help')\n")

    def parse_known_args(self, args=None, namespace=None):
        # values that begin with '-' (--frame -x,y,z): see common.join_dash_values
        from .common import dash_value_options, join_dash_values

        words = sys.argv[1:] if args is None else list(args)
        words = join_dash_values(words, dash_value_options(), self._option_string_actions)
        return super().parse_known_args(words, namespace)


def build_parser() -> argparse.ArgumentParser:
    """The ``shref`` parser with every subcommand of :data:`COMMANDS` registered."""
    from .._version import __version__

    parser = _Parser(prog="shref", description="Reference validator for SH diffuse lighting.")
    parser.add_argument("--version", action="version", version=f"shref {__version__}")
    parser.add_argument("--variant", help="Mitsuba variant: cuda_ad_rgb, llvm_ad_rgb or "
                        "scalar_rgb (default: SHREF_VARIANT, else the fastest usable)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module in COMMANDS.values():
        importlib.import_module(module, __name__).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``shref`` console script; returns the exit code."""
    from .._backend import BackendError, select_variant
    from ..errors import ShrefInputError
    from ._budget import check_budget
    from .common import check_flags

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        check_flags(args)  # the shared options' values, before any work
        check_budget(args)  # estimated memory (refused above the limit) and long-run time
        select_variant(args.variant)
        return int(args.handler(args) or 0)
    except ShrefInputError as exc:
        print(f"shref: error: {exc}", file=sys.stderr)
        return 2
    except BackendError as exc:
        print(f"shref: backend error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("shref: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
