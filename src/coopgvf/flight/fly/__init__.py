"""``coopgvf fly``: the cooperative guidance of a scenario sent to vehicles over MAVLink 2.

Agent ``i`` of the scenario is the vehicle whose MAVLink system id is ``i`` (component 1;
``[[agents]] system_id`` overrides it), heard on any of the links (each vehicle is commanded
on the link it was last heard on; ``--agent`` guides only some agents, one ``fly`` per vehicle
on board). For
each vehicle ``fly`` reads ``HEARTBEAT`` (mode, armed), ``GLOBAL_POSITION_INT`` (position,
ground velocity, ``time_boot_ms``), ``ATTITUDE`` (roll, pitch, yaw) and ``VFR_HUD``
(airspeed); converts the position to ``{I}`` through ``[origin]``
(:class:`~coopgvf.model.geodesy.LocalFrame`, pymap3d); and runs the agent's
:class:`~coopgvf.model.controller.Controller` at ``[control] rate`` on the vehicle's own clock: tick
``n`` runs when a position stamped ``n / rate`` or later has arrived, so a simulator running
faster than real time is flown the same way. The guidance's ground-velocity command goes
through the wind triangle of the JSBSim loop (:mod:`coopgvf.model.flight_dynamics.air_data`, the
aircraft's
own wind estimate) and becomes, in the vehicle's guided mode:

- ``SET_ATTITUDE_TARGET`` at every tick: the roll (clamped to ``bank_max``) and, as the
  pitch, the flight-path angle ``asin(hdot_c / V_c)`` (clamped to ``climb_rate_max``); yaw
  the current one; body rates and thrust ignored (``type_mask`` 71);
- ``COMMAND_LONG MAV_CMD_DO_CHANGE_SPEED`` (airspeed, clamped to ``[v_min, v_max]``) every
  0.2 s of vehicle time.

Why these: the guidance commands a course *rate* (a roll, in a coordinated turn), which the
heading command of ArduPlane's guided mode (a course to reach, through its own lateral loop)
cannot carry without an extra lag; the roll attitude target is what ArduPlane GUIDED accepts
directly (for ``GUIDED_TIMEOUT`` seconds, so it is streamed), and the airspeed stays with the
autopilot's own speed loop through the standard change-speed command instead of a raw thrust.

Multirotors (``integrator`` agents) and rovers (``unicycle`` agents), in ArduPilot's GUIDED or
PX4's OFFBOARD (the firmware from the ``HEARTBEAT``: :func:`~coopgvf.flight.link.modes_of`),
get one ``SET_POSITION_TARGET_LOCAL_NED`` velocity setpoint per command
(``MAV_FRAME_LOCAL_NED``): the integrator's velocity (clamped to ``v_max``), or the unicycle's
speed along its heading with the yaw rate ``-omega`` (the turn rate, counter-clockwise about
up, is a clockwise yaw rate about down), turned from ``{I}`` (east-north-up) into the NED axes
at the vehicle. PX4 takes OFFBOARD only while setpoints stream: with ``--engage``,
zero-velocity setpoints are streamed before the request. A 2-D scenario flies in the
horizontal plane (the altitude is not guided; the vertical setpoint is 0).

Each agent's ``theta`` is broadcast as a ``CGVF_THETA`` message (:mod:`coopgvf.flight.
theta`) at the ``[communication] rate`` (the control rate without the section); what arrives,
from this process's other agents or from the link, is kept per neighbour and estimated by the
communication model's settings (:class:`~coopgvf.engine.communication.Communication`: extrapolate or
hold, the rate sent ``"guidance"`` or ``"total"``, the timeout).

Safety: nothing is commanded to a vehicle that is not armed and in its guided mode
(``GUIDED``, PX4 ``OFFBOARD``); ``--engage`` requests it (once a second until the vehicle
reports it, and never again after it has left it); without it ``fly`` waits and says for
what. A vehicle whose position is older than
``--telemetry-timeout`` (1 s, wall clock) is not commanded until fresh telemetry arrives again,
and that is logged. With ``[safety]`` a vehicle leaving the radius around the origin or the
altitude band is sent a ``RTL`` (or ``LOITER``) mode request and no more guidance. SIGINT and
SIGTERM stop commanding and close the logs. Everything received passes the gate first
(ranges, clocks, the peers' bounds), and a flight with refused messages or withheld
commands ends ``degraded``. The logs: DIR/results.nc, DIR/summary.json and
DIR/flight.mcap (:func:`coopgvf.outputs.export.mcap.write_mcap`), of this process's agents.

The package's modules (``coopgvf.flight.fly.*``), from the link to the records:

- ``options``: :class:`FlyOptions`, what ``fly`` is asked to do;
- ``vehicle``: :class:`~coopgvf.flight.fly.vehicle.Vehicle`, the state kept of each vehicle;
- ``telemetry``: every received message, through the gate (:mod:`coopgvf.flight.gate`),
  taken into that state (a theta message into ``peers``), the firmware check, waiting to
  hear the vehicles, the freshness of positions;
- ``peers``: the newest theta of every agent, the communication model's estimate of it, and
  the bounds a peer's message must keep;
- ``ticks``: the vehicle clock and the ticks run on it (the guidance, the theta sent);
- ``commands``: the commands of a tick (attitude targets, speed commands, velocity
  setpoints), clamped; the last barrier before one is sent; the safety fence; the requests
  of the guided mode;
- ``records``: DIR/results.nc, DIR/summary.json and DIR/flight.mcap of the flight;
- ``events``: what ``fly`` tells (on stderr and in summary.json's ``events``, bounded);
- ``flight``: :func:`fly` itself, the links and the loop that joins the others.
"""

from coopgvf.flight.fly.flight import fly
from coopgvf.flight.fly.options import FlyOptions

__all__ = ["FlyOptions", "fly"]
