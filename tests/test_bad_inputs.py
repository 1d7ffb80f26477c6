"""Bad inputs at the command line: one row of ``docs/bad-inputs.md`` per row of ``ROWS``.

Every row runs ``python -m coopgvf.cli`` in a subprocess, as a user would, and checks what the
user gets: the exit code (2 bad input, 1 failed run, 130 interrupted), exactly one line on
stderr holding the expected text, and no traceback. Rows that fail while running also check
that the partial results are written and marked failed. The library-level refusals behind
these rows (the exact messages, many more variants) are tested in ``tests/test_scenario.py``,
``tests/test_formula.py`` and ``tests/test_cli.py``; this file does not repeat them, it checks
that each reaches the user as documented.

Also here: Ctrl-C during a run, a run into a directory with earlier results (left
byte-identical), and property-based fuzzing of the loader with structured TOML (the text
fuzzing is in ``tests/test_scenario.py`` and ``tests/test_formula.py``).
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
import typing
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import tomli_w
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from conftest import singular_scenario
from coopgvf.errors import CoopGVFError
from coopgvf.scenario import Scenario, builtin_text, load_text

# every test here runs the CLI in subprocesses (the table: about 60 of them) or fuzzes the loader
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: Seconds a single command may take before the test calls it a hang.
TIMEOUT = 60.0
#: Seconds within which the refusals that must come "at once" return (Python start-up and
#: the imports take 1-2 s of it on an idle machine).
QUICK = 15.0
#: Commands of the table run at the same time.
WORKERS = max(2, min(6, 2 * (os.cpu_count() or 1)))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT / "src"), env.get("PYTHONPATH", "")) if p
    )
    env["MPLBACKEND"] = "Agg"
    return env


def edit(name: str, *pairs: tuple[str, str]) -> str:
    """The text of built-in ``name`` with each ``(old, new)`` replaced once (``old`` must occur)."""
    text = builtin_text(name)
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


# ----------------------------------------------------------------------------- scenarios

#: paper-2d without its agents and edges (the graph rows add their own).
HEAD_2D = builtin_text("paper-2d").split("[[agents]]")[0]


def graph(n_agents: int, edges: list[tuple[int, int, float]]) -> str:
    agents = "".join(f"\n[[agents]]\nposition = [{k}.0, 1.0]\n" for k in range(n_agents))
    links = "".join(f"\n[[edges]]\nbetween = [{i}, {j}]\ndelta = {d}\n" for i, j, d in edges)
    return HEAD_2D + agents + links


#: A transformation whose Jacobian diag(1 - t, 1) becomes singular at t = 1 s (as in
#: tests/test_cli.py, with a coarser step).
SINGULAR = singular_scenario(step=0.01, output_interval=0.05)

#: A frame whose feed-forward 1/(1 - t)**2 is infinite at t = 1 s: every agent's velocity is.
NON_FINITE = SINGULAR.replace('"x*(1 - t)"', '"x + 1/(1 - t)"').replace("singular", "blow-up")
assert 'method = "rk4"\nstep = 0.01\n' in NON_FINITE

AIRCRAFT_IN_2D = edit(
    "paper-2d",
    (
        'kind = "unicycle"\nposition = [0.0, 0.0]\nheading = "pi/4"\nspeed = "1"\n'
        'turn_rate = "0.5*sin(t)"',
        'kind = "aircraft"\nposition = [0.0, 0.0, 1.0]\nbody_velocity = [1.0, 0.0, 0.0]',
    ),
)


#: escort-c172 with its first aircraft a kinematic fixed-wing.
JSBSIM_AND_FIXED_WING = edit("escort-c172", ('model = "jsbsim"\naircraft = "c172x"\n',
                                             'model = "fixed-wing"\n'))
#: escort-c172-wind flown by kinematic fixed-wing agents, its turbulence kept.
KINEMATIC_TURBULENCE = re.sub(
    r"\[(origin|control)\]\n(\w+ = [^\n]*\n)+", "",
    builtin_text("escort-c172-wind").replace('model = "jsbsim"\naircraft = "c172x"\n',
                                             'model = "fixed-wing"\n'))


def turn_rate(formula: str) -> str:
    """paper-2d with ``target.turn_rate`` set to ``formula`` in the file (TOML-quoted)."""
    return edit("paper-2d", ('turn_rate = "0.5*sin(t)"', f"turn_rate = {json.dumps(formula)}"))


# ----------------------------------------------------------------------------- the table


@dataclass
class Row:
    """One bad input: what the user runs, and what they must get back.

    ``scenario`` is TOML text (str with a newline, or bytes) written to ``{tmp}/scenario.toml``
    and passed as SCENARIO, else passed as SCENARIO verbatim (a built-in name or a path).
    ``args`` follow ``run SCENARIO``; ``--out {out} --quiet --no-figures`` is added unless
    ``--out`` is there; ``--debug`` is moved in front of ``run``. Placeholders ``{tmp}``,
    ``{out}`` and ``{marker}`` (a file that must never be created) are filled in everywhere.
    """

    id: str
    scenario: str | bytes
    args: list[str]
    code: int
    needle: str
    agent: str = ""  # run failures: the agent (or "target") the message must name
    seconds: float = TIMEOUT  # the command must return within this
    setup: Callable[[Path], None] | None = None  # called with {tmp} before the command
    refused_at_load: bool = True  # exit 2 before the output directory is even created
    marks: tuple = ()
    cmd: str = "run"  # the command; only ``run`` gets ``--out {out} --quiet --no-figures``
    later_samples: bool = True  # a failed run stored samples after t = 0 (not if at step 1)


def earlier_results(tmp: Path) -> None:
    out = tmp / "out"
    out.mkdir()
    (out / "results.nc").write_bytes(b"earlier results.nc\x00\x01")
    (out / "summary.json").write_text('{"status": "success"}\n')


def a_regular_file(tmp: Path) -> None:
    (tmp / "file").write_text("a regular file, not a directory\n")


def a_symlink_loop(tmp: Path) -> None:
    (tmp / "loop-a.toml").symlink_to(tmp / "loop-b.toml")
    (tmp / "loop-b.toml").symlink_to(tmp / "loop-a.toml")


def a_dangling_symlink(tmp: Path) -> None:
    (tmp / "link.toml").symlink_to(tmp / "deleted.toml")


def a_run_with_a_foreign_scenario(tmp: Path) -> None:
    """A real paper-2d run whose results.nc then says it ran paper-3d (an edited file, in a
    folder without coopgvf's manifest, as a run of an earlier version: the manifest would
    refuse the edited file first)."""
    import netCDF4

    from coopgvf.base.output_folder import MANIFEST_NAME

    out = tmp / "out"
    subprocess.run([sys.executable, "-m", "coopgvf.cli", "run", "paper-2d", "--set", "t_end=0.5",
                    "--out", str(out), "--quiet", "--no-figures"], cwd=tmp, env=_env(),
                   check=True, capture_output=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    with netCDF4.Dataset(out / "results.nc", "a") as nc:
        nc.setncattr("scenario", builtin_text("paper-3d"))
    (out / MANIFEST_NAME).unlink()


#: An integer beyond the float range (TOML integers are unbounded), and one beyond the 4300
#: digits Python converts.
HUGE = "1" + "0" * 400
HUGER = "1" + "0" * 5000


def sweep_file(values: str, overrides: str = '["t_end=1"]') -> str:
    """A sweep of paper-2d over field.k_c, with the given values and fixed overrides."""
    return (f'name = "bad-sweep"\nbase = "paper-2d"\noverrides = {overrides}\n\n'
            f'[[parameters]]\nkey = "field.k_c"\nvalues = {values}\n')


def agents_file(n: int) -> str:
    """paper-2d with ``n`` [[agents]] and k_c = 0 (no graph needed)."""
    head = HEAD_2D.replace("k_c = 1.0", "k_c = 0.0")
    assert head != HEAD_2D
    return head + "".join(f"\n[[agents]]\nposition = [{k}.0, 1.0]\n" for k in range(n))


def transform(components: str) -> list[str]:
    return ["--set", f"transform={{kind = 'expression', components = {components}}}"]



ROWS = [
    # --- the scenario file ------------------------------------------------------------------
    Row("toml-syntax", edit("paper-2d", ("b = 1.0", "b = = 1.0")), [], 2,
        "scenario.toml: invalid TOML: Invalid value (at line 9, column 5)"),
    Row("missing-key", edit("paper-2d", ("a = 2.0\n", "")), [], 2,
        "missing required key 'a' in path (kind 'ellipse')"),
    Row("unknown-key", edit("paper-2d", ('speed = "1"', 'speeed = "1"')), [], 2,
        "unknown key 'speeed' in target (did you mean 'speed'?)"),
    Row("wrong-type", edit("paper-2d", ("t_end = 15.0", "t_end = [15.0]")), [], 2,
        "t_end: expected a number or a formula string, got a list"),
    Row("wrong-length", edit("paper-3d", ("position = [0.0, 0.0, 1.0]", "position = [0.0, 0.0]")),
        [], 2, "target.position: must have 3 entries in a 3-D scenario, got 2"),
    Row("2d-path-3d-target", AIRCRAFT_IN_2D, [], 2,
        "target: kind 'aircraft' is 3-D only, but the scenario is 2-D (dimension = 2)"),
    Row("not-utf8", b"name = \"\xff\xfe\"\n", [], 2, "cannot read the scenario file"),
    # --- numbers ----------------------------------------------------------------------------
    Row("gain-inf", edit("paper-2d", ("k = [1.0, 1.0]", "k = [inf, 1.0]")), [], 2,
        "field.k: entry 0: must be a finite number, got inf"),
    Row("gain-nan", edit("paper-2d", ("g = 1.0", "g = nan")), [], 2,
        "field.g: must be a finite number, got nan"),
    Row("gain-negative", "paper-2d", ["--set", "field.k=-1"], 2,
        "field.k: must be positive (> 0), got -1"),
    Row("k_c-negative", "paper-3d", ["--set", "field.k_c=-5"], 2,
        "field.k_c: must be >= 0, got -5"),
    Row("t_end-zero", "paper-2d", ["--set", "t_end=0"], 2, "t_end: must be positive (> 0), got 0"),
    Row("t_end-negative", edit("paper-2d", ("t_end = 15.0", "t_end = -15.0")), [], 2,
        "t_end: must be positive (> 0), got -15"),
    Row("step-larger-than-run", "paper-2d",
        ["--set", "solver.method=rk4", "--set", "solver.step=20"], 2,
        "solver.step: 20 s is larger than the run (t_end = 15 s)"),
    Row("output-too-many-samples", "paper-2d",
        ["--set", "t_end=1e9", "--set", "solver.output_interval=1e-3"], 2,
        "would store 1e+12 samples, more than 1e+06; set solver.output_interval >= 1000",
        seconds=QUICK),
    Row("output-interval-too-small", "paper-2d", ["--set", "solver.output_interval=1e-9"], 2,
        "would store 1.5e+10 samples", seconds=QUICK),
    Row("output-too-much-data", "ring-2d",
        ["--set", "ring.agents=2000", "--set", "t_end=1000", "--set",
         "solver.output_interval=0.01"], 2,
        "ring-2d: output_interval = 0.01 s would store 100002 samples of 6003 numbers (4.8 GB)",
        seconds=QUICK + 10),
    Row("rk4-trajectory-728TiB", "ring-2d",
        ["--set", "t_end=1e12", "--set", "solver.output_interval=1e7"], 2,
        "ring-2d: the compiled RK4 engine computes the target's trajectory before the agents': "
        "1e+14 steps of 0.01 s would take 5.28e+07 GB, more than the budget of 2 GB; use "
        "solver.step >= 2.64e+05 s or t_end <= 3.79e+04 s", seconds=QUICK),
    Row("rk4-trajectory-1e6s", "ring-2d",
        ["--set", "t_end=1e6", "--set", "solver.output_interval=1"], 2,
        "1e+08 steps of 0.01 s would take 52.8 GB", seconds=QUICK),
    Row("rk4-tiny-step", "paper-2d",
        ["--set", "solver.method=rk4", "--set", "solver.step=1e-7", "--set",
         "solver.output_interval=1e-3"], 2,
        "1.5e+08 steps of 1e-07 s would take 79.2 GB, more than the budget of 2 GB",
        seconds=QUICK),
    Row("rk4-tiny-step-every-step", "paper-2d",
        ["--set", "solver.method=rk4", "--set", "solver.step=1e-7"], 2,
        "t_end / output_interval = 15 / 1e-07 (the default) would store 1.5e+08 samples",
        seconds=QUICK),
    Row("time-limit-adaptive", "paper-2d",
        ["--set", "t_end=1e12", "--set", "solver.output_interval=1e6", "--set",
         "solver.time_limit=2"], 1, "over the time limit of 2 s (wall clock), at t = ",
        later_samples=False),
    Row("time-limit-compiled", "ring-2d",
        ["--set", "ring.agents=5000", "--set", "t_end=1000", "--set",
         "solver.output_interval=1", "--set", "solver.time_limit=2"], 1,
        "over the time limit of 2 s (wall clock), at t = "),
    Row("huge-int-t_end", "paper-2d", ["--set", f"t_end={HUGE}"], 2,
        "paper-2d: t_end: must be a finite number within the float range (up to 1.8e+308), "
        "got an integer of 401 digits (about 10**400)"),
    Row("huge-int-path.a", "paper-2d", ["--set", f"path.a=-{HUGE}"], 2,
        "path.a: must be a finite number within the float range (up to 1.8e+308), got an "
        "integer of 401 digits (about -10**400)"),
    Row("huge-int-theta", "paper-2d", ["--set", f"agents.0.theta={HUGE}"], 2,
        "agents.0.theta (agent 1): must be a finite number within the float range"),
    Row("huge-int-in-file", edit("paper-2d", ("t_end = 15.0", f"t_end = {HUGE}")), [], 2,
        "scenario.toml: t_end: must be a finite number within the float range"),
    Row("huge-int-vector-entry", edit("paper-2d", ("k = [1.0, 1.0]", f"k = [1.0, {HUGE}]")),
        [], 2, "field.k: entry 1: must be a finite number within the float range"),
    Row("int-over-4300-digits", edit("paper-2d", ("t_end = 15.0", f"t_end = {HUGER}")), [], 2,
        "scenario.toml: invalid TOML: an integer of 5001 digits is longer than the 4300 digits "
        "Python reads"),
    Row("int-over-4300-digits-set", "paper-2d", ["--set", f"t_end={HUGER}"], 2,
        "an integer of 5001 digits is longer than the 4300 digits Python reads"),
    Row("huge-int-sweep-value", sweep_file(f"[1, {HUGE}]"), ["--out", "{out}"], 2,
        "parameters.0: values.1 must be a finite number within the float range", cmd="sweep",
        seconds=QUICK),
    Row("int-over-4300-digits-sweep", sweep_file(f"[1, {HUGER}]"), ["--out", "{out}"], 2,
        "scenario.toml: invalid TOML: an integer of 5001 digits is longer than the 4300 digits",
        cmd="sweep", seconds=QUICK),
    Row("huge-int-sweep-override", sweep_file("[1, 2]", f'["t_end={HUGE}"]'), ["--out", "{out}"],
        2, "overrides.0 must be a finite number within the float range", cmd="sweep",
        seconds=QUICK),
    # --- the communication graph ------------------------------------------------------------
    Row("graph-disconnected", graph(4, [(1, 2, 0), (3, 4, 0)]), [], 2,
        "edges: the communication graph is disconnected: 2 components {1, 2}; {3, 4}"),
    Row("graph-self-loop", graph(2, [(1, 2, 0), (2, 2, 0)]), [], 2, "self-loop"),
    Row("graph-unknown-agent", graph(2, [(1, 3, 0)]), [], 2,
        "edges: edge 1-3 names unknown agent 3"),
    Row("graph-inconsistent-cycle", graph(3, [(1, 2, 1), (2, 3, 1), (3, 1, 1)]), [], 2,
        "not 0, so no formation can satisfy them"),
    Row("no-agents", HEAD_2D, [], 2, "agents: no agents; add [[agents]] tables or a [ring]"),
    Row("ring-zero-agents", "ring-2d", ["--set", "ring.agents=0"], 2,
        "ring.agents: must be greater than or equal to 1, got 0"),
    Row("agents-over-limit", agents_file(100_001), [], 2,
        "agents: 100001 [[agents]] tables, more than the 100000 agents a scenario may have"),
    Row("communication-rate-tiny", "paper-2d",
        ["--set", "solver.method=rk4", "--set", "solver.step=0.01", "--set",
         "communication.rate=1e-18"], 2,
        "communication.rate: the broadcast period 1/rate = 1e+18 s is longer than the run "
        "(t_end = 15 s)", cmd="validate"),
    Row("communication-rate-tiny-run", "paper-2d",
        ["--set", "solver.method=rk4", "--set", "solver.step=0.01", "--set",
         "communication.rate=1e-18"], 2, "communication.rate: the broadcast period"),
    # --- [avoidance] ---------------------------------------------------------------------------
    Row("avoidance-sensing-radius", "crossing-2d", ["--set", "avoidance.sensing_radius=0.2"], 2,
        "avoidance: sensing_radius must be larger than separation (0.5 m), got 0.2 m",
        cmd="validate"),
    Row("avoidance-fixed-wing", "paper-3d-fixed-wing", ["--set", "avoidance.separation=5"], 2,
        "avoidance: agents.0.model (agent 1) is 'fixed-wing'; the safety filter steers "
        "integrator and unicycle agents only"),
    # --- JSBSim aircraft: [[agents]] model = "jsbsim", [control], [environment], [origin] -----
    Row("jsbsim-unknown-aircraft", "escort-c172", ["--set", "agents.0.aircraft=c999"], 2,
        "agents.0.aircraft (agent 1): unknown JSBSim aircraft 'c999'; the installed jsbsim "
        "ships: 737, 787-8"),
    Row("jsbsim-no-aircraft", "paper-3d", ["--set", "agents.0.model=jsbsim"], 2,
        'agents.0 (agent 1): model = "jsbsim" needs an aircraft, e.g. aircraft = "c172x"'),
    Row("jsbsim-2d", "paper-2d",
        ["--set", "agents.0.model=jsbsim", "--set", "agents.0.aircraft=c172x"], 2,
        "agents.0.model (agent 1): model 'jsbsim' is 3-D only, but the scenario is 2-D"),
    Row("jsbsim-mixed-models", JSBSIM_AND_FIXED_WING, [], 2,
        "agents.0.model (agent 1): a scenario flies all its agents on JSBSim or none; agent 1 "
        "has model 'fixed-wing'"),
    Row("jsbsim-initial-speed", "escort-c172", ["--set", "agents.0.initial_speed=60"], 2,
        "agents.0.initial_speed (agent 1): 60 m/s is outside [v_min, v_max] = [30, 55] m/s"),
    Row("jsbsim-trim-failure", "escort-c172",
        ["--set", "agents.0.v_max=90", "--set", "agents.0.initial_speed=85"], 2,
        "agent 1: JSBSim cannot trim 'c172x' in level flight at 85 m/s airspeed and 670.1 m "
        "altitude", refused_at_load=False),
    Row("jsbsim-wind-above-v_min", "escort-c172", ["--set", "environment.wind=[40.0, 0.0, 0.0]"],
        2, "environment.wind: a horizontal wind of 40 m/s is not below agents.0.v_min (agent 1) "
        "= 30 m/s"),
    Row("environment-wind-length", "escort-c172", ["--set", "environment.wind=[1.0, 2.0]"], 2,
        "environment.wind: must have 3 entries in a 3-D scenario, got 2"),
    Row("environment-turbulence-unknown", "escort-c172",
        ["--set", "environment.turbulence=strong"], 2,
        "environment.turbulence: must be 'none', 'light', 'moderate' or 'severe', got 'strong'"),
    Row("environment-turbulence-kinematic", KINEMATIC_TURBULENCE, [], 2,
        "environment.turbulence: 'moderate' needs model = \"jsbsim\" agents"),
    Row("environment-seed-negative", "escort-c172", ["--set", "environment.seed=-1"], 2,
        "environment.seed: must be greater than or equal to 0, got -1"),
    Row("environment-without-aircraft", "paper-2d",
        ["--set", "environment.wind=[1.0, 0.0, 0.0]"], 2,
        "environment: [environment] applies to model = \"jsbsim\" agents only (and to "
        "scenarios whose agents are all model = \"fixed-wing\")"),
    Row("origin-without-jsbsim", "paper-3d", ["--set", "origin.latitude=10.0"], 2,
        "origin: [origin] applies to model = \"jsbsim\" agents only"),
    Row("origin-latitude-range", "escort-c172", ["--set", "origin.latitude=95.0"], 2,
        "origin.latitude: must be a number in [-90, 90], got 95.0"),
    Row("origin-latitude-pole", "escort-c172", ["--set", "origin.latitude=89.5"], 2,
        "origin.latitude: must be within 89 degrees of the equator"),
    Row("origin-altitude-range", "escort-c172", ["--set", "origin.altitude=1e6"], 2,
        "origin.altitude: must be a number in [-10000, 100000], got 1000000.0"),
    Row("control-without-jsbsim", "paper-3d", ["--set", "control.rate=10.0"], 2,
        "control: [control] applies to model = \"jsbsim\" agents only"),
    Row("control-rate-zero", "escort-c172", ["--set", "control.rate=0"], 2,
        "control.rate: must be positive (> 0), got 0.0"),
    Row("control-physics-below-rate", "escort-c172", ["--set", "control.physics_rate=20.0"], 2,
        "control.physics_rate: 20 Hz is below the guidance rate control.rate = 50 Hz"),
    Row("control-physics-rate-huge", "escort-c172",
        ["--set", "control.rate=1e9", "--set", "control.physics_rate=1e9"], 2,
        "control.physics_rate: 1e+09 Hz is above the 10000 Hz a flight may ask"),
    Row("control-ticks-over-budget", "escort-c172",
        ["--set", "control.rate=10000", "--set", "control.physics_rate=10000", "--set",
         "t_end=5e4"], 2,
        "control.rate: 10000 Hz over t_end = 50000 s is 500000001 guidance ticks"),
    Row("communication-jsbsim-rate", "escort-c172", ["--set", "communication.rate=7.0"], 2,
        "communication.rate: JSBSim aircraft broadcast at guidance ticks, so the broadcast "
        "period 1/rate = 0.142857 s must be a whole number of ticks of 1/control.rate = 0.02 s"),
    Row("communication-jsbsim-dropouts", "escort-c172",
        ["--set", "communication.rate=5.0", "--set",
         "communication.dropouts=[{agent = 2, leave = 1.0}]"], 2,
        "communication.dropouts: a dropout freezes an agent in place, which an aircraft in "
        "flight cannot do"),
    # --- formulas ---------------------------------------------------------------------------
    Row("formula-unknown-function", turn_rate("0.5*sinus(t)"), [], 2,
        "target.turn_rate: unknown function 'sinus' in formula '0.5*sinus(t)'"),
    Row("formula-unknown-symbol", turn_rate("0.5*sin(tau)"), [], 2,
        "target.turn_rate: unknown symbol 'tau' in formula '0.5*sin(tau)'; allowed: t, pi, e"),
    Row("formula-syntax", "paper-2d", ["--set", "target.turn_rate=0.5*sin(t"], 2,
        "target.turn_rate: syntax error in formula '0.5*sin(t' at column 8"),
    Row("formula-os-system", turn_rate("__import__('os').system('touch {marker}')"), [], 2,
        "target.turn_rate: attribute access is not allowed"),
    Row("formula-open", "paper-2d", ["--set", "target.heading=open('{marker}', 'w')"], 2,
        "target.heading: unknown function 'open'"),
    Row("formula-in-transform",
        "paper-2d",
        ["--set", "transform={kind = 'expression', components = "
                  "['x', \"__import__('os').system('touch {marker}')\"]}"], 2,
        "transform: attribute access is not allowed"),
    Row("formula-attribute", turn_rate("().__class__.__bases__[0].__subclasses__()"), [], 2,
        "attribute access is not allowed"),
    Row("formula-lambda", turn_rate("(lambda: 1)()"), [], 2, "only calls of named functions"),
    Row("formula-lambda-bare", "paper-2d", ["--set", "target.speed=lambda t: t"], 2,
        "target.speed: lambda expressions are not allowed"),
    Row("formula-9**9**9", turn_rate("9**9**9"), [], 2,
        "target.turn_rate: exponent too large (at most 1000 in absolute value)", seconds=QUICK),
    Row("formula-huge-constant", "paper-2d", ["--set", "target.heading=exp(exp(exp(exp(5))))"],
        2, "target.heading: constant too large", seconds=QUICK),
    Row("formula-newline", "paper-2d", ["--set", "target.turn_rate=sin(t\n)+x"], 2,
        "target.turn_rate: unknown symbol 'x' in formula 'sin(t\\n)+x'"),
    # --- paths and the first step -----------------------------------------------------------
    Row("path-lissajous-point", "paper-2d",
        ["--set", "path={kind = 'lissajous', amplitude = [0, 0], frequency = [1, 2]}"], 2,
        "path: every amplitude (or its frequency) and the slope are zero, so the path is a "
        "single point"),
    Row("path-expression-point", "paper-2d",
        ["--set", "path={kind = 'expression', x = '1', y = '2*pi'}"], 2,
        "path: every component is a constant, so the path is a single point"),
    Row("spline-three-identical", "paper-2d",
        ["--set", "path={kind = 'spline', waypoints = [[1, 1], [1, 1], [1, 1]], closed = true}"],
        2, "path: a closed spline needs at least 3 distinct waypoints, got 1 distinct of 3"),
    Row("first-step-constant-transform", "paper-2d", transform("[1, 2]"), 2,
        "paper-2d: the first step fails: the Jacobian of the transformation is singular at "
        "t = 0 s for point 1", cmd="validate"),
    Row("first-step-repeated-component", "paper-2d", transform("['x', 'x']"), 2,
        "the first step fails: the Jacobian of the transformation is singular at t = 0 s",
        cmd="validate"),
    Row("first-step-singular-x*t", "paper-2d", transform("['x*t', 'y']"), 2,
        "the first step fails: the Jacobian of the transformation is singular at t = 0 s",
        cmd="validate"),
    Row("first-step-not-real", "paper-2d", ["--set", "target.turn_rate=sqrt(t-5)"], 2,
        "paper-2d: the first step fails: the right-hand side became non-finite at t = 0 s (the "
        "target's rate)", cmd="validate"),
    Row("step-ignored-adaptive", "paper-2d", ["--set", "solver.step=0.1"], 0,
        "coopgvf: warning: solver.step = 0.1 s is ignored: method 'DOP853' chooses its own "
        "steps", cmd="validate"),
    Row("kc-left-out", edit("paper-2d", ("k_c = 1.0\n", "")), [], 0,
        "coopgvf: warning: field.k_c is not set, so the agents do not coordinate (k_c = 0) "
        "although 1 [[edges]] link them", cmd="validate"),
    Row("kc-zero-explicit", edit("paper-2d", ("k_c = 1.0\n", "k_c = 0\n")), [], 0, "",
        cmd="validate"),
    Row("delta-left-out", edit("paper-2d", ('delta = "pi/4"\n', "")), [], 0,
        "coopgvf: warning: edges.0 (1-2): delta is not set, so the two agents are driven to "
        "the same point of the path (delta = 0)", cmd="validate"),
    # --- failures during the run ------------------------------------------------------------
    Row("singular-jacobian", SINGULAR, [], 1,
        "the Jacobian of the transformation is singular at t = 1 s", agent="agent 1"),
    Row("pitch-pi/2", "paper-3d", ["--set", "target.body_rates=[0, 1, 0]", "--set", "t_end=5"],
        1, "pitch", agent="target"),
    Row("non-finite-state", NON_FINITE, [], 1, "became non-finite at t = 1 s", agent="agent 1"),
    Row("non-finite-state-compiled", "ring-2d",
        ["--set", "field.k=1e50", "--set", "t_end=1", "--set", "solver.output_interval=0.01"],
        1, "the state became non-finite at t = 0.02 s", agent="agent 1"),
    Row("non-finite-state-adaptive",
        NON_FINITE.replace('method = "rk4"\nstep = 0.01\n', 'method = "DOP853"\n', 1),
        ["--set", "solver.rtol=1e-6"], 1, "at t = 1 s", agent="agent 1"),
    Row("target-blow-up-turn-rate", "ring-2d", ["--set", "target.turn_rate=1/(5-t)"], 1,
        "the target's state became non-finite at t = 5 s", agent="target"),
    Row("target-blow-up-speed", "paper-2d", ["--set", "target.speed=1e308"], 1,
        "the right-hand side became non-finite", agent="(the target, whose state or rate is "
        "beyond the float range)", later_samples=False),
    Row("target-blow-up-speed-compiled", "ring-2d", ["--set", "target.speed=1e308"], 1,
        "the state became non-finite at t = 0.01 s", agent="(the target, whose state or rate "
        "is beyond the float range)", later_samples=False),
    # --- the output directory ---------------------------------------------------------------
    Row("out-has-results", "paper-2d", ["--set", "t_end=1"], 2,
        "already holds results (results.nc, summary.json); choose another --out or pass "
        "--force", setup=earlier_results),
    Row("out-parent-is-a-file", "paper-2d", ["--out", "{tmp}/file/out"], 2,
        "output directory '{tmp}/file/out' is not writable: Not a directory",
        setup=a_regular_file),
    Row("out-under-proc", "paper-2d", ["--out", "/proc/coopgvf-bad-inputs/out"], 2,
        "output directory '/proc/coopgvf-bad-inputs/out' is not writable"),
    Row("out-unreadable-proc", "paper-2d", ["--out", "/proc/1/fdinfo"], 2,
        "output directory '/proc/1/fdinfo' cannot be used: Permission denied"),
    # --- the command line -------------------------------------------------------------------
    Row("set-without-equals", "paper-2d", ["--set", "t_end"], 2,
        "bad override 't_end': expected KEY=VALUE, e.g. t_end=30"),
    Row("set-bad-index", "paper-2d", ["--set", "agents.2.theta=1"], 2,
        "bad override 'agents.2.theta=1': agents has 2 entries (indices 0..1)"),
    Row("set-superscript-index", "paper-2d", ["--set", "agents.\u00b2.theta=1"], 2,
        "bad override 'agents.\u00b2.theta=1': agents is a list; index it from 0, e.g. agents.0"),
    Row("set-arabic-index", "paper-2d", ["--set", "agents.\u0661.theta=1"], 2,
        "bad override 'agents.\u0661.theta=1': agents is a list; index it from 0"),
    Row("bom", b"\xef\xbb\xbf" + builtin_text("paper-2d").encode(), [], 0, "",
        cmd="validate"),
    Row("symlink-loop", "{tmp}/loop-a.toml", [], 2, "{tmp}/loop-a.toml: is a loop of symbolic "
        "links", setup=a_symlink_loop),
    Row("symlink-dangling", "{tmp}/link.toml", [], 2,
        "{tmp}/link.toml: is a symbolic link to '{tmp}/deleted.toml', which does not exist",
        setup=a_dangling_symlink),
    Row("stored-scenario-mismatch", "{out}", [], 2,
        "results.nc: the stored scenario does not match the data: its path is 3-D, the "
        "positions are 2-D", cmd="plot", setup=a_run_with_a_foreign_scenario),
    Row("animate-fps-1e9", "{tmp}", ["--fps", "1e9"], 2,
        "--fps must be between 1 and 50 for a GIF, whose frame delays are whole hundredths of "
        "a second", cmd="animate"),
    Row("animate-fps-mp4", "{tmp}", ["--fps", "1000", "--format", "mp4"], 2,
        "--fps must be between 1 and 240 for an MP4", cmd="animate"),
    Row("scheduler-not-a-url", "gain-g", ["--scheduler", "not a url", "--out", "{out}"], 2,
        "--scheduler 'not a url': missing port number in address 'not a url'", cmd="sweep",
        seconds=QUICK),
    Row("scheduler-port-99999", "gain-g",
        ["--scheduler", "tcp://127.0.0.1:99999", "--out", "{out}"], 2,
        "--scheduler 'tcp://127.0.0.1:99999': port 99999 is not in 1..65535", cmd="sweep",
        seconds=QUICK),
    Row("unknown-builtin", "paper-2e", [], 2,
        "no scenario file 'paper-2e' and no built-in of that name (did you mean 'paper-2d'?)"),
    Row("missing-file", "{tmp}/missing.toml", [], 2,
        "no scenario file '{tmp}/missing.toml' and no built-in of that name"),
    Row("scenario-is-a-directory", "{tmp}", [], 2, "{tmp}: is not a file"),
    Row("unknown-option", "paper-2d", ["--sett", "t_end=1"], 2,
        "unrecognized arguments: --sett t_end=1"),
    Row("debug-shows-traceback", "paper-2d", ["--debug", "--set", "t_end=0"], 1,
        "ScenarioError: paper-2d: t_end: must be positive (> 0), got 0"),
]


def _fill(text: str, tmp: Path) -> str:
    return (
        text.replace("{tmp}", str(tmp))
        .replace("{out}", str(tmp / "out"))
        .replace("{marker}", str(tmp / "marker"))
    )


def command(row: Row, tmp: Path) -> list[str]:
    if isinstance(row.scenario, bytes) or "\n" in row.scenario:
        source = tmp / "scenario.toml"
        if isinstance(row.scenario, bytes):
            source.write_bytes(row.scenario)
        else:
            source.write_text(_fill(row.scenario, tmp), encoding="utf-8")
        scenario = str(source)
    else:
        scenario = _fill(row.scenario, tmp)
    args = [_fill(a, tmp) for a in row.args]
    debug = ["--debug"] if "--debug" in args else []
    args = [a for a in args if a != "--debug"]
    if row.cmd != "run":
        return [sys.executable, "-m", "coopgvf.cli", *debug, row.cmd, scenario, *args]
    if "--out" not in args:
        args += ["--out", str(tmp / "out")]
    return [sys.executable, "-m", "coopgvf.cli", *debug, "run", scenario, *args, "--quiet",
            "--no-figures"]


def _snapshot(directory: Path) -> dict[str, tuple[bytes, int]]:
    return {
        str(p.relative_to(directory)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def _check_partial_results(out: Path, status: str) -> xr.Dataset:
    """``results.nc`` and ``summary.json`` of a run that stopped early, marked ``status``."""
    assert not list(out.rglob("*.part")), "a half-written file was left behind"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == status
    with xr.open_dataset(out / "results.nc", engine="netcdf4") as ds:
        ds = ds.load()
    assert ds.attrs["solver_status"] == status
    assert ds.sizes["time"] >= 1 and float(ds["time"][0]) == 0.0
    assert summary["t_final"] == pytest.approx(float(ds["time"][-1]))
    return ds


@dataclass
class Outcome:
    tmp: Path
    before: dict[str, tuple[bytes, int]]  # the output directory before the command
    proc: subprocess.CompletedProcess | None = None
    elapsed: float = 0.0
    error: BaseException | None = None  # e.g. subprocess.TimeoutExpired: a hang


@pytest.fixture(scope="module")
def outcomes(request, tmp_path_factory) -> dict[str, Outcome]:
    """Every selected row's command, run a few at a time (they are independent processes,
    and mostly wait on start-up), so that the table takes seconds rather than minutes."""
    rows = [
        item.callspec.params["row"]
        for item in request.session.items
        if getattr(item, "originalname", "") == "test_bad_input"
    ]
    done: dict[str, Outcome] = {}
    for row in rows:
        tmp = tmp_path_factory.mktemp(re.sub(r"\W", "_", row.id))
        if row.setup is not None:
            row.setup(tmp)
        out = tmp / "out"
        done[row.id] = Outcome(tmp, _snapshot(out) if out.is_dir() else {})

    def launch(row: Row) -> None:
        outcome = done[row.id]
        start = time.perf_counter()
        try:
            outcome.proc = subprocess.run(
                command(row, outcome.tmp), cwd=outcome.tmp, env=_env(), capture_output=True,
                text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL,
            )
        except BaseException as err:  # reported by the row's test
            outcome.error = err
        outcome.elapsed = time.perf_counter() - start

    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        list(pool.map(launch, rows))
    return done


@pytest.mark.parametrize("row", [pytest.param(r, id=r.id, marks=r.marks) for r in ROWS])
def test_bad_input(row: Row, outcomes: dict[str, Outcome]):
    outcome = outcomes[row.id]
    if outcome.error is not None:
        raise outcome.error
    tmp_path, proc, elapsed, before = outcome.tmp, outcome.proc, outcome.elapsed, outcome.before
    out = tmp_path / "out"
    needle = _fill(row.needle, tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == row.code, proc.stderr
    assert not (tmp_path / "marker").exists(), "a formula was executed"
    assert elapsed < row.seconds, f"took {elapsed:.1f} s"
    if "--debug" in row.args:
        assert "Traceback (most recent call last)" in proc.stderr
        assert needle in lines[-1], proc.stderr
        return
    assert "Traceback" not in proc.stderr
    if row.code == 0:  # accepted: at most one warning line
        assert len(lines) == (1 if needle else 0), proc.stderr
        assert all(ln.startswith("coopgvf: warning: ") and needle in ln for ln in lines), lines
        return
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    assert needle in line, line
    if row.code == 2:
        assert line.startswith("coopgvf: error: "), line
        if row.setup is None and row.refused_at_load:
            assert not out.exists(), "the output directory was created"
        if out.is_dir():
            assert _snapshot(out) == before, "the output directory was changed"
        return
    # the run started and failed: one line naming the time and the agent, partial results
    assert line.startswith("coopgvf: run failed: "), line
    assert "t = " in line and row.agent in line, line
    assert line.endswith(f"; partial results written to {out}"), line
    ds = _check_partial_results(out, "failed")
    t_failed = float(re.search(r"t = ([0-9.e+-]+) s", line).group(1))
    # every sample up to the failure, no more
    assert (0 < float(ds["time"][-1]) if row.later_samples else ds.sizes["time"] >= 1)
    assert float(ds["time"][-1]) <= t_failed
    assert t_failed < tomllib.loads((out / "scenario.toml").read_text())["t_end"]


def test_every_documented_row_is_tested():
    """docs/bad-inputs.md lists each row's id, and lists no id that is not tested."""
    text = (ROOT / "docs" / "bad-inputs.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([\w*/.-]+)` \|", text, flags=re.M))
    assert documented == {r.id for r in ROWS}


