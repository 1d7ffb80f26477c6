"""One JSBSim aircraft: a silent :class:`jsbsim.FGFDMExec`, trimmed, and what it measures.

JSBSim is quiet and leaves nothing behind here: its log goes to a logger of ours before the
first ``FGFDMExec`` (nothing is printed; the text of a warning explains a trim failure), its
debug level is 0; its output path is a private temporary
folder set *before* ``load_model`` (c172x declares a CSV output that ``load_model`` would
otherwise create in the working folder), output is disabled after, and the folder is removed
by :meth:`JSBSimAircraft.close`.

Conventions. JSBSim's attitude is the aerospace one: ``phi`` positive right wing down,
``theta`` positive nose up, ``psi`` the true heading from north, clockwise. The project's
heading and course are from ``x`` = east, counter-clockwise: ``psi_project = pi/2 - psi``.
Positions and velocities come in ``{I}``, the ENU frame of
:class:`~coopgvf.model.geodesy.LocalFrame`,
from JSBSim's ECEF position and velocity (rotated into ``{I}`` by pymap3d's rotation).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.geodesy import LocalFrame

__all__ = [
    "FT",
    "TURBULENCE",
    "JSBSimAircraft",
    "Measurement",
    "available_aircraft",
]

#: One foot, m.
FT = 0.3048
#: JSBSim's turbulence settings per ``[environment] turbulence``: the MIL-F-8785C (Dryden)
#: model (``atmosphere/turb-type = 3``), with the standard's probability of exceedance
#: (``severity`` index 3: 1e-2 "light", 4: 1e-3 "moderate", 6: 1e-5 "severe") and its wind
#: speed at 20 ft (15, 30 and 45 kt), used below 1000 ft above ground.
TURBULENCE: dict[str, tuple[int, float]] = {"none": (0, 0.0), "light": (3, 15.0),
                                            "moderate": (4, 30.0), "severe": (6, 45.0)}
_KT = 1852.0 / 3600.0
#: The properties :meth:`JSBSimAircraft.measure` and :meth:`JSBSimAircraft.attitude` read.
_READ = ("position/ecef-x-ft", "position/ecef-y-ft", "position/ecef-z-ft",
         "velocities/ecef-x-fps", "velocities/ecef-y-fps", "velocities/ecef-z-fps",
         "position/lat-geod-deg", "position/long-gc-deg", "attitude/phi-rad",
         "attitude/theta-rad", "attitude/psi-rad", "velocities/vt-fps", "velocities/p-rad_sec",
         "velocities/q-rad_sec", "velocities/r-rad_sec", "aero/beta-rad",
         "velocities/v-down-fps", "aero/alpha-rad")



@cache
def _jsbsim():
    """Import jsbsim once, its log routed to :data:`_LOG` (nothing printed, no banner)."""
    import jsbsim

    class _Collect(jsbsim.FGLogger):
        """Keeps the text of JSBSim's warnings and errors (the last 50) for our messages."""

        def __init__(self):
            super().__init__()
            self.level, self.parts = 0, []

        def set_level(self, level):
            self.level, self.parts = int(level), []

        def file_location(self, filename, line):
            pass

        def message(self, message):
            self.parts.append(message)

        def format(self, format):
            pass

        def flush(self):
            text = " ".join("".join(self.parts).split())
            if self.level >= int(jsbsim.LogLevel.WARN) and text:
                _LOG.append(text)
                del _LOG[:-50]
            self.parts = []

    logger = _Collect()
    jsbsim.set_logger(logger)
    _KEEP.append(logger)  # JSBSim holds a pointer to it: keep it alive
    return jsbsim


#: JSBSim's recent warnings and errors (see :func:`_jsbsim`), newest last.
_LOG: list[str] = []
_KEEP: list = []


def available_aircraft() -> tuple[str, ...]:
    """The aircraft models shipped with the installed jsbsim (``aircraft/<name>/<name>.xml``).

    Examples
    --------
    >>> "c172x" in available_aircraft()
    True
    """
    root = Path(_jsbsim().get_default_root_dir()) / "aircraft"
    return tuple(sorted((p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file()),
                        key=str.lower))


