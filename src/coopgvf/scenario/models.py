"""Pydantic models of a scenario file, and how each section builds the library's objects.

Every model forbids unknown keys; the variants of ``[path]``, ``[target]`` and ``[transform]``
are discriminated unions on ``kind``. Validation happens in three layers:

1. field by field: numbers may be numbers or constant formula strings (``"pi/4"``, evaluated
   with :func:`coopgvf.formula.constant`, never ``eval``); functions of time stay as given
   (numbers or formula strings in ``t``, parsed once here to refuse bad text early);
   non-finite numbers and non-positive gains are refused;
2. across sections (:meth:`Scenario._check`): kinds and vector lengths against
   ``dimension``, agents against ``[ring]``, solver settings against ``t_end``;
3. by building the library objects once (:meth:`Scenario.build_system`), so that the
   library's own checks (connected graph, consistent cycle offsets, closed path for a ring)
   refuse a scenario at load time rather than when it runs.

Key paths in messages use the dotted syntax of overrides, with 0-based list indices:
``agents.1.position`` is the second ``[[agents]]`` table, i.e. agent 2, and messages add
``(agent 2)`` to say so; likewise ``edges.0.delta (edge 1)``.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import warnings
from collections.abc import Iterator
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    field_validator,
    model_validator,
)

from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.formula import Formula, constant

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.kinematics import AbstractKinematics
    from coopgvf.paths.base import AbstractPath
    from coopgvf.result import SimulationResult
    from coopgvf.simulation import CooperativeSystem
    from coopgvf.transforms import AbstractTransform

__all__ = [
    "MAX_AGENTS",
    "MAX_OUTPUT_SAMPLES",
    "METHODS",
    "AgentSpec",
    "CommunicationSpec",
    "EdgeSpec",
    "FieldSpec",
    "PathSpec",
    "RingSpec",
    "Scenario",
    "SolverSpec",
    "TargetSpec",
    "TransformSpec",
    "key_path",
]

#: Most agents a ``[ring]`` may generate.
MAX_AGENTS = 100_000
#: Most output samples (``t_end / output_interval``) a scenario may ask for.
MAX_OUTPUT_SAMPLES = 1_000_000
#: Integration methods: the adaptive methods of ``scipy.integrate.solve_ivp`` and ``rk4``.
METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "rk4")


# ----------------------------------------------------------------------------- helpers


def key_path(*parts: str | int) -> str:
    """A key path as written in messages and overrides, 0-based list indices.

    Examples
    --------
    >>> key_path("agents", 1, "position")
    'agents.1.position (agent 2)'
    >>> key_path("field", "k")
    'field.k'
    """
    text = ".".join(str(p) for p in parts)
    if len(parts) >= 2 and isinstance(parts[1], int) and parts[0] in ("agents", "edges"):
        text += f" ({parts[0][:-1]} {parts[1] + 1})"
    return text


def _show(value: Any) -> str:
    """A value for a message: numbers compactly, other values by repr, shortened."""
    text = repr(value)
    return text if len(text) <= 80 else text[:60] + "..." + text[-10:]


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _type_name(value: Any) -> str:
    return {str: "a string", bool: "a boolean", list: "a list", dict: "a table"}.get(
        type(value), type(value).__name__
    )


def _number(value: Any) -> float:
    """A finite number from a number or a constant formula string."""
    if isinstance(value, str):
        return constant(value)
    if not _is_number(value):
        raise ValueError(f"expected a number or a formula string, got {_type_name(value)}")
    result = float(value)
    if not math.isfinite(result):
        raise ValueError(f"must be a finite number, got {_show(value)}")
    return result


def _number_or_list(value: Any) -> float | list[float]:
    if isinstance(value, list):
        out = []
        for k, item in enumerate(value):
            try:
                out.append(_number(item))
            except ValueError as err:
                raise ValueError(f"entry {k}: {err}") from None
        return out
    return _number(value)


def _formula_in(variables: tuple[str, ...]):
    def check(value: Any) -> float | str:
        if isinstance(value, str):
            Formula(value, variables)  # refuses bad or unsafe text; the text is kept as given
            return value
        return _number(value)

    return check


def _positive(value: float | list[float]) -> float | list[float]:
    values = value if isinstance(value, list) else [value]
    if not all(v > 0 for v in values):
        raise ValueError(f"must be positive (> 0), got {_show(value)}")
    return value


def _non_negative(value: float) -> float:
    if not value >= 0:
        raise ValueError(f"must be >= 0, got {_show(value)}")
    return value


def _pair(value: list[int]) -> list[int]:
    if len(value) != 2:
        raise ValueError(f"must be two agent numbers [i, j], got {_show(value)}")
    return value


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got a boolean ({str(value).lower()})")
    return value


def _method(value: Any) -> Any:
    if isinstance(value, str):
        for name in METHODS:
            if value.lower() == name.lower():
                return name
        raise ValueError(f"unknown method {value!r}; use one of {', '.join(METHODS)}")
    return value


Number = Annotated[float, BeforeValidator(_number)]
PositiveNumber = Annotated[float, BeforeValidator(_number), AfterValidator(_positive)]
NonNegativeNumber = Annotated[float, BeforeValidator(_number), AfterValidator(_non_negative)]
Vector = list[Number]
Scalars = Annotated[float | list[float], BeforeValidator(_number_or_list)]
PositiveScalars = Annotated[
    float | list[float], BeforeValidator(_number_or_list), AfterValidator(_positive)
]
TimeValue = Annotated[float | str, BeforeValidator(_formula_in(("t",)))]
ThetaFormula = Annotated[float | str, BeforeValidator(_formula_in(("theta",)))]
StrictInt = Annotated[int, Field(strict=True)]


def _formula_text(value: Any) -> float | str:
    """Formula text whose variables are only known at build time (checked then)."""
    if isinstance(value, str):
        return value
    return _number(value)


FormulaText = Annotated[float | str, BeforeValidator(_formula_text)]


@contextlib.contextmanager
def _section(key: str) -> Iterator[None]:
    """Re-raise the library's errors while building ``key`` as ScenarioError naming it."""
    try:
        yield
    except ScenarioError:
        raise
    except CoopGVFError as err:
        raise ScenarioError(f"{key}: {err}") from err


