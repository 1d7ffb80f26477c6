"""The ``coopgvf`` command line (the top layer): argument parsing, one module per subcommand.

:func:`main` is the console script; :func:`build_parser` the whole parser. The modules:
:mod:`~coopgvf.cli.parser` (the parser class and the exit codes every subcommand shares),
:mod:`~coopgvf.cli.program` (the whole parser and the main loop: one-line errors, ``--debug``)
and one module per subcommand, each with ``add_parser(subparsers)`` and ``run(args) -> int``:
``run``, ``scenarios`` (``scenarios``, ``show``, ``validate``), ``plot``, ``field``,
``animate``, ``view``, ``export``, ``sweep``, ``fly`` and ``sitl``. Each is thin: it turns the
arguments into values, reads what the command reads, and calls the library.
"""

from coopgvf.cli.program import build_parser, main

__all__ = ["build_parser", "main"]
