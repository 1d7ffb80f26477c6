"""The simulated system of vehicles: :class:`VehicleSystem` (the engine layer).

A :class:`~coopgvf.engine.system.CooperativeSystem` whose agents have the models of
:mod:`coopgvf.model.vehicles` (integrators with limits, unicycles, fixed-wing aircraft): the state
with the headings, the right-hand side from the vehicle laws, the steady wind of the
fixed-wing agents, and the vehicles' series and feasibility report of a result.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.engine.system import CooperativeSystem
from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance.vehicles import check_models
from coopgvf.model.field import inertial_command
from coopgvf.model.targets import Static
from coopgvf.model.transforms import Rigid2D, Rigid3D
from coopgvf.model.vehicles import (
    SPEED_EPS,
    IntegratorModel,
    VehicleModel,
    VehicleParams,
    field_jacobians,
    field_time_derivative,
    find_violations,
    vehicle_laws,
)
from coopgvf.model.vehicles.wind_triangle import wind_triangle

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["VehicleSystem"]


@dataclass
class VehicleSystem(CooperativeSystem):
    """A :class:`~coopgvf.engine.system.CooperativeSystem` whose agents are vehicles.

    The state is ``y = (zeta, I X_1..I X_N, theta_1..theta_N, psi_a, psi_b, ...)``: the
    headings of the agents that have one (unicycles, fixed-wing aircraft), in agent order,
    after the thetas. :meth:`split` still returns ``(zeta, X, theta)``, so that
    :func:`coopgvf.engine.simulate.simulate` and :func:`coopgvf.engine.assemble.build_result` work
    unchanged; :meth:`headings_of` gives the headings.

    Parameters
    ----------
    vehicles : VehicleModel or sequence of VehicleModel
        One per agent (one model: the same for all); plain integrators by default.
    headings : array_like, shape (N,), optional
        Initial headings, rad (NaN or None: along the field's direction at ``t = 0``);
        ignored for integrators.

    Examples
    --------
    >>> from coopgvf import Circle, GuidingField, Static
    >>> from coopgvf.model.vehicles import UnicycleModel
    >>> sys_ = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
    ...                      positions=[[3.0, 0.0]], thetas=[0.0],
    ...                      vehicles=UnicycleModel(v_max=2.0, turn_rate_max=4.0),
    ...                      headings=[0.0])
    >>> sys_.state_size, sys_.rhs(0.0, sys_.initial_state()).shape
    (7, (7,))
    """

    vehicles: VehicleModel | Sequence[VehicleModel] | None = None
    headings: ArrayLike | None = None
    #: Steady wind, the air's velocity in ``{I}`` (m/s, 3-D): fixed-wing agents then fly the
    #: airspeed and heading that keep their course (:meth:`apply_wind`); None: calm air.
    wind: ArrayLike | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.wind is not None:
            w = np.asarray(self.wind, dtype=float).reshape(-1)
            if w.shape != (3,) or self.dim != 3 or not np.all(np.isfinite(w)):
                raise CoopGVFError(f"wind must be 3 finite numbers (m/s, a 3-D problem), got "
                                   f"{self.wind!r}")
            self.wind = w if np.any(w) else None
        N, n = self.n_agents, self.dim
        models = self.vehicles
        if models is None:
            models = IntegratorModel()
        if isinstance(models, VehicleModel):
            models = [models] * N
        models = tuple(models)
        if len(models) != N:
            raise CoopGVFError(f"vehicles must have {N} entries (one per agent), got {len(models)}")
        for i, m in enumerate(models):
            if not isinstance(m, VehicleModel):
                raise CoopGVFError(
                    f"vehicle of agent {i + 1} must be a VehicleModel, got {type(m).__name__}"
                )
            try:
                m.check_dim(n)
            except CoopGVFError as err:
                raise CoopGVFError(f"agent {i + 1}: {err}") from None
        self.vehicles = models
        self.params = VehicleParams(models)
        if self.avoidance is not None:
            check_models(self.params.code)
        self._heading_index = np.flatnonzero(self.params.steered)
        # initial headings: given, or along the field at t = 0
        zeta0 = self.kinematics.initial_state()
        u0, _ = inertial_command(self.field, self.transform, self.positions, self.thetas, zeta0,
                                 self.kinematics.derivative(0.0, zeta0), 0.0)
        aligned = np.arctan2(u0[:, 1], u0[:, 0])
        if self.headings is None:
            psi0 = aligned
        else:
            psi0 = np.asarray(self.headings, dtype=float).reshape(-1)
            if psi0.shape != (N,):
                raise CoopGVFError(f"headings must have {N} entries, got {psi0.shape[0]}")
            if np.any(np.isinf(psi0)):
                raise CoopGVFError("headings must be finite (or NaN: along the field)")
            psi0 = np.where(np.isnan(psi0), aligned, psi0)
        self.headings = psi0

    # -- layout ---------------------------------------------------------------------------
    @property
    def state_size(self) -> int:
        return super().state_size + len(self._heading_index)

    def initial_state(self) -> NDArray[np.float64]:
        """``y(0) = (zeta0, I X, theta, headings of the steered agents)``."""
        return np.concatenate([super().initial_state(), self.headings[self._heading_index]])

    def split(self, y: NDArray[np.float64]):
        """``(zeta, X (..., N, n), theta (..., N))``, as for a plain system."""
        m, n, N = self.kinematics.state_size, self.dim, self.n_agents
        zeta = y[..., :m]
        x = y[..., m : m + N * n].reshape(y.shape[:-1] + (N, n))
        theta = y[..., m + N * n : m + N * (n + 1)]
        return zeta, x, theta

    def headings_of(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Headings ``(..., N)`` of a state (NaN for agents without one)."""
        start = self.kinematics.state_size + self.n_agents * (self.dim + 1)
        out = np.full(y.shape[:-1] + (self.n_agents,), np.nan)
        out[..., self._heading_index] = y[..., start:]
        return out

    def vehicle_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """The agents' vehicle rows ``(N, 9)`` (the model's code, then
        :meth:`VehicleModel.row`: the layout of :class:`coopgvf.model.compiled.Vehicle`) and the
        wind (or None), for the compiled RK4
        (:func:`coopgvf.engine.compiled_rk4.is_vehicle_system`).

        Examples
        --------
        >>> from coopgvf import Circle, GuidingField, Static
    >>> from coopgvf.model.vehicles import UnicycleModel
        >>> sys_ = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
        ...                      positions=[[3.0, 0.0]], thetas=[0.0],
        ...                      vehicles=UnicycleModel(v_max=2.0))
        >>> rows, wind = sys_.vehicle_rows()
        >>> rows[0, :3].tolist(), wind is None
        ([1.0, 0.0, 2.0], True)
        """
        rows = np.array([(m.code, *m.row()) for m in self.vehicles], dtype=float)
        return rows, self.wind

    # -- the laws -------------------------------------------------------------------------
    def _time_derivative(self, x, theta, zeta, zetadot, t):
        if isinstance(self.kinematics, Static) and isinstance(self.transform, Rigid2D | Rigid3D):
            return np.zeros_like(x)  # a frame at rest adds nothing
        return field_time_derivative(self.field, self.transform, self.kinematics.derivative,
                                     x, theta, zeta, zetadot, t)

    def laws(self, u, chi_theta, coupling, dudx, dudtheta, dudt, psi) -> dict[str, Any]:
        """Every agent's command (:func:`vehicle_laws` with this system's models)."""
        return vehicle_laws(self.params, u, chi_theta, coupling, dudx, dudtheta, dudt, psi)

    def commands(self, t: float, y: NDArray[np.float64],
                 coupling: NDArray[np.float64] | None = None) -> dict[str, Any]:
        """Every agent's command at state ``y`` (see :meth:`laws`), plus ``zetadot``.

        ``coupling`` (shape ``(N,)``) is ``k_c c_i``; by default the consensus of the
        formation over the true thetas (the communication engine gives its own, from the
        messages each agent holds).
        """
        zeta, x, theta = self.split(y)
        psi = self.headings_of(y)
        zetadot = self.kinematics.derivative(t, zeta)
        if coupling is None:
            coupling = np.zeros(self.n_agents)
            if self.formation is not None and self.k_c:
                coupling = self.k_c * self.formation.consensus(theta)
        u, chi_theta, dudx, dudth = field_jacobians(self.field, self.transform, x, theta, zeta,
                                                   zetadot, t)
        dudt = self._time_derivative(x, theta, zeta, zetadot, t)
        out = self.laws(u, chi_theta, coupling, dudx, dudth, dudt, psi)
        if self.wind is not None:
            self.apply_wind(out)
        if self.avoidance is not None:
            xdot, omega, status = self.avoid(t, x, zeta, zetadot, out["xdot"],
                                             params=self.params, psi=psi, omega=out["omega"])
            moved = self.params.steered & (status != 0)
            out["speed"] = np.where(moved, np.sqrt(np.sum(xdot * xdot, axis=-1)), out["speed"])
            out["xdot"], out["omega"], out["avoidance_status"] = xdot, omega, status
        out["zetadot"] = zetadot
        out["u"] = u
        return out

    def apply_wind(self, out: dict[str, Any]) -> None:
        """Fly the fixed-wing agents' commands in the steady wind ``w`` (in place).

        The law's horizontal velocity ``V_h e`` (``e`` along the course ``psi``) is taken as
        the ground velocity wanted; the aircraft flies the airspeed of the wind triangle,
        ``V_a = sat(sqrt(|V_h e - w_h|^2 + hdot^2), v_min, v_max)``, with the heading that
        keeps its course, so that its ground velocity (air velocity plus wind) is
        ``G e + (0, 0, hdot + w_z)``, ``G = w_h.e + sqrt(V_ah^2 - (w_h x e)^2)``: ``V_h``
        itself unless the airspeed saturates. ``out["airspeed"]`` gets ``V_a``, the roll
        ``atan(omega G / (g0 cos(psi - psi_a)))`` (the coordinated turn in wind), limited to
        the bank limit. The formulas: :func:`coopgvf.model.vehicles.wind_triangle.wind_triangle`.
        """
        p = self.params
        fw = p.fixed_wing
        w = np.asarray(self.wind, dtype=float)
        xdot, climb = out["xdot"], np.where(fw, out["climb"], 0.0)
        vh = np.sqrt(np.maximum(np.where(fw, out["speed"], 0.0) ** 2 - climb**2, 0.0))
        tri = wind_triangle(vh, out["psi"], climb, np.where(fw, out["omega"], 0.0), w, p.v_lo,
                            p.v_hi, p.g0)
        g, e = tri.ground_speed, tri.e
        xdot[:, 0] = np.where(fw, g * e[:, 0], xdot[:, 0])
        xdot[:, 1] = np.where(fw, g * e[:, 1], xdot[:, 1])
        xdot[:, 2] = np.where(fw, climb + w[2], xdot[:, 2])
        out["roll"] = np.where(fw, np.clip(tri.roll, -p.bank, p.bank), out["roll"])
        out["airspeed"] = np.where(fw, tri.airspeed, np.nan)

    def avoidance_status(self, t: float, y: NDArray[np.float64]) -> NDArray[np.int64]:
        """Each agent's filter status at state ``y`` (0 unchanged, 1 changed, 2 infeasible)."""
        return self.commands(t, y)["avoidance_status"]

    def rhs(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dy/dt``: the target, every agent's motion, theta and the headings."""
        return self.state_rate(self.commands(t, y))

    def state_rate(self, commands: dict[str, Any]) -> NDArray[np.float64]:
        """``dy/dt`` from the :meth:`commands` at a state."""
        c = commands
        return np.concatenate([c["zetadot"], c["xdot"].ravel(), c["thetadot"],
                               c["omega"][self._heading_index]])

    # -- feasibility ----------------------------------------------------------------------
    def demand(self, t: float, y: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """What each agent would need once converged, at its current ``theta``.

        At the path point ``X* = F^-1(f(theta_i), zeta, t)`` moving with the ideal
        ``thetadot = s`` (no coordination): the speed ``|u*|`` (for a constant-speed vehicle,
        the least speed that keeps up with the path, ``min_{l >= 0} |a + l b|`` with ``a``
        the velocity of the point fixed in {P} and ``b = u* - a``), the turn rate
        ``psidot*`` of the field's direction along that motion (the motion of a
        constant-speed vehicle being scaled to its speed), the climb rate ``u*_z`` and the
        bank ``atan(V psidot* / g0)`` of the coordinated turn.

        In a :attr:`wind`, a fixed-wing agent of commanded airspeed flies the ground velocity
        ``u*`` through the air at ``u* - w`` (:meth:`apply_wind`, the wind triangle of
        :func:`coopgvf.model.vehicles.wind_triangle.wind_triangle`): its speed demand is the
        airspeed
        ``|u* - w|`` (what ``v_min``/``v_max`` bound), its climb-rate demand the climb
        through the air ``u*_z - w_z`` and its bank that of the coordinated turn in wind,
        ``atan(|psidot*| G / (g0 cos(psi* - psi_a)))`` with the horizontal ground speed
        ``G = |u*_h|`` (at the saturated airspeed, as flown) and the air heading ``psi_a``
        (``cos`` at least 0.5, as in :meth:`apply_wind`). The turn-rate demand stays the
        course's rate. Constant-speed agents (a fixed-wing with a constant ``speed``
        included) keep their calm-air demands: :meth:`apply_wind` flies their constant speed
        over the ground.

        Returns
        -------
        dict of ndarray, shape (N,)
            ``speed``, ``turn_rate``, ``climb_rate`` (NaN in 2-D), ``bank`` (NaN but for
            fixed-wing agents).
        """
        zeta, _, theta = self.split(y)
        zetadot = self.kinematics.derivative(t, zeta)
        tf, fld, p = self.transform, self.field, self.params
        x_star = tf.inverse(fld.path.evaluate(theta), zeta, t)
        u, _, dudx, dudth = field_jacobians(fld, tf, x_star, theta, zeta, zetadot, t)
        dudt = self._time_derivative(x_star, theta, zeta, zetadot, t)
        norm = np.sqrt(np.sum(u * u, axis=-1))
        safe = np.maximum(norm, SPEED_EPS)
        const = self.params.const
        scale = np.where(const, self.params.v_const / safe, 1.0)
        xdot = u * scale[:, None]
        thetadot = fld.sign * scale
        udot = np.einsum("...ij,...j->...i", dudx, xdot) + dudth * thetadot[:, None] + dudt
        uh2 = u[:, 0] ** 2 + u[:, 1] ** 2
        turn = (u[:, 0] * udot[:, 1] - u[:, 1] * udot[:, 0]) / (uh2 + SPEED_EPS**2)
        speed = norm
        if np.any(const):
            a = tf.to_inertial(x_star, zeta, zetadot, np.zeros_like(x_star), t)
            b = u - a
            lam = np.maximum(0.0, -np.sum(a * b, axis=-1) / np.maximum(np.sum(b * b, -1),
                                                                        SPEED_EPS**2))
            keep_up = np.sqrt(np.sum((a + lam[:, None] * b) ** 2, axis=-1))
            speed = np.where(const, keep_up, norm)
        v = np.where(const, p.v_const, np.clip(norm, p.v_lo, p.v_hi))
        climb = u[:, 2] if self.dim == 3 else np.full(len(norm), np.nan)
        bank = np.where(p.fixed_wing, np.arctan(v * np.abs(turn) / p.g0), np.nan)
        if self.wind is not None:  # the fixed-wing flies u* through the air: u* - w
            flies = p.fixed_wing & ~const
            climb_air = u[:, 2] - self.wind[2]
            tri = wind_triangle(np.sqrt(uh2), np.arctan2(u[:, 1], u[:, 0]), climb_air, turn,
                                self.wind, p.v_lo, p.v_hi, p.g0)
            speed = np.where(flies, tri.airspeed_needed, speed)
            climb = np.where(flies, climb_air, climb)
            bank = np.where(flies, np.abs(tri.roll), bank)
        return {"speed": speed, "turn_rate": turn, "climb_rate": climb, "bank": bank}

    def finish_result(self, result: SimulationResult, y: NDArray[np.float64]) -> None:
        """Add the vehicles' time series and the feasibility report to ``result``.

        Called by :func:`coopgvf.engine.assemble.build_result`. ``result.extra`` gains, per agent:
        ``heading``, ``speed``, ``speed_command``, ``turn_rate_command``, ``roll_command``,
        ``climb_rate_command``, ``field_speed`` and the demands (``demand_speed``,
        ``demand_turn_rate``, ``demand_climb_rate``, ``demand_bank``); ``result.attrs``
        gains ``vehicle_models``, ``feasible``, ``infeasible_first`` and ``infeasibilities``.
        A :class:`UserWarning` reports an infeasible run.
        """
        t = np.asarray(result.t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), self.state_size)
        names = ("heading", "speed", "speed_command", "turn_rate_command", "roll_command",
                 "climb_rate_command", "field_speed", "demand_speed", "demand_turn_rate",
                 "demand_climb_rate", "demand_bank")
        series = {k: np.full((len(t), self.n_agents), np.nan) for k in names}
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            for k in range(len(t)):
                if not np.all(np.isfinite(y[k])):
                    continue
                try:
                    c = self.commands(float(t[k]), y[k])
                    d = self.demand(float(t[k]), y[k])
                except CoopGVFError:
                    continue
                _store_commands(series, k, c)
                series["demand_speed"][k] = d["speed"]
                series["demand_turn_rate"][k] = d["turn_rate"]
                series["demand_climb_rate"][k] = d["climb_rate"]
                series["demand_bank"][k] = d["bank"]
        for name in names:
            result.extra[name] = (("time", "agent"), series[name], {"units": _UNITS[name]})
        dem = {"speed": series["demand_speed"], "turn_rate": series["demand_turn_rate"],
               "climb_rate": series["demand_climb_rate"], "bank": series["demand_bank"]}
        found = find_violations(self.params, self.dim, t, dem)
        result.attrs["vehicle_models"] = ",".join(m.kind for m in self.vehicles)
        result.attrs["feasible"] = not found
        result.attrs["infeasible_first"] = found[0] if found else None
        result.attrs["infeasibilities"] = found
        if found:
            first = found[0]
            label = f"{result.name}: " if result.name else ""
            more = f" ({len(found) - 1} more in summary.json)" if len(found) > 1 else ""
            warnings.warn(
                f"{label}infeasible: agent {first['agent']} from t = {first['t']:.3g} s: "
                f"{first['reason']} (needs {first['value']:.3g} {first['unit']}, limit "
                f"{first['limit']:.3g} {first['unit']}, for {first['duration']:.3g} s, longer "
                f"than the grace period of {self.params.grace[first['agent'] - 1]:g} s){more}",
                UserWarning,
                stacklevel=2,
            )


    def record_commands(self, result: SimulationResult, y: NDArray[np.float64],
                        coupling: NDArray[np.float64]) -> None:
        """Replace the command series of ``result.extra`` by those at the couplings applied.

        :meth:`finish_result` evaluates the commands with the formation's consensus over the
        true thetas; a run whose agents heard each other through messages
        (:func:`coopgvf.engine.communication.simulate_with_communication`) applied ``coupling``
        (``k_c c_i`` per sample and agent, shape ``(T, N)``) instead: the turn-rate and roll
        commands depend on it. The demands and the feasibility report do not.
        """
        t = np.asarray(result.t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), self.state_size)
        series = {k: np.full((len(t), self.n_agents), np.nan) for k in _COMMAND_SERIES}
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            for k in range(len(t)):
                if not np.all(np.isfinite(y[k])):
                    continue
                try:
                    c = self.commands(float(t[k]), y[k], np.asarray(coupling[k], dtype=float))
                except CoopGVFError:
                    continue
                _store_commands(series, k, c)
        for name in _COMMAND_SERIES:
            result.extra[name] = (("time", "agent"), series[name], {"units": _UNITS[name]})


#: The series of :meth:`VehicleSystem.finish_result` taken from the commands, and all units.
_COMMAND_SERIES = ("heading", "speed", "speed_command", "turn_rate_command", "roll_command",
                   "climb_rate_command", "field_speed")
_UNITS = {"heading": "rad", "speed": "m/s", "speed_command": "m/s",
          "turn_rate_command": "rad/s", "roll_command": "rad", "climb_rate_command": "m/s",
          "field_speed": "m/s", "demand_speed": "m/s", "demand_turn_rate": "rad/s",
          "demand_climb_rate": "m/s", "demand_bank": "rad"}


def _store_commands(series: dict[str, NDArray], k: int, c: dict[str, Any]) -> None:
    """Sample ``k`` of the command series from the :meth:`VehicleSystem.commands` ``c``."""
    series["heading"][k] = c["psi"]
    series["speed"][k] = np.sqrt(np.sum(c["xdot"] ** 2, axis=-1))
    series["speed_command"][k] = c["speed"]
    series["turn_rate_command"][k] = c["omega"]
    series["roll_command"][k] = c["roll"]
    series["climb_rate_command"][k] = c["climb"]
    series["field_speed"][k] = c["field_speed"]