def check_aircraft(name: str, label: str = "aircraft") -> str:
    """``name`` if it is a shipped aircraft, else a :class:`CoopGVFError` listing them."""
    names = available_aircraft()
    if name not in names:
        raise CoopGVFError(
            f"{label}: unknown JSBSim aircraft {name!r}; the installed jsbsim ships: "
            f"{', '.join(names)}"
        )
    return name


@dataclass(frozen=True)
class Measurement:
    """What the aircraft's sensors give at one instant (the loop's only input).

    ``position`` and ``velocity`` (GNSS: ground velocity) in ``{I}`` (m, m/s); ``roll``,
    ``pitch`` (rad, aerospace signs: right wing down, nose up) and ``heading`` (rad, the
    project's convention: from east, counter-clockwise); ``airspeed`` (true airspeed, m/s);
    body rates ``p, q, r`` (rad/s); ``beta`` (sideslip, rad: the sideslip vane or the lateral
    accelerometer); ``alpha`` (angle of attack, rad: the angle-of-attack vane of an air-data
    boom).
    """

    t: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    roll: float
    pitch: float
    heading: float
    airspeed: float
    p: float
    q: float
    r: float
    beta: float
    latitude: float
    longitude: float
    alpha: float = 0.0


class JSBSimAircraft:
    """One aircraft in JSBSim, started trimmed in level flight with its engine running.

    Parameters
    ----------
    aircraft : str
        A model shipped with jsbsim (:func:`available_aircraft`), e.g. ``"c172x"``.
    frame : LocalFrame
        ``{I}``: the ENU frame at the scenario's origin.
    position : array_like, shape (3,)
        Initial position in ``{I}``, m (``z`` is the height above the origin's altitude).
    heading : float
        Initial heading, rad, from east, counter-clockwise (in calm air, the course).
    airspeed : float
        Initial true airspeed, m/s.
    rate : float
        JSBSim's integration rate, Hz (120 by default, JSBSim's own).
    wind : array_like, shape (3,)
        Steady wind, the air's velocity in ``{I}`` (east, north, up), m/s.
    turbulence : str
        ``"none"``, ``"light"``, ``"moderate"`` or ``"severe"`` (:data:`TURBULENCE`).
    seed : int
        Seed of JSBSim's turbulence generator.
    label : str
        Names the aircraft in messages (``"agent 2"``).

    Raises
    ------
    CoopGVFError
        Unknown aircraft (the message lists the shipped ones), or a trim failure naming the
        aircraft, the speed and the altitude.
    """

    def __init__(self, aircraft: str, frame: LocalFrame, position: ArrayLike, heading: float,
                 airspeed: float, *, rate: float = 120.0, wind: ArrayLike = (0.0, 0.0, 0.0),
                 turbulence: str = "none", seed: int = 0, label: str = "aircraft"):
        jsbsim = _jsbsim()
        check_aircraft(aircraft, label)
        if turbulence not in TURBULENCE:
            raise CoopGVFError(f"turbulence must be one of {', '.join(TURBULENCE)}, "
                               f"got {turbulence!r}")
        self.name, self.frame, self.label = aircraft, frame, label
        self._tmp = tempfile.mkdtemp(prefix="coopgvf-jsbsim-")
        fdm = jsbsim.FGFDMExec(None)
        try:
            fdm.set_debug_level(0)
            fdm.set_output_path(self._tmp)
            fdm.load_model(aircraft)
            fdm.disable_output()
            fdm.set_dt(1.0 / float(rate))
            pos = np.asarray(position, dtype=float)
            lat, lon, alt = frame.to_geodetic(pos)
            self.lat0, self.lon0 = float(lat), float(lon)
            fdm["ic/lat-geod-deg"] = float(lat)
            fdm["ic/long-gc-deg"] = float(lon)
            fdm["ic/h-sl-ft"] = float(alt) / FT
            fdm["ic/psi-true-deg"] = math.degrees(math.pi / 2 - float(heading)) % 360.0
            fdm["ic/vt-fps"] = float(airspeed) / FT
            fdm["ic/gamma-deg"] = 0.0
            fdm.run_ic()
            fdm["propulsion/set-running"] = -1
            fdm["fcs/mixture-cmd-norm"] = 1.0
            _LOG.clear()
            try:  # in calm air: JSBSim's full trim fails in a crosswind ("rdot")
                fdm["simulation/do_simple_trim"] = 1
            except jsbsim.TrimFailureError as err:
                why = "; ".join([str(err).strip() or "trim failed", *_LOG[-2:]])
                raise CoopGVFError(
                    f"{label}: JSBSim cannot trim {aircraft!r} in level flight at "
                    f"{float(airspeed):g} m/s airspeed and {float(alt):.1f} m altitude "
                    f"({why}); choose a speed inside its envelope (initial_speed, or v_min "
                    "and v_max)"
                ) from None
            w = frame.enu_to_local_vector(self.lat0, self.lon0, np.asarray(wind, dtype=float))
            if np.any(w):
                self._start_in_wind(fdm, w)
            severity, w20 = TURBULENCE[turbulence]
            if severity:
                fdm["atmosphere/randomseed"] = int(seed)
                fdm["atmosphere/turb-type"] = 3
                fdm["atmosphere/turbulence/milspec/severity"] = severity
                fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20 * _KT / FT
        except BaseException:
            self._fdm = fdm
            self.close()
            raise
        self._fdm = fdm
        self._bind(fdm)
        self.dt = fdm.get_delta_t()
        #: The trim: throttle, pitch (rad), airspeed (m/s), aileron and rudder commands.
        self.trim_throttle = float(fdm["fcs/throttle-cmd-norm"])
        self.trim_pitch = float(fdm["attitude/theta-rad"])
        self.trim_airspeed = float(fdm["velocities/vt-fps"]) * FT
        self.trim_aileron = float(fdm["fcs/aileron-cmd-norm"])
        self.trim_rudder = float(fdm["fcs/rudder-cmd-norm"])

    @staticmethod
    def _start_in_wind(fdm, w: NDArray[np.float64]) -> None:
        """Start again from the calm-air trim, in the wind ``w`` (local east, north, up).

        In a uniform steady wind the motion relative to the air is that of calm air, so the
        calm trim (attitude, angles of attack and sideslip, controls, engine) is the trim in
        wind: the initial conditions are set again with the same air-relative state and the
        wind (``ic/vw-dir-deg`` is the direction the air moves to, clockwise from north), and
        the trimmed controls are kept: the same attitude, and the ground velocity the calm
        trim's plus the wind.
        """
        att = [fdm[k] for k in ("attitude/psi-rad", "attitude/theta-rad", "attitude/phi-rad")]
        # in calm air the ground velocity is the air velocity; in wind it is that plus w
        ned = [fdm[k] for k in ("velocities/v-north-fps", "velocities/v-east-fps",
                                "velocities/v-down-fps")]
        fdm["ic/vw-mag-fps"] = math.hypot(w[0], w[1]) / FT
        fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(w[0], w[1])) % 360.0
        fdm["ic/psi-true-rad"], fdm["ic/theta-rad"], fdm["ic/phi-rad"] = att
        fdm["ic/vn-fps"] = ned[0] + w[1] / FT
        fdm["ic/ve-fps"] = ned[1] + w[0] / FT
        fdm["ic/vd-fps"] = ned[2]
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["atmosphere/wind-down-fps"] = -w[2] / FT
        got = (fdm["atmosphere/wind-east-fps"] * FT, fdm["atmosphere/wind-north-fps"] * FT)
        if not np.allclose(got, w[:2], atol=1e-6):  # pragma: no cover - a JSBSim change
            raise CoopGVFError(f"JSBSim took the wind {w[:2]} as {got}")

    def _bind(self, fdm) -> None:
        """Resolve, once, the property nodes read and written at every step: a node's
        ``get_double_value`` costs about a tenth of ``fdm[name]``'s look-up by name (and its
        ``set_double_value`` a fifteenth), and the loop reads or writes about 40 a step."""
        node = fdm.get_property_manager().get_node
        self._get = {name: node(name).get_double_value for name in _READ}
        set_ail, set_ele, set_rud, set_thr = (node(f"fcs/{c}-cmd-norm").set_double_value
                                              for c in ("aileron", "elevator", "rudder",
                                                        "throttle"))

        def controls(aileron: float, elevator: float, rudder: float, throttle: float) -> None:
            set_ail(aileron)
            set_ele(elevator)
            set_rud(rudder)
            set_thr(throttle)

        self._controls = controls
        self._run = fdm.run
        g = self._get
        att = tuple(g[k] for k in ("attitude/phi-rad", "attitude/theta-rad",
                                   "velocities/vt-fps", "velocities/p-rad_sec",
                                   "velocities/q-rad_sec", "aero/beta-rad",
                                   "velocities/v-down-fps"))

        def attitude() -> tuple[float, float, float, float, float, float, float]:
            phi, theta, vt, p, q, beta, vd = att
            return phi(), theta(), vt() * FT, p(), q(), beta(), -vd() * FT

        self._attitude = attitude

    # -- the simulator ---------------------------------------------------------------------
    @property
    def t(self) -> float:
        """JSBSim's time since the trim, s."""
        return float(self._fdm.get_sim_time())

    def controls(self, aileron: float, elevator: float, rudder: float, throttle: float) -> None:
        """Set the normalised commands (aileron positive rolls right, elevator positive
        pitches nose down, rudder positive yaws nose left, throttle in [0, 1])."""
        self._controls(aileron, elevator, rudder, throttle)

    def step(self) -> None:
        """Advance JSBSim by one of its steps (``dt``)."""
        if not self._run():
            raise CoopGVFError(f"{self.label}: JSBSim stopped at t = {self.t:.3f} s")

    def measure(self) -> Measurement:
        """What the sensors read now."""
        g = self._get
        ecef = (g["position/ecef-x-ft"]() * FT, g["position/ecef-y-ft"]() * FT,
                g["position/ecef-z-ft"]() * FT)
        vel = (g["velocities/ecef-x-fps"]() * FT, g["velocities/ecef-y-fps"]() * FT,
               g["velocities/ecef-z-fps"]() * FT)
        return Measurement(
            t=self._fdm.get_sim_time(), position=self.frame.ecef_to_enu(ecef),
            velocity=self.frame.ecef_vector_to_enu(vel),
            roll=g["attitude/phi-rad"](), pitch=g["attitude/theta-rad"](),
            heading=math.pi / 2 - g["attitude/psi-rad"](),
            airspeed=g["velocities/vt-fps"]() * FT, p=g["velocities/p-rad_sec"](),
            q=g["velocities/q-rad_sec"](), r=g["velocities/r-rad_sec"](),
            beta=g["aero/beta-rad"](), latitude=g["position/lat-geod-deg"](),
            longitude=g["position/long-gc-deg"](), alpha=g["aero/alpha-rad"](),
        )

    def attitude(self) -> tuple[float, float, float, float, float, float, float]:
        """What the autopilot reads at every JSBSim step, cheaply: ``(roll, pitch,
        airspeed, p, q, beta, hdot)`` (rad, rad, m/s, rad/s, rad/s, rad, m/s; signs as in
        :class:`Measurement`; ``hdot`` the local vertical speed)."""
        return self._attitude()

    def true_wind(self) -> NDArray[np.float64]:
        """JSBSim's total wind (steady and turbulence) in ``{I}``, m/s: for tests only; the
        guidance never reads it."""
        fdm = self._fdm
        lat, lon = fdm["position/lat-geod-deg"], fdm["position/long-gc-deg"]
        return self.frame.local_to_enu_vector(lat, lon,
                                              fdm["atmosphere/total-wind-east-fps"] * FT,
                                              fdm["atmosphere/total-wind-north-fps"] * FT,
                                              -fdm["atmosphere/total-wind-down-fps"] * FT)

    def __getitem__(self, name: str) -> float:
        """A JSBSim property (read only), e.g. ``aircraft["aero/alpha-rad"]``."""
        return float(self._fdm[name])

    def close(self) -> None:
        """Release JSBSim and remove its private output folder."""
        # the bound nodes and methods hold JSBSim too
        self._fdm = self._run = self._get = self._controls = self._attitude = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self) -> JSBSimAircraft:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "_tmp", None) is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
