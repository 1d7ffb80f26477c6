"""The ``coopgvf`` command line: load a scenario, call the library, write the results.

It stays thin: every computation lives in the library. Errors the user can act on
(:class:`~coopgvf.errors.CoopGVFError`, unreadable files) are printed as one line on stderr
with a non-zero exit code; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["build_parser", "main"]

EXIT_ERROR = 2
EXIT_FAILED_RUN = 1
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, like every other error."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"coopgvf: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    from coopgvf import __version__

    p = _Parser(
        prog="coopgvf",
        description="Non-singular cooperative guiding vector fields for paths on moving targets.",
    )
    p.add_argument("--version", action="version", version=f"coopgvf {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="run a scenario (a TOML file or a built-in name)")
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
    r.add_argument("--force", action="store_true",
                   help="replace the earlier run in DIR (only files coopgvf wrote there)")
    r.add_argument("--quiet", action="store_true", help="no progress bar and no table")

    sub.add_parser("scenarios", help="list the built-in scenarios")

    s = sub.add_parser("show", help="print a built-in scenario as TOML")
    s.add_argument("name", metavar="NAME", help="a built-in scenario name")

    v = sub.add_parser("validate", help="check a scenario file without running it")
    v.add_argument("scenario", metavar="FILE", help="scenario file (or built-in name)")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value before validating")

    pl = sub.add_parser("plot", help="redraw the figures of a saved run")
    pl.add_argument("directory", metavar="DIR", help="output directory of a run")

    f = sub.add_parser("field", help="draw field portraits (ordinary vs non-singular field)")
    f.add_argument("source", metavar="SCENARIO_OR_PATH",
                   help="a scenario file, a built-in scenario, or a path kind (e.g. circle)")
    f.add_argument("--out", metavar="FILE", help="image file to write (PNG or PDF)")
    f.add_argument("--theta", type=float, default=None,
                   help="the value of theta at which to draw the field in {P}")
    f.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value (or a path parameter)")

    a = sub.add_parser("animate", help="animate a saved run in {I} and {P}")
    a.add_argument("directory", metavar="DIR", help="output directory of a run")
    a.add_argument("--format", choices=("gif", "mp4"), default="gif",
                   help="GIF (no ffmpeg needed) or MP4 (packaged ffmpeg)")
    a.add_argument("--fps", type=float, default=20,
                   help="frames per second of the video (GIF: 1 to 50, MP4: 1 to 240)")
    a.add_argument("--out", metavar="FILE", help="file to write (default DIR/animation.FORMAT)")

    w = sub.add_parser("view", help="write an interactive 3-D view of a run as one HTML file")
    w.add_argument("directory", metavar="DIR", help="output directory of a run")
    w.add_argument("--out", metavar="FILE", help="file to write (default DIR/view.html)")

    ex = sub.add_parser("export", help="write a saved run as a ROS 2 log (MCAP) for Foxglove")
    ex.add_argument("directory", metavar="RUN_DIR", help="output directory of a run")
    ex.add_argument("--format", choices=("mcap",), default="mcap", help="the file format")
    ex.add_argument("--out", metavar="FILE", help="file to write (default RUN_DIR/run.mcap)")
    ex.add_argument("--force", action="store_true", help="replace a file coopgvf exported")
    ex.add_argument("--start", metavar="T0", help="Unix time of t = 0: seconds or an ISO 8601 "
                    "date with its UTC offset (default 0: 1970-01-01T00:00:00Z)")
    ex.add_argument("--path-rate", type=float, default=10.0, metavar="HZ",
                    help="paths published per second of run time; 0: every output time")

    sw = sub.add_parser("sweep", help="run a parameter sweep on Dask")
    sw.add_argument("sweep", metavar="SWEEP", help="sweep file or built-in sweep name")
    sw.add_argument("--workers", type=int, default=None, help="local Dask workers")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="address of an existing scheduler")
    sw.add_argument("--out", metavar="DIR", help="output directory (default out/<name>)")
    sw.add_argument("--force", action="store_true",
                    help="start again, discarding this sweep's earlier records (only coopgvf's)")

    fl = sub.add_parser("fly", help="guide MAVLink 2 vehicles (ArduPilot GUIDED, PX4 OFFBOARD) "
                        "by a scenario")
    fl.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    fl.add_argument("--mavlink", metavar="URL", action="append", required=True,
                    help="pymavlink connection: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
                    "or DEVICE,BAUD")
    fl.add_argument("--engage", action="store_true",
                    help="request GUIDED (PX4: OFFBOARD) from armed vehicles")
    fl.add_argument("--agent", type=int, action="append", metavar="N",
                    help="guide only agent N (repeatable; default every agent)")
    fl.add_argument("--duration", type=float, metavar="S", help="vehicle seconds (default t_end)")
    fl.add_argument("--telemetry-timeout", type=float, default=1.0, metavar="S",
                    help="stop commanding a vehicle whose position is older (wall s)")
    fl.add_argument("--wait", type=float, default=10.0, metavar="S",
                    help="give up when no vehicle is heard for this long (wall s)")
    fl.add_argument("--out", metavar="DIR", help="output directory (default out/<name>-fly)")
    fl.add_argument("--force", action="store_true", help="replace results already in DIR")
    fl.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value")

    si = sub.add_parser("sitl", help="serve a scenario's JSBSim and kinematic agents as MAVLink "
                        "test vehicles")
    si.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    si.add_argument("--mavlink", metavar="URL", action="append", required=True,
                    help="pymavlink connection (repeatable: every link hears every vehicle)")
    si.add_argument("--speedup", type=float, default=1.0, metavar="K",
                    help="vehicle time per wall second (0: as fast as possible)")
    si.add_argument("--duration", type=float, metavar="S", help="vehicle seconds (default t_end)")
    si.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                    help="telemetry rate in vehicle time")
    si.add_argument("--guided-timeout", type=float, metavar="S",
                    help="no guidance for this long: back to CRUISE (aircraft), stop "
                    "(ArduPilot) or leave OFFBOARD (PX4); default 3 s, PX4 1 s")
    si.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot",
                    help="the modes the kinematic vehicles report (default ardupilot)")
    si.add_argument("--loss", type=float, default=0.0, metavar="P",
                    help="test feature: drop each packet, both ways, with probability P")
    si.add_argument("--seed", type=int, default=0, help="seed of --loss")
    si.add_argument("--mute", action="append", metavar="AGENT:T",
                    help="test feature: vehicle AGENT stops sending at vehicle time T")
    si.add_argument("--disarmed", action="store_true", help="start the vehicles disarmed")
    si.add_argument("--agent", type=int, action="append", metavar="N",
                    help="serve only agent N (repeatable; default every agent it can serve)")
    si.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value")
    return p


def _delegate(module: str, *, geometry: bool = False):
    """A command implemented by ``cli_main(args) -> int`` in a library module; with
    ``geometry``, one that reads a run folder back and gets the scenario reader for it
    (:func:`coopgvf.scenario.runner.geometry`: the outputs layer does not read scenarios)."""

    def command(args) -> int:
        import importlib

        main = importlib.import_module(module).cli_main
        if geometry:
            from coopgvf.scenario.runner import geometry as rebuild

            return main(args, geometry=rebuild)
        return main(args)

    return command


def _subcommand(module: str):
    """A command implemented by ``run(args) -> int`` in a module of the CLI layer."""

    def command(args) -> int:
        import importlib

        return importlib.import_module(module).run(args)

    return command


def _cmd_scenarios(args) -> int:
    from coopgvf.scenario import builtin_description, builtin_names

    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {builtin_description(name)}")
    return 0


def _cmd_show(args) -> int:
    from coopgvf.scenario import builtin_text

    sys.stdout.write(builtin_text(args.name))
    return 0


def _cmd_validate(args) -> int:
    from coopgvf.engine.checks import check_first_step
    from coopgvf.errors import CoopGVFError, ScenarioError
    from coopgvf.scenario import load_scenario

    sc = load_scenario(args.scenario, args.overrides)
    system = sc.build_system()
    try:  # what would stop the run at its first step (the run's own message)
        check_first_step(system)
    except CoopGVFError as err:
        raise ScenarioError(f"{args.scenario}: the first step fails: {err}") from err
    agents = f"{system.n_agents} agent{'s' if system.n_agents != 1 else ''}"
    t_end = sc.simulate_kwargs()["t_end"]
    print(f"{args.scenario}: valid scenario {sc.name!r} ({sc.dimension}-D, {agents}, "
          f"t_end = {t_end:g} s)")
    return 0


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
    settle = summary["path_error_below_1e-3_after"]
    table.add_row("path errors < 1e-3 after (s)", "never" if settle is None else f"{settle:.3g}")
    low = summary["min_field_norm"]  # null when not a finite number
    table.add_row("min field norm", "not finite" if low is None else f"{low:.3g}")
    table.add_row("wall time (s)", f"{result.wall_time:.3g}")
    Console().print(table)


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


def _cmd_run(args) -> int:
    import numpy as np

    from coopgvf.base.output_folder import check_output_path, default_output
    from coopgvf.outputs.saved_run import prepare_run
    from coopgvf.scenario import load_scenario

    if args.out:  # a path that cannot be written is refused before the scenario is loaded
        check_output_path(args.out, kind="directory")
    sc = load_scenario(args.scenario, args.overrides)
    system = sc.build_system()
    kwargs = sc.simulate_kwargs()
    directory = Path(args.out) if args.out else default_output(sc.name, f"{args.scenario}: name")
    out = prepare_run(directory, force=args.force, figures=not args.no_figures)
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
    write_run(sc, result, out, log=log, figures=not args.no_figures)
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


def _cmd_plot(args) -> int:
    from coopgvf.base.output_folder import (
        Commit,
        FolderLock,
        check_output_path,
        check_replaceable,
        read_manifest,
        recover,
    )
    from coopgvf.outputs.figures.panels import FIGURE_FILES, save_figures
    from coopgvf.outputs.run_data import read_results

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
        check_replaceable(directory, [*FIGURE_FILES, *old], manifest)
        with Commit(directory, kind="run", run_id=manifest.run_id if manifest else None,
                    keep=lambda name: not name.startswith("figures/")) as commit:
            commit.write("figures", lambda p: save_figures(result, p))
            written = commit.commit()
    print(f"{len(written)} figure files written to {directory / 'figures'}")
    return 0


_COMMANDS = {
    "run": _cmd_run,
    "scenarios": _cmd_scenarios,
    "show": _cmd_show,
    "validate": _cmd_validate,
    "plot": _cmd_plot,
    "field": _delegate("coopgvf.studies.portraits"),
    "animate": _delegate("coopgvf.outputs.animation", geometry=True),
    "view": _delegate("coopgvf.outputs.view", geometry=True),
    "sweep": _delegate("coopgvf.studies.sweep"),
    "export": _delegate("coopgvf.outputs.export", geometry=True),
    "fly": _subcommand("coopgvf.cli.fly"),
    "sitl": _subcommand("coopgvf.cli.sitl"),
}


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
            return _COMMANDS[args.command](args)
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
    except Terminated:
        print("coopgvf: terminated by SIGTERM", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("coopgvf: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:  # a command that stopped between preparing its folder and writing it
        from coopgvf.base.output_folder import release_all

        release_all()

