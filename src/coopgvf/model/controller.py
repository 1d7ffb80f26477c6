"""The guidance law of one agent, for use on board at a fixed rate (outside the simulator).

A :class:`Controller` holds one agent's vehicle model, the field, the target's model and the
agent's links; :meth:`Controller.command` turns what the agent knows at a control tick — the
time, its own state, the target's state and its neighbours' ``theta`` — into the command of
its vehicle, and advances its own ``theta`` by one fixed step::

    ctrl = load_scenario("paper-2d-unicycle").controller(1, rate=50.0)  # or Controller.from_system
    cmd = ctrl.command(t, [x, y, psi], zeta, {2: theta_2})
    cmd.speed, cmd.turn_rate      # unicycle: speed and heading rate
    cmd.roll, cmd.climb_rate      # fixed-wing: bank and climb rate (and cmd.speed: airspeed)
    cmd.velocity                  # integrator: the inertial velocity
    cmd.theta                     # the updated theta, to broadcast

With an ``[avoidance]`` section (the controller's ``avoidance``) the command goes through the
safety filter of the simulator (:func:`coopgvf.model.avoidance.vehicles.filter_commands`) with
the other agents' positions (and a unicycle's heading) given as ``neighbours``::

    cmd = ctrl.command(t, [x, y, psi], zeta, {2: theta_2}, neighbours=[[x2, y2, psi2]])
    cmd.filter_status             # 0 kept, 1 changed, 2 infeasible (the fallback)

It computes exactly what :class:`coopgvf.engine.vehicle_system.VehicleSystem` integrates (the tests
compare
the two at the same states). For the common case — a closed-form path
(:class:`~coopgvf.model.paths.TrigPath`) on a rigid frame, a target whose kinematics are
:class:`~coopgvf.model.targets.Static`, :class:`~coopgvf.model.targets.Unicycle`,
:class:`~coopgvf.model.targets.Aircraft` or :class:`~coopgvf.model.targets.Prescribed` — one
command is one call of the compiled core (C, :mod:`coopgvf.model.compiled`, shared with the RK4
kernel) plus the target's inputs at ``t`` and ``t +- h``: a few microseconds; any other problem,
or an install without the compiled core (no C compiler), goes through the vectorised numpy code
of the simulator (about a millisecond).

``target_state`` is the target's state ``zeta`` (its rate then comes from the target's
model), or ``(zeta, zetadot)``, or ``(zeta, zetadot, zetaddot)`` when the second derivative is
measured too (then the target's model is not used at all).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance import Avoidance
from coopgvf.model.avoidance.onboard import OnboardFilter, neighbour_rows
from coopgvf.model.compiled import (
    IN_SLOT,
    Flag,
    In,
    Nbr,
    Out,
    Target,
    Vehicle,
    library,
    parameter_sets,
    untyped,
)
from coopgvf.model.field import GuidingField
from coopgvf.model.paths.trig import TrigPath
from coopgvf.model.rotations import PITCH_MARGIN, euler_rates_zyx
from coopgvf.model.targets import (
    AbstractKinematics,
    Aircraft,
    Prescribed,
    Static,
    TimeFunction,
    Unicycle,
)
from coopgvf.model.transforms import AbstractTransform, Rigid2D, Rigid3D
from coopgvf.model.vehicles import (
    TIME_STEP,
    IntegratorModel,
    VehicleModel,
    VehicleParams,
    field_jacobians,
    field_time_derivative,
    vehicle_laws,
)

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = ["Command", "Controller", "target_rate"]

# offsets of the compiled command's rows as module globals (read on every call)
_X, _PSI, _THETA, _FLAGS = In.X, In.PSI, In.THETA, In.FLAGS
_ZETA, _ZETADOT, _ZDD = In.ZETA, In.ZETADOT, In.ZDD
_ZDS_PLUS, _ZDS_MINUS = In.ZDS_PLUS, In.ZDS_MINUS
_FLAG_ZETADOT, _FLAG_ZDD = Flag.ZETADOT, Flag.ZDD
_XDOT, _SPEED, _OMEGA, _ROLL = Out.XDOT, Out.SPEED, Out.OMEGA, Out.ROLL
_CLIMB, _PSI_D, _THETADOT = Out.CLIMB, Out.PSI_D, Out.THETADOT


class Command(NamedTuple):
    """One agent's command at one tick.

    ``velocity`` is the inertial velocity the command produces (the command itself for an
    integrator); ``speed`` the commanded speed (airspeed of a fixed-wing); ``turn_rate`` the
    heading-rate command ``omega`` (NaN for an integrator); ``roll`` and ``climb_rate`` the
    fixed-wing's bank and climb commands (NaN otherwise); ``heading`` the field's direction
    ``psi_d``; ``thetadot`` and ``theta`` (after the step) the virtual coordinate;
    ``filter_status`` the safety filter's (0 the field's command kept, or no filter; 1 changed;
    2 infeasible, the fallback).
    """

    velocity: NDArray[np.float64]
    speed: float
    turn_rate: float
    roll: float
    climb_rate: float
    heading: float
    thetadot: float
    theta: float
    filter_status: int = 0


# ----------------------------------------------------------------------------- fast inputs


def _scalar(fn: TimeFunction) -> Callable[[float], float]:
    """A fast scalar evaluator of a function of time (number, formula or callable)."""
    if fn.is_constant:
        value = fn(0.0)
        return lambda t: value
    if fn.formula is not None:
        return fn.formula.scalar()
    return lambda t: float(fn(t))


def target_rate(kinematics: AbstractKinematics) -> Callable[[float, ArrayLike], NDArray]:
    """``zetadot = rate(t, zeta)``: the target's kinematics, fast for the built-in targets.

    Equal to ``kinematics.derivative`` (to round-off); falls back to it for other targets.

    Examples
    --------
    >>> tgt = Unicycle([0.0, 0.0], 0.0, speed=1.0, turn_rate="0.5*sin(t)")
    >>> rate = target_rate(tgt)
    >>> bool(np.allclose(rate(1.0, [0.0, 0.0, 0.3]), tgt.derivative(1.0, [0.0, 0.0, 0.3])))
    True
    """
    if isinstance(kinematics, Static):
        zeros = np.zeros(kinematics.state_size)
        return lambda t, zeta: zeros.copy()
    if isinstance(kinematics, Unicycle):
        v, w = _scalar(kinematics.speed), _scalar(kinematics.turn_rate)

        def unicycle(t, zeta):
            speed, psi = v(t), zeta[2]
            return np.array([speed * math.cos(psi), speed * math.sin(psi), w(t)])

        return unicycle
    if isinstance(kinematics, Aircraft):
        lib = library()
        if lib is None:
            return kinematics.derivative
        fns = [_scalar(f) for f in (*kinematics.body_velocity, *kinematics.body_rates)]
        limit = np.pi / 2 - PITCH_MARGIN
        z, inputs = np.empty(6), np.empty(6)
        pointers = (z.ctypes.data, inputs.ctypes.data)
        call = lib.coopgvf_target_rate

        def aircraft(t, zeta):
            z[:] = zeta
            for k, f in enumerate(fns):
                inputs[k] = f(t)
            out = np.empty(6)
            if call(Target.AIRCRAFT, *pointers, limit, out.ctypes.data):
                euler_rates_zyx(z[3:6], inputs[3:6])  # raises AttitudeSingularityError
            return out

        return aircraft
    if isinstance(kinematics, Prescribed):
        rates = [f.scalar() for f in kinematics._rates]
        return lambda t, zeta: np.array([f(t) for f in rates])
    return kinematics.derivative


# ----------------------------------------------------------------------------- the API


class Controller:
    """The guidance law of one agent, evaluated at a fixed rate on board.

    Parameters
    ----------
    field : GuidingField
        The field in the target's frame.
    kinematics : AbstractKinematics
        The target's model (its rate when not measured, and the frame).
    vehicle : VehicleModel, optional
        The agent's model (a plain integrator by default).
    transform : AbstractTransform, optional
        ``{I} -> {P}`` (the target's rigid frame by default).
    neighbours : sequence of (int, float, float)
        ``(j, Delta_ij, a_ij)`` per neighbour ``j`` (agent numbers from 1): the consensus term
        is ``c_i = -sum_j a_ij (theta_i - theta_j - Delta_ij)``.
    k_c : float
        Coordination gain.
    rate : float
        Control rate, Hz: :meth:`command` advances ``theta`` by ``thetadot / rate``.
    theta : float
        Initial virtual coordinate.
    agent : int
        This agent's number (from 1), for messages.
    avoidance : Avoidance, optional
        The safety filter (a scenario's ``[avoidance]``): :meth:`command` then takes the
        neighbours' positions (``neighbours=``) and filters the command as the simulator does.

    Notes
    -----
    For a closed-form path on a rigid frame (:attr:`compiled` is True) a command is one call of
    the compiled core (C, :mod:`coopgvf.model.compiled`; the same functions as the compiled RK4),
    with
    the inputs and outputs in buffers allocated here once. Any other problem, and an install
    without the compiled core (no C compiler when coopgvf was installed), goes through the
    numpy code of the simulator (:func:`~coopgvf.model.vehicles.field_jacobians`,
    :func:`~coopgvf.model.vehicles.vehicle_laws`): the same command, about a hundred times slower.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> ctrl = load_scenario("paper-2d-unicycle").controller(1, rate=50.0)
    >>> cmd = ctrl.command(0.0, [2.0, 1.0, 1.88], [0.0, 0.0, np.pi / 4], {2: 0.0})
    >>> round(cmd.speed, 3), round(cmd.turn_rate, 3), round(cmd.theta, 4)
    (1.92, 0.887, 0.0216)
    """

    def __init__(
        self,
        field: GuidingField,
        kinematics: AbstractKinematics,
        vehicle: VehicleModel | None = None,
        *,
        transform: AbstractTransform | None = None,
        neighbours: Sequence[tuple[int, float, float]] = (),
        k_c: float = 0.0,
        rate: float = 50.0,
        theta: float = 0.0,
        agent: int = 1,
        avoidance: Avoidance | None = None,
    ):
        self.field = field
        self.kinematics = kinematics
        self.vehicle = IntegratorModel() if vehicle is None else vehicle
        if not isinstance(self.vehicle, VehicleModel):
            raise CoopGVFError(f"vehicle must be a VehicleModel, got {type(vehicle).__name__}")
        self.transform = kinematics.transform() if transform is None else transform
        self.dim = field.dim
        self.vehicle.check_dim(self.dim)
        if self.transform.dim != self.dim or kinematics.dim != self.dim:
            raise CoopGVFError("the field, the target and the transform must have one dimension")
        rate = float(rate)
        if not math.isfinite(rate) or rate <= 0:
            raise CoopGVFError(f"rate must be a number of Hz > 0, got {rate!r}")
        self.rate, self.dt = rate, 1.0 / rate
        self.k_c = float(k_c)
        self.agent = int(agent)
        self.neighbours = tuple(int(j) for j, _, _ in neighbours)
        self._delta = np.array([float(d) for _, d, _ in neighbours])
        self._weight = np.array([float(w) for _, _, w in neighbours])
        self.theta = float(theta)
        self.theta0 = self.theta
        self.params = VehicleParams([self.vehicle])
        self._rate = target_rate(kinematics)
        self._own = self.dim + (1 if self.vehicle.has_heading else 0)
        self.avoidance = avoidance
        self._filter = None if avoidance is None else OnboardFilter(
            avoidance, self.vehicle, self.transform, self.dim)
        self.compiled = (library() is not None and isinstance(field.path, TrigPath)
                         and type(self.transform) in (Rigid2D, Rigid3D))
        if self.compiled:
            self._setup_compiled()

    def _setup_compiled(self) -> None:
        """The buffers and pointers of the compiled command, made once."""
        n, kin = self.dim, self.kinematics
        self._m = kin.state_size
        self._set = np.ascontiguousarray(parameter_sets([(self.field, self.k_c)], n)[0])
        self._vrow = np.zeros(Vehicle.SIZE)
        self._vrow[Vehicle.CODE] = self.vehicle.code
        self._vrow[Vehicle.CODE + 1:] = self.vehicle.row()
        self._in = np.zeros(In.SIZE)
        self._in[In.H] = TIME_STEP
        self._in[In.PITCH_LIMIT] = np.pi / 2 - PITCH_MARGIN
        self._cin = (ctypes.c_double * In.SIZE).from_buffer(self._in)
        n_nbr = len(self.neighbours) if self.k_c else 0
        self._nbr = np.zeros((Nbr.ROWS, max(1, n_nbr)))
        self._nbr[Nbr.DELTA, :n_nbr] = self._delta[:n_nbr]
        self._nbr[Nbr.WEIGHT, :n_nbr] = self._weight[:n_nbr]
        self._nbr[Nbr.HEARD, :n_nbr] = 1.0
        self._n_nbr = n_nbr
        self._cnbr = (ctypes.c_double * self._nbr.size).from_buffer(self._nbr)
        self._out = np.zeros(Out.SIZE)
        if isinstance(kin, Static):
            self._kind, fns = Target.STATIC, []
        elif isinstance(kin, Unicycle):
            self._kind, fns = Target.UNICYCLE, [kin.speed, kin.turn_rate]
        elif isinstance(kin, Aircraft):
            self._kind, fns = Target.AIRCRAFT, [*kin.body_velocity, *kin.body_rates]
        else:
            self._kind, fns = Target.RATES, []
        self._call = untyped("coopgvf_command")
        i64, ptr = ctypes.c_int64, ctypes.c_void_p
        self._args = (i64(n), i64(self._m), i64(self._kind), ptr(self._in.ctypes.data),
                      ptr(self._set.ctypes.data), ptr(self._vrow.ctypes.data), i64(n_nbr),
                      ptr(self._nbr.ctypes.data), ptr(self._out.ctypes.data))
        e = max(1, n_nbr)  # the neighbours' (theta, heard) slots in the flat rows
        self._slots = tuple((j, Nbr.THETA * e + k, Nbr.HEARD * e + k)
                            for k, j in enumerate(self.neighbours[:n_nbr]))
        # the target's inputs: constants written once, each other function of time once per
        # time however many inputs share it (the same formula text)
        shared: dict[Any, tuple[Callable[[float], float], list[int]]] = {}
        for k, fn in enumerate(fns):
            if fn.is_constant:
                for j in range(3):
                    self._in[In.INPUTS + IN_SLOT * j + k] = fn(0.0)
                continue
            key = ("formula", fn.formula.text) if fn.formula is not None else ("fn", id(fn))
            shared.setdefault(key, (_scalar(fn), []))[1].append(In.INPUTS + k)
        self._varying = [(f, tuple((k, k + IN_SLOT, k + 2 * IN_SLOT) for k in slots))
                         for f, slots in shared.values()]

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_system(cls, system: CooperativeSystem, agent: int, *, rate: float = 50.0):
        """The controller of agent ``agent`` (from 1) of a (vehicle) system."""
        n_agents = system.n_agents
        if not 1 <= int(agent) <= n_agents:
            raise CoopGVFError(f"agent must be 1..{n_agents}, got {agent!r}")
        i = int(agent)
        models = getattr(system, "vehicles", None)  # a VehicleSystem's, one per agent
        vehicle = models[i - 1] if models is not None else None
        neighbours = []
        form = system.formation
        if form is not None and system.k_c:
            for (a, b), d, w in zip(form.edges, form.offsets, form.weights, strict=True):
                if a == i:
                    neighbours.append((b, float(d), float(w)))
                elif b == i:
                    neighbours.append((a, -float(d), float(w)))
        return cls(system.field, system.kinematics, vehicle, transform=system.transform,
                   neighbours=neighbours, k_c=system.k_c, rate=rate,
                   theta=float(system.thetas[i - 1]), agent=i,
                   avoidance=getattr(system, "avoidance", None))

    def reset(self, theta: float | None = None) -> None:
        """Set ``theta`` back to its initial value (or to ``theta``)."""
        self.theta = self.theta0 if theta is None else float(theta)

    # -- evaluation -----------------------------------------------------------------------
    def coupling(self, theta: float, neighbour_thetas) -> float:
        """``k_c c_i`` from the neighbours' ``theta`` (a mapping by agent number, or a sequence
        in the order of :attr:`neighbours`; missing neighbours are left out)."""
        if neighbour_thetas is None or not self.k_c or not self.neighbours:
            return 0.0
        total = 0.0
        if isinstance(neighbour_thetas, Mapping):
            for j, d, w in zip(self.neighbours, self._delta, self._weight, strict=True):
                if j in neighbour_thetas:
                    total -= w * (theta - float(neighbour_thetas[j]) - d)
        else:
            values = self._listed(neighbour_thetas)
            for v, d, w in zip(values, self._delta, self._weight, strict=True):
                total -= w * (theta - float(v) - d)
        return self.k_c * total

    def _listed(self, neighbour_thetas) -> list:
        """The neighbours' thetas given as a sequence, one per neighbour (in the order of
        :attr:`neighbours`)."""
        values = list(neighbour_thetas)
        if len(values) != len(self.neighbours):
            raise CoopGVFError(
                f"agent {self.agent} has {len(self.neighbours)} neighbours "
                f"{list(self.neighbours)}; got {len(values)} thetas (or pass a mapping)"
            )
        return values

    def _measured(self, target_state):
        """``(zeta, zetadot, zetaddot)`` as given (None for what is not), shapes checked."""
        m = self.kinematics.state_size
        if type(target_state) is np.ndarray and target_state.shape == (m,):  # the usual case
            return [target_state.astype(float, copy=False), None, None]
        if isinstance(target_state, tuple | list) and len(target_state) in (2, 3) and np.ndim(
            target_state[0]
        ) == 1:
            given = [np.asarray(z, dtype=float) for z in target_state]
            given += [None] * (3 - len(given))
        else:
            given = [np.asarray(target_state, dtype=float), None, None]
        if any(z is not None and z.shape != (m,) for z in given):
            raise CoopGVFError(
                f"the target's state must have {m} entries {self.kinematics.state_names}"
            )
        return given

    def _target(self, t: float, target_state):
        zeta, zetadot, zdd = self._measured(target_state)
        if zetadot is None:
            zetadot = np.asarray(self._rate(t, zeta), dtype=float)
        return zeta, zetadot, zdd, TIME_STEP

    def _own_state(self, own_state: ArrayLike):
        if type(own_state) is list and len(own_state) == self._own:  # the usual case
            try:
                return [float(v) for v in own_state]
            except TypeError:
                pass
        own = np.asarray(own_state, dtype=float).reshape(-1)
        if own.shape != (self._own,):
            names = "position" + (" and heading" if self.vehicle.has_heading else "")
            raise CoopGVFError(
                f"own_state of a {self.vehicle.kind} must have {self._own} entries ({names})"
            )
        return own

    def evaluate(self, t: float, own_state: ArrayLike, theta: float, target_state,
                 neighbour_thetas=None, *, neighbours: ArrayLike | None = None) -> Command:
        """The command at ``theta`` without changing the controller (see :meth:`command`)."""
        if self.avoidance is None:
            if neighbours is not None:
                raise CoopGVFError(
                    f"neighbours: agent {self.agent}'s controller has no avoidance (a "
                    "scenario's [avoidance]) to use the neighbours' positions for")
            return self._nominal(t, own_state, theta, target_state, neighbour_thetas)
        rows = neighbour_rows(neighbours, self.dim)  # checked before anything is computed
        own = self._own_state(own_state)
        if not all(math.isfinite(v) for v in own):
            raise CoopGVFError(f"own_state must be finite, got {list(own)!r}")
        cmd = self._nominal(t, own, theta, target_state, neighbour_thetas)
        t = float(t)
        n = self.dim
        psi = float(own[n]) if self.vehicle.has_heading else math.nan
        out = self._filter(t, own[:n], psi, cmd.velocity, cmd.turn_rate, rows,
                           lambda: self._target(t, target_state)[:2])
        if out is None:  # kept: the field's command, exactly
            return cmd
        velocity, speed, turn_rate, status = out
        return cmd._replace(velocity=velocity, speed=speed, turn_rate=turn_rate,
                            filter_status=status)

    def _nominal(self, t, own_state, theta, target_state, neighbour_thetas) -> Command:
        """The field's (and the vehicle law's) command, unfiltered."""
        own = self._own_state(own_state)
        t = float(t)
        theta = float(theta)
        if self.compiled:
            cmd = self._compiled_command(t, own, theta, target_state, neighbour_thetas)
            if cmd is not None:
                return cmd
        zeta, zetadot, zdd, h = self._target(t, target_state)
        coupling = self.coupling(theta, neighbour_thetas)
        n = self.dim
        x = np.asarray(own[:n], dtype=float)
        psi = float(own[n]) if self.vehicle.has_heading else 0.0
        c = self._numpy(t, x, psi, theta, zeta, zetadot, zdd, h, coupling)
        return Command(c["xdot"][0].copy(), float(c["speed"][0]), float(c["omega"][0]),
                       float(c["roll"][0]), float(c["climb"][0]), float(c["psi_d"][0]),
                       float(c["thetadot"][0]), theta + self.dt * float(c["thetadot"][0]))

    def _compiled_command(self, t, own, theta, target_state, neighbour_thetas) -> Command | None:
        """One call of the compiled core; None at an aircraft target's pitch singularity (the
        numpy code then names it)."""
        n, m, cin, buf = self.dim, self._m, self._cin, self._in
        for a in range(n):
            cin[_X + a] = own[a]
        cin[_PSI] = own[n] if self.vehicle.has_heading else 0.0
        cin[_THETA] = theta
        zeta, zetadot, zdd = self._measured(target_state)
        buf[_ZETA:_ZETA + m] = zeta
        flags = 0
        if zetadot is not None:
            buf[_ZETADOT:_ZETADOT + m] = zetadot
            flags += _FLAG_ZETADOT
        if zdd is not None:
            buf[_ZDD:_ZDD + m] = zdd
            flags += _FLAG_ZDD
        cin[_FLAGS] = flags
        h = TIME_STEP
        if self._kind == Target.RATES:  # the rates from the target's model, here
            if zetadot is None:
                zetadot = np.asarray(self._rate(t, zeta), dtype=float)
                buf[_ZETADOT:_ZETADOT + m] = zetadot
            if zdd is None:
                buf[_ZDS_PLUS:_ZDS_PLUS + m] = self._rate(t + h, zeta + h * zetadot)
                buf[_ZDS_MINUS:_ZDS_MINUS + m] = self._rate(t - h, zeta - h * zetadot)
        else:  # the model's inputs only, at the times needed; the rates in C
            now, around = zetadot is None, zdd is None
            tp, tm = t + h, t - h
            for f, slots in self._varying:
                if now:
                    v = f(t)
                    for k, _, _ in slots:
                        cin[k] = v
                if around:
                    vp, vm = f(tp), f(tm)
                    for _, kp, km in slots:
                        cin[kp] = vp
                        cin[km] = vm
        if self._n_nbr:
            self._heard(neighbour_thetas)
        if self._call(*self._args):
            return None
        out = self._out
        o = out.tolist()
        thetadot = o[_THETADOT]
        return Command(out[_XDOT:_XDOT + n].copy(), o[_SPEED], o[_OMEGA], o[_ROLL], o[_CLIMB],
                       o[_PSI_D], thetadot, theta + self.dt * thetadot)

    def _heard(self, neighbour_thetas) -> None:
        """The neighbours' theta, and which were heard, into the compiled command's rows."""
        c = self._cnbr
        if neighbour_thetas is None:
            for _, _, heard in self._slots:
                c[heard] = 0.0
        elif isinstance(neighbour_thetas, Mapping):
            for j, th, heard in self._slots:
                if j in neighbour_thetas:
                    c[th] = float(neighbour_thetas[j])
                    c[heard] = 1.0
                else:
                    c[heard] = 0.0
        else:
            values = self._listed(neighbour_thetas)
            for (_, th, heard), v in zip(self._slots, values, strict=True):
                c[th] = float(v)
                c[heard] = 1.0

    def _numpy(self, t, x, psi, theta, zeta, zetadot, zdd, h, coupling) -> dict[str, Any]:
        xs, th = x[None, :], np.array([theta])
        u, chi_theta, dudx, dudth = field_jacobians(self.field, self.transform, xs, th, zeta,
                                                   zetadot, t)
        if zdd is None and isinstance(self.kinematics, Static) and isinstance(
            self.transform, Rigid2D | Rigid3D
        ):
            dudt = np.zeros_like(xs)
        else:
            dudt = field_time_derivative(self.field, self.transform, self._rate, xs, th, zeta,
                                         zetadot, t, zetaddot=zdd, h=h)
        return vehicle_laws(self.params, u, chi_theta, np.array([coupling]), dudx, dudth, dudt,
                            np.array([psi]))

    def command(self, t: float, own_state: ArrayLike, target_state,
                neighbour_thetas=None, *, neighbours: ArrayLike | None = None) -> Command:
        """The command of this agent at time ``t``, and ``theta`` advanced by one step.

        Parameters
        ----------
        t : float
            Time, s (the target's formulas are functions of it).
        own_state : array_like
            The agent's position in ``{I}`` (integrator), and its heading or course after it
            (unicycle: ``(x, y, psi)``; fixed-wing: ``(x, y, z, psi)``).
        target_state : array_like or tuple
            ``zeta``, ``(zeta, zetadot)`` or ``(zeta, zetadot, zetaddot)``.
        neighbour_thetas : mapping or sequence, optional
            The neighbours' ``theta``: ``{j: theta_j}`` by agent number (missing ones are left
            out of the consensus), or in the order of :attr:`neighbours`.
        neighbours : array_like, shape (M, n) or (M, 3) in 2-D, optional
            With :attr:`avoidance` only: the positions in ``{I}`` of the other agents the
            filter keeps apart from (any agents, not only the formation's neighbours; those
            farther than the sensing radius are ignored), measured now (docs/avoidance.md:
            the guarantee assumes fresh positions). In 2-D a third column is a unicycle's
            heading (its filter steers the point ``lookahead`` ahead of it, so a unicycle
            neighbour's heading is needed for the pair condition the two share); NaN there,
            or two columns, for an integrator. None or no rows: the obstacles only.

        Returns
        -------
        Command
            ``theta`` is the updated value (``theta + thetadot / rate``), also kept here.
            With :attr:`avoidance` the velocity (and a unicycle's speed and turn rate) is the
            filtered one, ``filter_status`` says whether it was changed.
        """
        cmd = self.evaluate(t, own_state, self.theta, target_state, neighbour_thetas,
                            neighbours=neighbours)
        self.theta = cmd.theta
        return cmd

    def __repr__(self) -> str:
        return (f"Controller(agent={self.agent}, vehicle={self.vehicle!r}, rate={self.rate:g} "
                f"Hz, neighbours={list(self.neighbours)}, compiled={self.compiled})")
