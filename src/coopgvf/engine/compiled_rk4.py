"""Compiled fixed-step RK4 for the common case: closed-form paths on rigid moving frames.

The generic engine (:class:`coopgvf.engine.solvers.RK4` with ``engine="numpy"``) evaluates the
right-hand side with numpy, which costs tens of array passes per evaluation. For the case
that covers the paper, swarms and sweeps — a :class:`~coopgvf.model.paths.TrigPath` (line,
circle, ellipse, Lissajous, trefoil, lemniscate, helix) on a
:class:`~coopgvf.model.transforms.Rigid2D` or :class:`~coopgvf.model.transforms.Rigid3D` frame —
this
module fuses the whole RK4 step into one compiled loop over agents (C, ``_rk4.c`` in the
compiled core :mod:`coopgvf.model.compiled`, built at install and called through ctypes; threads
over the machine's cores for large swarms).

It computes exactly the same equations as the generic engine (tests compare the two to
round-off): the target's kinematics do not depend on the agents, so its RK4 stages are
computed first in Python (calling the user's formulas; :mod:`coopgvf.engine.target_trajectory`),
and the
agents' RK4 then reads them.

Many runs that share the step (a *batch*) are integrated together as one system: each agent
carries the index of its parameter set (gains, path) and of its target.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.system import CooperativeSystem
from coopgvf.engine.target_trajectory import target_rk4
from coopgvf.errors import CoopGVFError
from coopgvf.model.compiled import Avoid, Frame2, Frame3, avoid_row, library, parameter_sets
from coopgvf.model.paths.trig import TrigPath
from coopgvf.model.rotations import PITCH_MARGIN, body_rates_from_euler_rates, body_to_inertial_zyx
from coopgvf.model.targets import Aircraft, Static, Unicycle
from coopgvf.model.transforms import Rigid2D, Rigid3D
from coopgvf.model.vehicles import TIME_STEP

__all__ = ["FastRK4", "available", "supports", "threads"]


def supports(system) -> bool:
    """Whether ``system`` can use the compiled RK4 (closed-form path, rigid frame).

    A plain :class:`~coopgvf.engine.system.CooperativeSystem`, or a vehicle system (see
    :func:`is_vehicle_system`); other subclasses change the dynamics.
    """
    if type(system) is not CooperativeSystem and not is_vehicle_system(system):
        return False
    return isinstance(system.field.path, TrigPath) and type(system.transform) in (
        Rigid2D,
        Rigid3D,
    )


def is_vehicle_system(system) -> bool:
    """Whether the class of ``system`` itself defines ``vehicle_rows``.

    Such a system (:class:`~coopgvf.engine.vehicle_system.VehicleSystem`) declares that its agents
    run the
    vehicle laws of the compiled core: state ``(X, theta, psi)`` per agent, the laws of
    ``vehicle_rows()`` (its rows and wind), its headings in ``headings`` and which agents have
    one in ``params.steered``. A subclass that changes the dynamics does not inherit it.
    """
    return "vehicle_rows" in vars(type(system))


# ----------------------------------------------------------------------------------------
# target stages (Python: they call the user's formulas)
# ----------------------------------------------------------------------------------------
def _frame_params(dim: int, zeta: NDArray, zetadot: NDArray) -> NDArray:
    """What the kernel reads of the frame, for states ``zeta (..., m)`` and their rates.

    2-D: ``(x_d, y_d, cos psi, sin psi, xdot_d, ydot_d, psidot)``; 3-D: ``(X_d, C row-major,
    Xdot_d, body rates omega)`` (:class:`~coopgvf.model.compiled.Frame2`, ``Frame3``).
    """
    if dim == 2:
        out = np.empty(zeta.shape[:-1] + (Frame2.SIZE,))
        out[..., Frame2.XD:Frame2.XD + 2] = zeta[..., :2]
        out[..., Frame2.COS] = np.cos(zeta[..., 2])
        out[..., Frame2.SIN] = np.sin(zeta[..., 2])
        out[..., Frame2.VD:Frame2.VD + 2] = zetadot[..., :2]
        out[..., Frame2.W] = zetadot[..., 2]
        return out
    c = body_to_inertial_zyx(zeta[..., 3:6])
    out = np.empty(zeta.shape[:-1] + (Frame3.SIZE,))
    out[..., Frame3.XD:Frame3.XD + 3] = zeta[..., :3]
    out[..., Frame3.C:Frame3.C + 9] = c.reshape(c.shape[:-2] + (9,))
    out[..., Frame3.VD:Frame3.VD + 3] = zetadot[..., :3]
    out[..., Frame3.W:Frame3.W + 3] = body_rates_from_euler_rates(zeta[..., 3:6],
                                                                  zetadot[..., 3:6])
    return out


#: Frame parameters per RK4 stage that the kernel reads (see :func:`_frame_params`).
_FRAME_PARAMS = {2: 7, 3: 18}
#: Target state sizes (Rigid2D, Rigid3D).
_STATE_SIZE = {2: 3, 3: 6}


def trajectory_bytes(dim: int, n_targets: int, n_steps: int) -> int:
    """Bytes that :meth:`FastRK4.run` holds at once for the targets' trajectories.

    Per step and target: the frame parameters of the four stages (``4 P`` floats) twice
    (per target, then gathered for the kernel), their finiteness mask and the states
    (``m`` floats); while computing them, the stages and rates of the kinematics (``8 m``
    floats) and the closed forms' temporaries. Measured peaks (tracemalloc, 10^5 and
    4 x 10^5 steps) are 504 B per step in 2-D and 1104-1258 B in 3-D; the estimate,
    ``72 P + 8 m``, is 528 and 1344 B.

    Examples
    --------
    >>> trajectory_bytes(2, 1, 1_000_000) / 1e6  # MB
    528.0
    """
    p, m = _FRAME_PARAMS[dim], _STATE_SIZE[dim]
    return int(n_targets) * int(n_steps) * (72 * p + 8 * m)


def target_stages(kinematics, dim: int, step: float, n_steps: int, *, keep: bool = False):
    """RK4 stages of the target alone: frame parameters ``(n_steps, 4, P)`` and states.

    Returns ``(params, states, n_done, error)``: ``states[s]`` is ``zeta`` after ``s`` steps;
    when the kinematics raise (e.g. pitch reaching +-pi/2) ``n_done < n_steps`` and ``error``
    is the exception. With ``keep``, the :class:`~coopgvf.engine.target_trajectory.RK4Stages` too
    (fifth).
    """
    run = target_rk4(kinematics, step, n_steps)
    params = _frame_params(dim, run.zs, run.ks)
    if keep:
        return params, run.states, len(run.zs), run.error, run
    return params, run.states, len(run.zs), run.error


def _rates(kinematics, t: NDArray, zeta: NDArray) -> NDArray:
    """``zetadot`` at times ``t (...)`` and states ``zeta (..., m)`` (vectorised for unicycle
    and aircraft targets; :meth:`~coopgvf.model.targets.AbstractKinematics.derivative` per time
    otherwise)."""
    if isinstance(kinematics, Unicycle):
        v, w = kinematics.speed.values(t), kinematics.turn_rate.values(t)
        psi = zeta[..., 2]
        return np.stack([v * np.cos(psi), v * np.sin(psi), w], axis=-1)
    if isinstance(kinematics, Aircraft):
        att = zeta[..., 3:6]
        roll, pitch = att[..., 0], att[..., 1]
        if np.all(np.abs(np.arctan2(np.sin(pitch), np.cos(pitch))) <= np.pi / 2 - PITCH_MARGIN):
            uvw = np.stack([f.values(t) for f in kinematics.body_velocity], axis=-1)
            p, q, r = (f.values(t) for f in kinematics.body_rates)
            kx = np.matmul(body_to_inertial_zyx(att), uvw[..., None])[..., 0]
            sr, cr = np.sin(roll), np.cos(roll)
            a = q * sr + r * cr
            return np.concatenate([kx, np.stack([p + a * np.tan(pitch), q * cr - r * sr,
                                                 a / np.cos(pitch)], axis=-1)], axis=-1)
    out = np.empty(zeta.shape)  # (and an aircraft at its singularity: derivative names it)
    for k in np.ndindex(t.shape):
        out[k] = kinematics.derivative(float(t[k]), zeta[k])
    return out


def frames_around(kinematics, dim: int, zs: NDArray, ks: NDArray, first: int, step: float,
                  h: float) -> NDArray:
    """The frame rows at each RK4 stage time ``+- h`` of the steps ``first, first + 1, ...``.

    With the stage states and rates ``zs, ks (B, 4, m)``: ``zeta +- h zetadot`` moving at the
    target's rate there, as :func:`coopgvf.model.vehicles.field_time_derivative` predicts them for
    the central difference ``du/dt``. Returns ``(B, 4, 2, P)``: ``[..., 0, :]`` at ``+ h``,
    ``[..., 1, :]`` at ``- h``.
    """
    t = (first + np.arange(len(zs)))[:, None] * step
    t = np.concatenate([t, t + 0.5 * step, t + 0.5 * step, t + step], axis=1)
    zp, zm = zs + h * ks, zs - h * ks
    plus = _frame_params(dim, zp, _rates(kinematics, t + h, zp))
    minus = _frame_params(dim, zm, _rates(kinematics, t - h, zm))
    return np.stack([plus, minus], axis=2)


# ----------------------------------------------------------------------------------------
# the compiled kernel (_rk4.c in the compiled core, called through ctypes)
# ----------------------------------------------------------------------------------------
_KERNEL: list = []  # [library or None], loaded on first use


def _load_kernel(name: str = "coopgvf_rk4"):
    """The entry point ``name`` of the compiled core (``coopgvf_rk4``, or
    ``coopgvf_rk4_vehicles``), or None when it is not built."""
    if not _KERNEL:
        _KERNEL.append(library())
    return None if _KERNEL[0] is None else getattr(_KERNEL[0], name)


def available() -> bool:
    """Whether the compiled kernel was built at install (it needs a C compiler).

    Without it every run uses the numpy engine, which computes the same thing more slowly.
    """
    return _load_kernel() is not None


#: Agents from which the RK4 loop runs in threads (below, waking the threads at every step
#: costs more than they save). Measured on 2 cores, ring-2d, ns per agent-step serial vs 2
#: threads: 12 agents 1800 vs 1915, 50: 494 vs 489, 100: 299 vs 266, 1,000: 128 vs 78,
#: 5,000: 114 vs 61.
PARALLEL_THRESHOLD = 100


def threads(n_agents: int) -> int:
    """Threads for a loop over ``n_agents`` agents.

    One below :data:`PARALLEL_THRESHOLD`; otherwise ``COOPGVF_THREADS`` if set, else the
    cores this process may run on.
    """
    import os

    if n_agents < PARALLEL_THRESHOLD:
        return 1
    env = os.environ.get("COOPGVF_THREADS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise CoopGVFError(
                f"COOPGVF_THREADS must be a whole number of threads, got {env!r}"
            ) from None
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# ----------------------------------------------------------------------------------------
# the integrator
# ----------------------------------------------------------------------------------------
@dataclass
class FastRK4:
    """The compiled RK4 of one system or of a batch of systems sharing dimension and step.

    Parameters
    ----------
    systems : sequence of CooperativeSystem
        Each must satisfy :func:`supports`; all of the same dimension, and all vehicle
        systems (:func:`is_vehicle_system`, run by ``coopgvf_rk4_vehicles``) or none.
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
        avoid = [getattr(s, "avoidance", None) is not None for s in systems]
        if any(avoid) and len(systems) > 1:
            raise CoopGVFError("systems with [avoidance] run one at a time, not in a batch")
        self.avoid = avoid_row(systems[0].avoidance, systems[0].dim) if avoid[0] else None
        kinds = {is_vehicle_system(s) for s in systems}
        if len(kinds) != 1:
            raise CoopGVFError("a batch must be all vehicle systems or all plain systems")
        self.vehicles = kinds.pop()
        self.systems = systems
        self.dim = dims.pop()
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
        self.sets = parameter_sets(sets, self.dim)
        self._adjacency(systems, n_total)
        if self.vehicles:
            self._vehicle_rows(systems)

    def _vehicle_rows(self, systems) -> None:
        """The vehicle rows ``(N, Vehicle.SIZE)``, the wind per agent ``(N, 3)`` (zero: calm;
        None when every run is calm) and which targets move (``du/dt`` then is not 0)."""
        rows, winds, calm = [], [], True
        for s in systems:
            r, w = s.vehicle_rows()
            rows.append(np.asarray(r, dtype=float))
            calm = calm and w is None
            winds.append(np.zeros((s.n_agents, 3)) if w is None else np.broadcast_to(
                np.asarray(w, dtype=float), (s.n_agents, 3)))
        self.vrows = np.ascontiguousarray(np.concatenate(rows))
        self.wind = None if calm else np.ascontiguousarray(np.concatenate(winds))
        self.moving = np.array([not isinstance(k, Static) for k in self.targets],
                               dtype=np.int64)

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

    def _frames(self, tp_all: NDArray, runs, step: float, n_run: int):
        """``frames(a, b)``: the vehicles' frame rows of steps ``a..b-1`` for the kernel,
        ``(b - a, 4, T, 3 P)``: per target the rows at the stage time, at ``+ TIME_STEP`` and at
        ``- TIME_STEP`` (left 0 for a static target, whose ``du/dt`` is 0), made for windows of
        at least 256 steps at a time."""
        n_t, size = tp_all.shape[2], tp_all.shape[3]
        window: list = [0, 0, None]

        def frames(a: int, b: int) -> NDArray:
            if not window[0] <= a < b <= window[1]:
                e = min(n_run, max(b, a + 256))
                blk = np.zeros((e - a, 4, n_t, 3 * size))
                blk[..., :size] = tp_all[a:e]
                for j, kin in enumerate(self.targets):
                    if self.moving[j]:
                        r = runs[j]
                        around = frames_around(kin, self.dim, r.zs[a:e], r.ks[a:e], a, step,
                                               TIME_STEP)
                        blk[:, :, j, size:] = around.reshape(e - a, 4, 2 * size)
                window[:] = [a, e, blk]
            return window[2][a - window[0]:b - window[0]]

        return frames

    def _interrupted_at_start(self, n: int):
        """Ctrl-C while the target's stages were computed: the initial state only."""
        out = []
        for s in self.systems:
            y0 = s.initial_state()[None, :]
            out.append((np.zeros(1), y0, "interrupted",
                        "interrupted by the user at t = 0 s (while preparing the run)", 0))
        return out

    @staticmethod
    def _target_too_large(tp_all: NDArray, s_done: int, target: int) -> bool:
        """Whether the target's frame in the step that failed is so large that its square
        overflows (every agent's feed-forward then does): the target is to blame."""
        k = min(s_done, len(tp_all) - 1)
        if k < 0:
            return False
        with np.errstate(over="ignore", invalid="ignore"):
            return not np.isfinite(np.linalg.norm(tp_all[k, :, target, :]))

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
        avoid = self.avoid is not None
        kernel = _load_kernel("coopgvf_rk4_avoid" if avoid else
                              "coopgvf_rk4_vehicles" if self.vehicles else "coopgvf_rk4")
        if kernel is None:
            raise CoopGVFError(
                "the compiled kernel is not built (it needs a C compiler when coopgvf is "
                "installed); use engine='numpy'"
            )
        n_steps = round(t_end / step)
        n = self.dim
        stages, states, done = [], [], []
        first_error = None
        vehicles = self.vehicles
        try:
            computed = [target_stages(kin, n, step, n_steps, keep=vehicles)
                        for kin in self.targets]
        except KeyboardInterrupt:
            computed = None
        if computed is None:
            return self._interrupted_at_start(n)
        runs = [c[4] for c in computed] if vehicles else []
        for par, st, n_done, err, *_ in computed:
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
        y = np.empty((n_total, n + 2 if vehicles else n + 1))
        for k, s in enumerate(self.systems):
            a, b = self.offsets_agents[k], self.offsets_agents[k + 1]
            y[a:b, :n] = s.positions
            y[a:b, n] = s.thetas
            if vehicles:
                y[a:b, n + 1] = s.headings
        n_threads = threads(n_total)
        work = np.empty(3 * y.size)
        fixed = (n, n_threads)
        n_par = tp_all.shape[3] * (3 if vehicles else 1)
        sizes = (tp_all.shape[2], n_par, n_total, self.sets.shape[1])
        arrays = [a.ctypes.data for a in (self.tgt, self.pset, self.sets, self.ptr, self.nbr,
                                          self.dlt, self.wts, work)]
        step_bytes = tp_all[0].nbytes if n_run else 0
        frames = None
        if vehicles:
            arrays += [self.vrows.ctypes.data, 0 if self.wind is None else self.wind.ctypes.data,
                       self.moving.ctypes.data, TIME_STEP]
            frames = self._frames(tp_all, runs, step, n_run)
        if avoid:  # the safety filter (_avoid.h): its parameters and work
            if not vehicles:
                arrays += [0, 0, 0, 0.0]
            n_obs = int(self.avoid[Avoid.NOBS])
            av_work = np.empty(4 * n_total * (n + 2) + n_total + 2 * n_obs * n + 1)
            arrays += [int(vehicles), self.avoid.ctypes.data, av_work.ctypes.data]
        # steered agents: their headings follow the thetas in each system's output rows
        steered = [np.flatnonzero(s.params.steered) if vehicles else np.zeros(0, dtype=int)
                   for s in self.systems]
        # each system's output rows ``[zeta, positions, thetas]``, allocated once (t = 0, every
        # ``every``-th step, and t_end) and filled as the run samples
        n_rows = 1 + n_run // every + int(n_run == n_steps and n_steps % every != 0)
        bounds = list(zip(self.offsets_agents[:-1], self.offsets_agents[1:], strict=True))
        zsize = [states[self.tgt[a]].shape[1] for a, _ in bounds]
        many = len(self.systems) > 1
        if many:  # a batch: every agent's sample in one array, split into the runs at the end
            pos, ths = np.empty((n_rows, n_total, n)), np.empty((n_rows, n_total))
            psis = np.empty((n_rows, n_total)) if vehicles else None

            def record(row: int) -> None:
                pos[row] = y[:, :n]
                ths[row] = y[:, n]
                if psis is not None:
                    psis[row] = y[:, n + 1]
        else:  # one system: its output rows directly (no second copy of a large swarm)
            z0 = zsize[0]
            heads = steered[0]
            end = z0 + n_total * (n + 1)
            outs = [np.empty((n_rows, end + len(heads)))]

            def record(row: int) -> None:
                outs[0][row, z0:z0 + n_total * n] = y[:, :n].reshape(-1)
                outs[0][row, z0 + n_total * n:end] = y[:, n]
                if len(heads):
                    outs[0][row, end:] = y[heads, n + 1]

        samples = [0]
        record(0)
        status, message = "success", "the run reached t_end"
        agents_failed = False  # the agents' state, not the target's, stopped the run
        h = step
        s_done = 0
        # one compiled call per output sample, and at most about 0.1 s of work per call so
        # that progress and Ctrl-C are seen between calls (the kernel runs without the
        # interpreter)
        chunk = max(1, min(every, int(2e6 // max(1, n_total))))
        try:
            while s_done < n_run:
                upto = min(n_run, s_done + chunk, (s_done // every + 1) * every)
                m = upto - s_done
                if frames is None:
                    tp = tp_all.ctypes.data + s_done * step_bytes
                else:  # the frames at the stage times and +- TIME_STEP (kept alive as block)
                    block = frames(s_done, upto)
                    tp = block.ctypes.data
                done = kernel(*fixed, m, h, y.ctypes.data, tp, *sizes, *arrays)
                if done < 0:
                    raise CoopGVFError(f"the safety filter ran out of memory at t = "
                                       f"{s_done * h:.6g} s")
                bad = done < m
                s_done += done
                if bad or not np.all(np.isfinite(y)):
                    self._bad_agent = int(np.argmax(~np.all(np.isfinite(y), axis=1)))
                    agents_failed = True
                    status = "failed"
                    message = f"the state became non-finite at t = {s_done * h:.6g} s"
                    break
                if s_done % every == 0 or s_done == n_steps:
                    record(len(samples))
                    samples.append(s_done)
                if progress is not None:
                    progress(s_done * h)
        except KeyboardInterrupt:
            status = "interrupted"
            message = f"interrupted by the user at t = {samples[-1] * h:.6g} s"
        except CoopGVFError as err:  # raised by ``progress``, e.g. a time limit
            status, message = "failed", str(err)
        if status == "success" and first_error is not None:
            n_done, err = first_error
            text = str(err)
            if "t = " not in text:
                text = f"after t = {n_done * h:.6g} s (the target): {text}"
            status, message = "failed", text
        out = []
        ts = np.array(samples, dtype=float) * h
        r = len(samples)
        for z, (a, b), heads in zip(zsize, bounds, steered, strict=True):
            if many:
                end = z + (b - a) * (n + 1)
                yk = np.empty((r, end + len(heads)))
                yk[:, z:z + (b - a) * n] = pos[:r, a:b].reshape(r, -1)
                yk[:, z + (b - a) * n:end] = ths[:r, a:b]
                if len(heads):
                    yk[:, end:] = psis[:r, a + heads]
            else:
                yk = outs[0] if r == n_rows else outs[0][:r].copy()  # stopped early: the rows
            yk[:, :z] = states[self.tgt[a]][samples]
            msg = message
            if status == "failed" and agents_failed:
                i = self._bad_agent
                where = (
                    f"agent {i - a + 1}" if a <= i < b else "another run of the batch"
                )
                if a <= i < b and self._target_too_large(tp_all, s_done, int(self.tgt[a])):
                    where = "the target, whose state or rate is beyond the float range"
                msg = f"{message} ({where})"
            out.append((ts, yk, status, msg, 4 * s_done))
        return out