# ----------------------------------------------------------------------------- earlier results


def test_existing_results_are_left_byte_identical(tmp_path):
    """A real earlier run (with figures), then a second run without --force: refused, every
    file untouched (contents and modification times). tests/test_cli.py checks the same
    in-process for results.nc and that --force then replaces it."""
    out = tmp_path / "run"
    base = [sys.executable, "-m", "coopgvf.cli", "run", "paper-2d", "--out", str(out),
            "--quiet", "--set", "t_end=0.5"]
    first = subprocess.run(base, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                           timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    assert first.returncode == 0, first.stderr
    before = _snapshot(out)
    assert {"results.nc", "summary.json", "scenario.toml", "figures/summary.png"} <= set(before)
    for extra in (["--set", "t_end=1"], ["--set", "t_end=1", "--no-figures"]):
        again = subprocess.run(base + extra, cwd=tmp_path, env=_env(), capture_output=True,
                               text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
        assert again.returncode == 2
        assert again.stderr.count("\n") == 1 and "already holds results" in again.stderr
        assert _snapshot(out) == before


# ----------------------------------------------------------------------------- Ctrl-C


@pytest.mark.parametrize(
    ("args", "samples"),
    [
        # the case: the compiled RK4 engine, 2000 agents; its first seconds are set-up
        (["ring-2d", "--set", "ring.agents=2000", "--set", "t_end=1000",
          "--set", "solver.output_interval=1"], 1),
        # the adaptive solver's loop is running within a fraction of a second
        (["paper-2d", "--set", "t_end=10000"], 2),
    ],
    ids=["ring-2000-rk4", "paper-2d-adaptive"],
)
def test_ctrl_c_writes_partial_results(args, samples, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "coopgvf.cli", "run", *args, "--out", str(out), "--quiet",
         "--no-figures"],
        cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        stdin=subprocess.DEVNULL,
        # a shell that runs the suite in the background ignores SIGINT, and the child would
        # inherit that (Python then installs no KeyboardInterrupt handler): restore it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while not out.is_dir():  # made once the scenario is loaded, just before the run
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        time.sleep(3.0)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("coopgvf: interrupted by the user at t = "), lines[0]
    assert lines[0].endswith(f"; partial results written to {out}"), lines[0]
    ds = _check_partial_results(out, "interrupted")
    assert ds.sizes["time"] >= samples
    assert float(ds["time"][-1]) < 1000.0
    assert (out / "scenario.toml").is_file()


# ----------------------------------------------------------------------------- fuzzing


def _models(annotation: Any) -> tuple[list[type[BaseModel]], bool]:
    """The pydantic models an annotation refers to, and whether it is a list of them."""
    origin = typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation], False
    if origin is typing.Annotated:
        return _models(typing.get_args(annotation)[0])
    if origin is list:
        models, _ = _models(typing.get_args(annotation)[0])
        return models, bool(models)
    found: list[type[BaseModel]] = []
    is_list = False
    for arg in typing.get_args(annotation):
        models, listed = _models(arg)
        found += [m for m in models if m not in found]
        is_list = is_list or listed
    return found, is_list


def _literals(annotation: Any) -> list[Any]:
    if typing.get_origin(annotation) is typing.Literal:
        return list(typing.get_args(annotation))
    out: list[Any] = []
    for arg in typing.get_args(annotation):
        out += _literals(arg)
    return out


FORMULAS = st.sampled_from([
    "pi/4", "0.5*sin(t)", "2*cos(theta)", "sin(theta)", "x - x_d", "y*cos(psi)", "t", "1/0",
    "__import__('os').system('true')", "9**9**9", "exp(1000)", "sqrt(-1)", "log(0)", "theta",
    "continuous", "rigid", "expression", "rk4", "DOP853", "hold", "x", "y", "z", "",
])
SCALARS = st.one_of(
    st.integers(-3, 40),
    st.sampled_from([0, 1, 2, 3, -1, 10**6, 2**63 - 1, -(2**63), 10**30]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 0.001, 15.0, 1e9]),
    st.booleans(),
    FORMULAS,
    st.text(max_size=10),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["kind", "a", "x", "zz"]), inner, max_size=2),
    ),
    max_leaves=6,
)


