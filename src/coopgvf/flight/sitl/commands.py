"""What ``coopgvf sitl`` does with a received message: attitude targets and velocity
setpoints to their vehicle, ``COMMAND_LONG`` (mode, arming, speed) applied or refused, and
acknowledged.

Every command passes the gate first (:func:`coopgvf.flight.gate.command_fault`): a
``COMMAND_LONG`` with a parameter that is NaN, infinite or out of range is answered
``MAV_RESULT_DENIED`` and changes nothing (so does a ``COMMAND_INT`` guided slew command); an
attitude target or a setpoint that is not finite is dropped. Both are counted in the link's
:class:`~coopgvf.flight.gate.Tally`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from coopgvf.flight.gate import MAX_SPEED, command_fault
from coopgvf.flight.sitl.aircraft import TestVehicle
from coopgvf.flight.sitl.kinematic import KinematicVehicle
from coopgvf.flight.sitl.param_protocol import PARAM_MESSAGES, answer_params

if TYPE_CHECKING:
    from coopgvf.flight.sitl.transport import Link


def handle(mu, link: Link, by_id: dict, msg) -> None:
    """Apply one received message to the test vehicle it targets (``by_id``: by system id);
    a ``COMMAND_LONG`` is acknowledged on ``link``, a parameter message answered with
    ``PARAM_VALUE``; a ``HEARTBEAT`` (no target) reaches every vehicle (the GCS failsafe)."""
    ml = mu.mavlink
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        for tv in by_id.values():
            if isinstance(tv, TestVehicle):
                tv.on_heartbeat(msg.get_srcSystem())
        return
    tv = by_id.get(getattr(msg, "target_system", -1))
    if tv is None:
        return
    if kind in PARAM_MESSAGES:
        answer_params(link, tv, msg)
        return
    if kind not in ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG",
                    "COMMAND_INT"):
        return
    changes_speed = kind == "COMMAND_LONG" and msg.command == ml.MAV_CMD_DO_CHANGE_SPEED
    if changes_speed and not isinstance(tv, TestVehicle):
        link.send(tv, link.conn.mav.command_ack_encode(msg.command,
                                                       ml.MAV_RESULT_UNSUPPORTED))
        link.flush()
        return
    why = command_fault(msg, ml, (0.0, MAX_SPEED) if isinstance(tv, TestVehicle) else None)
    if why:
        link.tally.refuse(f"vehicle {tv.sysid}", kind, why)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            link.send(tv, link.conn.mav.command_ack_encode(msg.command, ml.MAV_RESULT_DENIED))
            link.flush()
        return
    if kind == "SET_ATTITUDE_TARGET":
        if isinstance(tv, TestVehicle):
            tv.on_attitude_target(msg.q, int(msg.type_mask), float(msg.thrust))
        return
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        if isinstance(tv, KinematicVehicle):
            tv.on_position_target(msg)
        return
    if kind == "COMMAND_INT":  # ArduPlane's guided slew commands; nothing else modelled
        result = ml.MAV_RESULT_UNSUPPORTED
        if msg.command in (43000, 43001) and isinstance(tv, TestVehicle) and not tv.ideal:
            result = getattr(ml, "MAV_RESULT_" + tv.guided_slew(
                msg.command, msg.frame, msg.z, msg.param1, msg.param2, msg.param3))
        link.send(tv, link.conn.mav.command_ack_encode(msg.command, result))
        link.flush()
        return
    if kind != "COMMAND_LONG":
        return
    result = ml.MAV_RESULT_ACCEPTED
    if msg.command == ml.MAV_CMD_DO_SET_MODE:
        mode = tv.modes.from_request(msg.param2, msg.param3)
        if mode is None or not int(msg.param1) & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = ml.MAV_RESULT_UNSUPPORTED
        elif mode == tv.modes.guided and not tv.armed:
            result = ml.MAV_RESULT_DENIED
        elif mode == tv.modes.guided and isinstance(tv, KinematicVehicle) and not tv.may_guide():
            result = ml.MAV_RESULT_TEMPORARILY_REJECTED
            tv.events.append(f"t = {tv.t:.2f} s: vehicle {tv.sysid} refused {mode} (no "
                             "setpoints streaming)")
        else:
            tv.set_mode(mode, "requested")
    elif msg.command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
        tv.armed = msg.param1 == 1.0
        tv.events.append(f"t = {tv.t:.2f} s: vehicle {tv.sysid} "
                         f"{'armed' if tv.armed else 'disarmed'}")
    elif msg.command == ml.MAV_CMD_DO_CHANGE_SPEED and isinstance(tv, TestVehicle):
        if tv.ideal and not (msg.param2 > 0 and tv.mode == "GUIDED"):
            result = ml.MAV_RESULT_DENIED
        else:  # ArduPlane: accepted, applied only within the airspeed limits
            tv.change_speed(int(msg.param1), float(msg.param2))
    elif msg.command == ml.MAV_CMD_SET_MESSAGE_INTERVAL and hasattr(tv, "streams"):
        if not tv.streams.set_interval(msg.param1, msg.param2):
            result = ml.MAV_RESULT_DENIED
    else:
        result = ml.MAV_RESULT_UNSUPPORTED
    link.send(tv, link.conn.mav.command_ack_encode(msg.command, result))
    link.flush()
