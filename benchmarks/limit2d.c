/* The C yardstick of benchmarks/bench_scale.py: what the 2-D swarm costs when nothing but the
 * arithmetic is paid for.
 *
 * It integrates, hand-coded, the problem of the built-in scenario ring-2d: N agents on a ring
 * graph (edge i -> i+1 with offset 2 pi / N, the closing edge N -> 1 with 2 pi / N - 2 pi, so
 * that the offsets add up to zero around the cycle), the ellipse f(theta) = (2 cos theta,
 * sin theta) in the frame {P} of a unicycle target (speed 1, turn rate 0.5 sin t, starting at
 * the origin heading along x), field gains k = (1, 1), g = 1, coordination gain k_c = 1,
 * agents drawn uniformly in [-2, 2]^2 with theta = 0, fixed-step RK4. It stores nothing, checks
 * nothing and writes nothing: a lower bound for any implementation of the same mathematics
 * (docs/theory.md), not a second implementation of coopgvf (its start positions are its own,
 * so its errors are not coopgvf's).
 *
 * usage: limit2d N STEPS DT
 * prints: N=... steps=... wall=...s ns_per_agent_step=... max_path_err=... max_coord_err=...
 * (wall is the integration loop alone, start-up excluded).
 *
 * Built by benchmarks/bench_scale.py with gcc -O3 -march=native. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef struct {
    int n;          /* agents */
    double offset;  /* 2 pi / n, the offset of every edge but the closing one */
} Problem;

/* The state: the target (x, y, psi), then (x, y, theta) of each agent. */
static double target_turn_rate(double t) { return 0.5 * sin(t); }

/* The offset of the edge from agent i to agent i + 1 (mod n). */
static double edge_offset(const Problem *p, int i) {
    return i == p->n - 1 ? p->offset - 2.0 * M_PI : p->offset;
}

static void derivative(const Problem *p, double t, const double *y, double *dy) {
    const double psi = y[2], c = cos(psi), s = sin(psi), omega = target_turn_rate(t);
    dy[0] = c;  /* the target moves at speed 1 along its heading */
    dy[1] = s;
    dy[2] = omega;
    for (int i = 0; i < p->n; i++) {
        const double *a = y + 3 + 3 * i;
        const double theta = a[2];
        /* the agent in {P}: rotate the offset from the target by -psi */
        const double ex = a[0] - y[0], ey = a[1] - y[1];
        const double px = c * ex + s * ey, py = -s * ex + c * ey;
        /* the path and its tangent at theta */
        const double fx = 2.0 * cos(theta), fy = sin(theta);
        const double tx = -2.0 * sin(theta), ty = cos(theta);
        const double phi1 = px - fx, phi2 = py - fy;
        /* the lifted field in {P} (n = 2: the (-1)^n sign is +1), g = 1, k = (1, 1) */
        const double chi_x = tx - phi1, chi_y = ty - phi2;
        const double chi_theta = 1.0 + phi1 * tx + phi2 * ty;
        /* back to {I}: the target's velocity, minus the frame's rotation of the point,
           plus the field rotated by psi */
        const double rx = chi_x - omega * py, ry = chi_y + omega * px;
        double *o = dy + 3 + 3 * i;
        o[0] = c + c * rx - s * ry;
        o[1] = s + s * rx + c * ry;
        /* consensus with the two neighbours on the ring */
        const int next = (i + 1) % p->n, prev = (i + p->n - 1) % p->n;
        const double to_next = theta - y[3 + 3 * next + 2] - edge_offset(p, i);
        const double to_prev = theta - y[3 + 3 * prev + 2] + edge_offset(p, prev);
        o[2] = chi_theta - (to_next + to_prev);
    }
}

static void rk4_step(const Problem *p, double t, double h, double *y, double *k1, double *k2,
                     double *k3, double *k4, double *stage, int size) {
    derivative(p, t, y, k1);
    for (int m = 0; m < size; m++) stage[m] = y[m] + 0.5 * h * k1[m];
    derivative(p, t + 0.5 * h, stage, k2);
    for (int m = 0; m < size; m++) stage[m] = y[m] + 0.5 * h * k2[m];
    derivative(p, t + 0.5 * h, stage, k3);
    for (int m = 0; m < size; m++) stage[m] = y[m] + h * k3[m];
    derivative(p, t + h, stage, k4);
    for (int m = 0; m < size; m++) y[m] += h / 6.0 * (k1[m] + 2.0 * (k2[m] + k3[m]) + k4[m]);
}

int main(int argc, char **argv) {
    Problem p = {argc > 1 ? atoi(argv[1]) : 1000, 0.0};
    const int steps = argc > 2 ? atoi(argv[2]) : 3000;
    const double h = argc > 3 ? atof(argv[3]) : 0.01;
    if (p.n < 2 || steps < 1 || !(h > 0)) {
        fprintf(stderr, "usage: limit2d N STEPS DT (N >= 2, STEPS >= 1, DT > 0)\n");
        return 2;
    }
    p.offset = 2.0 * M_PI / p.n;
    const int size = 3 + 3 * p.n;
    double *buf = calloc((size_t)size * 6, sizeof(double));
    if (buf == NULL) return 1;
    double *y = buf, *k1 = buf + size, *k2 = buf + 2 * size, *k3 = buf + 3 * size,
           *k4 = buf + 4 * size, *stage = buf + 5 * size;
    srand(1);
    for (int i = 0; i < p.n; i++) {
        y[3 + 3 * i] = 4.0 * rand() / RAND_MAX - 2.0;
        y[3 + 3 * i + 1] = 4.0 * rand() / RAND_MAX - 2.0;
    }
    struct timespec start, stop;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (int s = 0; s < steps; s++) rk4_step(&p, s * h, h, y, k1, k2, k3, k4, stage, size);
    clock_gettime(CLOCK_MONOTONIC, &stop);
    const double wall = (stop.tv_sec - start.tv_sec) + 1e-9 * (stop.tv_nsec - start.tv_nsec);
    /* the largest path and coordination errors at the end */
    double path_err = 0.0, coord_err = 0.0;
    const double c = cos(y[2]), s = sin(y[2]);
    for (int i = 0; i < p.n; i++) {
        const double ex = y[3 + 3 * i] - y[0], ey = y[3 + 3 * i + 1] - y[1];
        const double theta = y[3 + 3 * i + 2];
        const double e = hypot(c * ex + s * ey - 2.0 * cos(theta), -s * ex + c * ey - sin(theta));
        if (e > path_err) path_err = e;
        const double d = fabs(theta - y[3 + 3 * ((i + 1) % p.n) + 2] - edge_offset(&p, i));
        if (d > coord_err) coord_err = d;
    }
    printf("N=%d steps=%d wall=%.4fs ns_per_agent_step=%.2f max_path_err=%.3g "
           "max_coord_err=%.3g\n", p.n, steps, wall, 1e9 * wall / ((double)p.n * steps),
           path_err, coord_err);
    free(buf);
    return 0;
}