def _value(info: Any, depth: int) -> st.SearchStrategy[Any]:
    """Values for a field: its literals (kinds, methods), tables of its models, anything."""
    if info is None:  # a key the model does not have
        return VALUES
    choices = [VALUES]
    literals = _literals(info.annotation)
    if literals:
        choices.insert(0, st.sampled_from(literals))
    nested, is_list = _models(info.annotation)
    if nested and depth < 3:
        inner = st.one_of([_table(m, depth + 1) for m in nested])
        choices.insert(0, st.lists(inner, max_size=3) if is_list else inner)
    return st.one_of(choices)


def _table(model: type[BaseModel], depth: int) -> st.SearchStrategy[dict]:
    """Tables with keys of ``model`` (and an occasional unknown key), random values."""
    names = [*model.model_fields, "zzz", "kindd"]
    return st.sets(st.sampled_from(names), max_size=6).flatmap(
        lambda chosen: st.fixed_dictionaries(
            {k: _value(model.model_fields.get(k), depth) for k in sorted(chosen)}
        )
    )


def _kinds(model: type[BaseModel]) -> list[Any]:
    info = model.model_fields.get("kind")
    return _literals(info.annotation) if info is not None else []


@st.composite
def scenarios(draw) -> dict:
    """Whole scenarios: mostly a built-in with one to three keys (anywhere) set to random
    values, random tables or removed; sometimes a table built from the models' keys alone."""
    if draw(st.integers(0, 4)) == 0:
        return draw(_table(Scenario, 0))
    data = tomllib.loads(builtin_text(draw(st.sampled_from(["paper-2d", "paper-3d", "ring-2d"]))))
    sections = [k for k, v in Scenario.model_fields.items() if _models(v.annotation)[0]]
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(sections) | st.sampled_from(list(Scenario.model_fields)))
        info = Scenario.model_fields[key]
        models, is_list = _models(info.annotation)
        action = draw(st.sampled_from(["set", "delete", "edit", "edit"] if models else
                                      ["set", "delete"]))
        if action == "delete":
            data.pop(key, None)
            continue
        if action == "set":
            data[key] = draw(_value(info, 0))
            continue
        node = data.get(key)  # edit one key of the section (or of one of its tables)
        if is_list:
            if not isinstance(node, list) or not node:
                node = data[key] = [{}]
            node = node[draw(st.integers(0, len(node) - 1))]
        elif not isinstance(node, dict):
            node = data[key] = {}
        if not isinstance(node, dict):
            continue
        matching = [m for m in models if not _kinds(m) or node.get("kind") in _kinds(m)]
        model = matching[0] if matching else draw(st.sampled_from(models))
        sub = draw(st.sampled_from([*model.model_fields, "zzz"]))
        if sub in node and draw(st.booleans()):
            del node[sub]
        else:
            node[sub] = draw(_value(model.model_fields.get(sub), 1))
    return data


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_fuzz_structured_toml_loads_or_raises_coopgvf_error(data):
    text = tomli_w.dumps(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # field.g > 1 warns, on purpose
        try:
            scenario = load_text(text)
        except CoopGVFError as err:
            message = str(err)
            assert message.startswith("<text>: ") and "\n" not in message, message
            return
        assert isinstance(scenario, Scenario)
        assert math.isfinite(scenario.t_end) and scenario.t_end > 0
        assert load_text(scenario.source_text) == scenario  # the text stored with results


def test_fuzz_strategy_reaches_every_section():
    """The strategy draws every top-level key of the real model (so a new section is fuzzed
    without editing this file)."""
    seen: set[str] = set()

    @settings(max_examples=200, deadline=None, database=None)
    @given(_table(Scenario, 0))
    def collect(table):
        seen.update(table)

    collect()
    assert set(Scenario.model_fields) <= seen


# ----------------------------------------------------------------------------- input classes


def _float_leaves(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Key paths of every float in a parsed scenario (lists included, by index)."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _float_leaves(v, (*prefix, k))]
    if isinstance(node, list):
        return [p for k, v in enumerate(node) for p in _float_leaves(v, (*prefix, k))]
    return [prefix] if isinstance(node, float) else []


def _set_at(data: Any, path: tuple, value: Any) -> None:
    for part in path[:-1]:
        data = data[part]
    data[path[-1]] = value


BUILTINS = {name: tomllib.loads(builtin_text(name)) for name in ("paper-2d", "paper-3d",
                                                                  "ring-2d")}
FLOAT_LEAVES = [(name, path) for name, data in BUILTINS.items() for path in _float_leaves(data)]


@settings(max_examples=150, deadline=None)
@given(
    leaf=st.sampled_from(FLOAT_LEAVES),
    magnitude=st.integers(min_value=2**1024, max_value=10**4000),
    negative=st.booleans(),
)
def test_every_number_refuses_integers_beyond_the_float_range(leaf, magnitude, negative):
    """Any float of a built-in scenario (a gain, a time, a position entry, a tolerance...)
    replaced by an integer beyond the float range is refused in one line naming its key."""
    import copy

    name, path = leaf
    data = copy.deepcopy(BUILTINS[name])
    _set_at(data, path, -magnitude if negative else magnitude)
    with pytest.raises(CoopGVFError) as info:
        load_text(tomli_w.dumps(data), source=name)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    assert "within the float range" in message, message
    key = next(p for p in reversed(path) if isinstance(p, str))  # e.g. 'position' of agents.1
    assert f"{key}" in message, (path, message)


#: Characters ``str.isdigit`` accepts that are not ASCII (superscripts, other scripts' digits).
NON_ASCII_DIGITS = [chr(c) for c in range(0x80, 0x110000) if chr(c).isdigit()]


@settings(max_examples=100, deadline=None)
@given(before=st.text("01", max_size=2), digit=st.sampled_from(NON_ASCII_DIGITS),
       after=st.text("01", max_size=2))
def test_only_ascii_digits_index_lists(before, digit, after):
    """An index with any non-ASCII digit (``²``, ``١``, ``０``) is refused, never read as a
    number; the message is one line."""
    index = before + digit + after
    with pytest.raises(CoopGVFError) as info:
        load_text(builtin_text("paper-2d"), [f"agents.{index}.theta=1"], source="paper-2d")
    message = str(info.value)
    assert "agents is a list; index it from 0" in message and "\n" not in message


@settings(max_examples=100, deadline=None)
@given(st.text(alphabet=st.sampled_from(list("t+*()1sin \n\r\t\x0b\x0c\x1c\x85\u2028")),
               min_size=1, max_size=20).filter(lambda s: any(not c.isprintable() for c in s)))
def test_formula_messages_stay_one_line(text):
    """Whatever line-breaking characters a formula holds, a refusal is one line."""
    try:
        load_text(builtin_text("paper-2d"), [f"target.turn_rate={text}"], source="paper-2d")
    except CoopGVFError as err:
        assert len(str(err).splitlines()) == 1, str(err)
