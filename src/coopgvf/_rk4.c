/* Compiled fixed-step RK4 of the agents of coopgvf (see kernels.py, which calls it through
 * ctypes and documents the arrays).
 *
 * Closed-form paths (sums of sinusoids plus a line, coopgvf.paths.TrigPath) on rigid moving
 * frames in 2-D and 3-D, for one run or a batch of runs integrated together: every agent
 * carries the index of its parameter set (path, gains) and of its target, whose RK4 stages
 * were computed beforehand (the target does not depend on the agents). The consensus term
 * reads the neighbours' theta from CSR lists.
 *
 * The equations are those of coopgvf.field and coopgvf.simulation (the numpy engine); the two
 * agree to round-off (tests check 1e-12; the path's sinusoids are summed by frequency here).
 * The per-agent mathematics (path, field, consensus) is that of _core.h, which the on-board
 * command (_core.c) shares.
 *
 * Parallel: one OpenMP region per step, the four stages as worksharing loops over agents
 * with a barrier between them (a stage reads its neighbours' previous stage).
 *
 * Part of the compiled library coopgvf._core (see _core.c and setup.py).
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
} Sys;

static inline double consensus(const Sys *restrict s, int64_t i, const double *restrict x,
                               int n1, double w) {
    double cons = 0.0;
    for (int64_t e = s->ptr[i]; e < s->ptr[i + 1]; e++)
        cons = cg_consensus_term(cons, w, x[s->nbr[e] * n1 + n1 - 1], s->dlt[e], s->wts[e]);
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
        out[DIM] = chi_theta + P[CG_SET_KC] * consensus(s, i, x, DIM + 1, w);                \
    }

DEFINE_AGENT(agent2, 2)
DEFINE_AGENT(agent3, 3)

/* n_steps RK4 steps of the agents' state y (N, DIM + 1), in place, with the target's frame
 * parameters tps (n_steps, 4, T, P); work holds 3 N (DIM + 1) doubles. Returns the number of
 * steps done: fewer when the state became non-finite (the step that made it so included).
 * A macro, so that each dimension gets its own loops with DIM a constant (OpenMP outlines the
 * parallel region before the compiler would propagate a constant argument). */
#define DEFINE_RK4(NAME, DIM, AGENT)                                                         \
    static int64_t NAME(int n_threads, int64_t n_steps, double h, double *restrict y,        \
                        const double *restrict tps, int64_t n_targets, const Sys *restrict s, \
                        double *restrict work) {                                             \
        const int64_t N = s->n_agents;                                                       \
        const int n1 = DIM + 1;                                                              \
        const int64_t stage = n_targets * s->n_par;                                          \
        double *restrict sa = work, *restrict sb = work + N * n1;                            \
        double *restrict acc = work + 2 * N * n1;                                            \
        const double hh = 0.5 * h, h6 = h / 6.0;                                             \
        for (int64_t st = 0; st < n_steps; st++) {                                           \
            const double *tp = tps + st * 4 * stage;                                         \
            int64_t bad = 0;                                                                 \
            _Pragma("omp parallel num_threads(n_threads) if (n_threads > 1)") {              \
                double k[DIM + 1];                                                           \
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

DEFINE_RK4(rk4_2d, 2, agent2)
DEFINE_RK4(rk4_3d, 3, agent3)

/* The entry point called through ctypes (flat arguments: see kernels.py). */
int64_t coopgvf_rk4(int64_t dim, int64_t n_threads, int64_t n_steps, double h, double *y,
                    const double *tps, int64_t n_targets, int64_t n_par, int64_t n_agents,
                    int64_t stride, const int64_t *tgt, const int64_t *pset,
                    const double *sets, const int64_t *ptr, const int64_t *nbr,
                    const double *dlt, const double *wts, double *work) {
    const Sys s = {n_agents, n_par, stride, tgt, pset, sets, ptr, nbr, dlt, wts};
    if (dim == 2) return rk4_2d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    if (dim == 3) return rk4_3d((int)n_threads, n_steps, h, y, tps, n_targets, &s, work);
    return -1;
}
