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

/* ---------------------------------------------------------------------------- avoidance */
/* The RK4 of coopgvf_rk4 / coopgvf_rk4_vehicles with the safety filter of _avoid.h at every
 * stage (coopgvf.model.avoidance): the agents' nominal rates first, then the grid of the
 * points they steer (an integrator's position, a unicycle's point ahead), then each agent's
 * filtered rate, then the RK4 sums. One system, one target (coopgvf.engine.compiled_rk4). */
#include "_avoid.h"

typedef struct {
    const double *restrict av; /* enum cg_avoid */
    int vehicles;
    double *restrict kb;   /* (N, n1) nominal rates of a stage */
    double *restrict kf;   /* (N, n1) filtered rates */
    double *restrict pt;   /* (N, dim) points */
    double *restrict w0;   /* (N, dim) nominal point velocities */
    double *restrict look; /* (N,) look-ahead (0: integrator) */
    double *restrict obs;  /* (K, 2 dim) obstacle centres and velocities in {I} */
} Av;

/* the obstacles in {I} at the frame row t of the stage (barriers.obstacle_motion) */
static void av_obstacles(const Av *v, int dim, const double *t) {
    const int64_t K = (int64_t)v->av[CG_AV_NOBS];
    for (int64_t k = 0; k < K; k++) {
        const double *o = v->av + CG_AV_OBS + k * CG_OB_SIZE;
        double *c = v->obs + k * 2 * dim, *cv = c + dim;
        if (o[CG_OB_MOVING] == 0.0) {
            for (int a = 0; a < dim; a++) c[a] = o[CG_OB_C + a], cv[a] = 0.0;
            continue;
        }
        double C[9], w[3];
        cg_frame_rotation(dim, t, C, w);
        const double *xd = t, *vd = t + (dim == 2 ? CG_F2_VD : CG_F3_VD);
        double wx[3];
        if (dim == 2) {
            wx[0] = -w[2] * o[CG_OB_C + 1], wx[1] = w[2] * o[CG_OB_C];
        } else {
            const double *q = o + CG_OB_C;
            wx[0] = w[1] * q[2] - w[2] * q[1];
            wx[1] = w[2] * q[0] - w[0] * q[2];
            wx[2] = w[0] * q[1] - w[1] * q[0];
        }
        for (int a = 0; a < dim; a++) {
            double pc = 0.0, pv = 0.0;
            for (int b = 0; b < dim; b++) {
                pc += C[a * dim + b] * o[CG_OB_C + b];
                pv += C[a * dim + b] * wx[b];
            }
            c[a] = xd[a] + pc;
            cv[a] = vd[a] + pv;
        }
    }
}

/* the points and nominal point velocities of every agent from the stage state x and the
 * nominal rates kb (vehicles.points, vehicles.filter_commands) */
static void av_points(const Sys *s, const Av *v, int dim, int n1, const double *x,
                      int n_threads) {
    const int64_t N = s->n_agents;
#pragma omp parallel for schedule(static) num_threads(n_threads) if (n_threads > 1)
    for (int64_t i = 0; i < N; i++) {
        const double *k = v->kb + i * n1;
        const int uni = v->vehicles && s->vrows[i * CG_V_SIZE + CG_V_CODE] == CG_MODEL_UNICYCLE;
        const double l = uni ? v->av[CG_AV_LOOK] : 0.0;
        v->look[i] = l;
        for (int a = 0; a < dim; a++) {
            v->pt[i * dim + a] = x[i * n1 + a];
            v->w0[i * dim + a] = k[a];
        }
        if (uni) {
            const double psi = x[i * n1 + dim + 1];
            const double e0 = cos(psi), e1 = sin(psi);
            v->pt[i * dim] += l * e0;
            v->pt[i * dim + 1] += l * e1;
            const double sp = k[0] * e0 + k[1] * e1, lw = l * k[dim + 1];
            v->w0[i * dim] = sp * e0 + lw * -e1;
            v->w0[i * dim + 1] = sp * e1 + lw * e0;
        }
    }
}

typedef struct {
    int64_t cap;
    int64_t *nb;
    double *A, *b, *nrm;
} AvBuf;

