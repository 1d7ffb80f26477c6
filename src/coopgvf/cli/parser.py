"""What every subcommand shares: the parser class with one-line usage errors, and the exit codes.

Each subcommand module (:mod:`coopgvf.cli.run`, :mod:`coopgvf.cli.plot`, ...) adds its parser
with ``add_parser(subparsers)``; the subparsers are of the class of the top parser,
:class:`Parser`, so a usage error of any subcommand is one line on stderr like every other
error. The exit codes are listed in the CLI reference (``docs/gen_pages.py`` reads them here);
143, terminated by SIGTERM, is :data:`coopgvf.base.signals.EXIT_TERMINATED`.
"""

from __future__ import annotations

import argparse

__all__ = ["EXIT_ERROR", "EXIT_FAILED_RUN", "EXIT_INTERRUPTED", "Parser"]

#: Bad input: one line ``coopgvf: error: ...`` on stderr.
EXIT_ERROR = 2
#: The run failed (partial results are written, marked failed).
EXIT_FAILED_RUN = 1
#: Interrupted with Ctrl-C.
EXIT_INTERRUPTED = 130


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, like every other error."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"coopgvf: error: {message} (see '{self.prog} --help')\n")
