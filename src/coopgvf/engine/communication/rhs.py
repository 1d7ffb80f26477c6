"""The right-hand side of the run: the consensus term from the receivers' estimates.

Used by :func:`coopgvf.engine.communication.run.simulate_with_communication`; not public.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.communication.network import Network
    from coopgvf.engine.system import CooperativeSystem


class Rhs:
    """The right-hand side with the consensus term from the receivers' estimates.

    For a vehicle system (:class:`coopgvf.engine.vehicle_system.VehicleSystem`) the coupling ``k_c
    c_i``
    from the messages goes into the vehicle laws (the heading rate reads ``thetadot``), and
    :attr:`coupling` keeps the last one applied.
    """

    def __init__(self, system: CooperativeSystem, net: Network):
        self.vehicles = callable(getattr(system, "state_rate", None))
        # the system without its own consensus: rhs gives chi_theta, to which k_c c is added
        self.base = system if self.vehicles else dataclasses.replace(system, formation=None,
                                                                     k_c=0.0)
        self.system, self.net = system, net
        m, n, N = system.kinematics.state_size, system.dim, system.n_agents
        self.x_slice = slice(m, m + N * n)
        self.theta_slice = slice(m + N * n, m + N * (n + 1))
        self.heading_slice = slice(m + N * (n + 1), system.state_size)
        self.steered = np.flatnonzero(system.params.steered) if self.vehicles else None
        self.coupling = np.zeros(N)
        self.nfev = 0

    def __call__(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        self.nfev += 1
        system, net = self.system, self.net
        theta = y[self.theta_slice]
        if self.vehicles:
            coupling = self.coupling_at(t, theta)
            c = system.commands(t, y, coupling)
            dy = system.state_rate(c)
            self.coupling = coupling
            self.guidance = dy[self.theta_slice] - coupling  # the path-following rate
        else:
            dy = self.base.rhs(t, y)
            self.guidance = dy[self.theta_slice].copy()  # chi_theta: the path-following rate
            if net.n_links:
                dy[self.theta_slice] = dy[self.theta_slice] + system.k_c * net.consensus(t, theta)
        off = ~net.agent_on
        if off.any():
            n = system.dim
            dx = dy[self.x_slice].reshape(-1, n)
            dx[off] = 0.0
            dy[self.theta_slice][off] = 0.0
            if self.vehicles:  # an agent that is off keeps its heading too
                dy[self.heading_slice][off[self.steered]] = 0.0
        if not np.all(np.isfinite(dy)):
            raise SimulationError(f"the right-hand side became non-finite at t = {t:.6g} s")
        return dy

    def coupling_at(self, t: float, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """``k_c c_i`` from the messages held at ``t``."""
        if self.net.n_links:
            return self.system.k_c * self.net.consensus(t, theta)
        return np.zeros(self.system.n_agents)

    def sent_rate(self, dy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The thetadot messages carry, from the last evaluation ``dy`` at a boundary."""
        if self.net.comm.thetadot == "guidance":
            return self.guidance
        return dy[self.theta_slice]
