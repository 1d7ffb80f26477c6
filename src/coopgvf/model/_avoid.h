/* The safety filter of the compiled core: the grid neighbour search, each agent's barriers and
 * the exact solution of its small quadratic program (coopgvf.model.avoidance: grid.py,
 * barriers.py, vehicles.py and qp.py are the readable reference; a test compares the two at
 * random states). Included by _rk4.c, whose coopgvf_rk4_avoid runs it at every RK4 stage.
 *
 *   grid     cells of side 2 R (R the sensing radius) hashed into buckets; the neighbours of
 *            an agent are the agents closer than R of the 2^n cells on its side of its cell's
 *            middle (a candidate counts only when its cell is exactly the one looked for),
 *            sorted by index. (grid.py uses cells of side R and their 3^n; the pairs found are
 *            the same, every pair closer than R.)
 *   qp       min |u - u0|^2 s.t. A u >= b, |u| <= radius, by enumerating the active sets of at
 *            most n rows (with the sphere: n - 1) in the order of qp.py
 */
#ifndef COOPGVF_AVOID_H
#define COOPGVF_AVOID_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

/* the parameters of the filter (coopgvf.model.compiled.Avoid): the scalars, then NOBS obstacles
 * of CG_OB_SIZE numbers each (centre in 3 slots, radius, 1 when fixed in {P}) */
enum cg_avoid { CG_AV_SEP = 0, CG_AV_GAMMA = 1, CG_AV_RADIUS = 2, CG_AV_LOOK = 3,
                CG_AV_NOBS = 4, CG_AV_OBS = 5 };
enum cg_obstacle { CG_OB_C = 0, CG_OB_R = 3, CG_OB_MOVING = 4, CG_OB_SIZE = 5 };
/* the statuses of cg_qp (coopgvf.model.avoidance.qp) */
enum cg_qp_status { CG_QP_UNCHANGED = 0, CG_QP_CHANGED = 1, CG_QP_INFEASIBLE = 2 };
#define CG_QP_TOL 1e-9  /* coopgvf.model.avoidance.qp.TOL */
#define CG_HARD_ROWS 4  /* coopgvf.model.avoidance.barriers.HARD_ROWS */
#define CG_CELL_LIMIT 4503599627370496.0 /* 2^52, coopgvf.model.avoidance.grid.CELL_LIMIT */

/* ---------------------------------------------------------------------------- grid */

static const uint64_t cg_hash_mul[3] = {1u, 73856093u, 19349663u}; /* grid.HASH */

typedef struct {
    int64_t n, dim, bits;
    double side;     /* the cells' side, 2 r */
    int64_t *cell;   /* (n, dim) integer cells; INT64_MIN in column 0: not in the grid */
    int64_t *head;   /* (2^bits + 1,) bucket starts */
    int64_t *order;  /* (n,) agents by bucket */
    int64_t *scell;  /* (n, dim) their cells, in the same order (a bucket's scan is contiguous) */
    double *spt;     /* (n, dim) their points, likewise */
} cg_grid;

static inline uint64_t cg_cell_key(const int64_t *c, int dim) {
    uint64_t k = 0;
    for (int a = 0; a < dim; a++) k += (uint64_t)c[a] * cg_hash_mul[a];
    return k;
}

static inline int64_t cg_bucket(uint64_t key, int64_t bits) {
    return (int64_t)((key * 0x9E3779B97F4A7C15ull) >> (64 - bits));
}

/* build the grid of the points p (n, dim) with cells of side 2 r (a point's neighbours closer
 * than r are then in the 2^n cells on its side of its cell's middle); returns 0, or -1
 * (memory) */
