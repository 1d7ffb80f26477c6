"""Running a sweep: the runs not finished yet, on Dask, recorded as they come back."""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopgvf.studies.sweep.cluster import check_scheduler_address, dask_client
from coopgvf.studies.sweep.errors import SweepError
from coopgvf.studies.sweep.load import load_sweep
from coopgvf.studies.sweep.output import prepare_directory, release_directory, write_record
from coopgvf.studies.sweep.plan import Sweep
from coopgvf.studies.sweep.plot import plot_sweep, plottable
from coopgvf.studies.sweep.progress import progress_bar
from coopgvf.studies.sweep.results import assemble, csv_text, read_records
from coopgvf.studies.sweep.worker import run_point


@dataclasses.dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    directory: Path
    n_runs: int
    n_skipped: int  #: finished in an earlier, interrupted call
    n_computed: int  #: run by this call
    n_failed: int  #: records (old and new) whose status is not success
    n_pending: int  #: runs without a record (interrupted, or lost with a worker)
    wall_time: float
    interrupted: bool
    failures: list[tuple[int, str]]  #: (index, message) of the failed runs, by index
    lost: list[tuple[int, str]] = dataclasses.field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.n_pending == 0


def run_sweep(
    sweep: Sweep | str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = False,
    figures: bool = True,
    on_record: Callable[[int, dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Run every point of ``sweep`` not finished yet in ``out`` and write the results.

    Parameters
    ----------
    sweep : Sweep or str or path
        A sweep, or a sweep file / built-in name for :func:`load_sweep`.
    out : str or path, optional
        Output directory (default ``out/<name>``). If it holds this sweep's runs from an
        earlier call, those are kept and not run again; a different sweep there is refused
        unless ``force``, which discards it.
    workers : int, optional
        Worker processes of the local cluster (default 2). Not with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``) whose workers can import
        coopgvf; by default a local cluster is started and stopped.
    progress : bool
        Show a progress bar over runs on stderr.
    figures : bool
        Write ``sweep.png`` (:func:`plot_sweep`) for a grid of one or two numeric parameters.
    on_record : callable, optional
        Called with ``(index, record)`` after each record is written (a
        ``KeyboardInterrupt`` raised there interrupts the sweep like Ctrl-C).

    Returns
    -------
    SweepOutcome
        Counts, and whether the sweep was interrupted; ``sweep.nc`` and ``sweep.csv`` are
        written in every case (runs not done yet have ``status = "pending"``).
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    if scheduler and workers is not None:
        raise SweepError("--workers sets the size of the local cluster; it cannot be used "
                         "with --scheduler (the scheduler's cluster has its own workers)")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise SweepError(f"--workers must be >= 1, got {workers!r}")
    if scheduler:
        check_scheduler_address(scheduler)
    start = time.perf_counter()
    if out is not None:
        directory = Path(out)
    else:
        from coopgvf.base.output_folder import OutputError, default_output

        try:
            directory = default_output(sweep.name, "sweep name")
        except OutputError as err:
            raise SweepError(str(err)) from err
    prepare_directory(sweep, directory, force)
    try:
        return _run_prepared(sweep, directory, workers, scheduler, progress, figures,
                             on_record, start)
    finally:
        release_directory(directory)


def _run_prepared(sweep: Sweep, directory: Path, workers, scheduler, progress, figures,
                  on_record, start: float) -> SweepOutcome:
    records = read_records(directory)
    points = sweep.points()
    records = {i: r for i, r in records.items() if i < len(points)}
    todo = [p for p in points if p.index not in records]
    n_skipped = len(records)
    computed, lost = 0, []
    interrupted = False
    collect = sweep.collect()
    if todo:
        # imported before a Ctrl-C or SIGTERM is taken as "stop and write what is done": one
        # cut short inside an import would leave the module half made for the writing below
        import distributed
        import xarray  # noqa: F401

        bar, task = progress_bar(len(points), n_skipped, progress)
        failed_count = sum(r.get("status") != "success" for r in records.values())
        try:
            if bar is not None:
                bar.start()
            with dask_client(workers, scheduler) as client:
                import uuid

                tag = uuid.uuid4().hex[:8]
                futures = {}
                for p in todo:
                    future = client.submit(
                        run_point, sweep.base_source, None, list(p.overrides), collect,
                        base_text=sweep.base_text, time_limit=sweep.spec.time_limit,
                        key=f"coopgvf-run-{tag}-{p.index}",
                        pure=False,
                    )
                    futures[future] = p
                try:
                    for future in distributed.as_completed(list(futures)):
                        p = futures.pop(future)
                        try:
                            result = future.result()
                        except Exception as err:  # the worker died, cannot unpickle, ...
                            lost.append((p.index, f"{type(err).__name__}: {err}"))
                            continue
                        finally:
                            future.release()
                        if result.get("status") == "interrupted":
                            lost.append((p.index, str(result.get("message", ""))))
                            continue
                        rec = {"index": p.index,
                               "parameters": dict(zip(sweep.dims, p.values, strict=True)),
                               "overrides": list(p.overrides), **result}
                        write_record(directory, p.index, json.dumps(rec, indent=1) + "\n")
                        records[p.index] = rec
                        computed += 1
                        failed_count += rec["status"] != "success"
                        if bar is not None:
                            bar.update(task, advance=1, failed=failed_count)
                        if on_record is not None:
                            on_record(p.index, rec)
                except KeyboardInterrupt:
                    _stopping()
                    interrupted = True
                    client.cancel(list(futures))
        except KeyboardInterrupt:
            _stopping()
            interrupted = True
        finally:
            if bar is not None:
                bar.stop()
    _write_outputs(sweep, directory, records, figures=figures)
    failures = sorted((i, str(r.get("message", ""))) for i, r in records.items()
                      if r.get("status") != "success")
    return SweepOutcome(
        directory=directory,
        n_runs=len(points),
        n_skipped=n_skipped,
        n_computed=computed,
        n_failed=len(failures),
        n_pending=len(points) - len(records),
        wall_time=time.perf_counter() - start,
        interrupted=interrupted,
        failures=failures,
        lost=sorted(lost),
    )


def _stopping() -> None:
    """Note a Ctrl-C (SIGTERM notes itself), which silences distributed's shutdown logs."""
    import signal

    from coopgvf.base.signals import note, received

    if received() is None:
        note(signal.SIGINT)


def _write_outputs(sweep: Sweep, directory: Path, records, *, figures: bool) -> None:
    """Commit ``sweep.nc``, ``sweep.csv`` and (if drawn) ``sweep.png`` together."""
    from coopgvf.base.output_folder import Commit, read_manifest

    ds = assemble(sweep, records)
    text = csv_text(sweep, records)
    manifest = read_manifest(directory)
    with Commit(directory, kind="sweep", run_id=manifest.run_id if manifest else None,
                keep=lambda name: name in ("sweep.json", "sweep.toml")) as commit:
        commit.write("sweep.nc", lambda p: ds.to_netcdf(p, engine="netcdf4"))
        commit.write("sweep.csv", lambda p: p.write_text(text, encoding="utf-8"))
        if figures and plottable(ds):
            fig = plot_sweep(ds)
            commit.write("sweep.png", lambda p: fig.savefig(p, format="png", dpi=120))
        commit.commit()