def _check_length(vector: list | None, n: int, key: str, dim: int) -> None:
    if vector is not None and len(vector) != n:
        raise ScenarioError(
            f"{key}: must have {n} entries in a {dim}-D scenario, got {len(vector)}"
        )


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Variant(_Model):
    """A variant of a section, told apart by ``kind``; ``dims`` are the dimensions it allows."""

    dims: ClassVar[tuple[int, ...]] = (2, 3)
    #: Fields that are vectors of ``dimension`` entries.
    vectors: ClassVar[tuple[str, ...]] = ()

    def check(self, dim: int, section: str) -> None:
        kind = getattr(self, "kind", "")
        if dim not in self.dims:
            raise ScenarioError(
                f"{section}: kind {kind!r} is {self.dims[0]}-D only, but the scenario is "
                f"{dim}-D (dimension = {dim})"
            )
        for name in self.vectors:
            _check_length(getattr(self, name), dim, f"{section}.{name}", dim)


# ----------------------------------------------------------------------------- [path]


class LinePath(_Variant):
    """``point + theta * direction`` (open)."""

    kind: Literal["line"]
    point: Vector
    direction: Vector
    vectors: ClassVar = ("point", "direction")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Line

        return Line(self.point, self.direction)


class CirclePath(_Variant):
    kind: Literal["circle"]
    radius: PositiveNumber
    center: Vector = [0.0, 0.0]
    dims: ClassVar = (2,)
    vectors: ClassVar = ("center",)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Circle

        return Circle(self.radius, self.center)


class EllipsePath(_Variant):
    kind: Literal["ellipse"]
    a: PositiveNumber
    b: PositiveNumber
    center: Vector = [0.0, 0.0]
    dims: ClassVar = (2,)
    vectors: ClassVar = ("center",)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Ellipse

        return Ellipse(self.a, self.b, self.center)


class LissajousPath(_Variant):
    kind: Literal["lissajous"]
    amplitude: Vector
    frequency: Vector
    phase: Vector | None = None
    offset: Vector | None = None
    vectors: ClassVar = ("amplitude", "frequency", "phase", "offset")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Lissajous

        return Lissajous(self.amplitude, self.frequency, self.phase, self.offset)