static int cg_grid_build(cg_grid *g, const double *p, int64_t n, int dim, double r,
                         int n_threads) {
    int64_t bits = 1;
    while (((int64_t)1 << bits) < n) bits++;
    const int64_t T = (int64_t)1 << bits;
    const double side = 2.0 * r;
    g->n = n, g->dim = dim, g->bits = bits, g->side = side;
    g->cell = malloc(sizeof(int64_t) * (size_t)(n * dim + 1));
    g->head = calloc((size_t)(T + 1), sizeof(int64_t));
    g->order = malloc(sizeof(int64_t) * (size_t)(n + 1));
    g->scell = malloc(sizeof(int64_t) * (size_t)(n * dim + 1));
    g->spt = malloc(sizeof(double) * (size_t)(n * dim + 1));
    int64_t *bucket = malloc(sizeof(int64_t) * (size_t)(n + 1));
    int64_t *fill = malloc(sizeof(int64_t) * (size_t)T);
    if (!g->cell || !g->head || !g->order || !g->scell || !g->spt || !bucket || !fill) {
        free(bucket), free(fill);
        return -1;
    }
#pragma omp parallel for schedule(static) num_threads(n_threads) if (n_threads > 1)
    for (int64_t i = 0; i < n; i++) {
        int ok = 1;
        for (int a = 0; a < dim; a++) {
            const double q = floor(p[i * dim + a] / side);
            if (!(fabs(q) < CG_CELL_LIMIT)) ok = 0;
            g->cell[i * dim + a] = ok ? (int64_t)q : 0;
        }
        if (!ok) {
            g->cell[i * dim] = INT64_MIN;
            bucket[i] = -1;
        } else {
            bucket[i] = cg_bucket(cg_cell_key(g->cell + i * dim, dim), bits);
        }
    }
    for (int64_t i = 0; i < n; i++)
        if (bucket[i] >= 0) g->head[bucket[i] + 1]++;
    for (int64_t b = 0; b < T; b++) g->head[b + 1] += g->head[b];
    for (int64_t b = 0; b < T; b++) fill[b] = g->head[b];
    for (int64_t i = 0; i < n; i++)
        if (bucket[i] >= 0) {
            const int64_t k = fill[bucket[i]]++;
            g->order[k] = i;
            for (int a = 0; a < dim; a++) {
                g->scell[k * dim + a] = g->cell[i * dim + a];
                g->spt[k * dim + a] = p[i * dim + a];
            }
        }
    free(fill);
    free(bucket);
    return 0;
}

static void cg_grid_free(cg_grid *g) {
    free(g->cell), free(g->head), free(g->order), free(g->scell), free(g->spt);
    g->cell = g->head = g->order = g->scell = NULL;
    g->spt = NULL;
}

/* the neighbours of agent i closer than r, sorted, into out (at most cap; returns the count,
 * which may exceed cap: then call again with a larger buffer) */
static int64_t cg_grid_neighbours(const cg_grid *g, const double *p, int64_t i, double r,
                                  int64_t *out, int64_t cap) {
    const int dim = (int)g->dim;
    const int64_t *ci = g->cell + i * dim;
    if (ci[0] == INT64_MIN) return 0;
    int64_t count = 0;
    int lo[3] = {0, 0, 0}, span[3] = {1, 1, 1};
    int n_off = 1;
    for (int a = 0; a < dim; a++) { /* the cells on this side of the middle (both near it) */
        const double f = p[i * dim + a] / g->side - (double)ci[a];
        lo[a] = f < 0.5 + 1e-6 ? -1 : 0;
        span[a] = (f > 0.5 - 1e-6 ? 1 : 0) - lo[a] + 1;
        n_off *= span[a];
    }
    /* the buckets first, their heads prefetched together (the scans are bound by memory
     * latency: independent loads overlap) */
    int64_t cq[27][3], bk[27];
    for (int o = 0; o < n_off; o++) {
        int rem = o;
        for (int a = 0; a < dim; a++) {
            cq[o][a] = ci[a] + lo[a] + rem % span[a];
            rem /= span[a];
        }
        bk[o] = cg_bucket(cg_cell_key(cq[o], dim), g->bits);
        __builtin_prefetch(g->head + bk[o]);
    }
    int64_t first[27], last[27];
    for (int o = 0; o < n_off; o++) {
        first[o] = g->head[bk[o]], last[o] = g->head[bk[o] + 1];
        if (first[o] < last[o]) {
            __builtin_prefetch(g->scell + first[o] * dim);
            __builtin_prefetch(g->spt + first[o] * dim);
        }
    }
    for (int o = 0; o < n_off; o++) {
        for (int64_t s = first[o]; s < last[o]; s++) {
            const int64_t *cj = g->scell + s * dim;
            int same = 1;
            for (int a = 0; a < dim; a++) same &= cj[a] == cq[o][a];
            if (!same) continue;
            double d2 = 0.0;
            for (int a = 0; a < dim; a++) {
                const double d = p[i * dim + a] - g->spt[s * dim + a];
                d2 += d * d;
            }
            if (!(d2 < r * r)) continue;
            const int64_t j = g->order[s];
            if (j == i) continue;
            if (count < cap) out[count] = j;
            count++;
        }
    }
    if (count <= cap)
        for (int64_t a = 1; a < count; a++) { /* insertion sort: few neighbours */
            const int64_t v = out[a];
            int64_t k = a - 1;
            while (k >= 0 && out[k] > v) {
                out[k + 1] = out[k];
                k--;
            }
            out[k + 1] = v;
        }
    return count;
}

