"""Vehicle models: agents that cannot move in every direction (docs/theory.md section 9).

The paper's agents are single integrators, ``I Xdot = u``, with ``u`` the inertial field of
:func:`coopgvf.model.field.inertial_command`. Real vehicles have a heading, a speed range and a turn
limit. Each agent of a :class:`~coopgvf.engine.vehicle_system.VehicleSystem` has one of three
models:

- :class:`IntegratorModel`: ``I Xdot = u``, optionally with the speed saturated to ``v_max``
  (the direction kept);
- :class:`UnicycleModel` (rover, boat; 2-D): ``xdot = v cos psi, ydot = v sin psi,
  psidot = omega``, the speed ``v`` commanded within ``[v_min, v_max]`` (or constant) and the
  turn rate ``|omega| <= turn_rate_max``;
- :class:`FixedWingModel` (3-D): airspeed ``V`` within ``[v_min, v_max]`` (or constant),
  course ``psi`` in the horizontal plane, climb rate ``hdot`` limited, and the roll angle of
  the coordinated turn ``phi = atan(V omega / g0)`` limited by the bank limit (which bounds
  ``omega`` by ``g0 tan(bank_max) / V``).

The heading law of both (docs/theory.md section 9)::

    psi_d     = atan2(u_y, u_x)
    psidot_d  = (u_x udot_y - u_y udot_x) / (u_x^2 + u_y^2)
    udot      = du/dX Xdot + du/dtheta thetadot + du/dt
    omega     = sat(psidot_d + k_psi h(psi_d - psi), turn limit)

with ``h(e) = sin e`` where ``cos e >= 0`` and ``sign(sin e)`` (``+1`` at ``e = pi``) beyond a
quarter turn: the sine law for small errors, at full strength beyond 90 degrees so that a
vehicle facing away from the field does not rest on the antipodal equilibrium of the pure
sine law. ``du/dX`` and ``du/dtheta`` are exact (:func:`field_jacobians`, from
:meth:`coopgvf.model.field.GuidingField.jacobian` and the closed-form frame of a rigid target);
``du/dt``, the moving frame's own contribution, is a central difference in time along the
target's motion (:func:`field_time_derivative`).

Feasibility (:meth:`coopgvf.engine.vehicle_system.VehicleSystem.demand`,
:mod:`~coopgvf.model.vehicles.feasibility`): at every stored sample, the command each agent would
need once converged, at its current ``theta`` (the point ``f(theta)`` of the path, moving
with the ideal ``thetadot = s``), is compared with its limits. A demand beyond a limit for
longer than the model's ``grace`` period (1 s by default) makes the run infeasible: a
:class:`UserWarning` names the first agent, time and reason, and ``result.attrs`` holds
``feasible`` and ``infeasible_first`` (written to ``summary.json``).

The package is the model (it runs nothing): :mod:`~coopgvf.model.vehicles.models`,
:mod:`~coopgvf.model.vehicles.laws`, :mod:`~coopgvf.model.vehicles.feasibility` and
:mod:`~coopgvf.model.vehicles.wind_triangle` (the wind triangle of a fixed-wing in a steady wind).
The system that
integrates vehicles is :class:`coopgvf.engine.vehicle_system.VehicleSystem` (the engine), its figure
:func:`coopgvf.outputs.figures.vehicles.plot_vehicle_result` (the outputs).
"""

from __future__ import annotations

from coopgvf.model.vehicles.feasibility import LIMIT_MARGIN, describe_infeasibility, find_violations
from coopgvf.model.vehicles.laws import (
    SPEED_EPS,
    TIME_STEP,
    field_jacobians,
    field_time_derivative,
    heading_correction,
    vehicle_laws,
)
from coopgvf.model.vehicles.models import (
    GRAVITY,
    MODELS,
    FixedWingModel,
    IntegratorModel,
    UnicycleModel,
    VehicleModel,
    VehicleParams,
)

__all__ = [
    "GRAVITY",
    "LIMIT_MARGIN",
    "MODELS",
    "SPEED_EPS",
    "TIME_STEP",
    "FixedWingModel",
    "IntegratorModel",
    "UnicycleModel",
    "VehicleModel",
    "VehicleParams",
    "describe_infeasibility",
    "field_jacobians",
    "field_time_derivative",
    "find_violations",
    "heading_correction",
    "vehicle_laws",
]
