"""``coopgvf sitl``: the aircraft and kinematic agents of a scenario as MAVLink 2 *test
vehicles* that follow the autopilots' guided rules.

This is a test vehicle for ``coopgvf fly``, not an autopilot: every ``model = "jsbsim"``
agent of a scenario is one JSBSim aircraft (:class:`~coopgvf.model.flight_dynamics.airframe.
JSBSimAircraft`) seen on the link as system id = its agent number, component 1,
``MAV_TYPE_FIXED_WING``, ``MAV_AUTOPILOT_ARDUPILOTMEGA``, with ArduPlane's mode numbers
(:data:`~.link.ARDUPLANE`) and, by default, ArduPlane's GUIDED rules (:class:`TestVehicle`;
``ideal=True``, ``sitl --ideal``, keeps the idealised vehicle). Every ``integrator`` and
``unicycle`` agent is a :class:`KinematicVehicle` (a multirotor, a rover) that takes velocity
setpoints, with ArduCopter's or ArduRover's modes and rules, or PX4's (``--autopilot px4``).
docs/mavlink.md has the table of the rules modelled, each with the firmware's source file and
function.

Sent, in the vehicles' simulated time (``time_boot_ms`` = JSBSim's time since the trim):
``HEARTBEAT`` at 1 Hz (mode, armed), ``GLOBAL_POSITION_INT``, ``ATTITUDE`` and ``VFR_HUD``
at ``--rate`` (4 Hz) or at what ``MAV_CMD_SET_MESSAGE_INTERVAL`` asks (altitudes are heights
above the WGS84 ellipsoid, JSBSim's sea level), ``COMMAND_ACK`` for every command,
``PARAM_VALUE`` for the parameter protocol, ``STATUSTEXT`` (ArduPlane's "Set airspeed"); each
vehicle with its own sequence numbers.

Modes of the aircraft (``custom_mode``):

- ``CRUISE`` (7), the mode at start: hold the course and the altitude of the moment the mode
  is entered, at the trim airspeed.
- ``GUIDED`` (15), on ``MAV_CMD_DO_SET_MODE`` while armed: ``SET_ATTITUDE_TARGET``'s roll and
  pitch held as attitudes, its thrust used when the mask and ``TRIM_THROTTLE`` allow (else a
  TECS-like throttle from the height of the entry and the airspeed demand), airspeed demands
  from ``MAV_CMD_DO_CHANGE_SPEED`` within ``[AIRSPEED_MIN, AIRSPEED_MAX]``; no attitude target
  for ``GUIDED_TIMEOUT`` (``--guided-timeout``, 3 s of vehicle time): loiter around the point
  of entry, still in GUIDED; the GCS failsafe (RTL) when ``FS_GCS_ENABL`` is set.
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

- ``aircraft``: :class:`TestVehicle`, a JSBSim aircraft with ArduPlane's modes and rules;
- ``arduplane``: ArduPlane's inner loops under a forced attitude (pitch hold, TECS-like
  throttle);
- ``kinematic``: :class:`KinematicVehicle`, a multirotor or a rover;
- ``params``: the parameters a vehicle models, with the firmware's names and defaults;
- ``param_protocol``: ``PARAM_REQUEST_LIST``, ``PARAM_REQUEST_READ``, ``PARAM_SET``;
- ``streams``: the telemetry's rates (``MAV_CMD_SET_MESSAGE_INTERVAL``);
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
