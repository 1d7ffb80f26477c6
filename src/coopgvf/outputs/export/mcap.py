"""A run as a ROS 2 log: one MCAP file of standard ROS 2 messages, written with ``rosbags``.

The file opens in Foxglove Studio and in the ROS 2 tools (``ros2 bag info``, ``ros2 bag
play``) without coopgvf: every message is a standard ROS 2 type (Jazzy definitions), serialised
as CDR, the message definitions are stored in the file, and the ``rosbag2`` metadata record is
written into the MCAP file the way ``ros2 bag record -s mcap`` writes it.

Topics (``i`` = agent number from 1, ``i_j`` = an edge of the formation), one message per
output time of the run unless said otherwise:

========================================  =================================  ====================
topic                                     type                               content
========================================  =================================  ====================
``/coopgvf/run_info``                     ``std_msgs/msg/String``            JSON, once (below)
``/coopgvf/agent_i/pose``                 ``geometry_msgs/msg/PoseStamped``  agent in ``{I}``
``/coopgvf/agent_i/theta``                ``std_msgs/msg/Float64``           virtual coordinate
``/coopgvf/agent_i/path_error``           ``std_msgs/msg/Float64``           ``|P X - f(theta)|``
``/coopgvf/agent_i/field_norm``           ``std_msgs/msg/Float64``           ``|chi_P|``
``/coopgvf/agent_i/NAME``                 ``std_msgs/msg/Float64``           each extra series
``/coopgvf/edge_i_j/coordination_error``  ``std_msgs/msg/Float64``           coordination error
``/coopgvf/target/pose``                  ``geometry_msgs/msg/PoseStamped``  target in ``{I}``
``/coopgvf/path``                         ``nav_msgs/msg/Path``              path in ``{I}``
``/tf``                                   ``tf2_msgs/msg/TFMessage``         ``map -> target``
========================================  =================================  ====================

The coordination error is ``theta_i - theta_j - Delta_ij``; the path is published at
``path_rate`` (below).

- Frames: ``{I}`` is ``map`` (every pose and the path are in it); ``{P}``, the target's frame,
  is ``target``. ``/tf`` carries ``map -> target`` only for the rigid transformations
  (``Rigid2D``, ``Rigid3D``), where ``{P}`` is exactly the target's pose; a 2-D run is
  published in the plane ``z = 0``.
- Orientations: the target's from its attitude (2-D: the heading about ``z``; 3-D: the Z-Y-X
  roll, pitch, yaw of :mod:`coopgvf.model.rotations`). An agent's by REP 103, its body axes
  FLU (x forward, y left, z up) in the ENU ``map``: from the ``yaw`` series of an aircraft
  run (the nose's heading) or the ``heading`` series of a vehicle run (yaw only: the
  kinematic models hold no roll or pitch state), with the ``roll`` (positive right wing down:
  a positive rotation about body x) and ``pitch`` (positive nose up: a negative rotation
  about FLU y) series used too when the run stores them, each read in the convention its
  ``convention`` attribute names (aircraft runs store aviation's, :mod:`coopgvf.model.aviation`;
  the yaw is turned into ENU's, from east counter-clockwise); identity at the samples where
  the run stores no finite heading (single-integrator agents: identity throughout).
- Extra series: every ``(time, agent)`` array of ``result.extra`` (the vehicles' headings,
  speeds, commands and demands, in their ``results.nc`` units) is one ``Float64`` topic per
  agent; an extra with other dimensions after ``time`` is one ``std_msgs/msg/Float64MultiArray``
  topic ``/coopgvf/NAME`` (row-major, its dimensions named in the layout); an extra without a
  time dimension is not a time series and is not written. A name that is not a ROS 2 topic
  token, or that would take one of the topics above, is refused.
- The path: :func:`coopgvf.outputs.presentation.path_points` samples it in ``{P}`` (one period of a
  closed
  path, else the range of theta the agents covered), mapped into ``{I}`` with the inverse
  transformation at each published time. It is published at most ``path_rate`` times per
  second of run time (the first output time of each ``1 / path_rate`` interval, and the last
  one), or at every output time with ``path_rate = 0``: a ``Path`` of 120 poses is 8.7 kB.
  The poses' orientations are identity. No path is written when the run carries no path.
- Time: the message at run time ``t`` is stamped (header and log time) ``start_ns + round(t *
  1e9)`` nanoseconds since the Unix epoch; ``start_ns = 0`` by default, so ``t = 0`` is
  1970-01-01T00:00:00Z.
- ``/coopgvf/run_info`` (one message at the first output time) is JSON: ``writer``
  (``"coopgvf"``), ``coopgvf_version``, ``run`` (the run's name), ``status``, ``message``,
  ``time_origin_ns``, ``frames``, ``theta_unit``, ``path_rate``, ``source`` and
  ``scenario`` (the TOML text, when known). The same fields are in the ``rosbag2`` metadata's
  ``custom_data``. :func:`written_by_coopgvf` reads it; but what a file says of itself is
  no proof (anyone can write that record), so a file is replaced only when its folder's
  manifest lists it unchanged (:func:`coopgvf.base.output_folder.write_managed`).

The chunks are compressed with zstd (Foxglove, the ROS 2 MCAP storage plugin and the ``mcap``
readers all read it).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "DEFAULT_PATH_RATE",
    "FRAME_INERTIAL",
    "FRAME_TARGET",
    "PATH_SAMPLES",
    "RUN_INFO_TOPIC",
    "ExportError",
    "parse_start",
    "path_indices",
    "write_mcap",
    "written_by_coopgvf",
]

#: Frame id of ``{I}`` (REP 105's world-fixed frame).
FRAME_INERTIAL = "map"
#: Frame id of ``{P}``, the target's frame.
FRAME_TARGET = "target"
#: Topic of the JSON record that says which run, and that coopgvf wrote the file.
RUN_INFO_TOPIC = "/coopgvf/run_info"
#: Paths published per second of run time, by default.
DEFAULT_PATH_RATE = 10.0
#: Poses in each ``nav_msgs/msg/Path``.
PATH_SAMPLES = 120
#: The typestore whose message definitions are written (the current ROS 2 LTS).
_STORE = "ROS2_JAZZY"
#: Builtin_interfaces/Time holds the seconds in an int32.
_MAX_NS = (2**31 - 1) * 10**9


class ExportError(CoopGVFError):
    """An export was asked for with invalid arguments, from an unusable run or onto a file it
    may not replace."""


# -- arguments -------------------------------------------------------------------------------
def parse_start(text: str | float | int) -> int:
    """The Unix time of ``t = 0``, in integer nanoseconds, from seconds or an ISO 8601 date.

    ``text`` is a number of seconds since 1970-01-01T00:00:00Z (read exactly, not through a
    float), or an ISO 8601 date and time with its UTC offset.

    Examples
    --------
    >>> parse_start("0")
    0
    >>> parse_start("1700000000.123456789")
    1700000000123456789
    >>> parse_start("2024-05-01T12:00:00+00:00")
    1714564800000000000
    """
    from datetime import UTC, datetime

    raw = str(text).strip()
    try:
        value = Decimal(raw)
    except InvalidOperation:
        value = None
    if value is not None:
        if not value.is_finite():
            raise ExportError(f"--start must be a finite number of seconds, got {raw!r}")
        ns = int(value * 10**9)
    else:
        try:
            when = datetime.fromisoformat(raw)
        except ValueError:
            raise ExportError(
                "--start must be seconds since 1970-01-01T00:00:00Z or an ISO 8601 date with "
                f"its UTC offset (e.g. 2024-05-01T12:00:00+00:00), got {raw!r}"
            ) from None
        if when.tzinfo is None:
            raise ExportError(
                f"--start {raw!r} has no UTC offset; add one, e.g. {raw}+00:00 for UTC"
            )
        delta = when - datetime(1970, 1, 1, tzinfo=UTC)
        ns = (delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000
    if not 0 <= ns <= _MAX_NS:
        raise ExportError(
            f"--start must lie between 1970-01-01T00:00:00Z and 2038-01-19T03:14:07Z (ROS 2 "
            f"stamps hold int32 seconds), got {raw!r}"
        )
    return ns


def path_indices(t: NDArray[np.float64], rate: float) -> NDArray[np.intp]:
    """Indices of the output times at which the path is published at ``rate`` per second.

    The first output time of each interval ``[t0 + k / rate, t0 + (k + 1) / rate)``, and the
    last output time; every output time when ``rate`` is 0.

    Examples
    --------
    >>> path_indices(np.arange(0.0, 1.01, 0.1), 4.0)
    array([ 0,  3,  5,  8, 10])
    >>> path_indices(np.arange(3.0), 0.0)
    array([0, 1, 2])
    """
    t = np.asarray(t, dtype=float)
    if not (math.isfinite(rate) and rate >= 0):
        raise ExportError(
            f"path_rate (--path-rate) must be 0 (every output time) or a positive rate in "
            f"Hz, got {rate}"
        )
    if len(t) == 0:
        return np.zeros(0, dtype=np.intp)
    if rate == 0:
        return np.arange(len(t), dtype=np.intp)
    slot = np.floor((t - t[0]) * rate + 1e-9).astype(np.int64)
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = slot[1:] != slot[:-1]
    keep[-1] = True
    return np.nonzero(keep)[0].astype(np.intp)


def written_by_coopgvf(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an MCAP file that :func:`write_mcap` wrote (its run record says so).

    Any file that is not such an MCAP file (another format, a bag of someone else's, a file
    that cannot be read) gives False.
    """
    from rosbags.rosbag2 import Reader

    path = Path(path)
    if path.suffix != ".mcap" or not path.is_file():
        return False
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections
                     if c.topic == RUN_INFO_TOPIC and c.msgtype == "std_msgs/msg/String"]
            if not conns:
                return False
            from rosbags.typesys import Stores, get_typestore

            store = get_typestore(getattr(Stores, _STORE))
            for conn, _, raw in reader.messages(connections=conns):
                text = store.deserialize_cdr(raw, conn.msgtype).data
                return json.loads(text).get("writer") == "coopgvf"
    except Exception:  # any unreadable or foreign file is "not ours"
        return False
    return False


