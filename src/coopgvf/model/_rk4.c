/* Compiled fixed-step RK4 of the agents of coopgvf (see kernels.py, which calls it through
 * ctypes and documents the arrays).
 *
 * Closed-form paths (sums of sinusoids plus a line, coopgvf.model.paths.TrigPath) on rigid moving
 * frames in 2-D and 3-D, for one run or a batch of runs integrated together: every agent
 * carries the index of its parameter set (path, gains) and of its target, whose RK4 stages
 * were computed beforehand (the target does not depend on the agents). The consensus term
 * reads the neighbours' theta from CSR lists.
 *
 * The equations are those of coopgvf.model.field and coopgvf.engine.simulate (the numpy engine); the two
 * agree to round-off (tests check 1e-12; the path's sinusoids are summed by frequency here).
 * The per-agent mathematics (path, field, consensus) is that of _core.h, which the on-board
 * command (_core.c) shares. Vehicle systems (coopgvf.model.vehicles: integrators with limits,
 * unicycles, fixed-wing aircraft, with a heading per agent) have their own entry point,
 * coopgvf_rk4_vehicles, whose agents run the vehicle laws of _core.h (cg_vehicle_law, the same
 * function as the on-board command, and cg_wind).
 *
 * Parallel: one OpenMP region per step, the four stages as worksharing loops over agents
 * with a barrier between them (a stage reads its neighbours' previous stage).
 *
 * Part of the compiled library coopgvf.model._core (see _core.c and setup.py).
 */
#include <stdint.h>

#include "_core.h"

typedef struct {
    int64_t n_agents, n_par;           /* agents, frame parameters per target */
    int64_t stride;                    /* doubles per parameter set (enum cg_set) */
    const int64_t *restrict tgt;       /* (N,) target of each agent */
    const int64_t *restrict pset;      /* (N,) parameter set of each agent */
    const double *restrict sets;       /* (S, stride) parameter sets */
    const int64_t *restrict ptr;       /* (N + 1,) CSR row pointers */
    const int64_t *restrict nbr;       /* (E,) neighbours */
    const double *restrict dlt;        /* (E,) offsets Delta_ij */
    const double *restrict wts;        /* (E,) weights a_ij */
    /* vehicles only (coopgvf_rk4_vehicles; NULL otherwise) */
    const double *restrict vrows;      /* (N, CG_V_SIZE) vehicle rows (enum cg_vehicle) */
    const double *restrict wind;       /* (N, 3) steady wind, or NULL for calm air */
    const int64_t *restrict moving;    /* (T,) 1: the target moves, du/dt by differences */
    double time_step;                  /* h of the central difference du/dt */
} Sys;

/* the consensus sum of agent i, theta in column col of the (N, n1) stage state x */
static inline double consensus(const Sys *restrict s, int64_t i, const double *restrict x,
                               int n1, int col, double w) {
    double cons = 0.0;
    for (int64_t e = s->ptr[i]; e < s->ptr[i + 1]; e++)
        cons = cg_consensus_term(cons, w, x[s->nbr[e] * n1 + col], s->dlt[e], s->wts[e]);
    return cons;
}

/* d/dt of agent i (X, theta) in DIM dimensions; x is the (N, DIM + 1) stage state, tp the
 * frame rows (enum cg_frame2 / cg_frame3) of each target */
#define DEFINE_AGENT(NAME, DIM)                                                               \
    static inline __attribute__((always_inline)) void NAME(const Sys *restrict s, int64_t i, \
                                                           const double *restrict x,         \
                                                           const double *restrict tp,        \
                                                           double *restrict out) {           \
        const double *restrict P = s->sets + s->pset[i] * s->stride;                         \
        const double *restrict t = tp + s->tgt[i] * s->n_par;                                \
        const double w = x[(DIM + 1) * i + DIM];                                             \
        double f[DIM], d[DIM], chi_theta;                                                    \
        cg_path(P, DIM, w, f, d, NULL);                                                      \
        cg_field##DIM(P, x + (DIM + 1) * i, t, f, d, out, &chi_theta);                      \
        out[DIM] = chi_theta + P[CG_SET_KC] * consensus(s, i, x, DIM + 1, DIM, w);           \
    }

DEFINE_AGENT(agent2, 2)
DEFINE_AGENT(agent3, 3)

