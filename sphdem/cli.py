"""The one command line: ``sphdem run | validate | crosscheck | bench``.

Each sub-command lives in its own module with ``add_arguments(parser)`` and
``main(args) -> int``; it is imported only when used. Input errors (a bad command line
included) end with one message and exit code 2, an unphysical run with 3, an engine that
fails while running with 4, never a traceback. Warp's own notices (modules loaded, the
start-up banner) are shown only with ``--verbose``.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from .errors import EngineFailure, InputError, SimulationAborted

COMMANDS = {
    "run": ("sphdem.runner", "run a case file"),
    "validate": ("sphdem.validation.harness", "run the validation cases and write report.html/report.json"),
    "crosscheck": ("sphdem.crosscheck", "run one case on two engines and report how they differ"),
    "bench": ("sphdem.bench", "print performance figures"),
}


class _Parser(argparse.ArgumentParser):
    """A bad command line is one line too: the error and where the help is."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="sphdem", description="GPU SPH fluid coupled to DEM granular solids")
    parser.add_argument("--version", action="version", version=f"sphdem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module, help_) in COMMANDS.items():
        if _find(module) is None:
            continue  # a sub-command whose module this checkout does not have yet
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(_module=module)
        importlib.import_module(module).add_arguments(p)
        p.add_argument("--verbose", action="store_true", help="also show Warp's notices (modules compiled and loaded)")
    return parser


def _find(module: str):
    try:
        return importlib.util.find_spec(module)
    except ModuleNotFoundError:  # a parent package is missing
        return None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _warp_notices(args.verbose)
    try:
        return int(importlib.import_module(args._module).main(args) or 0)
    except InputError as e:
        print(f"sphdem {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except (SimulationAborted, EngineFailure) as e:
        print(f"sphdem {args.command}: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:  # a run says what it kept
        print(f"sphdem {args.command}: interrupted" + (f"\n  {e}" if str(e) else ""), file=sys.stderr)
        return 130


def _warp_notices(verbose: bool) -> None:
    """Warp logs at INFO (each module it loads, its banner) only when asked; warnings always."""
    import warp as wp

    wp.config.log_level = wp.LOG_INFO if verbose else wp.LOG_WARNING


if __name__ == "__main__":
    sys.exit(main())
