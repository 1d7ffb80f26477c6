"""``coopgvf scenarios``, ``show`` and ``validate``: the built-in scenarios, and checking a file.

None of the three runs anything: ``scenarios`` lists the built-in scenarios, ``show`` prints
one as TOML, ``validate`` loads a scenario file and checks that its first step can be taken.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf scenarios``, ``show`` and ``validate`` and their arguments."""
    subparsers.add_parser("scenarios", help="list the built-in scenarios")

    s = subparsers.add_parser("show", help="print a built-in scenario as TOML")
    s.add_argument("name", metavar="NAME", help="a built-in scenario name")

    v = subparsers.add_parser("validate", help="check a scenario file without running it")
    v.add_argument("scenario", metavar="FILE", help="scenario file (or built-in name)")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value before validating")


def _scenarios(args: argparse.Namespace) -> int:
    from coopgvf.scenario import builtin_description, builtin_names

    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {builtin_description(name)}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from coopgvf.scenario import builtin_text

    sys.stdout.write(builtin_text(args.name))
    return 0


def _validate(args: argparse.Namespace) -> int:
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


_COMMANDS = {"scenarios": _scenarios, "show": _show, "validate": _validate}


def run(args: argparse.Namespace) -> int:
    """``coopgvf scenarios``, ``show NAME`` or ``validate FILE`` (by ``args.command``)."""
    return _COMMANDS[args.command](args)
