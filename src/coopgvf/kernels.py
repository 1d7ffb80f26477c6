"""Compiled fixed-step RK4 for the common case: closed-form paths on rigid moving frames.

The generic engine (:mod:`coopgvf.simulation`) evaluates the right-hand side with numpy, which
costs tens of array passes per evaluation. For the case that covers the paper, swarms and
sweeps — a :class:`~coopgvf.paths.TrigPath` (line, circle, ellipse, Lissajous, trefoil,
lemniscate, helix) on a :class:`~coopgvf.transforms.Rigid2D` or
:class:`~coopgvf.transforms.Rigid3D` frame — this module fuses the whole RK4 step into one
compiled loop over agents (numba, parallel over the machine's cores for large swarms).

It computes exactly the same equations as the generic engine (tests compare the two to
round-off): the target's kinematics do not depend on the agents, so its RK4 stages are
computed first in Python (calling the user's formulas), and the agents' RK4 then reads them.

Many runs that share the step (a *batch*) are integrated together as one system: each agent
carries the index of its parameter set (gains, path) and of its target.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.paths.trig import TrigPath
from coopgvf.rotations import body_rates_from_euler_rates, body_to_inertial_zyx
from coopgvf.transforms import Rigid2D, Rigid3D

__all__ = ["FastRK4", "supports"]


def supports(system) -> bool:
    """Whether ``system`` can use the compiled RK4 (closed-form path, rigid frame)."""
    from coopgvf.simulation import CooperativeSystem

    if type(system) is not CooperativeSystem:  # subclasses change the dynamics
        return False
    return isinstance(system.field.path, TrigPath) and type(system.transform) in (
        Rigid2D,
        Rigid3D,
    )


# ----------------------------------------------------------------------------------------
# target stages (Python: they call the user's formulas)
# ----------------------------------------------------------------------------------------
def _frame_params(dim: int, zeta: NDArray, zetadot: NDArray) -> NDArray:
    if dim == 2:
        c, s = np.cos(zeta[2]), np.sin(zeta[2])
        return np.array([zeta[0], zeta[1], c, s, zetadot[0], zetadot[1], zetadot[2]])
    c = body_to_inertial_zyx(zeta[3:6])
    w = body_rates_from_euler_rates(zeta[3:6], zetadot[3:6])
    return np.concatenate([zeta[:3], c.ravel(), zetadot[:3], w])


def target_stages(kinematics, dim: int, step: float, n_steps: int):
    """RK4 stages of the target alone: frame parameters ``(n_steps, 4, P)`` and states.

    Returns ``(params, states, n_done, error)``: ``states[s]`` is ``zeta`` after ``s`` steps;
    when the kinematics raise (e.g. pitch reaching +-pi/2) ``n_done < n_steps`` and ``error``
    is the exception.
    """
    n_par = 7 if dim == 2 else 18
    params = np.empty((n_steps, 4, n_par))
    states = np.empty((n_steps + 1, kinematics.state_size))
    z = kinematics.initial_state().astype(float)
    states[0] = z
    h = step
    deriv = kinematics.derivative
    for s in range(n_steps):
        t = s * h
        try:
            k1 = deriv(t, z)
            z2 = z + 0.5 * h * k1
            k2 = deriv(t + 0.5 * h, z2)
            z3 = z + 0.5 * h * k2
            k3 = deriv(t + 0.5 * h, z3)
            z4 = z + h * k3
            k4 = deriv(t + h, z4)
        except CoopGVFError as err:
            return params[:s], states[: s + 1], s, err
        for j, (zz, kk) in enumerate(((z, k1), (z2, k2), (z3, k3), (z4, k4))):
            params[s, j] = _frame_params(dim, zz, kk)
        z = z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        states[s + 1] = z
    return params, states, n_steps, None


# ----------------------------------------------------------------------------------------
# compiled agent loops
# ----------------------------------------------------------------------------------------
# One compiled (numba, cached on disk) loop per dimension, serial for small swarms and
# threaded (prange) for large ones.
@nb.njit(cache=True, inline="always")
def agent2(i, xs, th, tp, tgt, pset, amp, frq, pha, off, slo, kk, gx, gg, sg, kc,
           ptr, nbr, dlt, wts, out):
    n_terms = amp.shape[2]
    ti = tgt[i]
    p = pset[i]
    w_t = th[i]
    dx = xs[i, 0] - tp[ti, 0]
    dy = xs[i, 1] - tp[ti, 1]
    c = tp[ti, 2]
    s = tp[ti, 3]
    px = c * dx + s * dy
    py = -s * dx + c * dy
    f0 = off[p, 0] + slo[p, 0] * w_t
    f1 = off[p, 1] + slo[p, 1] * w_t
    d0 = slo[p, 0]
    d1 = slo[p, 1]
    for m in range(n_terms):
        # cos/sin of (w theta) once per frequency, phases by angle addition (the paper's
        # ellipse then costs one sincos per agent and stage, as the C yardstick)
        w0 = frq[p, 0, m]
        w1 = frq[p, 1, m]
        u0 = np.cos(w0 * w_t)
        v0 = np.sin(w0 * w_t)
        if w1 == w0:
            u1 = u0
            v1 = v0
        else:
            u1 = np.cos(w1 * w_t)
            v1 = np.sin(w1 * w_t)
        cp0 = pha[p, 0, m, 0]
        sp0 = pha[p, 0, m, 1]
        cp1 = pha[p, 1, m, 0]
        sp1 = pha[p, 1, m, 1]
        f0 += amp[p, 0, m] * (u0 * cp0 - v0 * sp0)
        f1 += amp[p, 1, m] * (u1 * cp1 - v1 * sp1)
        d0 -= amp[p, 0, m] * w0 * (v0 * cp0 + u0 * sp0)
        d1 -= amp[p, 1, m] * w1 * (v1 * cp1 + u1 * sp1)
    kp0 = kk[p, 0] * (px - f0)
    kp1 = kk[p, 1] * (py - f1)
    cx = sg[p] * d0 - gx[p, 0] * kp0
    cy = sg[p] * d1 - gx[p, 1] * kp1
    ct = sg[p] + gg[p] * (kp0 * d0 + kp1 * d1)
    cons = 0.0
    for e in range(ptr[i], ptr[i + 1]):
        cons -= wts[e] * (w_t - th[nbr[e]] - dlt[e])
    wz = tp[ti, 6]
    vx = cx - wz * py
    vy = cy + wz * px
    out[i, 0] = tp[ti, 4] + c * vx - s * vy
    out[i, 1] = tp[ti, 5] + s * vx + c * vy
    out[i, 2] = ct + kc[p] * cons

@nb.njit(cache=True, inline="always")
def agent3(i, xs, th, tp, tgt, pset, amp, frq, pha, off, slo, kk, gx, gg, sg, kc,
           ptr, nbr, dlt, wts, out):
    n_terms = amp.shape[2]
    ti = tgt[i]
    p = pset[i]
    w_t = th[i]
    d0 = xs[i, 0] - tp[ti, 0]
    d1 = xs[i, 1] - tp[ti, 1]
    d2 = xs[i, 2] - tp[ti, 2]
    # P X = C^T (X - X_d), C stored row-major in tp[ti, 3:12]
    p0 = tp[ti, 3] * d0 + tp[ti, 6] * d1 + tp[ti, 9] * d2
    p1 = tp[ti, 4] * d0 + tp[ti, 7] * d1 + tp[ti, 10] * d2
    p2 = tp[ti, 5] * d0 + tp[ti, 8] * d1 + tp[ti, 11] * d2
    f0 = off[p, 0] + slo[p, 0] * w_t
    f1 = off[p, 1] + slo[p, 1] * w_t
    f2 = off[p, 2] + slo[p, 2] * w_t
    e0 = slo[p, 0]
    e1 = slo[p, 1]
    e2 = slo[p, 2]
    for m in range(n_terms):
        w0 = frq[p, 0, m]
        w1 = frq[p, 1, m]
        w2 = frq[p, 2, m]
        u0 = np.cos(w0 * w_t)
        v0 = np.sin(w0 * w_t)
        if w1 == w0:
            u1 = u0
            v1 = v0
        else:
            u1 = np.cos(w1 * w_t)
            v1 = np.sin(w1 * w_t)
        if w2 == w0:
            u2 = u0
            v2 = v0
        elif w2 == w1:
            u2 = u1
            v2 = v1
        else:
            u2 = np.cos(w2 * w_t)
            v2 = np.sin(w2 * w_t)
        cp0 = pha[p, 0, m, 0]
        sp0 = pha[p, 0, m, 1]
        cp1 = pha[p, 1, m, 0]
        sp1 = pha[p, 1, m, 1]
        cp2 = pha[p, 2, m, 0]
        sp2 = pha[p, 2, m, 1]
        f0 += amp[p, 0, m] * (u0 * cp0 - v0 * sp0)
        f1 += amp[p, 1, m] * (u1 * cp1 - v1 * sp1)
        f2 += amp[p, 2, m] * (u2 * cp2 - v2 * sp2)
        e0 -= amp[p, 0, m] * w0 * (v0 * cp0 + u0 * sp0)
        e1 -= amp[p, 1, m] * w1 * (v1 * cp1 + u1 * sp1)
        e2 -= amp[p, 2, m] * w2 * (v2 * cp2 + u2 * sp2)
    kp0 = kk[p, 0] * (p0 - f0)
    kp1 = kk[p, 1] * (p1 - f1)
    kp2 = kk[p, 2] * (p2 - f2)
    ct = sg[p] + gg[p] * (kp0 * e0 + kp1 * e1 + kp2 * e2)
    wx = tp[ti, 15]
    wy = tp[ti, 16]
    wz = tp[ti, 17]
    v0 = sg[p] * e0 - gx[p, 0] * kp0 + wy * p2 - wz * p1
    v1 = sg[p] * e1 - gx[p, 1] * kp1 + wz * p0 - wx * p2
    v2 = sg[p] * e2 - gx[p, 2] * kp2 + wx * p1 - wy * p0
    out[i, 0] = tp[ti, 12] + tp[ti, 3] * v0 + tp[ti, 4] * v1 + tp[ti, 5] * v2
    out[i, 1] = tp[ti, 13] + tp[ti, 6] * v0 + tp[ti, 7] * v1 + tp[ti, 8] * v2
    out[i, 2] = tp[ti, 14] + tp[ti, 9] * v0 + tp[ti, 10] * v1 + tp[ti, 11] * v2
    cons = 0.0
    for e in range(ptr[i], ptr[i + 1]):
        cons -= wts[e] * (w_t - th[nbr[e]] - dlt[e])
    out[i, 3] = ct + kc[p] * cons

def advance2(y, tps, h, tgt, pset, amp, frq, pha, off, slo, kk, gx, gg, sg, kc,
            ptr, nbr, dlt, wts, k1, k2, k3, k4, xs, th):
    """RK4 steps with the target stages ``tps (steps, 4, T, P)``; returns the
    number of steps done (fewer when the state became non-finite)."""
    n_agents = y.shape[0]
    n = y.shape[1] - 1
    for st in range(tps.shape[0]):
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a]
            th[i] = y[i, n]
        tpk = tps[st, 0]
        for i in nb.prange(n_agents):
            agent2(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k1)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + 0.5 * h * k1[i, a]
            th[i] = y[i, n] + 0.5 * h * k1[i, n]
        tpk = tps[st, 1]
        for i in nb.prange(n_agents):
            agent2(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k2)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + 0.5 * h * k2[i, a]
            th[i] = y[i, n] + 0.5 * h * k2[i, n]
        tpk = tps[st, 2]
        for i in nb.prange(n_agents):
            agent2(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k3)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + h * k3[i, a]
            th[i] = y[i, n] + h * k3[i, n]
        tpk = tps[st, 3]
        for i in nb.prange(n_agents):
            agent2(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k4)
        bad = 0
        for i in nb.prange(n_agents):
            for a in range(n + 1):
                v = y[i, a] + (h / 6.0) * (
                    k1[i, a] + 2.0 * k2[i, a] + 2.0 * k3[i, a] + k4[i, a]
                )
                y[i, a] = v
                if not np.isfinite(v):
                    bad += 1
        if bad > 0:
            return st + 1
    return tps.shape[0]



def advance3(y, tps, h, tgt, pset, amp, frq, pha, off, slo, kk, gx, gg, sg, kc,
            ptr, nbr, dlt, wts, k1, k2, k3, k4, xs, th):
    """RK4 steps with the target stages ``tps (steps, 4, T, P)``; returns the
    number of steps done (fewer when the state became non-finite)."""
    n_agents = y.shape[0]
    n = y.shape[1] - 1
    for st in range(tps.shape[0]):
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a]
            th[i] = y[i, n]
        tpk = tps[st, 0]
        for i in nb.prange(n_agents):
            agent3(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k1)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + 0.5 * h * k1[i, a]
            th[i] = y[i, n] + 0.5 * h * k1[i, n]
        tpk = tps[st, 1]
        for i in nb.prange(n_agents):
            agent3(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k2)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + 0.5 * h * k2[i, a]
            th[i] = y[i, n] + 0.5 * h * k2[i, n]
        tpk = tps[st, 2]
        for i in nb.prange(n_agents):
            agent3(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k3)
        for i in nb.prange(n_agents):
            for a in range(n):
                xs[i, a] = y[i, a] + h * k3[i, a]
            th[i] = y[i, n] + h * k3[i, n]
        tpk = tps[st, 3]
        for i in nb.prange(n_agents):
            agent3(i, xs, th, tpk, tgt, pset, amp, frq, pha, off, slo, kk, gx,
                  gg, sg, kc, ptr, nbr, dlt, wts, k4)
        bad = 0
        for i in nb.prange(n_agents):
            for a in range(n + 1):
                v = y[i, a] + (h / 6.0) * (
                    k1[i, a] + 2.0 * k2[i, a] + 2.0 * k3[i, a] + k4[i, a]
                )
                y[i, a] = v
                if not np.isfinite(v):
                    bad += 1
        if bad > 0:
            return st + 1
    return tps.shape[0]



def _compiled(func, parallel: bool):
    """``func`` compiled serially, or in parallel threads under its own cache name.

    The parallel copy gets a distinct name so that numba's on-disk cache keeps the two
    variants apart (it keys the cache by qualified name, not by compilation flags).
    """
    if not parallel:
        return nb.njit(cache=True)(func)
    name = f"{func.__name__}_parallel"
    copy = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__)
    copy.__qualname__ = name
    return nb.njit(cache=True, parallel=True)(copy)


#: Agents from which the RK4 loop runs in parallel threads (below, threads cost more than
#: they save: measured 113 vs 125 ns/agent-step at 1,000 agents, 140 vs 72 at 10,000).
PARALLEL_THRESHOLD = 5000

_ADVANCE = {
    (2, False): _compiled(advance2, False),
    (3, False): _compiled(advance3, False),
    (2, True): _compiled(advance2, True),
    (3, True): _compiled(advance3, True),
}


# ----------------------------------------------------------------------------------------
# the integrator
# ----------------------------------------------------------------------------------------
def _path_arrays(path: TrigPath, k_max: int):
    n = path.dim
    amp = np.zeros((n, k_max))
    frq = np.zeros((n, k_max))
    pha = np.zeros((n, k_max, 2))  # cos and sin of the phases
    pha[..., 0] = 1.0
    kk = path._amp.shape[1]
    amp[:, :kk], frq[:, :kk] = path._amp, path._freq
    pha[:, :kk, 0], pha[:, :kk, 1] = np.cos(path._phase), np.sin(path._phase)
    return amp, frq, pha, path._offset, path._slope


@dataclass
class FastRK4:
    """The compiled RK4 of one system or of a batch of systems sharing dimension and step.

    Parameters
    ----------
    systems : sequence of CooperativeSystem
        Each must satisfy :func:`supports`; all of the same dimension.
    """

    systems: Sequence

    def __post_init__(self) -> None:
        systems = list(self.systems)
        if not systems:
            raise CoopGVFError("a batch needs at least one system")
        dims = {s.dim for s in systems}
        if len(dims) != 1:
            raise CoopGVFError(f"a batch must have one dimension, got {sorted(dims)}")
        for k, s in enumerate(systems):
            if not supports(s):
                raise CoopGVFError(
                    f"system {k + 1} cannot use the compiled RK4: it needs a closed-form path "
                    "(TrigPath) on a rigid frame"
                )
        self.systems = systems
        self.dim = dims.pop()
        k_max = max(s.field.path._amp.shape[1] for s in systems)
        self.offsets_agents = np.cumsum([0] + [s.n_agents for s in systems])
        n_total = int(self.offsets_agents[-1])
        # parameter sets and targets, shared between runs that are identical
        pkeys: dict = {}
        tkeys: dict = {}
        self.targets: list = []
        sets: list = []
        pset = np.empty(n_total, dtype=np.int64)
        tgt = np.empty(n_total, dtype=np.int64)
        for k, s in enumerate(systems):
            fld = s.field
            pkey = (repr(fld), float(s.k_c))
            if pkey not in pkeys:
                pkeys[pkey] = len(sets)
                sets.append((fld, float(s.k_c)))
            tkey = (repr(s.kinematics), type(s.transform).__name__)
            if tkey not in tkeys:
                tkeys[tkey] = len(self.targets)
                self.targets.append(s.kinematics)
            a, b = self.offsets_agents[k], self.offsets_agents[k + 1]
            pset[a:b] = pkeys[pkey]
            tgt[a:b] = tkeys[tkey]
        self.pset, self.tgt = pset, tgt
        arrays = [_path_arrays(f.path, k_max) for f, _ in sets]
        self.amp = np.ascontiguousarray([a[0] for a in arrays])
        self.frq = np.ascontiguousarray([a[1] for a in arrays])
        self.pha = np.ascontiguousarray([a[2] for a in arrays])
        self.off = np.ascontiguousarray([a[3] for a in arrays])
        self.slo = np.ascontiguousarray([a[4] for a in arrays])
        self.kk = np.ascontiguousarray([f.k for f, _ in sets])
        self.gx = np.ascontiguousarray([f.g_x for f, _ in sets])
        self.gg = np.array([f.g for f, _ in sets])
        self.sg = np.array([f.sign for f, _ in sets])
        self.kc = np.array([kc for _, kc in sets])
        self._adjacency(systems, n_total)

    def _adjacency(self, systems, n_total: int) -> None:
        """CSR neighbour lists: for agent i, neighbours j with Delta_ij and weight a_ij."""
        rows, cols, dels, wts = [], [], [], []
        for k, s in enumerate(systems):
            fm = s.formation
            if fm is None or not s.k_c or fm.n_edges == 0:
                continue
            base = self.offsets_agents[k]
            t = np.array([e[0] - 1 for e in fm.edges]) + base
            h = np.array([e[1] - 1 for e in fm.edges]) + base
            rows += [t, h]
            cols += [h, t]
            dels += [fm.offsets, -fm.offsets]
            wts += [fm.weights, fm.weights]
        if rows:
            r = np.concatenate(rows)
            order = np.argsort(r, kind="stable")
            r = r[order]
            self.nbr = np.concatenate(cols)[order].astype(np.int64)
            self.dlt = np.concatenate(dels)[order].astype(float)
            self.wts = np.concatenate(wts)[order].astype(float)
            self.ptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n_total))])
        else:
            self.nbr = np.zeros(0, dtype=np.int64)
            self.dlt = np.zeros(0)
            self.wts = np.zeros(0)
            self.ptr = np.zeros(n_total + 1, dtype=np.int64)
        self.ptr = self.ptr.astype(np.int64)

    def _interrupted_at_start(self, n: int):
        """Ctrl-C while the target's stages were computed: the initial state only."""
        out = []
        for s in self.systems:
            y0 = s.initial_state()[None, :]
            out.append((np.zeros(1), y0, "interrupted",
                        "interrupted by the user at t = 0 s (while preparing the run)", 0))
        return out

    def run(
        self,
        t_end: float,
        step: float,
        every: int,
        progress: Callable[[float], None] | None = None,
    ):
        """Integrate to ``t_end`` (a whole number of steps); sample every ``every`` steps.

        Returns, per system, ``(ts, ys, status, message, nfev)`` in the layout of the
        generic engine (``ys``: ``(n_samples, state_size)``).
        """
        n_steps = round(t_end / step)
        n = self.dim
        stages, states, done = [], [], []
        first_error = None
        try:
            computed = [target_stages(kin, n, step, n_steps) for kin in self.targets]
        except KeyboardInterrupt:
            computed = None
        if computed is None:
            return self._interrupted_at_start(n)
        for par, st, n_done, err in computed:
            stages.append(par)
            states.append(st)
            done.append(n_done)
            if err is not None and first_error is None:
                first_error = (n_done, err)
        n_run = min(done)
        tp_all = np.zeros((n_run, 4, len(self.targets), stages[0].shape[-1]))
        for j, par in enumerate(stages):
            tp_all[:, :, j, :] = par[:n_run]
        finite = np.all(np.isfinite(tp_all.reshape(n_run, -1)), axis=1)
        if not np.all(finite):
            n_run = int(np.argmin(finite))
            tp_all = tp_all[:n_run]
            first_error = (n_run, CoopGVFError(
                f"the target's state became non-finite at t = {(n_run + 1) * step:.6g} s"))
        n_total = int(self.offsets_agents[-1])
        y = np.empty((n_total, n + 1))
        for k, s in enumerate(self.systems):
            a, b = self.offsets_agents[k], self.offsets_agents[k + 1]
            y[a:b, :n] = s.positions
            y[a:b, n] = s.thetas
        advance = _ADVANCE[(n, n_total >= PARALLEL_THRESHOLD)]
        k1, k2, k3, k4 = (np.empty_like(y) for _ in range(4))
        xs = np.empty((n_total, n))
        th = np.empty(n_total)
        args = (self.tgt, self.pset, self.amp, self.frq, self.pha, self.off, self.slo,
                self.kk, self.gx, self.gg, self.sg, self.kc, self.ptr, self.nbr, self.dlt,
                self.wts, k1, k2, k3, k4, xs, th)
        samples = [0]
        ys = [y.copy()]
        status, message = "success", "the run reached t_end"
        h = step
        s_done = 0
        chunk = every  # one compiled call per output sample
        try:
            while s_done < n_run:
                upto = min(n_run, s_done + chunk)
                done = advance(y, tp_all[s_done:upto], h, *args)
                bad = done < upto - s_done
                s_done += done
                if bad or not np.all(np.isfinite(y)):
                    self._bad_agent = int(np.argmax(~np.all(np.isfinite(y), axis=1)))
                    status = "failed"
                    message = f"the state became non-finite at t = {s_done * h:.6g} s"
                    break
                if s_done % every == 0 or s_done == n_steps:
                    samples.append(s_done)
                    ys.append(y.copy())
                if progress is not None:
                    progress(s_done * h)
        except KeyboardInterrupt:
            status = "interrupted"
            message = f"interrupted by the user at t = {samples[-1] * h:.6g} s"
        if status == "success" and first_error is not None:
            n_done, err = first_error
            text = str(err)
            if "t = " not in text:
                text = f"after t = {n_done * h:.6g} s (the target): {text}"
            status, message = "failed", text
        out = []
        ts = np.array(samples, dtype=float) * h
        stack = np.stack(ys)
        for k in range(len(self.systems)):
            a, b = self.offsets_agents[k], self.offsets_agents[k + 1]
            zeta = states[self.tgt[a]][samples]
            agents = stack[:, a:b, :]
            yk = np.concatenate(
                [zeta, agents[:, :, :n].reshape(len(samples), -1), agents[:, :, n]], axis=1
            )
            msg = message
            if status == "failed" and "non-finite" in message:
                i = getattr(self, "_bad_agent", -1)
                where = (
                    f"agent {i - a + 1}" if a <= i < b else "another run of the batch"
                )
                msg = f"{message} ({where})"
            out.append((ts, yk, status, msg, 4 * s_done))
        return out
