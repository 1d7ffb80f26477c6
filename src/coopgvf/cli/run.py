"""``coopgvf run``: load a scenario, simulate it with a progress bar, write the run's folder.

Ctrl-C (or SIGTERM) stops the run at its next step and the partial results are written,
marked interrupted; a run that fails is written too, marked failed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coopgvf.cli.parser import EXIT_FAILED_RUN, EXIT_INTERRUPTED

__all__ = ["add_formats", "add_parser", "check_formats", "run"]


def add_formats(parser: argparse.ArgumentParser) -> None:
    """Add ``--formats`` (the figures' file formats) to a command that draws a run's figures."""
    parser.add_argument("--formats", default="png", metavar="LIST",
                        help="the figures' file formats, comma-separated, e.g. png,pdf,svg "
                             "(default png)")


def check_formats(text: str) -> tuple[str, ...]:
    """The formats ``--formats`` names, checked (a :class:`~coopgvf.errors.CoopGVFError` names
    the option, the rule and the value otherwise)."""
    from coopgvf.errors import CoopGVFError
    from coopgvf.outputs.figures.panels import check_formats as check

    try:
        return check(text)
    except ValueError as err:
        raise CoopGVFError(f"--formats: {err}") from None


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf run`` and its arguments."""
    r = subparsers.add_parser("run", help="run a scenario (a TOML file or a built-in name)")
    r.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    r.add_argument("--out", metavar="DIR",
                   help="output directory (default out/<name>; checked before the run starts)")
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. --set t_end=30 --set solver.method=rk4",
    )
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_formats(r)
    r.add_argument("--force", action="store_true",
                   help="replace the earlier run in DIR (only files coopgvf wrote there)")
    r.add_argument("--quiet", action="store_true", help="no progress bar and no table")


def _progress(t_end: float, enabled: bool):
    """A rich progress bar over simulated time (a no-op when not enabled)."""
    if not enabled:
        return None, None
    from coopgvf.outputs.presentation import progress_bar

    bar = progress_bar("simulating", "t = {task.completed:.2f} / {task.total:.2f} s")
    task = bar.add_task("run", total=t_end)
    last = [0.0]

    def update(t: float) -> None:
        if t - last[0] >= t_end / 200 or t >= t_end:
            last[0] = t
            bar.update(task, completed=min(t, t_end))

    return bar, update


def _num(value) -> str:
    return "none" if value is None else f"{value:.4g}"


def _print_table(result) -> None:
    from rich.console import Console
    from rich.table import Table

    summary = result.summary()
    table = Table(title=f"{result.name}: final errors at t = {summary['t_final']:g} s")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    pe = result.path_error[-1]
    ce = abs(result.coordination_error[-1]) if result.coordination_error.shape[1] else None
    shown = min(len(pe), 8)
    for i in range(shown):
        table.add_row(f"path error, agent {i + 1} (m)", f"{pe[i]:.3e}")
    if len(pe) > shown:
        table.add_row(f"max path error, {len(pe)} agents (m)", f"{pe.max():.3e}")
    if ce is not None:
        labels, unit = result.edge_labels, result.theta_unit
        for k in range(min(len(ce), 8)):
            table.add_row(f"coordination error, edge {labels[k]} ({unit})", f"{ce[k]:.3e}")
        if len(ce) > 8:
            table.add_row(f"max coordination error, {len(ce)} edges ({unit})", f"{ce.max():.3e}")
    closed = summary.get("closed_path")
    if closed is not None:  # at the path's own scale: % of its size and of a lap
        window = f"last {closed['window_s']:.3g} s"
        table.add_row(f"max path error, {window} (% of the path's {closed['size_m']:.3g} m)",
                      _pct(closed["path_error_max_pct"]))
        if ce is not None:
            table.add_row(f"max coordination error, {window} (% of a lap)",
                          _pct(closed["coordination_max_pct_lap"]))
        reach = closed["reach_s"]
        table.add_row(f"path errors < {100 * closed['reach_fraction']:g} % of the size after (s)",
                      "never" if reach is None else f"{reach:.3g}")
        if closed["roll_rms_rad"] is not None:
            table.add_row(f"RMS roll, {window} (deg)", f"{closed['roll_rms_deg']:.3g}")
    else:  # an open path has no size: the absolute threshold of summary.json
        settle = summary["path_error_below_1e-3_after"]
        table.add_row("path errors < 1e-3 m after (s)",
                      "never" if settle is None else f"{settle:.3g}")
    if "separation" in summary:  # a run with [avoidance]
        table.add_row(f"least distance between agents (m; separation {summary['separation']:g})",
                      _num(summary.get("min_distance")))
        if summary.get("min_clearance") is not None:
            table.add_row("least obstacle clearance (m)", _num(summary["min_clearance"]))
        table.add_row("agent-samples the filter changed (%)",
                      f"{100 * summary['filter_changed_fraction']:.3g}")
        table.add_row("agent-samples infeasible (%)",
                      f"{100 * summary['filter_infeasible_fraction']:.3g}")
    low = summary["min_field_norm"]  # null when not a finite number
    table.add_row("min field norm", "not finite" if low is None else f"{low:.3g}")
    table.add_row("wall time (s)", f"{result.wall_time:.3g}")
    Console().print(table)