static int av_reserve(AvBuf *B, int64_t rows, int dim) {
    if (rows <= B->cap) return 0;
    free(B->nb), free(B->A), free(B->b), free(B->nrm);
    B->cap = 2 * rows;
    B->nb = malloc(sizeof(int64_t) * (size_t)B->cap);
    B->A = malloc(sizeof(double) * (size_t)(B->cap * dim));
    B->b = malloc(sizeof(double) * (size_t)B->cap);
    B->nrm = malloc(sizeof(double) * (size_t)B->cap);
    if (!B->nb || !B->A || !B->b || !B->nrm) {
        B->cap = 0;
        return -1;
    }
    return 0;
}

/* the filtered rate of agent i (row kf) from its nominal (row kb); returns -1 when out of
 * memory */
static int av_filter(const Sys *s, const Av *v, int dim, int n1, const cg_grid *g, int64_t i,
                     const double *x, AvBuf *B) {
    const double *av = v->av;
    const double D = av[CG_AV_SEP], gam = av[CG_AV_GAMMA], R = av[CG_AV_RADIUS];
    const int64_t K = (int64_t)av[CG_AV_NOBS];
    const double *kb = v->kb + i * n1;
    double *kf = v->kf + i * n1;
    for (int a = 0; a < n1; a++) kf[a] = kb[a];
    if (av_reserve(B, CG_HARD_ROWS + K + 64, dim)) return -1;
    int64_t deg = cg_grid_neighbours(g, v->pt, i, R, B->nb, B->cap - CG_HARD_ROWS - K);
    if (deg > B->cap - CG_HARD_ROWS - K) { /* more neighbours than room: grow, search again */
        if (av_reserve(B, CG_HARD_ROWS + K + deg, dim)) return -1;
        deg = cg_grid_neighbours(g, v->pt, i, R, B->nb, B->cap - CG_HARD_ROWS - K);
    }
    const double *pi = v->pt + i * dim, *wi = v->w0 + i * dim;
    const double li = v->look[i];
    double *A = B->A, *b = B->b;
    const int64_t m = CG_HARD_ROWS + deg + K;
    for (int64_t r = 0; r < CG_HARD_ROWS * dim; r++) A[r] = 0.0;
    for (int64_t r = 0; r < CG_HARD_ROWS; r++) b[r] = 0.0;
    int bad = 0;
    for (int64_t e = 0; e < deg; e++) {
        const int64_t j = B->nb[e];
        const double *pj = v->pt + j * dim;
        double d[3], dd = 0.0, aw = 0.0;
        for (int a = 0; a < dim; a++) {
            d[a] = pi[a] - pj[a];
            dd += d[a] * d[a];
        }
        const double dij = D + li + v->look[j];
        double *row = A + (CG_HARD_ROWS + e) * dim;
        for (int a = 0; a < dim; a++) {
            row[a] = 2.0 * d[a];
            aw += row[a] * wi[a];
        }
        b[CG_HARD_ROWS + e] = -0.5 * gam * (dd - dij * dij);
        if (aw < b[CG_HARD_ROWS + e]) bad = 1;
    }
    for (int64_t k = 0; k < K; k++) {
        const double *c = v->obs + k * 2 * dim, *cv = c + dim;
        const double ro = av[CG_AV_OBS + k * CG_OB_SIZE + CG_OB_R] + 0.5 * D + li;
        double d[3], dd = 0.0, dv = 0.0, aw = 0.0;
        for (int a = 0; a < dim; a++) {
            d[a] = pi[a] - c[a];
            dd += d[a] * d[a];
            dv += d[a] * cv[a];
        }
        double *row = A + (CG_HARD_ROWS + deg + k) * dim;
        for (int a = 0; a < dim; a++) {
            row[a] = 2.0 * d[a];
            aw += row[a] * wi[a];
        }
        b[CG_HARD_ROWS + deg + k] = -gam * (dd - ro * ro) + 2.0 * dv;
        if (aw < b[CG_HARD_ROWS + deg + k]) bad = 1;
    }
    if (!bad) return 0;
    double radius = INFINITY;
    const double *vp = v->vehicles ? s->vrows + i * CG_V_SIZE : NULL;
    const int uni = li > 0;
    double e0 = 1.0, e1 = 0.0;
    if (vp && !uni) radius = vp[CG_V_HI];
    if (uni) {
        const double psi = x[i * n1 + dim + 1];
        e0 = cos(psi), e1 = sin(psi);
        const int cst = !isnan(vp[CG_V_CONST]);
        const double lo = cst ? vp[CG_V_CONST] : vp[CG_V_LO];
        const double hi = cst ? vp[CG_V_CONST] : vp[CG_V_HI];
        const double lw = li * vp[CG_V_WMAX];
        const double rows[4][2] = {{e0, e1}, {-e0, -e1}, {-e1, e0}, {e1, -e0}};
        const double rhs[4] = {lo, -hi, -lw, -lw};
        for (int r = 0; r < 4; r++) {
            if (!isfinite(rhs[r])) continue;
            A[r * 2] = rows[r][0], A[r * 2 + 1] = rows[r][1];
            b[r] = rhs[r];
        }
    }
    double u[3];
    const int st = cg_qp(dim, wi, A, b, B->nrm, m, CG_HARD_ROWS, radius, u);
    if (st == CG_QP_UNCHANGED) return 0;
    if (uni) {
        const double sp = u[0] * e0 + u[1] * e1;
        kf[0] = sp * e0;
        kf[1] = sp * e1;
        kf[dim + 1] = (u[0] * -e1 + u[1] * e0) / li;
    } else {
        for (int a = 0; a < dim; a++) kf[a] = u[a];
    }
    return 0;
}