class TrefoilPath(_Variant):
    kind: Literal["trefoil"]
    scale: PositiveNumber = 1.0

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Trefoil

        return Trefoil(self.scale, dim)


class LemniscatePath(_Variant):
    kind: Literal["lemniscate", "figure-eight"]
    a: PositiveNumber = 1.0
    b: PositiveNumber = 1.0
    dims: ClassVar = (2,)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Lemniscate

        return Lemniscate(self.a, self.b)


class HelixPath(_Variant):
    kind: Literal["helix"]
    radius: PositiveNumber = 1.0
    pitch: Number = 1.0
    dims: ClassVar = (3,)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import Helix

        return Helix(self.radius, self.pitch)


class ExpressionPathSpec(_Variant):
    """Components as formulas in ``theta``; ``z`` is required exactly in 3-D."""

    kind: Literal["expression"]
    x: ThetaFormula
    y: ThetaFormula
    z: ThetaFormula | None = None
    period: PositiveNumber | None = None

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        if dim == 3 and self.z is None:
            raise ScenarioError(f"{section}: missing required key 'z' in a 3-D scenario")
        if dim == 2 and self.z is not None:
            raise ScenarioError(f"{section}.z: a 2-D scenario has no z component; remove it")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import ExpressionPath

        parts = [self.x, self.y] + ([self.z] if dim == 3 else [])
        return ExpressionPath(*(str(p) for p in parts), period=self.period)


class SplinePathSpec(_Variant):
    kind: Literal["spline"]
    waypoints: list[Vector]
    closed: Annotated[bool, Field(strict=True)] = False

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        for k, point in enumerate(self.waypoints):
            _check_length(point, dim, f"{section}.waypoints.{k}", dim)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.paths import SplinePath

        return SplinePath(self.waypoints, closed=self.closed)


PathSpec = Annotated[
    LinePath
    | CirclePath
    | EllipsePath
    | LissajousPath
    | TrefoilPath
    | LemniscatePath
    | HelixPath
    | ExpressionPathSpec
    | SplinePathSpec,
    Field(discriminator="kind"),
]


# ----------------------------------------------------------------------------- [target]


class StaticTarget(_Variant):
    """At rest; ``attitude`` is a heading in 2-D and ``[roll, pitch, yaw]`` in 3-D."""

    kind: Literal["static"]
    position: Vector
    attitude: Scalars | None = None
    vectors: ClassVar = ("position",)

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        if dim == 2 and isinstance(self.attitude, list):
            raise ScenarioError(f"{section}.attitude: must be one heading (a number) in 2-D")
        if dim == 3 and self.attitude is not None:
            if not isinstance(self.attitude, list):
                raise ScenarioError(f"{section}.attitude: must be [roll, pitch, yaw] in 3-D")
            _check_length(self.attitude, 3, f"{section}.attitude", dim)

    def build(self) -> AbstractKinematics:
        from coopgvf.kinematics import Static

        return Static(self.position, self.attitude)


class UnicycleTarget(_Variant):
    kind: Literal["unicycle"]
    position: Vector
    heading: Number = 0.0
    speed: TimeValue
    turn_rate: TimeValue = 0.0
    dims: ClassVar = (2,)
    vectors: ClassVar = ("position",)

    def build(self) -> AbstractKinematics:
        from coopgvf.kinematics import Unicycle

        return Unicycle(self.position, self.heading, self.speed, self.turn_rate)


class AircraftTarget(_Variant):
    kind: Literal["aircraft"]
    position: Vector
    attitude: Vector = [0.0, 0.0, 0.0]
    body_velocity: list[TimeValue]
    body_rates: list[TimeValue] = [0.0, 0.0, 0.0]
    dims: ClassVar = (3,)
    vectors: ClassVar = ("position", "attitude", "body_velocity", "body_rates")

    def build(self) -> AbstractKinematics:
        from coopgvf.kinematics import Aircraft

        return Aircraft(self.position, self.attitude, self.body_velocity, self.body_rates)