/* ---------------------------------------------------------------------------- qp */

static inline double cg_dot(const double *a, const double *b, int n) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += a[k] * b[k];
    return s;
}

/* whether u meets rows [0, m) of (A, b) and |u| <= radius, within the tolerance of qp.py */
static int cg_qp_feasible(const double *u, const double *A, const double *b, const double *nrm,
                          int64_t m, int n, double radius) {
    const double nu = sqrt(cg_dot(u, u, n));
    for (int64_t k = 0; k < m; k++) {
        const double slack = cg_dot(A + k * n, u, n) - b[k];
        const double tol = CG_QP_TOL * (1.0 + fabs(b[k]) + nrm[k] * nu);
        if (slack < -tol) return 0;
    }
    return nu <= radius * (1.0 + CG_QP_TOL);
}

/* the inverse of a Gram matrix g (k x k, k = 1..3) into inv; 0 when (nearly) singular */
static int cg_gram_inverse(const double *g, int k, double *inv) {
    if (k == 1) {
        if (!(g[0] > 0)) return 0;
        inv[0] = 1.0 / g[0];
        return 1;
    }
    if (k == 2) {
        const double det = g[0] * g[3] - g[1] * g[2];
        if (!(det > 1e-12 * g[0] * g[3])) return 0;
        inv[0] = g[3] / det, inv[1] = -g[1] / det, inv[2] = -g[2] / det, inv[3] = g[0] / det;
        return 1;
    }
    double adj[9];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            const int r1 = c == 0 ? 1 : 0, r2 = c == 2 ? 1 : 2;
            const int c1 = r == 0 ? 1 : 0, c2 = r == 2 ? 1 : 2;
            const double minor = g[r1 * 3 + c1] * g[r2 * 3 + c2] - g[r1 * 3 + c2] * g[r2 * 3 + c1];
            adj[r * 3 + c] = ((r + c) % 2 ? -1.0 : 1.0) * minor;
        }
    const double det = g[0] * adj[0] + g[1] * adj[3] + g[2] * adj[6];
    if (!(det > 1e-12 * g[0] * g[4] * g[8])) return 0;
    for (int a = 0; a < 9; a++) inv[a] = adj[a] / det;
    return 1;
}

typedef struct {
    const double *u0, *A, *b, *nrm;
    int64_t m, hard;
    int n, dead;
    double radius;
    double best[3], cost, fallback[3], worst, fb_cost;
    int found;
} cg_qp_state;

/* one candidate c: the best feasible so far, or (while none is) the fallback */
static void cg_qp_consider(cg_qp_state *s, const double *c) {
    const int n = s->n;
    double e = 0.0;
    for (int a = 0; a < n; a++) e += (c[a] - s->u0[a]) * (c[a] - s->u0[a]);
    if (!s->dead && e < s->cost && cg_qp_feasible(c, s->A, s->b, s->nrm, s->m, n, s->radius)) {
        for (int a = 0; a < n; a++) s->best[a] = c[a];
        s->cost = e;
        s->found = 1;
    }
    if (!s->found && cg_qp_feasible(c, s->A, s->b, s->nrm, s->hard, n, s->radius)) {
        double v = -INFINITY;
        for (int64_t k = s->hard; k < s->m; k++) {
            const double w = (s->b[k] - cg_dot(s->A + k * n, c, n)) / s->nrm[k];
            if (w > v) v = w;
        }
        if (v < s->worst || (v == s->worst && e < s->fb_cost)) {
            for (int a = 0; a < n; a++) s->fallback[a] = c[a];
            s->worst = v;
            s->fb_cost = e;
        }
    }
}

