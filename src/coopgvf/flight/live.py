"""A flight streamed live to Foxglove over its WebSocket protocol (``--foxglove [HOST:]PORT``).

``coopgvf fly`` and ``coopgvf sitl`` with ``--foxglove`` start a Foxglove WebSocket server
(``foxglove-sdk``, the ``live`` extra) and publish, while they fly, the topics of
``flight.mcap`` (:mod:`coopgvf.outputs.export.mcap`) that exist during a flight, under the same
names, so that one Foxglove layout serves the live flight and its log:

========================================  ======================  ==========================
topic                                     schema (JSON)           from
========================================  ======================  ==========================
``/coopgvf/run_info``                     ``coopgvf.RunInfo``     once, at the start
``/coopgvf/agent_i/pose``                 ``foxglove.PoseInFrame``  fly and sitl
``/coopgvf/agent_i/theta``                ``coopgvf.Float64``     fly
``/coopgvf/agent_i/path_error``           ``coopgvf.Float64``     fly
``/coopgvf/edge_i_j/coordination_error``  ``coopgvf.Float64``     fly (both ends flown here)
``/coopgvf/target/pose``                  ``foxglove.PoseInFrame``  fly
``/coopgvf/path``                         ``foxglove.PosesInFrame``  fly, at most 1 Hz
========================================  ======================  ==========================

Messages are JSON: a pose is ``{"timestamp": {"sec", "nsec"}, "frame_id": "map", "pose":
{"position": {"x", "y", "z"}, "orientation": {"x", "y", "z", "w"}}}`` (Foxglove's own
``PoseInFrame``, which its 3-D panel draws), in ``{I}`` (``map``; a 2-D run in ``z = 0``),
oriented along the direction of motion (the course, about ``z``: the same for every vehicle
and every convention of its attitude); a number is ``{"data": x}`` (as ``std_msgs/msg/Float64``
in the log, so that a plot of ``/coopgvf/agent_1/theta.data`` serves both). Stamps and log
times are the vehicle time ``t`` in nanoseconds (``round(t * 1e9)``, as ``flight.mcap``'s
default start). The path is :data:`PATH_SAMPLES` points of ``f(theta)`` (one period of a
closed path, else theta within 1 of the agents' latest) mapped into ``{I}`` at the time,
published at most once a second of vehicle time (orientations identity). Nothing received
from a client changes the flight: the server advertises no client publishing, parameters or
services.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from coopgvf.errors import CoopGVFError

__all__ = ["FLOAT64", "PATH_SAMPLES", "LiveStream", "parse_address", "pose_message"]

#: Points of the path published on ``/coopgvf/path``.
PATH_SAMPLES = 120

#: The JSON schema of a number, as ``std_msgs/msg/Float64``.
FLOAT64 = {"type": "object", "properties": {"data": {"type": "number"}}}
_VECTOR = {"type": "object", "properties": {c: {"type": "number"} for c in "xyz"}}
_POSE_IN_FRAME = {
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"},
                                                       "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "pose": {"type": "object", "properties": {
            "position": _VECTOR,
            "orientation": {"type": "object",
                            "properties": {c: {"type": "number"} for c in "xyzw"}}}},
    },
}


_POSES_IN_FRAME = {
    "type": "object",
    "properties": {
        "timestamp": _POSE_IN_FRAME["properties"]["timestamp"],
        "frame_id": {"type": "string"},
        "poses": {"type": "array", "items": _POSE_IN_FRAME["properties"]["pose"]},
    },
}


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` as ``(host, port)``; the host defaults to ``127.0.0.1`` (this machine
    only: give ``0.0.0.0`` to be reached from others).

    >>> parse_address("8765"), parse_address("0.0.0.0:9000")
    (('127.0.0.1', 8765), ('0.0.0.0', 9000))
    """
    host, _, port = str(text).rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535 or (host and not host.strip("[]")):
        raise CoopGVFError(f"--foxglove must be [HOST:]PORT with a port 0-65535, got {text!r}")
    return (host.strip("[]") or "127.0.0.1"), number


def _stamp(t: float) -> tuple[int, dict[str, int]]:
    ns = round(t * 1e9)
    return ns, {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def pose_message(t: float, position, yaw: float) -> dict[str, Any]:
    """A ``foxglove.PoseInFrame`` in ``map`` at ``position`` (2 or 3 numbers), turned by
    ``yaw`` about ``z`` (rad, from x counter-clockwise)."""
    p = [float(c) for c in position] + [0.0] * (3 - len(position))
    half = 0.5 * (yaw if math.isfinite(yaw) else 0.0)
    return {"timestamp": _stamp(t)[1], "frame_id": "map", "pose": {
        "position": dict(zip("xyz", p, strict=True)),
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}}}


