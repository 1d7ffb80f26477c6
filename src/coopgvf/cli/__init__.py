"""The ``coopgvf`` command line (the top layer): argument parsing, one module per subcommand.

:func:`main` is the console script; :func:`build_parser` the whole parser.
"""

from coopgvf.cli.app import build_parser, main

__all__ = ["build_parser", "main"]