/* the candidates of the active set S (k rows) */
static void cg_qp_set(cg_qp_state *s, const int64_t *S, int k) {
    const int n = s->n;
    double q[3], q0[3] = {0.0, 0.0, 0.0};
    for (int a = 0; a < n; a++) q[a] = s->u0[a];
    if (k > 0) {
        double g[9], inv[9], r1[3], r2[3];
        for (int p = 0; p < k; p++)
            for (int c = 0; c < k; c++) g[p * k + c] = cg_dot(s->A + S[p] * n, s->A + S[c] * n, n);
        if (!cg_gram_inverse(g, k, inv)) return;
        for (int p = 0; p < k; p++) {
            r1[p] = s->b[S[p]] - cg_dot(s->A + S[p] * n, s->u0, n);
            r2[p] = s->b[S[p]];
        }
        double l1[3], l2[3];
        for (int p = 0; p < k; p++) {
            l1[p] = 0.0, l2[p] = 0.0;
            for (int c = 0; c < k; c++) {
                l1[p] += inv[p * k + c] * r1[c];
                l2[p] += inv[p * k + c] * r2[c];
            }
        }
        for (int a = 0; a < n; a++) {
            double m1 = 0.0, m2 = 0.0;
            for (int p = 0; p < k; p++) {
                m1 += s->A[S[p] * n + a] * l1[p];
                m2 += s->A[S[p] * n + a] * l2[p];
            }
            q[a] = s->u0[a] + m1;
            q0[a] = m2;
        }
        cg_qp_consider(s, q);
    }
    if (!isfinite(s->radius) || k == n) return;
    const double r2 = s->radius * s->radius - cg_dot(q0, q0, n);
    if (r2 < 0) return;
    const double r = sqrt(r2);
    double c[3] = {0.0, 0.0, 0.0};
    if (k == n - 1) {
        double t[3] = {0.0, 0.0, 0.0};
        const double *a0 = s->A + S[0] * n;
        if (n == 2) {
            t[0] = -a0[1], t[1] = a0[0];
        } else {
            const double *a1 = s->A + S[1] * n;
            t[0] = a0[1] * a1[2] - a0[2] * a1[1];
            t[1] = a0[2] * a1[0] - a0[0] * a1[2];
            t[2] = a0[0] * a1[1] - a0[1] * a1[0];
        }
        const double nt = sqrt(cg_dot(t, t, n));
        for (int a = 0; a < n; a++) t[a] /= nt;
        for (int a = 0; a < n; a++) c[a] = q0[a] + r * t[a];
        cg_qp_consider(s, c);
        for (int a = 0; a < n; a++) c[a] = q0[a] - r * t[a];
        cg_qp_consider(s, c);
    } else {
        double w[3];
        for (int a = 0; a < n; a++) w[a] = q[a] - q0[a];
        const double nw = sqrt(cg_dot(w, w, n));
        if (nw > 0) {
            for (int a = 0; a < n; a++) c[a] = q0[a] + (r / nw) * w[a];
            cg_qp_consider(s, c);
        }
    }
}

/* argmin |u - u0|^2 s.t. A u >= b (m rows, the first `hard` the vehicle's bounds), |u| <=
 * radius (qp.solve_qp). A, b are compacted in place (rows with a = 0 dropped); nrm holds m
 * doubles of work. Writes u; returns the status. */
static int cg_qp(int n, const double *u0, double *A, double *b, double *nrm, int64_t m,
                 int64_t hard, double radius, double *u) {
    int dead = 0;
    int64_t live = 0, live_hard = 0;
    for (int64_t k = 0; k < m; k++) {
        const double nk = sqrt(cg_dot(A + k * n, A + k * n, n));
        if (!(nk > 0)) {
            if (b[k] > 0) dead = 1;
            continue;
        }
        for (int a = 0; a < n; a++) A[live * n + a] = A[k * n + a];
        b[live] = b[k];
        nrm[live] = nk;
        if (k < hard) live_hard++;
        live++;
    }
    m = live;
    hard = live_hard;
    if (!dead && cg_qp_feasible(u0, A, b, nrm, m, n, radius)) {
        for (int a = 0; a < n; a++) u[a] = u0[a];
        return CG_QP_UNCHANGED;
    }
    cg_qp_state s = {u0, A, b, nrm, m, hard, n, dead, radius, {0, 0, 0}, INFINITY,
                     {0, 0, 0}, INFINITY, INFINITY, 0};
    int64_t S[3];
    for (int k = 0; k <= n; k++) {
        if (k > m) break;
        /* combinations of k rows out of m in lexicographic order */
        for (int p = 0; p < k; p++) S[p] = p;
        for (;;) {
            cg_qp_set(&s, S, k);
            int p = k - 1;
            while (p >= 0 && S[p] == m - k + p) p--;
            if (p < 0) break;
            S[p]++;
            for (int q = p + 1; q < k; q++) S[q] = S[q - 1] + 1;
        }
    }
    const double zero[3] = {0.0, 0.0, 0.0};
    cg_qp_consider(&s, zero);
    const double *src = s.found ? s.best : s.fallback;
    for (int a = 0; a < n; a++) u[a] = src[a];
    return s.found ? CG_QP_CHANGED : CG_QP_INFEASIBLE;
}

#endif
