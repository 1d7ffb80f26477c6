"""``coopgvf sitl``: the aircraft and kinematic agents of a scenario as MAVLink 2 *test
vehicles*.

This is a test vehicle for ``coopgvf fly``, not an autopilot: every ``model = "jsbsim"``
agent of a scenario is one JSBSim aircraft (:class:`~coopgvf.model.flight_dynamics.airframe.
JSBSimAircraft`) flown by the PID inner loops of :mod:`coopgvf.model.flight_dynamics.autopilot`,
and is
seen on the link as system id = its agent number, component 1, ``MAV_TYPE_FIXED_WING``,
``MAV_AUTOPILOT_ARDUPILOTMEGA`` (as ArduPlane: other clients, MAVSDK and MAVProxy, read
ArduPlane's modes only then), with ArduPlane's mode numbers (:data:`~.link.ARDUPLANE`), each
vehicle numbering its own packets (``transport``). Every
``integrator`` and ``unicycle`` agent is a :class:`KinematicVehicle` (a multirotor, a rover)
that takes velocity setpoints, with ArduCopter's or ArduRover's modes, or PX4's
(``--autopilot px4``); see that class.

Sent, in the vehicles' simulated time (``time_boot_ms`` = JSBSim's time since the trim):
``HEARTBEAT`` at 1 Hz (mode, armed), ``GLOBAL_POSITION_INT`` and ``ATTITUDE`` at ``--rate``
(50 Hz by default), ``VFR_HUD`` at 10 Hz (altitudes are heights above the WGS84 ellipsoid,
JSBSim's sea level), ``COMMAND_ACK`` for every command.

Modes of the aircraft (``custom_mode``):

- ``CRUISE`` (7), the mode at start: hold the course and the altitude of the moment the mode
  is entered, at the trim airspeed.
- ``GUIDED`` (15), on ``MAV_CMD_DO_SET_MODE`` while armed: roll from ``SET_ATTITUDE_TARGET``
  (its quaternion; the pitch is taken as the flight-path angle, ``hdot = V sin(pitch)``:
  this vehicle's autopilot holds a climb rate), airspeed from ``MAV_CMD_DO_CHANGE_SPEED``
  (speed type 0 or 1). No attitude target for ``--guided-timeout`` seconds (3, vehicle time)
  falls back to ``CRUISE``.
- ``LOITER`` (12): a left circle at 0.35 rad of bank at the altitude of entry.
- ``RTL`` (11): cruise toward the origin of ``{I}`` at the altitude of entry.

``MAV_CMD_COMPONENT_ARM_DISARM`` sets the armed flag (the aircraft is trimmed in the air and
armed at start; ``--disarmed`` starts it disarmed); guided is refused while disarmed.

Several links: every packet goes to each, and a ``DEBUG_FLOAT_ARRAY`` (the theta message)
arriving on one is forwarded to the others, as an autopilot routes it; ``--agent N`` serves
only some agents. Test features: ``--loss P --seed S`` drops each packet, both ways, with
probability ``P`` (seeded); ``--mute AGENT:T`` stops that vehicle's messages at vehicle time
``T``.
Time runs ``--speedup`` times faster than the wall clock (as fast as it can if 0).

The package's modules (``coopgvf.flight.sitl.*``):

- ``aircraft``: :class:`TestVehicle`, a JSBSim aircraft with ArduPlane's modes;
- ``kinematic``: :class:`KinematicVehicle`, a multirotor or a rover;
- ``vehicles``: the test vehicles of a scenario, with their firmware's defaults;
- ``telemetry``: the messages a test vehicle sends (position, attitude, airspeed, heartbeat);
- ``transport``: the links with the test features (datagrams, sequence numbers, loss, muted
  vehicles, theta messages forwarded);
- ``commands``: what a received command does to its vehicle, and its acknowledgement;
- ``server``: :func:`serve`, the loop that steps the vehicles in time.
"""

from coopgvf.flight.sitl.aircraft import TestVehicle
from coopgvf.flight.sitl.kinematic import KinematicVehicle
from coopgvf.flight.sitl.server import serve

__all__ = ["KinematicVehicle", "TestVehicle", "serve"]