/* n_steps RK4 steps with the filter at every stage (as DEFINE_RK4; returns -2 when out of
 * memory) */
#define DEFINE_RK4_AV(NAME, DIM, N1, AGENT)                                                  \
    static int64_t NAME(int n_threads, int64_t n_steps, double h, double *restrict y,        \
                        const double *restrict tps, int64_t n_targets, const Sys *restrict s, \
                        double *restrict work, const Av *v) {                                \
        const int64_t N = s->n_agents;                                                       \
        const int n1 = N1;                                                                   \
        const int64_t stage = n_targets * s->n_par;                                          \
        double *restrict sa = work, *restrict sb = work + N * n1;                            \
        double *restrict acc = work + 2 * N * n1;                                            \
        const double hh = 0.5 * h, h6 = h / 6.0;                                             \
        int failed = 0;                                                                      \
        for (int64_t st = 0; st < n_steps && !failed; st++) {                                \
            const double *tp = tps + st * 4 * stage;                                         \
            int64_t bad = 0;                                                                 \
            for (int sg = 0; sg < 4 && !failed; sg++) {                                      \
                const double *xs = sg == 0 ? y : (sg == 2 ? sb : sa);                        \
                const double *tps_ = tp + sg * stage;                                        \
                _Pragma("omp parallel for schedule(static) num_threads(n_threads) if (n_threads > 1)") \
                for (int64_t i = 0; i < N; i++) AGENT(s, i, xs, tps_, v->kb + i * n1);       \
                av_points(s, v, DIM, n1, xs, n_threads);                                                \
                av_obstacles(v, DIM, tps_);                                                  \
                cg_grid g;                                                                   \
                if (cg_grid_build(&g, v->pt, N, DIM, v->av[CG_AV_RADIUS], n_threads)) {                 \
                    cg_grid_free(&g);                                                        \
                    failed = 1;                                                              \
                    break;                                                                   \
                }                                                                            \
                _Pragma("omp parallel num_threads(n_threads) if (n_threads > 1)") {          \
                    AvBuf B = {0, NULL, NULL, NULL, NULL};                                   \
                    int oom = 0;                                       \
                    _Pragma("omp for schedule(dynamic, 256)")                                \
                    for (int64_t i = 0; i < N; i++)                                          \
                        if (!oom && av_filter(s, v, DIM, n1, &g, i, xs, &B)) oom = 1;        \
                    free(B.nb), free(B.A), free(B.b), free(B.nrm);                           \
                    if (oom) {                                                               \
                        _Pragma("omp atomic write") failed = 1;                              \
                    }                                                                        \
                }                                                                            \
                cg_grid_free(&g);                                                            \
                const double *kf = v->kf;                                                    \
                _Pragma("omp parallel for schedule(static) num_threads(n_threads) if (n_threads > 1) reduction(+ : bad)") \
                for (int64_t i = 0; i < N; i++) {                                            \
                    for (int a = 0; a < n1; a++) {                                           \
                        const double k = kf[i * n1 + a];                                     \
                        if (sg == 0) {                                                       \
                            acc[i * n1 + a] = k;                                             \
                            sa[i * n1 + a] = y[i * n1 + a] + hh * k;                         \
                        } else if (sg == 1) {                                                \
                            acc[i * n1 + a] += 2.0 * k;                                      \
                            sb[i * n1 + a] = y[i * n1 + a] + hh * k;                         \
                        } else if (sg == 2) {                                                \
                            acc[i * n1 + a] += 2.0 * k;                                      \
                            sa[i * n1 + a] = y[i * n1 + a] + h * k;                          \
                        } else {                                                             \
                            const double val = y[i * n1 + a] + h6 * (acc[i * n1 + a] + k);   \
                            y[i * n1 + a] = val;                                             \
                            bad += !isfinite(val);                                           \
                        }                                                                    \
                    }                                                                        \
                }                                                                            \
            }                                                                                \
            if (failed) return -2;                                                           \
            if (bad) return st + 1;                                                          \
        }                                                                                    \
        return failed ? -2 : n_steps;                                                        \
    }

