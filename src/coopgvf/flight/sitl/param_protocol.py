"""The parameter protocol of a ``coopgvf sitl`` vehicle (MAVLink's parameter microservice, as
ArduPilot's ``GCS_MAVLINK::handle_param_request_list``, ``handle_param_request_read`` and
``handle_param_set`` answer it): ``PARAM_REQUEST_LIST`` is answered with every parameter,
``PARAM_REQUEST_READ`` with one (by name, or by index when ``param_index`` >= 0), ``PARAM_SET``
with the value now held: the new one, or the old one when the value is refused (not finite,
out of the parameter's range, an unknown name). Every value is sent as
``MAV_PARAM_TYPE_REAL32``."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from coopgvf.flight.sitl.transport import Link

#: The messages of the protocol that :func:`answer_params` takes.
PARAM_MESSAGES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")
_REAL32 = 9  # MAV_PARAM_TYPE_REAL32


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0].strip()


def answer_params(link: Link, tv, msg) -> None:
    """Answer one parameter message to vehicle ``tv`` on ``link`` (nothing for a vehicle
    without parameters)."""
    store = getattr(tv, "params", None)
    if store is None:
        return
    names = store.names()
    kind = msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        chosen = list(range(len(names)))
    elif kind == "PARAM_REQUEST_READ":
        index = int(msg.param_index)
        if index >= 0:
            chosen = [index] if index < len(names) else []
        else:
            name = _name(msg.param_id)
            chosen = [names.index(name)] if name in names else []
    else:
        name = _name(msg.param_id)
        value = float(msg.param_value)
        why = store.fault(name, value)
        if why:
            link.tally.refuse(f"vehicle {tv.sysid}", "PARAM_SET", why)
        else:
            store.set(name, value)
            if name in ("GUID_TIMEOUT", "COM_OF_LOSS_T"):
                tv.guided_timeout = store[name]
        chosen = [names.index(name)] if name in names else []
    mav = link.conn.mav
    for k in chosen:
        link.send(tv, mav.param_value_encode(names[k].encode(), store[names[k]], _REAL32,
                                             len(names), k))
    link.flush()
