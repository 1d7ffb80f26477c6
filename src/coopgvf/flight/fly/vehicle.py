"""The state ``coopgvf fly`` keeps of each vehicle: what its telemetry said, its clock and
ticks, what was sent to it and the rows recorded."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from coopgvf.flight.gate import VehicleClock
from coopgvf.model.controller import Controller
from coopgvf.model.flight_dynamics.air_data import WindEstimator

#: The agent models ``fly`` guides, by family.
FIXED_WING_MODELS, KINEMATIC_MODELS = ("jsbsim", "fixed-wing"), ("integrator", "unicycle")


@dataclass
class Vehicle:
    """One vehicle as ``fly`` knows it: agent ``agent`` of the scenario, system id ``sysid``."""

    agent: int
    ctrl: Controller
    wind: WindEstimator
    sysid: int
    kind: str = "fixed-wing"  # or "integrator", "unicycle"
    modes: Any = None  # the link.Modes of its firmware, from its first HEARTBEAT
    refused: str = ""  # why this vehicle is never commanded (its HEARTBEAT's type)
    attitude: bool = False  # an ATTITUDE has arrived
    geo: Any = None  # (latitude, longitude) of the newest position
    stream_since: float | None = None  # PX4: wall time the setpoint stream began
    heartbeat: Any = None
    mode: str = ""
    armed: bool = False
    pos: Any = None  # (t_vehicle, position, velocity, wall) of the newest GLOBAL_POSITION_INT
    raw: list = field(default_factory=list)  # GLOBAL_POSITION_INTs not yet used, as numbers
    wind_t: float | None = None
    roll: float = 0.0
    pitch: float = 0.0
    yaw_ned: float = 0.0
    airspeed: float | None = None
    tick: int = 0
    engaged_once: bool = False
    last_request: float = -math.inf
    fenced: bool = False
    stale: bool = False
    waiting: str = ""
    last_speed_cmd: float = -math.inf
    commands: int = 0
    last_command_wall: float = -math.inf
    last_fresh_wall: float = -math.inf
    rows: dict = field(default_factory=dict)
    conn: Any = None  # the link the vehicle was last heard on
    params: dict = field(default_factory=dict)  # parameters read from the vehicle (fly.gcs)
    interval_acks: int = 0  # SET_MESSAGE_INTERVALs accepted since the last request
    last_setup: float = -math.inf  # wall time of the last request of rates and parameters
    setup_tries: int = 0
    setup_given_up: bool = False
    speed_sent: float | None = None  # the last DO_CHANGE_SPEED's airspeed
    throttle: float | None = None  # VFR_HUD's throttle, 0-1
    thrust_i: float = 0.0  # the airspeed loop's integral (fly.commands)
    alpha: float | None = None  # the angle of attack estimate, rad (fly.commands)
    last_cmd_t: float | None = None  # vehicle time of the last attitude target
    clock: VehicleClock = field(default_factory=VehicleClock)  # its positions' time_boot_ms