def _course(velocity) -> float:
    v = np.asarray(velocity, dtype=float)
    if v.size < 2 or not np.all(np.isfinite(v[:2])) or math.hypot(v[0], v[1]) < 1e-9:
        return 0.0
    return math.atan2(float(v[1]), float(v[0]))


class LiveStream:
    """The Foxglove WebSocket server of one flight, and its channels (opened on first use).

    Parameters
    ----------
    address : str
        ``[HOST:]PORT`` (:func:`parse_address`); port 0 picks a free one (:attr:`port`).
    system : CooperativeSystem
        The scenario's system: the path, the transformation and the formation give the path
        and coordination errors.
    name : str
        The run's name, in ``/coopgvf/run_info`` and the server's name.
    agents : sequence of int, optional
        The agents (from 1) flown here: their topics, those of the edges between them and the
        target's are advertised at once, so that a client sees them all when it connects.
    """

    def __init__(self, address: str, system, name: str = "", agents=None,
                 target: bool = True) -> None:
        host, port = parse_address(address)
        import foxglove

        self._foxglove = foxglove
        self.system = system
        try:
            self.server = foxglove.start_server(name=f"coopgvf {name}".strip(), host=host,
                                                port=port)
        except Exception as err:  # the SDK's own error type: the address is taken or bad
            raise CoopGVFError(f"--foxglove {address}: cannot serve there ({err})") from None
        self.port = int(self.server.port)
        self._channels: dict[str, Any] = {}
        self._thetas: dict[int, dict[int, float]] = {}  # agent -> {time ns: theta}
        self._target_ns = -1
        self._published: dict[int, int] = {}
        info = {"writer": "coopgvf", "run": name, "frames": {"inertial": "map"},
                "theta_unit": getattr(system.field.path, "theta_unit", "rad")}
        self._log("/coopgvf/run_info", {"type": "object"}, "coopgvf.RunInfo",
                  {"data": json.dumps(info)}, 0.0)
        mine = set(agents or ())
        for a in sorted(mine):
            self._channel(f"/coopgvf/agent_{a}/pose", _POSE_IN_FRAME, "foxglove.PoseInFrame")
            if target:  # fly: theta and the errors too
                for name in ("theta", "path_error"):
                    self._channel(f"/coopgvf/agent_{a}/{name}", FLOAT64, "coopgvf.Float64")
        self._path_ns = None
        if target:
            self._channel("/coopgvf/target/pose", _POSE_IN_FRAME, "foxglove.PoseInFrame")
            self._channel("/coopgvf/path", _POSES_IN_FRAME, "foxglove.PosesInFrame")
            for i, j in (system.formation.edges if system.formation is not None else ()):
                if i in mine and j in mine:
                    self._channel(f"/coopgvf/edge_{i}_{j}/coordination_error", FLOAT64,
                                  "coopgvf.Float64")

    # -- publishing ---------------------------------------------------------------------
    def _channel(self, topic: str, schema: dict, schema_name: str):
        channel = self._channels.get(topic)
        if channel is None:
            fg = self._foxglove
            channel = fg.Channel(topic, schema=fg.Schema(
                name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode()),
                message_encoding="json")
            self._channels[topic] = channel
        return channel

    def _log(self, topic: str, schema: dict, schema_name: str, message: dict, t: float) -> None:
        self._channel(topic, schema, schema_name).log(message, log_time=_stamp(t)[0])

    def _number(self, topic: str, value: float, t: float) -> None:
        if math.isfinite(value):
            self._log(topic, FLOAT64, "coopgvf.Float64", {"data": float(value)}, t)

    def agent(self, agent: int, t: float, position, velocity, theta: float | None = None,
              zeta=None) -> None:
        """Agent ``agent`` (from 1) at vehicle time ``t``: its pose, and with ``theta`` its
        theta, its path error (with the target's state ``zeta``) and the coordination errors
        of its edges whose other end is known."""
        self._log(f"/coopgvf/agent_{agent}/pose", _POSE_IN_FRAME, "foxglove.PoseInFrame",
                  pose_message(t, position, _course(velocity)), t)
        if theta is None or not math.isfinite(theta):
            return
        base = f"/coopgvf/agent_{agent}"
        self._number(f"{base}/theta", theta, t)
        s = self.system
        if zeta is not None:
            x = np.asarray(position, dtype=float)[: s.dim]
            try:
                moving = s.transform.forward(x, np.asarray(zeta, dtype=float), t)
                error = float(np.linalg.norm(moving - np.ravel(s.field.path.evaluate(theta))))
            except (CoopGVFError, ArithmeticError, ValueError):
                error = math.nan
            self._number(f"{base}/path_error", error, t)
        # the coordination error of each edge, once, when its second end reaches a time
        mine = self._thetas.setdefault(agent, {})
        mine[round(t * 1e9)] = float(theta)
        if len(mine) > 256:
            del mine[min(mine)]
        form = s.formation
        if form is None:
            return
        ns = round(t * 1e9)
        for (i, j), delta in zip(form.edges, form.offsets, strict=True):
            other = j if agent == i else i if agent == j else None
            if other is None or ns not in self._thetas.get(other, {}):
                continue
            th_i, th_j = self._thetas[i][ns], self._thetas[j][ns]
            self._number(f"/coopgvf/edge_{i}_{j}/coordination_error", th_i - th_j - float(delta),
                         t)

    def target(self, t: float, zeta) -> None:
        """The target at vehicle time ``t`` from its state ``zeta`` (position, then attitude:
        the heading in 2-D, roll, pitch, yaw in 3-D)."""
        z = np.asarray(zeta, dtype=float)
        dim = self.system.dim
        yaw = float(z[dim]) if dim == 2 else float(z[dim + 2])
        self._log("/coopgvf/target/pose", _POSE_IN_FRAME, "foxglove.PoseInFrame",
                  pose_message(t, z[:dim], yaw), t)
        ns = round(t * 1e9)
        if self._path_ns is None or ns - self._path_ns >= 1_000_000_000:
            points = self.path_inertial(t, z)
            if points is not None:
                self._path_ns = ns
                poses = [pose_message(t, p, 0.0)["pose"] for p in points]
                self._log("/coopgvf/path", _POSES_IN_FRAME, "foxglove.PosesInFrame",
                          {"timestamp": _stamp(t)[1], "frame_id": "map", "poses": poses}, t)

    def path_inertial(self, t: float, zeta) -> np.ndarray | None:
        """:data:`PATH_SAMPLES` points of the path in ``{I}`` at ``t`` (None when it cannot be
        mapped there, or no theta is known yet for a path that is not closed)."""
        path, s = self.system.field.path, self.system
        period = getattr(path, "period", None)
        if period is not None and math.isfinite(period) and period > 0:
            theta = np.linspace(0.0, float(period), PATH_SAMPLES)
        else:
            latest = [d[max(d)] for d in self._thetas.values() if d]
            if not latest:
                return None
            theta = np.linspace(min(latest) - 1.0, max(latest) + 1.0, PATH_SAMPLES)
        try:
            pts = np.asarray(path.evaluate(theta), dtype=float).reshape(PATH_SAMPLES, -1)
            out = np.asarray(s.transform.inverse(pts, np.asarray(zeta, dtype=float), t))
        except (CoopGVFError, ArithmeticError, ValueError, np.linalg.LinAlgError):
            return None
        return out if np.all(np.isfinite(out)) else None

    def fly_rows(self, vehicle, target) -> None:
        """The rows a ``coopgvf fly`` vehicle recorded since the last call (its ``rows``:
        ``(t, position, velocity, theta, ...)``), with the target from ``target.at(t)``."""
        for key in sorted(k for k in vehicle.rows if k > self._published.get(vehicle.agent, -1)):
            row = vehicle.rows[key]
            t = float(row[0])
            zeta = target.at(t)
            self.agent(vehicle.agent, t, row[1], row[2], float(row[3]), zeta)
            if round(t * 1e9) > self._target_ns:  # the target once per time, from any vehicle
                self._target_ns = round(t * 1e9)
                self.target(t, zeta)
            self._published[vehicle.agent] = key

    def sitl_vehicles(self, vehicles) -> None:
        """The present state of ``coopgvf sitl``'s test vehicles (each with ``sysid``, and
        ``plane.measure()`` for a JSBSim aircraft or ``p``, ``vel`` and ``t`` for a kinematic
        one): their poses, agent i = system id i."""
        for tv in vehicles:
            if hasattr(tv, "plane"):
                m = tv.plane.measure()
                self.agent(tv.sysid, float(m.t), m.position, m.velocity)
            else:
                self.agent(tv.sysid, float(tv.t), tv.p, tv.vel)

    def close(self) -> None:
        """Stop the server (clients are disconnected) and close the channels, a quarter of a
        second after the last message: the server sends from its own thread, and what it has
        not sent when it stops is lost (the flight's last sample)."""
        import time

        time.sleep(0.25)
        for channel in self._channels.values():
            channel.close()
        self.server.stop()
