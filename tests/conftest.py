"""Shared fixtures: the paper's two systems built from the Python API."""

from __future__ import annotations

import numpy as np
import pytest

from coopgvf import (
    Aircraft,
    CooperativeSystem,
    Ellipse,
    Formation,
    GuidingField,
    Lissajous,
    Unicycle,
)


def singular_scenario(step: float, output_interval: float) -> str:
    """A scenario whose transformation diag(1 - t, 1) becomes singular at t = 1 s."""
    return f"""
name = "singular"
dimension = 2
t_end = 2.0
[path]
kind = "circle"
radius = 1.0
[target]
kind = "static"
position = [0.0, 0.0]
[transform]
kind = "expression"
components = ["x*(1 - t)", "y"]
[field]
k = 1.0
[[agents]]
position = [2.0, 0.0]
[solver]
method = "rk4"
step = {step}
output_interval = {output_interval}
"""


def rot_zyx(att):
    """``Rz(yaw) Ry(pitch) Rx(roll)`` written out by hand (independent of the library)."""
    roll, pitch, yaw = att
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
    rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def hand_skew(w):
    """``[w]x`` written out by hand."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def paper2d_system(**overrides) -> CooperativeSystem:
    kw = dict(
        field=GuidingField(Ellipse(2.0, 1.0), k=[1.0, 1.0], g=1.0),
        kinematics=Unicycle([0.0, 0.0], np.pi / 4, speed=1.0, turn_rate="0.5*sin(t)"),
        positions=[[2.0, 1.0], [1.0, -2.0]],
        thetas=[0.0, 0.0],
        formation=Formation(2, [(1, 2)], [np.pi / 4]),
        k_c=1.0,
    )
    kw.update(overrides)
    return CooperativeSystem(**kw)


def paper3d_system(**overrides) -> CooperativeSystem:
    rate = "0.01*pi/180*sin(t)"
    kw = dict(
        field=GuidingField(Lissajous.paper_3d(), k=[1.0, 1.0, 1.0]),
        kinematics=Aircraft(
            [0.0, 0.0, 1.0],
            [0.0, 0.0, np.pi / 4],
            ["1 + 0.1*sin(t)", "0.1*cos(t)", "0.1*sin(t)"],
            [rate, rate, rate],
        ),
        positions=[[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 2.0]],
        thetas=[0.0] * 4,
        formation=Formation.chain(4, np.pi / 6),
        k_c=5.0,
    )
    kw.update(overrides)
    return CooperativeSystem(**kw)


@pytest.fixture
def paper2d():
    return paper2d_system()


@pytest.fixture
def paper3d():
    return paper3d_system()


def _saved_run(tmp_path_factory, scenario: str, t_end: float):
    from coopgvf.cli import main

    out = tmp_path_factory.mktemp(scenario) / "run"
    code = main(["run", scenario, "--out", str(out), "--set", f"t_end={t_end}",
                 "--no-figures", "--quiet"])
    assert code == 0
    return out


@pytest.fixture(scope="session")
def dir2d(tmp_path_factory):
    """Output directory of a short saved paper-2d run (3 s)."""
    return _saved_run(tmp_path_factory, "paper-2d", 3.0)


@pytest.fixture(scope="session")
def dir3d(tmp_path_factory):
    """Output directory of a short saved paper-3d run (2 s)."""
    return _saved_run(tmp_path_factory, "paper-3d", 2.0)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
