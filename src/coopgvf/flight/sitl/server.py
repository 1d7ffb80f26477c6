"""``coopgvf sitl`` itself: the scenario's test vehicles served on the links, stepped in their
simulated time (as fast as the wall clock allows, or ``speedup`` times faster than it)."""

from __future__ import annotations

import math
import time
from typing import Any

from coopgvf.errors import CoopGVFError
from coopgvf.flight.link import open_link
from coopgvf.flight.sitl.commands import handle
from coopgvf.flight.sitl.streams import DEFAULT_RATE, Streams
from coopgvf.flight.sitl.transport import Link
from coopgvf.flight.sitl.vehicles import ARDUPILOT_TIMEOUT, AUTOPILOTS, vehicles_of
from coopgvf.model.geodesy import LocalFrame

#: Rate of the outer loops outside the guided mode (in it they run at every step), Hz.
OUTER_RATE = 50.0


def serve(scenario, url: str | list[str], *, speedup: float = 1.0, duration: float | None = None,
          rate: float = DEFAULT_RATE, guided_timeout: float | None = None, loss: float = 0.0,
          seed: int = 0, mute: dict[int, float] | None = None, armed: bool = True,
          agents=None, autopilot: str = "ardupilot",
          signing_key=None, params=None, ideal: bool = False,
          foxglove: str | None = None) -> dict[str, Any]:
    """Serve the scenario's JSBSim and kinematic agents on ``url`` (one or several links) for
    ``duration`` s of vehicle time.

    ``guided_timeout`` None is each firmware's default
    (:data:`~coopgvf.flight.sitl.vehicles.ARDUPILOT_TIMEOUT`, or
    :data:`~coopgvf.flight.sitl.vehicles.PX4_TIMEOUT` for PX4's); ``autopilot``
    (``"ardupilot"`` or ``"px4"``) is the firmware the kinematic vehicles report (the JSBSim
    aircraft use ArduPlane's numbers). With ``signing_key`` (a key file,
    :func:`~coopgvf.flight.signing.read_key`) every packet sent is signed and every packet
    received unsigned or wrongly signed is refused. ``rate`` is the default rate of the
    streamed telemetry (``MAV_CMD_SET_MESSAGE_INTERVAL`` changes it per vehicle and message);
    ``params`` the ``(agent, NAME, value)`` set before the start (``--param``); ``ideal`` the
    idealised aircraft (see :class:`~coopgvf.flight.sitl.TestVehicle`). With ``foxglove``
    (``[HOST:]PORT``) the vehicles' poses are streamed live at the default telemetry rate
    (:mod:`coopgvf.flight.live`).
    Returns a summary: vehicles, flown time, wall time, packets sent and dropped, events.
    """
    if autopilot not in AUTOPILOTS:
        raise CoopGVFError(f"--autopilot must be one of {', '.join(AUTOPILOTS)}, got "
                           f"{autopilot!r}")
    timeout = ARDUPILOT_TIMEOUT if guided_timeout is None else guided_timeout
    for name, value, ok in (("speedup", speedup, speedup >= 0),
                            ("rate", rate, 1 <= rate <= 200),
                            ("guided-timeout", timeout, timeout > 0),
                            ("loss", loss, 0 <= loss < 1)):
        if not (math.isfinite(value) and ok):
            raise CoopGVFError(f"--{name}: {value!r} is out of range (speedup >= 0, rate 1-200 "
                               "Hz, guided-timeout > 0 s, loss in [0, 1))")
    t_end = float(scenario.t_end if duration is None else duration)
    if not (math.isfinite(t_end) and t_end > 0):
        raise CoopGVFError(f"--duration must be > 0 s, got {duration!r}")
    from coopgvf.scenario.environment import OriginSpec

    o = scenario.origin or OriginSpec()
    frame = LocalFrame(o.latitude, o.longitude, o.altitude)
    if agents is not None:
        n = len(scenario.agents)
        wrong = [a for a in agents if not 1 <= a <= n]
        if wrong:
            raise CoopGVFError(f"--agent must be 1..{n} (the scenario's agents), got {wrong[0]}")
    key = None
    if signing_key is not None:
        from coopgvf.flight.signing import read_key

        key = read_key(signing_key)
    vehicles = vehicles_of(scenario, guided_timeout, armed, agents, autopilot, params=params,
                           ideal=ideal)
    conns = []
    live = None
    try:
        if foxglove is not None:
            from coopgvf.flight.live import LiveStream

            live = LiveStream(foxglove, scenario.build_system(), scenario.name,
                              [tv.sysid for tv in vehicles], target=False)
        for u in [url] if isinstance(url, str) else url:
            conns.append(open_link(u, source_system=vehicles[0].sysid, source_component=1))
        from coopgvf.flight.link import mavutil

        mu = mavutil()
        ml = mu.mavlink
        link = Link(conns, loss, seed, mute or {})
        if key is not None:
            from coopgvf.flight.signing import sign

            for k, c in enumerate(conns):
                sign(c, key, lambda why, *_: link.tally.refuse("link", why, "a packet"),
                     link_id=k)
        by_id = {tv.sysid: tv for tv in vehicles}
        dt = vehicles[0].dt
        n_steps = round(t_end / dt)
        every_outer = max(1, round(1.0 / OUTER_RATE / dt))
        every_hb = max(1, round(1.0 / dt))
        every_live = max(1, round(1.0 / rate / dt))
        for tv in vehicles:
            tv.streams = Streams(rate, dt)
        wall0 = time.monotonic()
        mav = link.conn.mav
        for tv in vehicles:
            tv.outer()
        k = 0
        for k in range(n_steps + 1):
            t = k * dt
            for msg in link.receive():
                handle(mu, link, by_id, msg)
            if k % every_hb == 0:
                for tv in vehicles:
                    link.send(tv, tv.heartbeat(ml, mav))
            for tv in vehicles:
                wanted = tv.streams.wanted(t)
                if wanted:
                    for msg in tv.telemetry(mav, frame, wanted):
                        link.send(tv, msg)
                for text in getattr(tv, "texts", ()):
                    link.send(tv, mav.statustext_encode(ml.MAV_SEVERITY_INFO,
                                                        text.encode()[:50]))
                    link.texts += 1
                if getattr(tv, "texts", None):
                    tv.texts.clear()
                if k % every_outer == 0 or tv.mode == tv.modes.guided:
                    tv.outer()  # at every step in the guided mode
            if live is not None and k % every_live == 0:  # at the default telemetry rate
                live.sitl_vehicles(vehicles)
            link.flush()
            for tv in vehicles:
                tv.advance()
            if speedup > 0:
                ahead = wall0 + (t + dt) / speedup - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
        wall = time.monotonic() - wall0
        events = [e for tv in vehicles for e in tv.events] + link.events
        return {"vehicles": [tv.sysid for tv in vehicles], "flown_s": k * dt, "wall_s": wall,
                "packets_sent": link.sent, "packets_dropped": link.dropped, "events": events,
                "received": link.received, "statustexts": link.texts,
                "refused": link.tally.as_dict()["refused"]}
    finally:
        for c in conns:
            c.close()
        for tv in vehicles:
            tv.close()
        if live is not None:
            live.close()