# -- writing ---------------------------------------------------------------------------------
def _stamps(t: NDArray[np.float64], start_ns: int) -> list[int]:
    if not np.all(np.isfinite(t)):
        raise ExportError("the run's times are not all finite; it cannot be stamped")
    ns = [start_ns + round(float(v) * 1e9) for v in t]
    if ns and (min(ns) < 0 or max(ns) > _MAX_NS):
        raise ExportError(
            f"the run's times {float(t[0]):g} to {float(t[-1]):g} s from --start "
            f"{start_ns} ns fall outside 1970-01-01T00:00:00Z to 2038-01-19T03:14:07Z "
            "(MCAP log times are unsigned, ROS 2 stamps hold int32 seconds)"
        )
    return ns


def _quaternions_zyx(roll, pitch, yaw) -> NDArray[np.float64]:
    """``(..., 4)`` quaternions ``(x, y, z, w)`` of ``Rz(yaw) Ry(pitch) Rx(roll)``; identity
    where an angle is not finite."""
    from scipy.spatial.transform import Rotation

    angles = np.stack(np.broadcast_arrays(
        np.asarray(yaw, float), np.asarray(pitch, float), np.asarray(roll, float)), axis=-1)
    flat = angles.reshape(-1, 3)
    good = np.all(np.isfinite(flat), axis=1)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(flat), 1))
    if good.any():
        quat[good] = Rotation.from_euler("ZYX", flat[good]).as_quat()
    return quat.reshape(angles.shape[:-1] + (4,))