class PrescribedTarget(_Variant):
    """``state``: formulas in ``t`` for ``(x_d, y_d, psi)`` or ``(x_d, y_d, z_d, roll, ...)``."""

    kind: Literal["prescribed"]
    state: list[TimeValue]

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        _check_length(self.state, 3 if dim == 2 else 6, f"{section}.state", dim)

    def build(self) -> AbstractKinematics:
        from coopgvf.kinematics import Prescribed

        return Prescribed([str(s) if isinstance(s, str) else s for s in self.state])


TargetSpec = Annotated[
    StaticTarget | UnicycleTarget | AircraftTarget | PrescribedTarget,
    Field(discriminator="kind"),
]


# ----------------------------------------------------------------------------- [transform]


class RigidTransform(_Model):
    """The target's rigid frame (the default)."""

    kind: Literal["rigid"] = "rigid"

    def build(self, kinematics: AbstractKinematics) -> AbstractTransform | None:
        return None  # CooperativeSystem takes the kinematics' own rigid transform


class ExpressionTransformSpec(_Model):
    """``components``: formulas in ``x, y[, z]``, ``t`` and the target's state names."""

    kind: Literal["expression"]
    components: list[FormulaText]
    max_condition: PositiveNumber | None = None

    def build(self, kinematics: AbstractKinematics) -> AbstractTransform | None:
        from coopgvf.transforms import ExpressionTransform

        options = {} if self.max_condition is None else {"max_condition": self.max_condition}
        return ExpressionTransform(
            [str(c) for c in self.components], zeta_names=kinematics.state_names, **options
        )


def _transform_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        return value.get("kind", "rigid")
    return getattr(value, "kind", None)


TransformSpec = Annotated[
    Annotated[RigidTransform, Tag("rigid")] | Annotated[ExpressionTransformSpec, Tag("expression")],
    Discriminator(_transform_kind),
]


# ----------------------------------------------------------------------------- other sections


class FieldSpec(_Model):
    """Gains of the guiding vector field and the coordination gain ``k_c``."""

    k: PositiveScalars = 1.0
    g: PositiveNumber = 1.0
    g_x: PositiveScalars = 1.0
    k_c: NonNegativeNumber = 0.0
    direction: Annotated[Literal[1, -1], BeforeValidator(_not_bool)] = 1

    @field_validator("g")
    @classmethod
    def _warn_large_g(cls, value: float) -> float:
        if value > 1:
            warnings.warn(
                f"field.g = {value:g} is above the paper's sufficient bound 0 < g <= 1 for "
                "coordination; runs usually still converge",
                UserWarning,
                stacklevel=2,
            )
        return value


#: The vehicle keys of ``[[agents]]`` each ``model`` accepts (:mod:`coopgvf.vehicles`).
AGENT_MODEL_KEYS: dict[str, tuple[str, ...]] = {
    "integrator": ("v_max", "grace"),
    "unicycle": ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "grace"),
    "fixed-wing": ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "bank_max",
                   "climb_rate_max", "grace"),
}
_VEHICLE_KEYS = ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "bank_max",
                 "climb_rate_max", "grace")


