"""The vehicle clock of ``coopgvf fly`` and the ticks run on it: the guidance of each tick
(on the position of its time), the theta broadcast, the rows recorded and, after the newest
tick, its command (:mod:`.commands`)."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.flight.fly.commands import air_command, command, setpoint
from coopgvf.flight.fly.peers import Thetas
from coopgvf.flight.fly.vehicle import Vehicle
from coopgvf.flight.theta import ThetaMessage, encode

if TYPE_CHECKING:
    from coopgvf.flight.fly.options import FlyOptions


def _vehicle_time(v: Vehicle) -> float:
    """The vehicle clock: the time of its newest position."""
    if v.pos is None:
        return 0.0
    return v.pos[0]


def ticks(conns, ml, v: Vehicle, vehicle, times, target, thetas: Thetas, theta_every,
          every_out, safety, o: FlyOptions, events, latencies, frame, dim: int,
          track, tally) -> None:
    """Run the ticks of ``v`` that its newest position has reached, each on the first
    position of ``track`` (``(t, position, velocity, wall)``, oldest first) at or after its
    time; command after the last."""
    t_v, pos, vel, _ = v.pos
    heading = math.pi / 2 - v.yaw_ned
    ctrl = v.ctrl
    fixed = v.kind == "fixed-wing"
    w = None
    if fixed:
        # the wind estimate takes each new batch of positions once, at the newest
        w = v.wind.update(vel, v.airspeed, heading, max(t_v - v.wind_t, 0.0)
                          if v.wind_t is not None else 1.0 / ctrl.rate)
        v.wind_t = t_v
    ran = None
    tick_wall = time.monotonic()
    last = len(times) - 1
    j = 0
    while v.tick <= last and times[v.tick] <= t_v + 1e-6:
        tick_wall = time.monotonic()
        n = v.tick
        t = float(times[n])
        while track[j][0] < t - 1e-6:
            j += 1
        t_p, pos, vel, _ = track[j]
        if fixed:
            chi = math.atan2(vel[1], vel[0])
            own = [*pos, chi]
        elif v.kind == "unicycle":
            own = [float(pos[0]), float(pos[1]), heading]
        else:
            own = [float(c) for c in pos[:dim]]
        state = (target.zeta[n], target.zetadot[n], target.zetaddot[n])
        known = thetas.known(t, ctrl.neighbours)
        theta_before = ctrl.theta
        cmd = ctrl.command(t, own, state, known)
        sent = cmd.thetadot
        if thetas.comm.thetadot == "guidance":
            sent = cmd.thetadot - ctrl.coupling(theta_before, known)
        m = ThetaMessage(v.agent, theta_before, sent, t)
        thetas.put(m, t)  # the agents of this process know each other at every tick
        # a tick caught up long after its time (the first batch, after a gap in the telemetry)
        # is not broadcast: its message would be stale, and peers refuse a send time outside
        # their window of the communication timeout (coopgvf.flight.fly.peers)
        if n % theta_every == 0 and t_v - t <= 0.5 * thetas.comm.timeout:
            packet = encode(m)
            for c in conns:
                c.mav.send(packet)
        v.tick += 1
        is_last = v.tick > last or times[v.tick] > t_v + 1e-6
        record = n % every_out == 0 and t_p - t <= 1.0 / ctrl.rate + 1e-6
        if record or is_last:
            if fixed:
                air, roll, climb = air_command(cmd, vehicle, chi, heading, vel, w)
                out = (air, roll, climb)
                rec = (cmd.speed, air, roll, cmd.turn_rate, climb)
            else:
                out = setpoint(cmd, vehicle, v.kind, heading, dim)
                rec = (float(np.linalg.norm(out[0])), out[1])
            if record:
                # only with a position of its time (within a tick): a tick whose position
                # was lost runs on the next one, which is not its own
                v.rows[n // every_out] = (t, pos, vel, theta_before,
                                          w.copy() if w is not None else None, v.airspeed,
                                          v.roll, v.pitch, heading, rec)
            ran = (t, out)
    if ran is None:
        return
    t, out = ran
    command(ml, v, t, out, safety, o, events, frame, latencies, tick_wall, vehicle, tally)