def _agent_attitude(result: SimulationResult) -> NDArray[np.float64]:
    """``(n_t, N, 4)`` agent quaternions by REP 103 (see the module's notes).

    The body frame is FLU (x forward, y left, z up) in the ENU ``map``: the quaternion is that
    of ``Rz(yaw) Ry(-pitch) Rx(roll)`` with the yaw from east counter-clockwise, the pitch
    positive nose up (a negative rotation about FLU y) and the roll positive right wing down
    (a positive rotation about FLU x). The series are read in the convention their
    ``convention`` attribute names (:mod:`coopgvf.model.aviation`).
    """
    from coopgvf.model.aviation import enu_yaw, roll_right_wing_down

    shape = (len(result.t), result.n_agents)

    def series(name, convert=None):
        item = result.extra.get(name)
        if item is None or tuple(item[0]) != ("time", "agent"):
            return None
        values = np.asarray(item[1], dtype=float).reshape(shape)
        attrs = item[2] if len(item) > 2 else {}
        return values if convert is None else convert(values, attrs)

    yaw = series("yaw", enu_yaw)  # the nose's heading; else the vehicle's own heading
    if yaw is None:
        yaw = series("heading", enu_yaw)
    if yaw is None:
        return np.broadcast_to(np.array([0.0, 0.0, 0.0, 1.0]), shape + (4,))
    roll, pitch = series("roll", roll_right_wing_down), series("pitch")
    return _quaternions_zyx(0.0 if roll is None else roll, 0.0 if pitch is None else -pitch, yaw)