class AgentSpec(_Model):
    """One agent; ``model`` and the keys after it describe a vehicle (:mod:`coopgvf.vehicles`)."""

    position: Vector
    theta: Number = 0.0
    model: Literal["integrator", "unicycle", "fixed-wing"] = Field(
        "integrator",
        description="`integrator` (the paper's `I Xdot = u`), `unicycle` (rover or boat, 2-D: "
        "heading, speed range, turn limit) or `fixed-wing` (3-D: airspeed range, course, "
        "climb-rate and bank limits). Keys that do not apply to the model are refused.",
    )
    heading: Number | None = Field(
        None, description="rad. Initial heading (unicycle) or course (fixed-wing), from the "
        "inertial x axis, counter-clockwise; along the field's direction at t = 0 when not "
        "given.")
    speed: PositiveNumber | None = Field(
        None, description="m/s. A constant speed (airspeed) instead of a commanded one; "
        "`thetadot` is then scaled by `speed / |u|`. Within [v_min, v_max].")
    v_min: NonNegativeNumber | None = Field(
        None, description="m/s. Least commanded speed: 0 for a unicycle, 12 for a fixed-wing "
        "when not given (a fixed-wing needs v_min > 0).")
    v_max: PositiveNumber | None = Field(
        None, description="m/s. Largest speed: unlimited for an integrator or a unicycle, 25 "
        "for a fixed-wing when not given.")
    turn_rate_max: PositiveNumber | None = Field(
        None, description="rad/s. Largest turn rate `|omega|` (unlimited when not given; a "
        "fixed-wing is also limited by its bank).")
    k_psi: PositiveNumber | None = Field(
        None, description="1/s. Gain of the heading error (5 for a unicycle, 1 for a "
        "fixed-wing when not given).")
    bank_max: PositiveNumber | None = Field(
        None, description="rad. Bank limit of a fixed-wing (below pi/2; pi/4 when not given): "
        "the turn rate stays within `g0 tan(bank_max) / V`.")
    climb_rate_max: PositiveNumber | None = Field(
        None, description="m/s. Largest climb or sink rate of a fixed-wing (only its airspeed "
        "when not given).")
    grace: NonNegativeNumber | None = Field(
        None, description="s. How long a demand may stay beyond a limit before the run is "
        "reported infeasible (1 s when not given).")

    @model_validator(mode="after")
    def _keys_of_the_model(self) -> AgentSpec:
        allowed = AGENT_MODEL_KEYS[self.model]
        wrong = [k for k in _VEHICLE_KEYS if getattr(self, k) is not None and k not in allowed]
        if wrong:
            raise ValueError(
                f"{', '.join(wrong)}: not a key of model = {self.model!r} (its keys: "
                f"{', '.join(allowed)})"
            )
        return self

    @property
    def plain(self) -> bool:
        """True for the paper's unlimited integrator."""
        return self.model == "integrator" and self.v_max is None

    def vehicle(self):
        """The :class:`coopgvf.vehicles.VehicleModel` of this agent."""
        from coopgvf.vehicles import MODELS

        given = {k: getattr(self, k) for k in AGENT_MODEL_KEYS[self.model]
                 if k != "heading" and getattr(self, k) is not None}
        return MODELS[self.model](**given)


class EdgeSpec(_Model):
    """A link between agents ``between = [i, j]`` (numbered from 1) with offset ``delta``."""

    between: Annotated[list[StrictInt], AfterValidator(_pair)]
    delta: Number = 0.0
    weight: PositiveNumber = 1.0


class RingSpec(_Model):
    """Generate agents at seeded random positions and a ring graph spreading them evenly."""

    agents: Annotated[int, Field(strict=True, ge=1, le=MAX_AGENTS)] = 12
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    radius: PositiveNumber = 3.0
    theta: Number = 0.0


class SolverSpec(_Model):
    method: Annotated[
        Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "rk4"],
        BeforeValidator(_method),
    ] = "DOP853"
    rtol: PositiveNumber = 1e-10
    atol: PositiveNumber = 1e-12
    step: PositiveNumber | None = None
    output_interval: PositiveNumber | None = None


# ----------------------------------------------------------------------------- [communication]


def _rate(value: Any) -> float | str:
    if isinstance(value, str) and value.strip().lower() == "continuous":
        return "continuous"
    try:
        rate = _number(value)
    except ValueError:
        raise ValueError(f"must be a number of Hz or \"continuous\", got {_show(value)}") from None
    if not rate > 0:
        raise ValueError(f"must be > 0 Hz, or \"continuous\", got {_show(value)}")
    return rate


def _probability(value: float) -> float:
    if not 0 <= value <= 1:
        raise ValueError(f"must be a probability between 0 and 1, got {_show(value)}")
    return value


class DropoutSpec(_Model):
    """Agent ``agent`` (numbered from 1) stops moving and broadcasting from ``leave`` (s) on,
    until ``rejoin`` (s; never if absent)."""

    agent: Annotated[int, Field(strict=True, ge=1)]
    leave: NonNegativeNumber
    rejoin: NonNegativeNumber | None = None

    @model_validator(mode="after")
    def _order(self) -> DropoutSpec:
        if self.rejoin is not None and not self.rejoin > self.leave:
            raise ValueError(
                f"rejoin = {self.rejoin:g} s must be after leave = {self.leave:g} s"
            )
        return self


