"""``coopgvf field``: draw a field portrait (the ordinary field against the non-singular one)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf field`` and its arguments."""
    f = subparsers.add_parser("field",
                              help="draw field portraits (ordinary vs non-singular field)")
    f.add_argument("source", metavar="SCENARIO_OR_PATH",
                   help="a scenario file, a built-in scenario, or a path kind (e.g. circle)")
    f.add_argument("--out", metavar="FILE", help="image file to write (PNG or PDF)")
    f.add_argument("--theta", type=float, default=None,
                   help="the value of theta at which to draw the field in {P}")
    f.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value (or a path parameter)")


def run(args: argparse.Namespace) -> int:
    """``coopgvf field SOURCE [--out FILE] [--theta THETA] [--set KEY=VALUE ...]``.

    Writes :func:`coopgvf.studies.portraits.field_portrait` of ``args.source`` to ``args.out``
    (default ``out/field-<name>.png``) and returns 0; errors are raised as
    :class:`~coopgvf.errors.CoopGVFError` for the command line to print as one line.
    """
    from coopgvf.base.output_folder import (
        check_name,
        check_output_path,
        check_target,
        write_managed,
    )
    from coopgvf.studies import portraits
    from coopgvf.studies.portraits.output import output_format

    out = getattr(args, "out", None)
    if out:
        output_format(Path(out))  # refuse a bad file name before drawing
        check_output_path(out, kind="file")
        check_target(out)  # a file coopgvf did not write is refused before drawing
    fig, name = portraits.field_portrait(
        args.source, getattr(args, "theta", None), getattr(args, "overrides", None) or ()
    )
    target = Path(out) if out else Path("out") / f"field-{check_name(name)}.png"
    if not out:
        check_output_path(target, kind="file")
    written = write_managed(target, lambda p: portraits.save_portrait(fig, p))
    print(f"field portrait written to {written}")
    return 0
