"""The communication model at the ticks of an on-board loop (the JSBSim flight loop).

:func:`~coopgvf.engine.communication.run.simulate_with_communication` runs the message model of this
package inside a fixed-step RK4 integration. An on-board guidance loop has no RK4 stages: it
computes each agent's command once per tick and holds it. :class:`TickExchange` runs the same
links, losses, delays, jitter, estimators, timeout and topology switches (the same
``Network``, drawing the same random numbers in the same order) at those ticks, with the
guidance tick ``1 / rate`` as the step. At each tick, in the order of the RK4 loop's step
boundaries:

1. topology switches take effect;
2. the messages that arrived by the tick are processed (in order of arrival);
3. every agent due to broadcast sends ``(theta_i, thetadot_i, t)``, its ``theta`` at the
   tick and the rate it last computed (see :meth:`TickExchange.exchange`); zero-delay
   messages are used at once;
4. each receiver's estimate of every neighbour heard within ``timeout`` (``extrapolate``
   or ``hold``) at the tick's time is what its controller uses; a neighbour not heard is
   left out of its consensus sum.

With a broadcast at every tick and no delay or loss (or ``rate = "continuous"``) every
receiver uses its neighbours' ``theta`` of the same tick: the loop without communication.
Dropouts freeze an agent in place, which an aircraft cannot do: they are refused here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from coopgvf.engine.communication.config import Communication
from coopgvf.engine.communication.log import CommunicationLog
from coopgvf.engine.communication.network import Network
from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = ["TickExchange"]


class TickExchange:
    """The agents' ``theta`` exchanged through ``comm`` at the ticks of a guidance loop.

    Parameters
    ----------
    system : CooperativeSystem
        Its formation gives the links (both directions of every edge).
    comm : Communication
        Rate (a whole multiple of the tick's period, or continuous), delay, jitter, loss,
        estimator, rate carried, timeout, topology; no dropouts.
    tick : float
        Period of the guidance loop, s.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle
    >>> sys_ = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], 0.0, 0.0, "0"),
    ...     positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 1.0],
    ...     formation=Formation(2, [(1, 2)], [0.5]), k_c=1.0)
    >>> ex = TickExchange(sys_, Communication(10.0, delay=0.05), 0.05)
    >>> ex.exchange(0.0, [0.0, 1.0], [1.0, 1.0])   # sent now, not arrived yet
    [{}, {}]
    >>> ex.exchange(0.05, [0.05, 1.05], [1.0, 1.0])  # the messages of t = 0, extrapolated
    [{2: 1.05}, {1: 0.05}]
    >>> ex.log().summary()["delivered"]
    2
    """

    def __init__(self, system: CooperativeSystem, comm: Communication, tick: float):
        if not isinstance(comm, Communication):
            raise CoopGVFError(f"comm must be a Communication, got {type(comm).__name__}")
        tick = float(tick)
        if not np.isfinite(tick) or tick <= 0:
            raise CoopGVFError(f"tick must be a finite number > 0 seconds, got {tick!r}")
        if comm.dropouts:
            raise CoopGVFError(
                "dropouts freeze an agent in place, which an aircraft in flight cannot do; "
                "model a silent radio with loss or with a topology switch instead"
            )
        comm.check(system, tick)
        self.comm = comm
        self._net = Network(system, comm, tick)
        self._n = 0
        net = self._net
        # per link: the receiver's agent number and the sender's (controllers number from 1)
        self._pairs = [(int(r), int(s) + 1) for r, s in zip(net.receiver, net.sender,
                                                             strict=True)]

    def exchange(self, t: float, thetas: ArrayLike, rates: ArrayLike) -> list[dict[int, float]]:
        """One tick at time ``t``: deliver, broadcast, estimate.

        Parameters
        ----------
        t : float
            The tick's time, s (ticks in increasing order, one call per tick).
        thetas : array_like, shape (N,)
            Every agent's ``theta`` at the tick (what it broadcasts).
        rates : array_like, shape (N,)
            The ``thetadot`` each agent's message carries: its path-following rate
            ``chi_theta`` (``comm.thetadot == "guidance"``) or its whole ``thetadot``
            (``"total"``), as last computed.

        Returns
        -------
        list of dict
            Per agent (index ``i`` for agent ``i + 1``): ``{j: theta_j_hat(t)}`` for the
            neighbours ``j`` heard within the timeout on an active edge.
        """
        net = self._net
        t = float(t)
        theta = np.asarray(thetas, dtype=float)
        rate = np.asarray(rates, dtype=float)
        agents, edges = net.schedule(t)
        if self._n == 0 or not np.array_equal(edges, net.edge_on):
            net.set_activity(agents, edges)
        net.deliver(t)
        net.broadcast(self._n, t, theta, rate)
        net.deliver(t)  # zero-delay messages are used at once
        net.update_mask(t)
        self._n += 1
        if self.comm.estimator == "extrapolate":
            held = net.m_theta + net.m_thetadot * (t - net.m_sent)
        else:
            held = net.m_theta
        hat = np.where(net.live, theta[net.sender], held)
        known: list[dict[int, float]] = [{} for _ in range(net.n_agents)]
        for k in np.flatnonzero(net.mask):
            receiver, sender = self._pairs[k]
            known[receiver][sender] = float(hat[k])
        return known

    def log(self) -> CommunicationLog:
        """Every message so far (see :class:`~coopgvf.engine.communication.CommunicationLog`)."""
        return self._net.log()