class TopologySpec(_Model):
    """From ``time`` (s) on, only ``edges`` (``[[i, j], ...]``, edges of ``[[edges]]``) are on."""

    time: NonNegativeNumber
    edges: list[Annotated[list[StrictInt], AfterValidator(_pair)]]


class CommunicationSpec(_Model):
    """Sampled, delayed, lossy exchange of theta (:mod:`coopgvf.communication`)."""

    rate: Annotated[float | Literal["continuous"], BeforeValidator(_rate)]
    delay: NonNegativeNumber = 0.0
    jitter: NonNegativeNumber = 0.0
    loss: Annotated[float, BeforeValidator(_number), AfterValidator(_probability)] = 0.0
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    estimator: Literal["extrapolate", "hold"] = "extrapolate"
    thetadot: Literal["guidance", "total"] = "guidance"
    timeout: PositiveNumber = 1.0
    stagger: Annotated[bool, Field(strict=True)] = False
    dropouts: list[DropoutSpec] = []
    topology: list[TopologySpec] = []

    def check(self, scenario: Scenario) -> None:
        """Checks against the rest of the scenario (solver, agents, edges)."""
        s = scenario.solver
        if s.method != "rk4":
            raise ScenarioError(
                f"solver.method: [communication] is a sampled process simulated with fixed "
                f"steps; set solver.method = \"rk4\" and solver.step (got {s.method!r})"
            )
        if self.rate == "continuous" and (self.delay or self.jitter or self.loss):
            raise ScenarioError(
                "communication.rate: continuous communication has no delay, jitter or loss; "
                "give a broadcast rate in Hz to model them"
            )
        n = scenario.ring.agents if scenario.ring is not None else len(scenario.agents)
        for k, d in enumerate(self.dropouts):
            if d.agent > n:
                raise ScenarioError(
                    f"communication.dropouts.{k}.agent: there is no agent {d.agent}; agents "
                    f"are numbered 1..{n}"
                )
        times = [sw.time for sw in self.topology]
        for k in range(1, len(times)):
            if not times[k] > times[k - 1]:
                raise ScenarioError(
                    f"communication.topology.{k}.time: switch times must increase, got "
                    f"{times[k]:g} s after {times[k - 1]:g} s"
                )
        system = scenario.build_system()
        edges = set(system.formation.edges) if system.formation is not None else set()
        for k, sw in enumerate(self.topology):
            for i, j in sw.edges:
                if (i, j) not in edges and (j, i) not in edges:
                    raise ScenarioError(
                        f"communication.topology.{k}.edges: {i}-{j} is not one of the edges; "
                        "list it in [[edges]] (with its delta) and leave it out of the first "
                        "topology entry"
                    )
        with _section("communication"):
            self.build().check(system, s.step)  # type: ignore[arg-type]

    def build(self):
        """The :class:`coopgvf.communication.Communication` this section describes."""
        from coopgvf.communication import Communication, Dropout, TopologySwitch

        return Communication(
            self.rate,
            self.delay,
            jitter=self.jitter,
            loss=self.loss,
            seed=self.seed,
            estimator=self.estimator,
            thetadot=self.thetadot,
            timeout=self.timeout,
            dropouts=[Dropout(d.agent, d.leave, d.rejoin) for d in self.dropouts],
            topology=[TopologySwitch(t.time, [tuple(e) for e in t.edges]) for t in self.topology],
            stagger=self.stagger,
        )


def _ring_positions(ring: RingSpec, center: np.ndarray) -> np.ndarray:
    """Seeded positions uniform in the disk (2-D) or ball (3-D) of ``ring.radius``."""
    rng = np.random.default_rng(ring.seed)
    dim = len(center)
    direction = rng.standard_normal((ring.agents, dim))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radius = ring.radius * rng.random(ring.agents) ** (1.0 / dim)
    return center + radius[:, None] * direction


# ----------------------------------------------------------------------------- the scenario


