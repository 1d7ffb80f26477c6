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
 *
 * Parallel: one OpenMP region per step, the four stages as worksharing loops over agents
 * with a barrier between them (a stage reads its neighbours' previous stage).
 *
 * Built by setuptools at install (see setup.py); it is a Python extension module only so that
 * the build is a standard one: kernels.py loads the shared object with ctypes.
 */
#include <Python.h>
#include <math.h>
#include <stdint.h>

typedef struct {
    int64_t n_agents, n_par;           /* agents, frame parameters per target */
    int64_t stride;                    /* doubles per parameter set (see SET_* below) */
    const int64_t *restrict tgt;       /* (N,) target of each agent */
    const int64_t *restrict pset;      /* (N,) parameter set of each agent */
    const double *restrict sets;       /* (S, stride) parameter sets */
    const int64_t *restrict ptr;       /* (N + 1,) CSR row pointers */
    const int64_t *restrict nbr;       /* (E,) neighbours */
    const double *restrict dlt;        /* (E,) offsets Delta_ij */
    const double *restrict wts;        /* (E,) weights a_ij */
} Sys;

/* Layout of one parameter set of dimension d (kernels.py builds it): offsets (d), slopes (d),
 * gains k (d), g_x (d), g, sign, k_c, the number G of frequencies, then G groups of
 * (frequency W, then for each coordinate a: C_a, S_a, W C_a, W S_a). Coordinate a of the path
 * is f_a = off_a + slo_a theta + sum over groups of (C_a cos W theta - S_a sin W theta): the
 * terms A cos(W theta + phi) of one frequency are gathered into C_a = sum A cos phi and
 * S_a = sum A sin phi, so each frequency costs one sincos whatever the coordinates using it. */
#define SET_OFF(d) 0
#define SET_SLO(d) (d)
#define SET_K(d) (2 * (d))
#define SET_GX(d) (3 * (d))
#define SET_G(d) (4 * (d))
#define SET_SIGN(d) (4 * (d) + 1)
#define SET_KC(d) (4 * (d) + 2)
#define SET_NGROUPS(d) (4 * (d) + 3)
#define SET_GROUPS(d) (4 * (d) + 4)

/* f and f' at theta w for the parameter set P of dimension DIM */
static inline __attribute__((always_inline)) void path_point(const double *restrict P, int dim,
                                                             double w, double *restrict f,
                                                             double *restrict d) {
    for (int a = 0; a < dim; a++) {
        f[a] = P[SET_OFF(dim) + a] + P[SET_SLO(dim) + a] * w;
        d[a] = P[SET_SLO(dim) + a];
    }
    const int64_t G = (int64_t)P[SET_NGROUPS(dim)];
    const double *restrict q = P + SET_GROUPS(dim);
    for (int64_t g = 0; g < G; g++, q += 1 + 4 * dim) {
        const double u = cos(q[0] * w), v = sin(q[0] * w);
        for (int a = 0; a < dim; a++) {
            const double *restrict c = q + 1 + 4 * a;
            f[a] += u * c[0] - v * c[1];
            d[a] -= v * c[2] + u * c[3];
        }
    }
}

static inline double consensus(const Sys *restrict s, int64_t i, const double *restrict x,
                               int n1, double w) {
    double cons = 0.0;
    for (int64_t e = s->ptr[i]; e < s->ptr[i + 1]; e++)
        cons -= s->wts[e] * (w - x[s->nbr[e] * n1 + n1 - 1] - s->dlt[e]);
    return cons;
}

/* d/dt of agent i (x, y, theta) in 2-D; x is the (N, 3) stage state, tp the frame
 * parameters (x_d, y_d, cos psi, sin psi, xdot_d, ydot_d, psidot) of each target */
static inline __attribute__((always_inline)) void agent2(const Sys *restrict s, int64_t i,
                                                         const double *restrict x,
                                                         const double *restrict tp,
                                                         double *restrict out) {
    const double *restrict P = s->sets + s->pset[i] * s->stride;
    const double *restrict t = tp + s->tgt[i] * s->n_par;
    const double w = x[3 * i + 2];
    const double dx = x[3 * i] - t[0], dy = x[3 * i + 1] - t[1];
    const double c = t[2], sn = t[3];
    const double px = c * dx + sn * dy, py = -sn * dx + c * dy;
    double f[2], d[2];
    path_point(P, 2, w, f, d);
    const double kp0 = P[SET_K(2)] * (px - f[0]), kp1 = P[SET_K(2) + 1] * (py - f[1]);
    const double sg = P[SET_SIGN(2)];
    const double cx = sg * d[0] - P[SET_GX(2)] * kp0;
    const double cy = sg * d[1] - P[SET_GX(2) + 1] * kp1;
    const double ct = sg + P[SET_G(2)] * (kp0 * d[0] + kp1 * d[1]);
    const double cons = consensus(s, i, x, 3, w);
    const double wz = t[6];
    const double vx = cx - wz * py, vy = cy + wz * px;
    out[0] = t[4] + c * vx - sn * vy;
    out[1] = t[5] + sn * vx + c * vy;
    out[2] = ct + P[SET_KC(2)] * cons;
}

/* d/dt of agent i (x, y, z, theta) in 3-D; tp holds (X_d, C row-major, Xdot_d, omega) */
static inline __attribute__((always_inline)) void agent3(const Sys *restrict s, int64_t i,
                                                         const double *restrict x,
                                                         const double *restrict tp,
                                                         double *restrict out) {
    const double *restrict P = s->sets + s->pset[i] * s->stride;
    const double *restrict t = tp + s->tgt[i] * s->n_par;
    const double w = x[4 * i + 3];
    const double d0 = x[4 * i] - t[0], d1 = x[4 * i + 1] - t[1], d2 = x[4 * i + 2] - t[2];
    /* P X = C^T (X - X_d) */
    const double p0 = t[3] * d0 + t[6] * d1 + t[9] * d2;
    const double p1 = t[4] * d0 + t[7] * d1 + t[10] * d2;
    const double p2 = t[5] * d0 + t[8] * d1 + t[11] * d2;
    double f[3], e[3];
    path_point(P, 3, w, f, e);
    const double kp0 = P[SET_K(3)] * (p0 - f[0]);
    const double kp1 = P[SET_K(3) + 1] * (p1 - f[1]);
    const double kp2 = P[SET_K(3) + 2] * (p2 - f[2]);
    const double sg = P[SET_SIGN(3)];
    const double ct = sg + P[SET_G(3)] * (kp0 * e[0] + kp1 * e[1] + kp2 * e[2]);
    const double wx = t[15], wy = t[16], wz = t[17];
    const double v0 = sg * e[0] - P[SET_GX(3)] * kp0 + wy * p2 - wz * p1;
    const double v1 = sg * e[1] - P[SET_GX(3) + 1] * kp1 + wz * p0 - wx * p2;
    const double v2 = sg * e[2] - P[SET_GX(3) + 2] * kp2 + wx * p1 - wy * p0;
    out[0] = t[12] + t[3] * v0 + t[4] * v1 + t[5] * v2;
    out[1] = t[13] + t[6] * v0 + t[7] * v1 + t[8] * v2;
    out[2] = t[14] + t[9] * v0 + t[10] * v1 + t[11] * v2;
    out[3] = ct + P[SET_KC(3)] * consensus(s, i, x, 4, w);
}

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

/* A module with no Python functions: it exists so that setuptools builds this file like any
 * extension (kernels.py finds it by its module name and loads it with ctypes). */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_rk4",
                                    "Compiled RK4 kernel, called through ctypes.", -1, NULL,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__rk4(void) { return PyModule_Create(&module); }
