"""The ``coopgvf`` program: the whole parser, and the main loop that runs one subcommand.

It stays thin: every computation lives in the library, and each subcommand is one module of
this package with ``add_parser(subparsers)`` and ``run(args) -> int``. Errors the user can act
on (:class:`~coopgvf.errors.CoopGVFError`, unreadable files) are printed as one line on stderr
with a non-zero exit code; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
from types import ModuleType

from coopgvf.cli import animate, export, field, fly, plot, run, scenarios, sitl, sweep, view
from coopgvf.cli.parser import EXIT_ERROR, EXIT_INTERRUPTED, Parser

__all__ = ["COMMANDS", "build_parser", "main"]

#: The module of each subcommand, in the order of ``coopgvf --help``.
COMMANDS: dict[str, ModuleType] = {
    "run": run,
    "scenarios": scenarios,
    "show": scenarios,
    "validate": scenarios,
    "plot": plot,
    "field": field,
    "animate": animate,
    "view": view,
    "export": export,
    "sweep": sweep,
    "fly": fly,
    "sitl": sitl,
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``coopgvf``: its own options and one subparser per command."""
    from coopgvf import __version__

    p = Parser(
        prog="coopgvf",
        description="Non-singular cooperative guiding vector fields for paths on moving targets.",
    )
    p.add_argument("--version", action="version", version=f"coopgvf {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in dict.fromkeys(COMMANDS.values()):
        module.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``coopgvf`` command; returns the exit code."""
    args = build_parser().parse_args(argv)
    import warnings

    from coopgvf.errors import CoopGVFError

    def _one_line(message, category, filename, lineno, file=None, line=None):
        print(f"coopgvf: warning: {message}", file=sys.stderr)

    if not args.debug:
        warnings.showwarning = _one_line

    from coopgvf.base.signals import EXIT_TERMINATED, Terminated, terminate_as_interrupt

    try:
        with terminate_as_interrupt():
            return COMMANDS[args.command].run(args)
    except CoopGVFError as err:
        if args.debug:
            raise
        print(f"coopgvf: error: {err}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as err:
        if args.debug:
            raise
        print(f"coopgvf: error: {err}", file=sys.stderr)
        return EXIT_ERROR
    except ImportError as err:  # an optional package missing: which extra installs it
        from coopgvf.base.extras import missing_extra

        line = missing_extra(err)
        if line is None or args.debug:
            raise
        print(line, file=sys.stderr)
        return EXIT_ERROR
    except Terminated:
        print("coopgvf: terminated by SIGTERM", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("coopgvf: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:  # a command that stopped between preparing its folder and writing it
        from coopgvf.base.output_folder import release_all

        release_all()
