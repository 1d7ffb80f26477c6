"""``coopgvf sweep``: run a parameter sweep on Dask, and say what became of its runs."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf sweep`` and its arguments."""
    sw = subparsers.add_parser("sweep", help="run a parameter sweep on Dask")
    sw.add_argument("sweep", metavar="SWEEP", help="sweep file or built-in sweep name")
    sw.add_argument("--workers", type=int, default=None, help="local Dask workers")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="address of an existing scheduler")
    sw.add_argument("--out", metavar="DIR", help="output directory (default out/<name>)")
    sw.add_argument("--force", action="store_true",
                    help="start again, discarding this sweep's earlier records (only coopgvf's)")


def run(args: argparse.Namespace) -> int:
    """``coopgvf sweep SWEEP [--workers N] [--scheduler ADDRESS] [--out DIR] [--force]``.

    Exit codes: 0 every run succeeded; 1 the sweep finished but some runs failed (recorded
    in the results); 130 interrupted, 143 terminated by SIGTERM (resume with the same
    command).
    """
    from coopgvf.studies.sweep.load import load_sweep
    from coopgvf.studies.sweep.results import read_records
    from coopgvf.studies.sweep.run import run_sweep

    sweep = load_sweep(args.sweep)
    outcome = run_sweep(
        sweep,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        progress=sys.stderr.isatty(),
    )
    where = outcome.directory
    skipped = f", {outcome.n_skipped} done earlier" if outcome.n_skipped else ""
    rate = outcome.n_computed / outcome.wall_time if outcome.wall_time > 0 else 0.0
    print(f"{sweep.name}: {outcome.n_computed} runs in {outcome.wall_time:.1f} s "
          f"({rate:.2g} runs/s){skipped}; {outcome.n_failed} failed, "
          f"{outcome.n_pending} not run; results in {where} (sweep.nc, sweep.csv)")
    for index, message in outcome.lost[:5]:
        print(f"coopgvf: run {index} was lost: {message}", file=sys.stderr)
    if outcome.interrupted:
        import atexit
        import logging
        import signal

        # the stopped cluster's tasks are reported when collected as the process ends (this
        # runs before distributed's own exit handlers, registered earlier)
        atexit.register(logging.disable, logging.CRITICAL)

        from coopgvf.base.signals import EXIT_TERMINATED, received

        term = received() == signal.SIGTERM
        how = "terminated by SIGTERM" if term else "interrupted"
        print(f"coopgvf: sweep {how} with {outcome.n_pending} of {outcome.n_runs} runs "
              "not done; run the same command again to resume", file=sys.stderr)
        return EXIT_TERMINATED if term else 130
    if outcome.n_pending:
        print(f"coopgvf: {outcome.n_pending} of {outcome.n_runs} runs were lost to worker "
              "errors; run the same command again to retry them", file=sys.stderr)
        return 1
    if outcome.n_failed:
        for index, message in outcome.failures[:5]:
            print(f"coopgvf: run {index} failed: {message}", file=sys.stderr)
        more = outcome.n_failed - min(5, outcome.n_failed)
        tail = f" ({more} more in sweep.csv)" if more else ""
        print(f"coopgvf: {outcome.n_failed} of {outcome.n_runs} runs failed{tail}",
              file=sys.stderr)
        if getattr(args, "debug", False):
            for rec in read_records(where).values():
                if rec.get("traceback"):
                    print(rec["traceback"], file=sys.stderr)
                    break
        return 1
    return 0