def _pct(value) -> str:
    return "not finite" if value is None else f"{value:.3g} %"


def _not_started(system, kwargs):
    """The result of a run interrupted before ``simulate`` returned one: the initial state."""
    import numpy as np

    from coopgvf.engine.assemble import build_result

    return build_result(
        system,
        np.zeros(1),
        system.initial_state()[None, :],
        status="interrupted",
        message="interrupted by the user at t = 0 s, before the first stored step",
        nfev=0,
        wall_time=0.0,
        method=kwargs["solver"].method,
        name=kwargs["name"],
    )


class _interruptible:
    """Progress callback that turns Ctrl-C (or SIGTERM) into a stop at the next step.

    The first SIGINT or SIGTERM only sets a flag, which the callback checks after every step
    (the compiled kernel calls back at least every ~0.1 s of work): a signal that arrives
    inside compiled code (where Python defers it, or drops it inside a ctypes callback) or
    while the target's trajectory is prepared is not lost. A second one interrupts at once.
    Nothing is installed for a signal that is ignored (SIGINT in a background job).
    """

    def __init__(self, update):
        import signal

        from coopgvf.base.signals import raise_terminated

        self._update = update
        self._hit = False
        self._previous = {}
        for signum, default in ((signal.SIGINT, signal.default_int_handler),
                                (signal.SIGTERM, raise_terminated)):
            if signal.getsignal(signum) is default:
                try:
                    self._previous[signum] = signal.signal(signum, self._on_signal)
                except ValueError:  # not the main thread: signals go to the main thread
                    break

    def _on_signal(self, signum, frame):
        import signal

        from coopgvf.base.signals import Terminated, note

        note(signum)
        if self._hit:
            raise KeyboardInterrupt if signum == signal.SIGINT else Terminated
        self._hit = True

    def __call__(self, t: float) -> None:
        if self._hit:
            raise KeyboardInterrupt
        if self._update is not None:
            self._update(t)

    def restore(self) -> None:
        import signal

        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}


def _by_signal(result) -> None:
    """Say "by SIGTERM" rather than "by the user" in an interrupted result's message."""
    import signal

    from coopgvf.base.signals import received

    if result.status == "interrupted" and received() == signal.SIGTERM:
        result.message = result.message.replace("by the user", "by SIGTERM")


def run(args: argparse.Namespace) -> int:
    """``coopgvf run SCENARIO``: 0 success, 1 the run failed, 130 (143) interrupted."""
    import numpy as np

    from coopgvf.base.output_folder import check_output_path, default_output
    from coopgvf.outputs.saved_run import prepare_run
    from coopgvf.scenario import load_scenario

    formats = check_formats(args.formats)
    if args.out:  # a path that cannot be written is refused before the scenario is loaded
        check_output_path(args.out, kind="directory")
    sc = load_scenario(args.scenario, args.overrides)
    system = sc.build_system()
    kwargs = sc.simulate_kwargs()
    directory = Path(args.out) if args.out else default_output(sc.name, f"{args.scenario}: name")
    out = prepare_run(directory, force=args.force, figures=not args.no_figures, formats=formats)
    from coopgvf.scenario.runner import run_with_log, write_run

    show = not args.quiet and sys.stderr.isatty()
    bar, update = _progress(kwargs["t_end"], show)
    update = _interruptible(update)
    # numpy's floating-point warnings would add lines to the one-line answer: a run whose
    # state stops being finite is detected and reported as failed instead
    log = None
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if bar is not None:
                with bar:
                    result, log = run_with_log(sc, update)
            else:
                result, log = run_with_log(sc, update)
    except KeyboardInterrupt:  # Ctrl-C before the integration loop caught it (set-up)
        result = _not_started(system, kwargs)
    finally:
        update.restore()
    _by_signal(result)
    result.attrs["scenario_source"] = str(args.scenario)
    write_run(sc, result, out, log=log, figures=not args.no_figures, formats=formats)
    if not args.quiet:
        _print_table(result)
        print(f"results written to {out}")
    if result.status == "interrupted":
        print(f"coopgvf: {result.message}; partial results written to {out}", file=sys.stderr)
        import signal

        from coopgvf.base.signals import EXIT_TERMINATED, received

        return EXIT_TERMINATED if received() == signal.SIGTERM else EXIT_INTERRUPTED
    if not result.success:
        print(f"coopgvf: run failed: {result.message}; partial results written to {out}",
              file=sys.stderr)
        return EXIT_FAILED_RUN
    return 0