class Scenario(_Model):
    """A whole scenario: what a TOML file holds, validated (see :mod:`coopgvf.scenario`).

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d")
    >>> sc.target.kind, round(sc.target.heading, 6), sc.solver.method
    ('unicycle', 0.785398, 'DOP853')
    >>> sc.build_system().n_agents
    2
    """

    _system: Any = PrivateAttr(default=None)  # the objects built when validated

    def __eq__(self, other: object) -> bool:  # the built objects are a cache, not content
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.__dict__ == other.__dict__

    __hash__ = _Model.__hash__

    name: Annotated[str, Field(strict=True, min_length=1)]
    description: Annotated[str, Field(strict=True)] = ""
    dimension: Literal[2, 3]
    t_end: PositiveNumber
    path: PathSpec
    target: TargetSpec
    transform: TransformSpec | None = None
    field: FieldSpec = FieldSpec()
    agents: list[AgentSpec] = []
    edges: list[EdgeSpec] = []
    ring: RingSpec | None = None
    solver: SolverSpec = SolverSpec()
    communication: CommunicationSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        dim = self.dimension
        self.path.check(dim, "path")
        self.target.check(dim, "target")
        if isinstance(self.field.k, list):
            _check_length(self.field.k, dim, "field.k", dim)
        if isinstance(self.field.g_x, list):
            _check_length(self.field.g_x, dim, "field.g_x", dim)
        if self.transform is not None and self.transform.kind == "expression":
            _check_length(self.transform.components, dim, "transform.components", dim)
        self._check_agents()
        self._check_solver()
        # the library's own checks (graph, path, transform); the objects are kept for the run
        self._system = self._build_system()
        return self

    @model_validator(mode="after")
    def _check_communication(self) -> Scenario:
        if self.communication is not None:
            self.communication.check(self)
        return self

    def _check_agents(self) -> None:
        dim = self.dimension
        if self.ring is not None:
            if self.agents or self.edges:
                raise ScenarioError(
                    "ring: [ring] generates the agents and a ring graph; remove the "
                    "[[agents]] and [[edges]] tables, or remove [ring]"
                )
            return
        if not self.agents:
            raise ScenarioError("agents: no agents; add [[agents]] tables or a [ring] section")
        for k, agent in enumerate(self.agents):
            _check_length(agent.position, dim, key_path("agents", k, "position"), dim)
            wanted = {"unicycle": 2, "fixed-wing": 3}.get(agent.model, dim)
            if wanted != dim:
                raise ScenarioError(
                    f"{key_path('agents', k, 'model')}: model {agent.model!r} is {wanted}-D "
                    f"only, but the scenario is {dim}-D (dimension = {dim})"
                )
            if not agent.plain and self.communication is not None:
                raise ScenarioError(
                    f"{key_path('agents', k, 'model')}: vehicle models and speed limits do not "
                    "run with [communication] yet; remove one of them"
                )
        if len(self.agents) > 1 and self.field.k_c > 0 and not self.edges:
            raise ScenarioError(
                f"edges: {len(self.agents)} agents with field.k_c = {self.field.k_c:g} > 0 need "
                "a communication graph; add [[edges]] tables (or use [ring], or set k_c = 0)"
            )

    def _check_solver(self) -> None:
        s, t_end = self.solver, self.t_end
        if s.method == "rk4":
            if s.step is None:
                raise ScenarioError("solver.step: method 'rk4' needs a step, e.g. step = 0.01")
            if s.step > t_end:
                raise ScenarioError(
                    f"solver.step: {s.step:g} s is larger than the run (t_end = {t_end:g} s)"
                )
        if s.output_interval is not None and s.output_interval > t_end:
            raise ScenarioError(
                f"solver.output_interval: {s.output_interval:g} s is larger than the run "
                f"(t_end = {t_end:g} s)"
            )
        interval = self.output_interval()
        if t_end / interval > MAX_OUTPUT_SAMPLES:
            given = "" if s.output_interval is not None else " (the default)"
            raise ScenarioError(
                f"solver.output_interval: t_end / output_interval = {t_end:g} / {interval:g}"
                f"{given} would store {t_end / interval:.3g} samples, more than "
                f"{MAX_OUTPUT_SAMPLES:g}; set solver.output_interval >= "
                f"{t_end / MAX_OUTPUT_SAMPLES:g}"
            )
        if s.method == "rk4":
            ratio = interval / s.step  # type: ignore[operator]
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise ScenarioError(
                    f"solver.output_interval: {interval:g} s must be a whole multiple of "
                    f"solver.step = {s.step:g} s"
                )

    # -- building ------------------------------------------------------------------------
    def output_interval(self) -> float:
        """The sampling interval the run will use (the solver's default when not given)."""
        s = self.solver
        if s.output_interval is not None:
            return s.output_interval
        if s.method == "rk4" and s.step is not None:
            return s.step
        return min(0.01, self.t_end / 1500)

    def build_system(self) -> CooperativeSystem:
        """The library objects this scenario describes, as one :class:`CooperativeSystem`.

        They are built (and checked) once, when the scenario is validated; this returns them.

        Raises
        ------
        ScenarioError
            Naming the section whose objects the library refused.
        """
        if self._system is None:
            self._system = self._build_system()
        return self._system

    def _build_system(self) -> CooperativeSystem:
        from coopgvf.coordination import Formation
        from coopgvf.field import GuidingField
        from coopgvf.simulation import CooperativeSystem

        dim = self.dimension
        with _section("path"):
            path = self.path.build(dim)
        with _section("target"):
            kinematics = self.target.build()
        transform = None
        if self.transform is not None:
            with _section("transform"):
                transform = self.transform.build(kinematics)
        with _section("field"):
            f = self.field
            field = GuidingField(path, k=f.k, g=f.g, g_x=f.g_x, direction=f.direction)
        if self.ring is not None:
            ring = self.ring
            if path.period is None:
                raise ScenarioError(
                    f"ring: [ring] spreads the agents over the period of a closed path, but "
                    f"the path (kind {self.path.kind!r}) is open or has no known period; use a "
                    "closed path (or give path.period), or list [[agents]] and [[edges]]"
                )
            positions = _ring_positions(ring, kinematics.initial_state()[:dim])
            thetas = np.full(ring.agents, ring.theta)
            with _section("ring"):
                formation = Formation.ring(ring.agents, path.period)
        else:
            positions = np.array([a.position for a in self.agents], dtype=float)
            thetas = np.array([a.theta for a in self.agents], dtype=float)
            formation = None
            if self.edges:
                with _section("edges"):
                    formation = Formation(
                        len(self.agents),
                        [tuple(e.between) for e in self.edges],
                        offsets=[e.delta for e in self.edges],
                        weights=[e.weight for e in self.edges],
                    )
        if self.ring is None and not all(a.plain for a in self.agents):
            from coopgvf.vehicles import VehicleSystem

            vehicles = []
            for k, agent in enumerate(self.agents):
                with _section(key_path("agents", k)):
                    vehicles.append(agent.vehicle())
            headings = [math.nan if a.heading is None else a.heading for a in self.agents]
            with _section("agents"):
                return VehicleSystem(
                    field, kinematics, positions=positions, thetas=thetas,
                    formation=formation, k_c=f.k_c, transform=transform, vehicles=vehicles,
                    headings=headings,
                )
        with _section("scenario"):
            return CooperativeSystem(
                field,
                kinematics,
                positions=positions,
                thetas=thetas,
                formation=formation,
                k_c=f.k_c,
                transform=transform,
            )

    def simulate_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`coopgvf.simulation.simulate` besides the system."""
        s = self.solver
        return {
            "t_end": self.t_end,
            "method": s.method,
            "rtol": s.rtol,
            "atol": s.atol,
            "step": s.step,
            "output_interval": s.output_interval,
            "name": self.name,
        }

    def run(self, progress=None) -> SimulationResult:
        """Build the system and simulate it (``progress`` as in ``simulate``).

        With a ``[communication]`` section the run goes through
        :func:`coopgvf.communication.run_scenario` (which also returns the message log).
        """
        if self.communication is not None:
            from coopgvf.communication import run_scenario

            return run_scenario(self, progress=progress)[0]
        from coopgvf.simulation import simulate

        return simulate(self.build_system(), **self.simulate_kwargs(), progress=progress)

    @property
    def source_text(self) -> str:
        """This scenario as TOML (:func:`coopgvf.scenario.dump_scenario`), to store with results."""
        from coopgvf.scenario.loader import dump_scenario

        return dump_scenario(self)
