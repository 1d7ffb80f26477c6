"""``coopgvf plot``: redraw the figures of a saved run, in place of the old ones, as one commit."""

from __future__ import annotations

import argparse
from pathlib import Path

from coopgvf.cli.run import add_formats, check_formats

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf plot`` and its arguments."""
    pl = subparsers.add_parser("plot", help="redraw the figures of a saved run")
    pl.add_argument("directory", metavar="DIR", help="output directory of a run")
    add_formats(pl)


def run(args: argparse.Namespace) -> int:
    """``coopgvf plot DIR``: write ``DIR/figures/`` anew."""
    from coopgvf.base.output_folder import (
        Commit,
        FolderLock,
        check_output_path,
        check_replaceable,
        read_manifest,
        recover,
    )
    from coopgvf.outputs.figures.panels import figure_files, save_figures
    from coopgvf.outputs.run_data import read_results

    formats = check_formats(args.formats)
    directory = Path(args.directory)
    if not (directory / "results.nc").is_file():
        read_results(directory)  # the one-line refusal of a directory without results
    check_output_path(directory / "figures", option="plot", kind="directory")
    with FolderLock(directory):
        recover(directory)
        from coopgvf.scenario.runner import load_run

        result = load_run(directory)
        manifest = read_manifest(directory)
        old = [n for n in (manifest.files if manifest else ()) if n.startswith("figures/")]
        check_replaceable(directory, [*figure_files(formats), *old], manifest)
        with Commit(directory, kind="run", run_id=manifest.run_id if manifest else None,
                    keep=lambda name: not name.startswith("figures/")) as commit:
            commit.write("figures", lambda p: save_figures(result, p, formats=formats))
            written = commit.commit()
    print(f"{len(written)} figure files written to {directory / 'figures'}")
    return 0