/* d/dt of vehicle i (X, theta, psi) in DIM dimensions: the field, its exact Jacobians and its
 * central difference in time, the coupling and the vehicle law of _core.h (cg_vehicle_law,
 * as the on-board command), the wind triangle of a fixed-wing in wind (cg_wind). x is the
 * (N, DIM + 2) stage state (psi unused for integrators, whose psidot is 0); tp holds per
 * target the frame rows at the stage time, at + time_step and at - time_step. */
#define DEFINE_VEHICLE(NAME, DIM)                                                             \
    static inline __attribute__((always_inline)) void NAME(const Sys *restrict s, int64_t i, \
                                                           const double *restrict x,         \
                                                           const double *restrict tp,        \
                                                           double *restrict out) {           \
        const double *restrict P = s->sets + s->pset[i] * s->stride;                         \
        const int64_t tg = s->tgt[i];                                                        \
        const int64_t fs = s->n_par / 3;                                                     \
        const double *restrict t = tp + tg * s->n_par;                                       \
        const double *restrict xi = x + (DIM + 2) * i;                                       \
        const double w = xi[DIM], psi = xi[DIM + 1];                                         \
        const double *restrict vp = s->vrows + i * CG_V_SIZE;                                \
        double f[DIM], d[DIM], d2[DIM], u[DIM], dudx[DIM * DIM], dudth[DIM], dudt[DIM];      \
        double chi_theta, o[CG_OUT_SIZE];                                                    \
        cg_path(P, DIM, w, f, d, d2);                                                        \
        cg_field##DIM(P, xi, t, f, d, u, &chi_theta);                                        \
        cg_field_jacobians(DIM, P, t, d, d2, dudx, dudth);                                   \
        if (s->moving[tg]) {                                                                 \
            double up[DIM], um[DIM], ignored;                                                \
            cg_field##DIM(P, xi, t + fs, f, d, up, &ignored);                                \
            cg_field##DIM(P, xi, t + 2 * fs, f, d, um, &ignored);                            \
            for (int a = 0; a < DIM; a++) dudt[a] = (up[a] - um[a]) / (2.0 * s->time_step);  \
        } else {                                                                             \
            for (int a = 0; a < DIM; a++) dudt[a] = 0.0;                                     \
        }                                                                                    \
        const double coupling = P[CG_SET_KC] * consensus(s, i, x, DIM + 2, DIM, w);          \
        cg_vehicle_law(DIM, u, chi_theta, coupling, dudx, dudth, dudt, psi, vp, o);          \
        for (int a = 0; a < DIM; a++) out[a] = o[CG_OUT_XDOT + a];                           \
        const double *restrict wi = s->wind ? s->wind + 3 * i : NULL;                       \
        if (DIM == 3 && wi && vp[CG_V_CODE] == CG_MODEL_FIXED_WING &&                        \
            (wi[0] != 0.0 || wi[1] != 0.0 || wi[2] != 0.0)) {                                \
            double roll;                                                                     \
            cg_wind(o, vp, wi, psi, out, &roll);                                             \
        }                                                                                    \
        out[DIM] = o[CG_OUT_THETADOT];                                                       \
        out[DIM + 1] = vp[CG_V_CODE] == CG_MODEL_INTEGRATOR ? 0.0 : o[CG_OUT_OMEGA];        \
    }

DEFINE_VEHICLE(vehicle2, 2)
DEFINE_VEHICLE(vehicle3, 3)

/* n_steps RK4 steps of the agents' state y (N, N1), N1 = DIM + 1 (DIM + 2 for vehicles), in
 * place, with the target's frame parameters tps (n_steps, 4, T, P); work holds 3 N N1 doubles.
 * Returns the number of steps done: fewer when the state became non-finite (the step that made it so included).
 * A macro, so that each dimension gets its own loops with DIM a constant (OpenMP outlines the
 * parallel region before the compiler would propagate a constant argument). */