def _target_attitude(result: SimulationResult) -> NDArray[np.float64]:
    att = np.asarray(result.target_attitude, dtype=float)
    if result.dim == 2:
        return _quaternions_zyx(0.0, 0.0, att[:, 0])
    return _quaternions_zyx(att[:, 0], att[:, 1], att[:, 2])


def _xyz(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points ``(..., 2 or 3)`` as ``(..., 3)`` (2-D runs in the plane z = 0)."""
    p = np.asarray(p, dtype=float)
    if p.shape[-1] == 3:
        return p
    return np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)


def _run_info(result: SimulationResult, start_ns: int, path_rate: float, source: str) -> dict:
    from coopgvf import __version__

    return {
        "writer": "coopgvf",
        "coopgvf_version": __version__,
        "run": result.name,
        "status": result.status,
        "message": result.message,
        "time_origin_ns": int(start_ns),
        "frames": {"inertial": FRAME_INERTIAL, "target": FRAME_TARGET},
        "theta_unit": result.theta_unit,
        "path_rate": float(path_rate),
        "source": source,
        "scenario": str(result.attrs.get("scenario", "")),
    }


class _Bag:
    """The connections and message builders of one export (a thin layer over rosbags)."""

    def __init__(self, writer, store):
        self.writer, self.store, self.t = writer, store, store.types
        self.conns: dict[str, Any] = {}

    def connection(self, topic: str, msgtype: str):
        if topic not in self.conns:
            self.conns[topic] = (self.writer.add_connection(topic, msgtype, typestore=self.store),
                                 msgtype)
        return self.conns[topic]

    def write(self, topic: str, msgtype: str, ns: int, msg) -> None:
        conn, _ = self.connection(topic, msgtype)
        self.writer.write(conn, ns, self.store.serialize_cdr(msg, msgtype))

    def header(self, ns: int, frame: str = FRAME_INERTIAL):
        sec, nanosec = divmod(ns, 10**9)
        return self._header(stamp=self._time(sec=sec, nanosec=nanosec), frame_id=frame)

    def pose(self, header, p, q):
        """A PoseStamped from a header, a point ``p`` and a quaternion ``q`` (Python floats)."""
        return self._pose_stamped(
            header=header,
            pose=self._pose(position=self._point(x=p[0], y=p[1], z=p[2]),
                            orientation=self._quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))

    def float64(self, value):
        return self._float64(data=value)

    def __getattr__(self, name: str):  # _header, _pose, ...: the message classes, looked up once
        classes = {"_header": "std_msgs/msg/Header", "_time": "builtin_interfaces/msg/Time",
                   "_pose_stamped": "geometry_msgs/msg/PoseStamped",
                   "_pose": "geometry_msgs/msg/Pose", "_point": "geometry_msgs/msg/Point",
                   "_quaternion": "geometry_msgs/msg/Quaternion",
                   "_float64": "std_msgs/msg/Float64"}
        if name not in classes:
            raise AttributeError(name)
        value = self.t[classes[name]]
        setattr(self, name, value)
        return value


#: Names an extra series may not take: its topic would be one of the topics above.
_RESERVED = frozenset({"pose", "theta", "path_error", "field_norm", "run_info", "target", "path"})


def _time_series_extras(result: SimulationResult) -> list[tuple[str, tuple, NDArray]]:
    """``(name, dims, array)`` of the extras with a time dimension first.

    Raises
    ------
    ExportError
        If a name is not a ROS 2 topic name token (letters, digits and ``_``, not starting with
        a digit) or would take one of the topics of the module's table.
    """
    import re

    out = []
    for name, (dims, arr, *_) in result.extra.items():
        dims = tuple(dims)
        if not dims or dims[0] != "time":
            continue
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or "__" in name:
            raise ExportError(
                f"the run's series {name!r} cannot name a ROS 2 topic (letters, digits and "
                "single underscores, not starting with a digit)")
        if name in _RESERVED or name.startswith(("agent_", "edge_")):
            raise ExportError(f"the run's series {name!r} would take a topic of the export's own")
        out.append((name, dims, np.asarray(arr, dtype=float)))
    return out


def _write_messages(bag: _Bag, result: SimulationResult, ns: list[int], path_rate: float,
                    path_samples: int, info: dict) -> None:
    from coopgvf.model.transforms import Rigid2D, Rigid3D
    from coopgvf.outputs.presentation import path_inertial, path_points

    T = bag.t
    n_t, n_agents = len(result.t), result.n_agents
    if n_t == 0:
        raise ExportError("the run has no samples to export")
    pos = _xyz(result.position).tolist()  # Python floats: messages hold no numpy scalars
    att = np.asarray(_agent_attitude(result)).tolist()
    target = _xyz(result.target_position).tolist()
    target_q = _target_attitude(result).tolist()
    rigid = isinstance(result.transform, Rigid2D | Rigid3D)
    points = path_points(result, path_samples)
    publish = path_indices(result.t, path_rate) if points is not None else np.zeros(0, int)
    inertial = path_inertial(result, points, publish)
    path_at = {int(k): j for j, k in enumerate(publish)} if inertial is not None else {}
    extras = _time_series_extras(result)
    agent_series = {"theta": result.theta, "path_error": result.path_error,
                    "field_norm": result.field_norm}
    agent_series.update({name: arr for name, dims, arr in extras if dims == ("time", "agent")})
    agent_series = {k: np.asarray(v, dtype=float).tolist() for k, v in agent_series.items()}
    coordination = np.asarray(result.coordination_error, dtype=float).tolist()
    arrays = [(name, dims, arr) for name, dims, arr in extras if dims != ("time", "agent")]
    edges = [f"/coopgvf/edge_{i}_{j}/coordination_error" for i, j in result.edges]
    f64 = "std_msgs/msg/Float64"
    pose_t = "geometry_msgs/msg/PoseStamped"

    bag.write(RUN_INFO_TOPIC, "std_msgs/msg/String", ns[0],
              T["std_msgs/msg/String"](data=json.dumps(info)))
    for k in range(n_t):
        stamp = ns[k]
        header = bag.header(stamp)  # messages are immutable values: one header for them all
        for i in range(n_agents):
            base = f"/coopgvf/agent_{i + 1}"
            bag.write(f"{base}/pose", pose_t, stamp, bag.pose(header, pos[k][i], att[k][i]))
            for name, arr in agent_series.items():
                bag.write(f"{base}/{name}", f64, stamp, bag.float64(arr[k][i]))
        for e, topic in enumerate(edges):
            bag.write(topic, f64, stamp, bag.float64(coordination[k][e]))
        bag.write("/coopgvf/target/pose", pose_t, stamp, bag.pose(header, target[k], target_q[k]))
        if rigid:
            p, q = target[k], target_q[k]
            tf = T["geometry_msgs/msg/TransformStamped"](
                header=header, child_frame_id=FRAME_TARGET,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
            bag.write("/tf", "tf2_msgs/msg/TFMessage", stamp,
                      T["tf2_msgs/msg/TFMessage"](transforms=[tf]))
        if k in path_at:
            identity = (0.0, 0.0, 0.0, 1.0)
            poses = [bag.pose(header, p, identity) for p in _xyz(inertial[path_at[k]]).tolist()]
            bag.write("/coopgvf/path", "nav_msgs/msg/Path", stamp,
                      T["nav_msgs/msg/Path"](header=header, poses=poses))
        for name, dims, arr in arrays:
            row = arr[k]
            layout = T["std_msgs/msg/MultiArrayLayout"](
                dim=[T["std_msgs/msg/MultiArrayDimension"](
                    label=d, size=int(s), stride=int(np.prod(row.shape[j:], dtype=np.int64)))
                    for j, (d, s) in enumerate(zip(dims[1:], row.shape, strict=True))],
                data_offset=0)
            bag.write(f"/coopgvf/{name}", "std_msgs/msg/Float64MultiArray", stamp,
                      T["std_msgs/msg/Float64MultiArray"](
                          layout=layout, data=np.ascontiguousarray(row, dtype=np.float64).ravel()))


def write_mcap(
    result: SimulationResult,
    path: str | os.PathLike,
    *,
    start_ns: int = 0,
    path_rate: float = DEFAULT_PATH_RATE,
    path_samples: int = PATH_SAMPLES,
    force: bool = False,
    source: str = "",
    managed: bool = True,
) -> Path:
    """Write ``result`` as an MCAP file of ROS 2 messages at ``path`` (see the module's notes).

    Parameters
    ----------
    result
        A run (from :func:`coopgvf.simulate`, or read back with
        :func:`coopgvf.scenario.runner.load_run`); its ``path`` and ``transform`` give the path in
        ``{I}`` (without them no path is written).
    path
        The file to write; its name must end in ``.mcap``. It is written to a temporary name
        beside it and moved onto it, so it is either absent, the old file or the complete new
        one.
    start_ns
        Unix time of ``t = 0``, in nanoseconds (see :func:`parse_start`).
    path_rate
        Paths published per second of run time, 0 for every output time.
    path_samples
        Poses in each path message (at least 2).
    force
        Replace an existing file, only if its folder's manifest lists it unchanged (coopgvf
        wrote it there, :func:`coopgvf.base.output_folder.write_managed`); another file is
        never replaced, with or without ``force``.
    source
        Where the run came from (e.g. its results.nc), recorded in the run record.
    managed
        True: written as a commit that lists the file in its folder's manifest. False: ``path``
        is a new name inside a commit another writer makes (``coopgvf fly``'s flight.mcap),
        and is written there directly.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ExportError
        If an argument is invalid, the run has no samples or times outside the stamps' range,
        or ``path`` exists and may not be replaced.

    Examples
    --------
    >>> import tempfile
    >>> from coopgvf import CooperativeSystem, Ellipse, GuidingField, Unicycle, simulate
    >>> system = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], 0.0, 1.0, "0.2"),
    ...     positions=[[2, 1]], thetas=[0])
    >>> result = simulate(system, 1.0, output_interval=0.1)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_mcap(result, Path(tmp) / "run.mcap")
    ...     out.name, written_by_coopgvf(out)
    ('run.mcap', True)
    """
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from coopgvf.base.atomic import atomic_write

    target = Path(path)
    if target.suffix != ".mcap":
        raise ExportError(f"the output file must end in .mcap, got {str(target)!r}")
    if target.is_dir():
        raise ExportError(f"the output {str(target)!r} is a directory; give a file name")
    if not target.parent.is_dir():
        raise ExportError(f"the output's folder {str(target.parent)!r} does not exist")
    if managed:
        _check_replaceable(target, force)
    if not (isinstance(path_samples, int | np.integer) and path_samples >= 2):
        raise ExportError(f"path_samples must be an integer >= 2, got {path_samples!r}")
    rate = float(path_rate)
    path_indices(np.zeros(1), rate)  # validates the rate
    ns = _stamps(np.asarray(result.t, dtype=float), int(start_ns))
    info = _run_info(result, int(start_ns), rate, source)
    store = get_typestore(getattr(Stores, _STORE))

    def write(tmp_file: Path) -> None:
        folder = Path(tempfile.mkdtemp(dir=tmp_file.parent, prefix=f".{target.name}.bag."))
        try:
            bag_dir = folder / "bag"
            writer = Writer(bag_dir, version=Writer.VERSION_LATEST,
                            storage_plugin=StoragePlugin.MCAP)
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in info.items():
                writer.set_custom_data(f"coopgvf.{key}", value if isinstance(value, str)
                                       else json.dumps(value))
            with writer:
                _write_messages(_Bag(writer, store), result, ns, rate, int(path_samples), info)
            os.replace(bag_dir / "bag.mcap", tmp_file)
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    if not managed:
        return atomic_write(target, write)
    return _write_into(target, lambda p: atomic_write(p, write), force)


def _check_replaceable(target: Path, force: bool) -> None:
    """Before anything is computed: refuse an existing ``target`` that may not be replaced
    (:func:`coopgvf.base.output_folder.check_target`)."""
    from coopgvf.base.output_folder import OutputError, check_target

    try:
        check_target(target, force=force)
    except OutputError as err:
        raise ExportError(str(err).replace("pass --force to replace a file coopgvf wrote",
                                           "pass --force to replace a file coopgvf exported")
                          ) from None


def _write_into(target: Path, produce, force: bool) -> Path:
    """Write ``target`` with ``produce(path)`` as a commit that lists the file in its folder's
    manifest (:func:`coopgvf.base.output_folder.write_managed`), so that a later
    ``run --force`` replaces or removes it with the run's own files and a later export may
    replace it; an existing file the manifest does not list unchanged is never replaced.
    """
    from coopgvf.base.output_folder import OutputError, write_managed

    try:
        return write_managed(target, produce, force=force)
    except OutputError as err:
        raise ExportError(str(err)) from None
