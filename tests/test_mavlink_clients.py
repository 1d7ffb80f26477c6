"""``coopgvf sitl`` and ``coopgvf fly`` against MAVLink implementations that are not coopgvf's.

- MAVSDK (the ``mavsdk`` package: MAVSDK's C++ core, ``libcmavsdk``, behind a Python
  binding; it shares no code with pymavlink) connects to ``sitl`` as a ground station, sees
  every vehicle's position, attitude, flight mode and armed state, arms one and changes its
  mode.
- MAVProxy (``mavproxy``) routes between ``sitl`` and ``fly`` as on a companion computer
  (``--daemon``, no console, no state files), and the escort still flies; MAVProxy's own link
  statistics show no packet lost from the vehicles (each vehicle numbers its own packets).

Everything runs on loopback (127.0.0.1) with free ports, and every process is bounded (a
``--duration``, a ``timeout``, killed by its id in ``finally``).
"""

from __future__ import annotations

import json
import math
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from coopgvf.scenario import load_scenario

# each test flies the escort's four JSBSim aircraft over loopback UDP for 10-60 s
pytestmark = pytest.mark.slow

PY = [sys.executable, "-m", "coopgvf.cli"]
BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> tuple[str, str]:
    """Kill ``proc`` if it still runs; its whole output."""
    if proc.poll() is None:
        proc.kill()
    out, err = proc.communicate(timeout=30)
    return out or "", err or ""


# ------------------------------------------------------------------------------- MAVSDK
def _wait(what, predicate, timeout: float):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"MAVSDK: no {what} within {timeout} s")


