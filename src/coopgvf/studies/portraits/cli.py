"""The ``coopgvf field`` command (``coopgvf.cli`` delegates to :func:`cli_main`)."""

from __future__ import annotations

from pathlib import Path

from coopgvf.studies.portraits.output import output_format, save_portrait
from coopgvf.studies.portraits.portrait import field_portrait

__all__ = ["cli_main"]


def cli_main(args) -> int:
    """``coopgvf field SOURCE [--out FILE] [--theta THETA] [--set KEY=VALUE ...]``.

    Writes :func:`field_portrait` of ``args.source`` to ``args.out`` (default
    ``out/field-<name>.png``) and returns 0; errors are raised as
    :class:`~coopgvf.errors.CoopGVFError` for the command line to print as one line.
    """
    from coopgvf.base.output_folder import check_name, check_output_path, write_managed

    out = getattr(args, "out", None)
    if out:
        output_format(Path(out))  # refuse a bad file name before drawing
        check_output_path(out, kind="file")
    fig, name = field_portrait(
        args.source, getattr(args, "theta", None), getattr(args, "overrides", None) or ()
    )
    target = Path(out) if out else Path("out") / f"field-{check_name(name)}.png"
    if not out:
        check_output_path(target, kind="file")
    written = write_managed(target, lambda p: save_portrait(fig, p))
    print(f"field portrait written to {written}")
    return 0