#define DEFINE_RK4(NAME, DIM, N1, AGENT)                                                     \
    static int64_t NAME(int n_threads, int64_t n_steps, double h, double *restrict y,        \
                        const double *restrict tps, int64_t n_targets, const Sys *restrict s, \
                        double *restrict work) {                                             \
        const int64_t N = s->n_agents;                                                       \
        const int n1 = N1;                                                                   \
        const int64_t stage = n_targets * s->n_par;                                          \
        double *restrict sa = work, *restrict sb = work + N * n1;                            \
        double *restrict acc = work + 2 * N * n1;                                            \
        const double hh = 0.5 * h, h6 = h / 6.0;                                             \
        for (int64_t st = 0; st < n_steps; st++) {                                           \
            const double *tp = tps + st * 4 * stage;                                         \
            int64_t bad = 0;                                                                 \
            _Pragma("omp parallel num_threads(n_threads) if (n_threads > 1)") {              \
                double k[N1];                                                                \
                _Pragma("omp for schedule(static)") for (int64_t i = 0; i < N; i++) {        \
                    AGENT(s, i, y, tp, k);                                                   \
                    for (int a = 0; a < n1; a++) {                                           \
                        acc[i * n1 + a] = k[a];                                              \
                        sa[i * n1 + a] = y[i * n1 + a] + hh * k[a];                          \
                    }                                                                        \
                }                                                                            \
                _Pragma("omp for schedule(static)") for (int64_t i = 0; i < N; i++) {        \
                    AGENT(s, i, sa, tp + stage, k);                                          \
                    for (int a = 0; a < n1; a++) {                                           \
                        acc[i * n1 + a] += 2.0 * k[a];                                       \
                        sb[i * n1 + a] = y[i * n1 + a] + hh * k[a];                          \
                    }                                                                        \
                }                                                                            \
                _Pragma("omp for schedule(static)") for (int64_t i = 0; i < N; i++) {        \
                    AGENT(s, i, sb, tp + 2 * stage, k);                                      \
                    for (int a = 0; a < n1; a++) {                                           \
                        acc[i * n1 + a] += 2.0 * k[a];                                       \
                        sa[i * n1 + a] = y[i * n1 + a] + h * k[a];                           \
                    }                                                                        \
                }                                                                            \
                _Pragma("omp for schedule(static) reduction(+ : bad)")                       \
                for (int64_t i = 0; i < N; i++) {                                            \
                    AGENT(s, i, sa, tp + 3 * stage, k);                                      \
                    for (int a = 0; a < n1; a++) {                                           \
                        const double v = y[i * n1 + a] + h6 * (acc[i * n1 + a] + k[a]);      \
                        y[i * n1 + a] = v;                                                   \
                        bad += !isfinite(v);                                                 \
                    }                                                                        \
                }                                                                            \
            }                                                                                \
            if (bad) return st + 1;                                                          \
        }                                                                                    \
        return n_steps;                                                                      \
    }

DEFINE_RK4(rk4_2d, 2, 3, agent2)
DEFINE_RK4(rk4_3d, 3, 4, agent3)
DEFINE_RK4(rk4_vehicles_2d, 2, 4, vehicle2)
DEFINE_RK4(rk4_vehicles_3d, 3, 5, vehicle3)

/* The entry point called through ctypes (flat arguments: see kernels.py). */
int64_t coopgvf_rk4(int64_t dim, int64_t n_threads, int64_t n_steps, double h, double *y,
                    const double *tps, int64_t n_targets, int64_t n_par, int64_t n_agents,
                    int64_t stride, const int64_t *tgt, const int64_t *pset,
                    const double *sets, const int64_t *ptr, const int64_t *nbr,
                    const double *dlt, const double *wts, double *work) {
    const Sys s = {n_agents, n_par, stride, tgt, pset, sets, ptr, nbr, dlt, wts,
                   NULL, NULL, NULL, 0.0};
    if (dim == 2) return rk4_2d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    if (dim == 3) return rk4_3d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    return -1;
}

/* The same for vehicles (coopgvf.model.vehicles): y is (N, dim + 2), (X, theta, psi) per agent; tps
 * (n_steps, 4, T, n_par) holds per target three frame rows of n_par / 3 numbers (at the stage
 * time, at + time_step, at - time_step); vrows (N, CG_V_SIZE); wind (N, 3) or NULL; moving
 * (T,); work holds 3 N (dim + 2) doubles. A zero wind row is calm air. */
int64_t coopgvf_rk4_vehicles(int64_t dim, int64_t n_threads, int64_t n_steps, double h,
                             double *y, const double *tps, int64_t n_targets, int64_t n_par,
                             int64_t n_agents, int64_t stride, const int64_t *tgt,
                             const int64_t *pset, const double *sets, const int64_t *ptr,
                             const int64_t *nbr, const double *dlt, const double *wts,
                             double *work, const double *vrows, const double *wind,
                             const int64_t *moving, double time_step) {
    const Sys s = {n_agents, n_par, stride, tgt, pset, sets, ptr, nbr, dlt, wts,
                   vrows, wind, moving, time_step};
    if (dim == 2)
        return rk4_vehicles_2d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    if (dim == 3)
        return rk4_vehicles_3d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    return -1;
}
