"""What ``coopgvf sitl`` does with a received message: attitude targets and velocity
setpoints to their vehicle, ``COMMAND_LONG`` (mode, arming, speed) applied or refused, and
acknowledged.

Every command passes the gate first (:func:`coopgvf.flight.gate.command_fault`): a
``COMMAND_LONG`` with a parameter that is NaN, infinite or out of range is answered
``MAV_RESULT_DENIED`` and changes nothing; an attitude target or a setpoint that is not finite
is dropped. Both are counted in the link's :class:`~coopgvf.flight.gate.Tally`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from coopgvf.flight.gate import command_fault
from coopgvf.flight.sitl.aircraft import TestVehicle
from coopgvf.flight.sitl.kinematic import KinematicVehicle

if TYPE_CHECKING:
    from coopgvf.flight.sitl.transport import Link


def handle(mu, link: Link, by_id: dict, msg) -> None:
    """Apply one received message to the test vehicle it targets (``by_id``: by system id);
    a ``COMMAND_LONG`` is acknowledged on ``link``."""
    ml = mu.mavlink
    kind = msg.get_type()
    tv = by_id.get(getattr(msg, "target_system", -1))
    if tv is None:
        return
    if kind not in ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG"):
        return
    changes_speed = kind == "COMMAND_LONG" and msg.command == ml.MAV_CMD_DO_CHANGE_SPEED
    if changes_speed and not isinstance(tv, TestVehicle):
        link.send(tv, link.conn.mav.command_ack_encode(msg.command,
                                                       ml.MAV_RESULT_UNSUPPORTED))
        link.flush()
        return
    why = command_fault(msg, ml, getattr(tv, "speed_limits", None))
    if why:
        link.tally.refuse(f"vehicle {tv.sysid}", kind, why)
        if kind == "COMMAND_LONG":
            link.send(tv, link.conn.mav.command_ack_encode(msg.command, ml.MAV_RESULT_DENIED))
            link.flush()
        return
    if kind == "SET_ATTITUDE_TARGET":
        if isinstance(tv, TestVehicle):
            tv.on_attitude_target(msg.q)
        return
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        if isinstance(tv, KinematicVehicle):
            tv.on_position_target(msg)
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
        if int(msg.param1) in (0, 1) and msg.param2 > 0 and tv.mode == "GUIDED":
            tv.airspeed_cmd = float(msg.param2)
        else:
            result = ml.MAV_RESULT_DENIED
    else:
        result = ml.MAV_RESULT_UNSUPPORTED
    link.send(tv, link.conn.mav.command_ack_encode(msg.command, result))
    link.flush()
