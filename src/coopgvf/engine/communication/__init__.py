"""Imperfect communication of the virtual coordinates: sampled, delayed, lossy messages.

The consensus term of docs/theory.md section 5 assumes that agent ``i`` knows every neighbour's
``theta_j`` at every instant. Here each agent broadcasts, at a fixed rate, a message
``(theta_j, thetadot_j, t_sent)``; every directed link ``j -> i`` of the communication graph
loses it with probability ``loss`` or delivers it ``delay`` (plus a uniform ``jitter``) later.
Agent ``i`` keeps the newest message received from each neighbour and uses the estimate::

    extrapolate (default):  theta_j_hat(t) = theta_j + thetadot_j (t - t_sent)
    hold:                   theta_j_hat(t) = theta_j

The rate a message carries is by default the sender's path-following rate ``chi_theta_j``
(``thetadot="guidance"``: its thetadot without its own consensus correction ``k_c c_j``,
about ``(-1)^n`` once on the path), which removes the drift a held value lags by;
``thetadot="total"`` sends the whole ``thetadot_j``, whose consensus part, extrapolated over
the message's age, overshoots when ``k_c`` times the age is of order 1 (the paper's 3-D case
with ``k_c = 5`` diverges at 5 Hz with no loss; docs/communication.md).

in ``c_i = -sum_j a_ij (theta_i - theta_j_hat - Delta_ij)``, over the neighbours heard within
``timeout`` (a neighbour not heard for longer is left out of the sum until heard again).
Agents can drop out (stop moving and broadcasting) and rejoin; the set of active edges can
switch on a schedule.

The run is a fixed-step RK4 loop (:func:`simulate_with_communication`). Communication events
happen at step boundaries:

1. dropouts, rejoins and topology switches take effect at the first step boundary at or after
   their time;
2. messages that arrived by the boundary are processed in order of arrival (a message older
   than the one held, which jitter can cause, is ignored; a message to an inactive agent is
   discarded), so a delay that is not a multiple of the step is rounded up to the next
   boundary for use, while the log keeps the true arrival time;
3. agents whose broadcast is due send ``(theta_i, thetadot_i, t)``, with ``thetadot_i`` from
   the right-hand side at the boundary (see above); zero-delay messages are used at once;
4. the neighbours heard within ``timeout`` are fixed for the step, and the estimates are
   evaluated at each RK4 stage's time (extrapolation) from the messages held at the boundary.

The broadcast period must be a whole multiple of the step. Random draws come from
``numpy.random.default_rng`` streams spawned from ``seed`` (one for broadcast phases, one for
the links), drawn in a fixed order (by step, then link), so a seed fixes the run.
``rate=None`` (``"continuous"``) with no delay, jitter or loss uses the true ``theta_j`` at
every stage, so it reproduces :func:`coopgvf.engine.simulate.simulate` with ``method="rk4"``.

The sub-package holds one concept per module:

- :mod:`coopgvf.engine.communication.events`: the dropout and topology-switch records;
- :mod:`coopgvf.engine.communication.config`: :class:`Communication`, the settings and schedules;
- :mod:`coopgvf.engine.communication.log`: :class:`CommunicationLog` and its xarray conversion;
- :mod:`coopgvf.engine.communication.network`: the links, the receivers' messages, the queue;
- :mod:`coopgvf.engine.communication.rhs`: the right-hand side fed by the receivers' estimates;
- :mod:`coopgvf.engine.communication.run`: the integration loop :func:`simulate_with_communication`.

A scenario file with a ``[communication]`` section runs here through :mod:`coopgvf.scenario.runner`
(:func:`coopgvf.scenario.runner.run_with_log` also returns the message log).
"""

from coopgvf.engine.communication.config import ESTIMATORS, THETADOTS, Communication
from coopgvf.engine.communication.events import Dropout, TopologySwitch
from coopgvf.engine.communication.log import (
    STATUS_NAMES,
    CommunicationLog,
    communication_log_to_xarray,
)
from coopgvf.engine.communication.run import simulate_with_communication

__all__ = [
    "ESTIMATORS",
    "STATUS_NAMES",
    "THETADOTS",
    "Communication",
    "CommunicationLog",
    "Dropout",
    "TopologySwitch",
    "communication_log_to_xarray",
    "simulate_with_communication",
]
