"""The view's agents: attitude read from the run's series by name and attributes, the wing."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.engine.result import SimulationResult
from coopgvf.outputs.view_glyphs import OUTLINE, agent_attitude, wing_outline

angles = st.floats(-3.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(psi=angles, pitch=st.floats(-1.2, 1.2), roll=st.floats(-1.2, 1.2),
       size=st.floats(0.01, 100.0), centre=st.lists(st.floats(-1e3, 1e3), min_size=3,
                                                    max_size=3))
def test_the_wing_is_a_rigid_body_oriented_by_the_angles(psi, pitch, roll, size, centre):
    pts = wing_outline(np.array(centre), np.array(psi), np.array(pitch), np.array(roll), size)
    assert pts.shape == (5, 3)
    rel = pts - np.array(centre)
    forward = np.array([np.cos(psi) * np.cos(pitch), np.sin(psi) * np.cos(pitch),
                        np.sin(pitch)])
    np.testing.assert_allclose(rel[0], size * forward, atol=1e-9 * size)  # the nose
    span = rel[1] - rel[3]  # left tip minus right tip
    np.testing.assert_allclose(np.linalg.norm(span), 1.5 * size, rtol=1e-9)
    assert abs(span @ forward) < 1e-9 * size  # the wing across the nose's direction
    # the distances between the outline's points are those of the body: a rigid shape
    body = np.c_[OUTLINE * size, np.zeros(5)]
    for a in range(5):
        for b in range(a):
            np.testing.assert_allclose(np.linalg.norm(rel[a] - rel[b]),
                                       np.linalg.norm(body[a] - body[b]), rtol=1e-9, atol=1e-12)
    # roll positive right wing down: the left tip rises by 0.75 size sin(roll) cos(pitch)
    up_left = rel[1, 2] - (-0.7 * size * np.sin(pitch))
    np.testing.assert_allclose(up_left, 0.75 * size * np.sin(roll) * np.cos(pitch),
                               atol=1e-9 * size)


def _circle_run(extra: dict) -> SimulationResult:
    """One agent on the unit circle, counter-clockwise, 3-D, with the series ``extra``."""
    t = np.linspace(0, 2 * np.pi, 201)
    x = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=-1)[:, None, :]
    zeros = np.zeros((len(t), 1))
    return SimulationResult(t=t, position=x, position_moving=x, theta=zeros,
                            target_state=np.zeros((len(t), 6)), path_error=zeros,
                            coordination_error=np.zeros((len(t), 0)), field_norm=zeros,
                            edges=(), offsets=np.zeros(0), status="success", message="",
                            extra=extra)


def test_without_series_the_heading_is_the_motion():
    result = _circle_run({})
    heading, pitch, roll = agent_attitude(result)
    expected = np.angle(np.exp(1j * (result.t + np.pi / 2)))  # tangent, counter-clockwise
    off = np.angle(np.exp(1j * (heading[:, 0] - expected)))
    np.testing.assert_allclose(off[1:-1], 0, atol=1e-3)  # central differences inside
    np.testing.assert_allclose(off[[0, -1]], 0, atol=0.02)  # one-sided at the ends
    assert np.all(pitch == 0) and np.all(roll == 0)


@given(value=st.floats(-3, 3), bank=st.floats(-1, 1))
def test_series_are_read_by_their_names_and_conventions(value, bank):
    n_t = 201
    const = np.full((n_t, 1), value)
    banked = np.full((n_t, 1), bank)
    dims = ("time", "agent")
    math_convention = _circle_run({
        "yaw": (dims, const, {"long_name": "heading of the nose, from x (east), "
                                            "counter-clockwise"}),
        "roll": (dims, banked, {"long_name": "roll angle, positive into a counter-clockwise "
                                             "turn (left wing down)"}),
        "pitch": (dims, banked / 2, {"long_name": "pitch angle, positive nose up"})})
    heading, pitch, roll = agent_attitude(math_convention, [0, 100], [0])
    np.testing.assert_allclose(heading, value)
    np.testing.assert_allclose(roll, -bank)  # the view's roll is positive right wing down
    np.testing.assert_allclose(pitch, bank / 2)
    aviation = dataclasses.replace(math_convention, extra={
        "heading": (dims, const, {"long_name": "heading, from north, clockwise"}),
        "roll": (dims, banked, {"long_name": "roll angle, positive right wing down"})})
    heading, pitch, roll = agent_attitude(aviation, [0, 100], [0])
    np.testing.assert_allclose(heading, np.pi / 2 - value)
    np.testing.assert_allclose(roll, bank)
    assert np.all(pitch == 0)  # the motion's: the circle is level
    # a roll command without a long name has the guidance's sign; degrees become radians
    plain = dataclasses.replace(math_convention, extra={
        "roll_command": (dims, banked, {"units": "rad"}),
        "heading": (dims, np.degrees(const), {"units": "degree",
                                              "long_name": "heading, from north, clockwise "
                                                           "(not from x counter-clockwise)"}),
        "roll": (dims, banked, {"long_name": "positive right wing down (left wing down is "
                                             "negative)"})})
    heading, _, roll = agent_attitude(plain, [0, 100], [0])
    np.testing.assert_allclose(heading, np.pi / 2 - value)
    np.testing.assert_allclose(roll, bank)  # "roll" before "roll_command"
    del plain.extra["roll"]
    np.testing.assert_allclose(agent_attitude(plain, [0], [0])[2], -bank)