def test_mavsdk_sees_every_vehicle_arms_one_and_changes_its_mode(tmp_path):
    """One MAVSDK instance (a ground station) sees the four aircraft as four systems: their
    positions where the scenario starts them, attitudes that agree with their tracks, the
    firmware ArduPilot; disarmed at start, one armed; RTL and LOITER (MAVSDK's HOLD) set on it
    alone, and decoded back from its heartbeats."""
    from mavsdk import Autopilot, ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    scenario = load_scenario("escort-c172")
    origin = scenario.origin
    starts = {i + 1: np.asarray(a.position, float) for i, a in enumerate(scenario.agents)}
    port = _free_port()
    sitl = subprocess.Popen(
        [*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup", "1",
         "--duration", "25", "--disarmed"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        systems = _wait("four systems", lambda: sdk.get_systems() if sdk.system_count() >= 4
                        else None, 30.0)
        by_id = {s.get_system_id(): s for s in systems}
        assert sorted(by_id) == [1, 2, 3, 4]
        assert all(s.autopilot_type() == Autopilot.ARDUPILOT for s in systems)
        tel = {i: Telemetry(s) for i, s in by_id.items()}

        def fixes():
            got = {i: (t.position(), t.attitude_euler()) for i, t in tel.items()}
            ok = all(math.isfinite(p.latitude_deg) and math.isfinite(a.yaw_deg)
                     for p, a in got.values())
            return got if ok else None

        first = _wait("positions and attitudes", fixes, 15.0)
        t_first = time.monotonic()
        time.sleep(2.0)
        second = fixes()
        elapsed = time.monotonic() - t_first
        for i in by_id:
            (p0, _), (p1, att) = first[i], second[i]
            e0, n0, u0 = pymap3d.geodetic2enu(p0.latitude_deg, p0.longitude_deg,
                                              p0.absolute_altitude_m, origin.latitude,
                                              origin.longitude, origin.altitude)
            e1, n1, _ = pymap3d.geodetic2enu(p1.latitude_deg, p1.longitude_deg,
                                              p1.absolute_altitude_m, origin.latitude,
                                              origin.longitude, origin.altitude)
            # where the scenario starts it, flown at most 60 m/s since
            start = starts[i]
            flown = math.hypot(e0 - start[0], n0 - start[1])
            assert flown < 60.0 * 15.0
            assert abs(u0 - start[2]) < 30.0
            # CRUISE holds its course, wings level: the nose's heading (MAVSDK's yaw, from
            # north, clockwise) along the track, at 30-55 m/s
            speed = math.hypot(e1 - e0, n1 - n0) / elapsed
            assert 25.0 < speed < 60.0, speed
            bearing = math.degrees(math.atan2(e1 - e0, n1 - n0))
            off = (att.yaw_deg - bearing + 180.0) % 360.0 - 180.0
            assert abs(off) < 10.0, (i, att.yaw_deg, bearing)
            assert abs(att.roll_deg) < 5.0 and -5.0 < att.pitch_deg < 10.0
            assert tel[i].armed() is False
            assert tel[i].flight_mode() == FlightMode.UNKNOWN  # CRUISE: no MAVSDK name
        action = Action(by_id[2])
        action.arm()
        _wait("armed", lambda: tel[2].armed(), 5.0)
        assert not any(tel[i].armed() for i in (1, 3, 4))
        action.return_to_launch()
        _wait("RTL", lambda: tel[2].flight_mode() == FlightMode.RETURN_TO_LAUNCH, 5.0)
        action.hold()
        _wait("HOLD", lambda: tel[2].flight_mode() == FlightMode.HOLD, 5.0)
        assert all(tel[i].flight_mode() == FlightMode.UNKNOWN for i in (1, 3, 4))
        ended = sitl.communicate(timeout=60)  # its record, once its --duration is flown
    finally:
        sdk.destroy()
        _stop(sitl)
    # sitl's own record: vehicle 2 armed, then in RTL and LOITER, as MAVSDK asked
    record = ended[1]
    assert sitl.returncode == 0, record
    for event in ("vehicle 2 armed", "vehicle 2 RTL (requested)", "vehicle 2 LOITER (requested)"):
        assert event in record, record
    assert not re.search(r"vehicle [134] (armed|RTL|LOITER)", record), record


# ------------------------------------------------------------------------------- MAVProxy
def _link_lines(text: str) -> list[tuple[int, int, float]]:
    """``(packets, lost, loss %)`` of each ``link`` report MAVProxy printed."""
    return [(int(a), int(b), float(c)) for a, b, c in re.findall(
        r"link 1 (?:OK|DOWN) \((\d+) packets, .*?, (\d+) lost, ([\d.]+)% loss", text)]


def test_mavproxy_routes_the_escort_between_sitl_and_fly(tmp_path):
    """sitl -> MAVProxy -> fly, as on a companion computer: the escort still flies inside the
    bounds of issue 22 over the last 60 s of 200 s (path error <= 3 % of the path's size,
    coordination <= 2 % of a lap), and MAVProxy counts no packet lost from the vehicles."""
    master, out_port = _free_port(), _free_port()
    state = tmp_path / "mavproxy"
    state.mkdir()
    proxy = subprocess.Popen(
        [str(BIN / "mavproxy.py"), "--master", f"udpin:127.0.0.1:{master}", "--out",
         f"udpout:127.0.0.1:{out_port}", "--daemon", "--no-state", "--default-modules",
         "misc", "--cmd", "repeat add 5 link"],
        cwd=state, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = tmp_path / "fly"
    fly = subprocess.Popen(
        [*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{out_port}", "--engage",
         "--duration", "200", "--wait", "15", "--out", str(out), "--set",
         f"communication.rate={THETA_RATE}", "--set", f"control.rate={CONTROL_RATE}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)  # both listen before the vehicles talk
        sitl = subprocess.run(
            [*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{master}",
             "--speedup", str(SPEEDUP), "--rate", str(RATE), "--duration", "202",
             "--guided-timeout", str(3.0 * SPEEDUP)],
            capture_output=True, text=True, timeout=202 / SPEEDUP * 3 + 60)
        _, fly_err = fly.communicate(timeout=120)
        time.sleep(6.0)  # one more link report after the last packet
    finally:
        _stop(fly)
        proxy_out, _ = _stop(proxy)
    assert sitl.returncode == 0, sitl.stderr
    assert fly.returncode == 0, fly_err
    summary = json.loads((out / "summary.json").read_text())
    m = summary["fly"]["metrics"]
    reports = _link_lines(proxy_out)
    why = (f"{sitl.stderr.splitlines()[0]}; fly commands {summary['fly']['commands']}; "
           f"MAVProxy {reports[-1:]}; {m}; {fly_err}; {sitl.stderr}")
    assert m["path_error_max_pct"] <= 3.0, why
    assert m["coordination_max_pct_lap"] <= 2.0, why
    assert "left GUIDED" not in fly_err, why
    # the height on the path (ArduPlane's pitch attitude), within 1 % of the path's size
    from coopgvf.engine.flight_measures import path_size
    from coopgvf.scenario.runner import load_run

    result = load_run(out)
    last = result.t >= result.t[-1] - 60.0
    f = result.path.evaluate_with_derivatives(np.asarray(result.theta)[last], 1)[0]
    dz = np.asarray(result.position_moving)[last][..., 2] - f[..., 2]
    assert abs(float(dz.mean())) <= 0.01 * path_size(result), (dz.mean(), why)
    # fly's results.nc in aviation's conventions: the course is the bearing of the track, the
    # escort's right turns a positive roll
    import xarray as xr

    from coopgvf.model.aviation import FROM_NORTH_CLOCKWISE, RIGHT_WING_DOWN

    with xr.open_dataset(out / "results.nc", engine="netcdf4") as ds:
        ds = ds.load()
    assert ds["heading"].attrs["convention"] == FROM_NORTH_CLOCKWISE
    assert ds["roll"].attrs["convention"] == RIGHT_WING_DOWN
    x, t = ds["position"].values, ds["time"].values
    v = (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None, None]
    off = np.angle(np.exp(1j * (ds["heading"].values[1:-1] - np.arctan2(v[..., 0], v[..., 1]))))
    assert np.percentile(np.abs(off), 95) < 0.05
    assert np.mean(ds["roll"].values[t > 60]) > math.radians(8)
    # MAVProxy's link statistics: every packet the vehicles sent arrived, none counted lost
    # (with one sequence counter for the four vehicles it counted 75 % lost)
    assert reports, proxy_out[-2000:]
    packets, lost, pct = reports[-1]
    sent = int(re.search(r"; (\d+) packets, 0 dropped", sitl.stdout).group(1))
    assert (packets, lost, pct) == (sent, 0, 0.0), (reports[-3:], sent)
    # what fly sent the vehicles through MAVProxy (its forwarding reads one datagram per
    # loop: at SPEEDUP times real time it drops some; see docs/mavlink.md)
    received = int(re.search(r"'SET_ATTITUDE_TARGET': (\d+)", sitl.stderr).group(1))
    commands = sum(summary["fly"]["commands"].values())
    print(f"MAVProxy: {packets} packets from the vehicles, {lost} lost; attitude targets "
          f"{received} of {commands} arrived; path {m['path_error_max_pct']:.2f} %, "
          f"coordination {m['coordination_max_pct_lap']:.3f} % of a lap")
    assert received >= 0.5 * commands


#: The test vehicles' guided timeout is ArduPlane's 3 s of the wall clock (``--guided-timeout
#: 3 * SPEEDUP`` of vehicle time): MAVProxy is a real-time program, and at 4-5 times real
#: time the vehicles' default 3 s is 0.6-0.75 s of wall clock, which a loaded machine's
#: scheduler takes from one of the three processes now and then (each of three runs at 5 times
#: under ``nice -n 10`` at a load of 6 lost a vehicle to it; docs/mavlink.md).
#: the vehicle time per wall second through MAVProxy (the issue's 10 times real time), the
#: telemetry rate and fly's control rate (vehicle time): MAVProxy forwards one datagram per
#: loop, so at 10 times and fly's 50 Hz (telemetry asked at 50 Hz: about 4,000 packets a wall
#: second for four aircraft) it delivered them late, fly ticked at a fifth of its rate and the
#: path error reached 5.6 % (measured, idle); at 10 Hz it routes the flight whole: 0.51 % of
#: the path's size, 0.058 % of a lap, mean height error -0.011 %, against 0.49 %, 0.057 %,
#: -0.009 % without it (docs/mavlink.md)
SPEEDUP = 10
RATE = 10
CONTROL_RATE = 10.0
#: the theta broadcast (Hz of vehicle time): the agents of one fly know each other's theta at
#: every tick, so the broadcast is only for fly processes elsewhere; 2 Hz instead of 10 takes
#: 40 % of the datagrams off MAVProxy's uplink
THETA_RATE = 2.0