DEFINE_RK4_AV(rk4_av_2d, 2, 3, agent2)
DEFINE_RK4_AV(rk4_av_3d, 3, 4, agent3)
DEFINE_RK4_AV(rk4_av_vehicles_2d, 2, 4, vehicle2)
DEFINE_RK4_AV(rk4_av_vehicles_3d, 3, 5, vehicle3)

/* coopgvf_rk4_vehicles's arguments (vrows, wind, moving NULL and time_step 0 for a plain
 * system: vehicles = 0), then the filter's parameters av (enum cg_avoid) and its work:
 * 4 N (dim + 2) + N + 2 K dim doubles. Returns as coopgvf_rk4, or -2 when out of memory. */
int64_t coopgvf_rk4_avoid(int64_t dim, int64_t n_threads, int64_t n_steps, double h,
                          double *y, const double *tps, int64_t n_targets, int64_t n_par,
                          int64_t n_agents, int64_t stride, const int64_t *tgt,
                          const int64_t *pset, const double *sets, const int64_t *ptr,
                          const int64_t *nbr, const double *dlt, const double *wts,
                          double *work, const double *vrows, const double *wind,
                          const int64_t *moving, double time_step, int64_t vehicles,
                          const double *av, double *av_work) {
    const Sys s = {n_agents, n_par, stride, tgt, pset, sets, ptr, nbr, dlt, wts,
                   vrows, wind, moving, time_step};
    const int64_t N = n_agents, n1 = dim + (vehicles ? 2 : 1);
    const Av v = {av, (int)vehicles, av_work, av_work + N * n1, av_work + 2 * N * n1,
                  av_work + 2 * N * n1 + N * dim, av_work + 2 * N * n1 + 2 * N * dim,
                  av_work + 2 * N * n1 + 2 * N * dim + N};
    const int nt = (int)n_threads;
    if (vehicles) {
        if (dim == 2) return rk4_av_vehicles_2d(nt, n_steps, h, y, tps, n_targets, &s, work, &v);
        if (dim == 3) return rk4_av_vehicles_3d(nt, n_steps, h, y, tps, n_targets, &s, work, &v);
        return -1;
    }
    if (dim == 2) return rk4_av_2d(nt, n_steps, h, y, tps, n_targets, &s, work, &v);
    if (dim == 3) return rk4_av_3d(nt, n_steps, h, y, tps, n_targets, &s, work, &v);
    return -1;
}

/* The neighbour lists of the grid alone (coopgvf.model.avoidance.grid.neighbour_pairs, for the
 * test that keeps the two equal): ptr (n + 1) and nbr (cap) in CSR form, each list sorted.
 * Returns the number of pairs (more than cap: nbr holds the first cap), or -1 (memory). */
int64_t coopgvf_neighbours(int64_t dim, int64_t n, const double *points, double radius,
                           int64_t *ptr, int64_t *nbr, int64_t cap) {
    cg_grid g;
    if (cg_grid_build(&g, points, n, (int)dim, radius, 1)) {
        cg_grid_free(&g);
        return -1;
    }
    int64_t total = 0;
    int64_t *buf = malloc(sizeof(int64_t) * (size_t)(n + 1));
    if (!buf) {
        cg_grid_free(&g);
        return -1;
    }
    for (int64_t i = 0; i < n; i++) {
        ptr[i] = total;
        const int64_t c = cg_grid_neighbours(&g, points, i, radius, buf, n);
        for (int64_t k = 0; k < c; k++)
            if (total + k < cap) nbr[total + k] = buf[k];
        total += c;
    }
    ptr[n] = total;
    free(buf);
    cg_grid_free(&g);
    return total;
}
