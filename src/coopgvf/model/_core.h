/* The compiled core of coopgvf: the mathematics of one agent, written once in C.
 *
 * Static inline functions shared by the two entry points of the compiled library
 * (coopgvf.model._core): the fixed-step RK4 over agents (_rk4.c, called by coopgvf.engine.compiled_rk4) and the
 * on-board command of one agent (_core.c, called by coopgvf.model.controller). The numpy code
 * (coopgvf.model.field, coopgvf.model.vehicles, coopgvf.model.formation) stays the readable reference; the
 * tests compare the three at random states.
 *
 *   path      closed-form path (coopgvf.model.paths.TrigPath): f, f', f'' at theta
 *   frame     rigid frame of the target: 2-D (position, heading) and 3-D (position, ZYX Euler
 *             angles), the rows the field reads
 *   field     chi in the frame and the inertial command u, its Jacobians du/dX, du/dtheta
 *   target    the rates of the built-in targets' kinematics (unicycle, aircraft)
 *   laws      the vehicle laws (integrator with limits, unicycle, fixed-wing), the wind
 *             triangle of a fixed-wing
 *   consensus one term of the coupling -sum_j a_ij (theta_i - theta_j - Delta_ij)
 *
 * Every row passed between Python and C has its layout here as an enum of named offsets; the
 * Python mirror is coopgvf.model.compiled (a test reads this file and compares the two).
 *
 * Rounding: the RK4 kernel's operations are those it had before this header existed (the
 * numpy engine agrees to round-off; the library is built with -ffp-contract=off).
 */
#ifndef COOPGVF_CORE_H
#define COOPGVF_CORE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#define CG_INLINE static inline __attribute__((always_inline))

/* ---------------------------------------------------------------------------- layouts */

/* vehicle model codes (coopgvf.model.vehicles: IntegratorModel.code, ...) */
enum cg_model { CG_MODEL_INTEGRATOR = 0, CG_MODEL_UNICYCLE = 1, CG_MODEL_FIXED_WING = 2 };

/* one parameter set (path, field gains, coordination gain) of dimension d: the scalars, then
 * CG_BLOCK_COUNT blocks of d numbers at CG_SET_BLOCKS + block * d, then NGROUPS frequency
 * groups at CG_SET_BLOCKS + CG_BLOCK_COUNT * d of CG_GROUP_COEF + CG_COEF_COUNT * d numbers:
 * the frequency W, then for each coordinate a the coefficients (C, S, W C, W S). Coordinate a
 * of the path is f_a = off_a + slo_a theta + sum over groups of (C_a cos W theta - S_a sin W
 * theta): the terms A cos(W theta + phi) of one frequency gathered into C_a = sum A cos phi and
 * S_a = sum A sin phi, so each frequency costs one sincos whatever the coordinates using it. */
enum cg_set {
    CG_SET_G = 0,       /* g, the gain of the theta component */
    CG_SET_SIGN = 1,    /* the direction, +1 or -1 */
    CG_SET_KC = 2,      /* k_c, the coordination gain */
    CG_SET_NGROUPS = 3, /* number of frequency groups */
    CG_SET_BLOCKS = 4
};
enum cg_block { CG_BLOCK_OFF = 0, CG_BLOCK_SLO = 1, CG_BLOCK_K = 2, CG_BLOCK_GX = 3,
                CG_BLOCK_COUNT = 4 };
enum cg_group { CG_GROUP_W = 0, CG_GROUP_COEF = 1 };
enum cg_coef { CG_COEF_C = 0, CG_COEF_S = 1, CG_COEF_WC = 2, CG_COEF_WS = 3, CG_COEF_COUNT = 4 };

#define CG_SET(P, dim, block, a) ((P)[CG_SET_BLOCKS + (block) * (dim) + (a)])
#define CG_SET_GROUPS(dim) (CG_SET_BLOCKS + CG_BLOCK_COUNT * (dim))
#define CG_GROUP_SIZE(dim) (CG_GROUP_COEF + CG_COEF_COUNT * (dim))

/* what the field reads of the target's frame at one time: 2-D (x_d, y_d, cos psi, sin psi,
 * xdot_d, ydot_d, psidot); 3-D (X_d, the rotation C {P} -> {I} row-major, Xdot_d, the body
 * rates omega) */
enum cg_frame2 { CG_F2_XD = 0, CG_F2_COS = 2, CG_F2_SIN = 3, CG_F2_VD = 4, CG_F2_W = 6,
                 CG_F2_SIZE = 7 };
enum cg_frame3 { CG_F3_XD = 0, CG_F3_C = 3, CG_F3_VD = 12, CG_F3_W = 15, CG_F3_SIZE = 18 };

/* one vehicle's parameter row (coopgvf.model.vehicles.VehicleModel.row, after the code); inf where
 * unlimited, v_const NaN for a commanded speed */
enum cg_vehicle {
    CG_V_CODE = 0, CG_V_LO = 1, CG_V_HI = 2, CG_V_CONST = 3, CG_V_WMAX = 4, CG_V_KPSI = 5,
    CG_V_BANK = 6, CG_V_CLIMB = 7, CG_V_G0 = 8, CG_V_SIZE = 9
};

/* the command of one agent (vectors in slots of 3) */
enum cg_out {
    CG_OUT_SPEED = 0, CG_OUT_OMEGA = 1, CG_OUT_ROLL = 2, CG_OUT_CLIMB = 3, CG_OUT_PSI_D = 4,
    CG_OUT_THETADOT = 5, CG_OUT_PSID_DOT = 6, CG_OUT_NORM = 7, CG_OUT_CHI_THETA = 8,
    CG_OUT_XDOT = 9, CG_OUT_U = 12, CG_OUT_SIZE = 15
};

/* the inputs of one command (vectors in slots of 6); CG_IN_INPUTS holds the target's inputs
 * (unicycle: speed, turn rate; aircraft: u, v, w, p, q, r) at t, t + h and t - h */
enum cg_in {
    CG_IN_X = 0, CG_IN_PSI = 3, CG_IN_THETA = 4, CG_IN_H = 5, CG_IN_PITCH_LIMIT = 6,
    CG_IN_FLAGS = 7, CG_IN_ZETA = 8, CG_IN_ZETADOT = 14, CG_IN_ZDD = 20, CG_IN_ZDS_PLUS = 26,
    CG_IN_ZDS_MINUS = 32, CG_IN_INPUTS = 38, CG_IN_SIZE = 56
};
#define CG_IN_SLOT 6

/* how the command gets the target's rates: given (zetadot, and zetadot at t +- h, in the
 * inputs), a static target, or the kinematics of a unicycle or an aircraft from their inputs */
enum cg_target { CG_TARGET_RATES = 0, CG_TARGET_STATIC = 1, CG_TARGET_UNICYCLE = 2,
                 CG_TARGET_AIRCRAFT = 3 };
/* flags (CG_IN_FLAGS, a sum): zetadot measured (else from the target's model), zetaddot
 * measured */
enum cg_flag { CG_FLAG_ZETADOT = 1, CG_FLAG_ZDD = 2 };

/* the neighbour rows of one agent's command, (CG_NB_ROWS, E) */
enum cg_nbr { CG_NB_DELTA = 0, CG_NB_WEIGHT = 1, CG_NB_THETA = 2, CG_NB_HEARD = 3,
              CG_NB_ROWS = 4 };

/* ---------------------------------------------------------------------------- path */

/* f and f' (and f'' when d2 is not NULL) at theta w for the parameter set P */
CG_INLINE void cg_path(const double *restrict P, int dim, double w, double *restrict f,
                       double *restrict d, double *restrict d2) {
    for (int a = 0; a < dim; a++) {
        f[a] = CG_SET(P, dim, CG_BLOCK_OFF, a) + CG_SET(P, dim, CG_BLOCK_SLO, a) * w;
        d[a] = CG_SET(P, dim, CG_BLOCK_SLO, a);
        if (d2) d2[a] = 0.0;
    }
    const int64_t G = (int64_t)P[CG_SET_NGROUPS];
    const double *restrict q = P + CG_SET_GROUPS(dim);
    for (int64_t g = 0; g < G; g++, q += CG_GROUP_SIZE(dim)) {
        const double W = q[CG_GROUP_W];
        const double u = cos(W * w), v = sin(W * w);
        for (int a = 0; a < dim; a++) {
            const double *restrict c = q + CG_GROUP_COEF + CG_COEF_COUNT * a;
            f[a] += u * c[CG_COEF_C] - v * c[CG_COEF_S];
            d[a] -= v * c[CG_COEF_WC] + u * c[CG_COEF_WS];
            if (d2) d2[a] -= W * (u * c[CG_COEF_WC] - v * c[CG_COEF_WS]);
        }
    }
}

/* ---------------------------------------------------------------------------- frame */

/* the frame row of a 2-D target (x_d, y_d, psi) moving at zd */
CG_INLINE void cg_frame2(const double *restrict z, const double *restrict zd,
                         double *restrict t) {
    t[CG_F2_XD] = z[0];
    t[CG_F2_XD + 1] = z[1];
    t[CG_F2_COS] = cos(z[2]);
    t[CG_F2_SIN] = sin(z[2]);
    t[CG_F2_VD] = zd[0];
    t[CG_F2_VD + 1] = zd[1];
    t[CG_F2_W] = zd[2];
}

/* the frame row of a 3-D target (X_d, roll, pitch, yaw) moving at zd: C = Rz Ry Rx and the
 * body rates from the Euler rates (coopgvf.model.rotations) */
CG_INLINE void cg_frame3(const double *restrict z, const double *restrict zd,
                         double *restrict t) {
    const double cr = cos(z[3]), sr = sin(z[3]);
    const double cp = cos(z[4]), sp = sin(z[4]);
    const double cy = cos(z[5]), sy = sin(z[5]);
    double *restrict c = t + CG_F3_C;
    c[0] = cy * cp, c[1] = cy * sp * sr - sy * cr, c[2] = cy * sp * cr + sy * sr;
    c[3] = sy * cp, c[4] = sy * sp * sr + cy * cr, c[5] = sy * sp * cr - cy * sr;
    c[6] = -sp, c[7] = cp * sr, c[8] = cp * cr;
    for (int a = 0; a < 3; a++) {
        t[CG_F3_XD + a] = z[a];
        t[CG_F3_VD + a] = zd[a];
    }
    const double dr = zd[3], dp = zd[4], dy = zd[5];
    t[CG_F3_W] = dr - dy * sp;
    t[CG_F3_W + 1] = dp * cr + dy * sr * cp;
    t[CG_F3_W + 2] = -dp * sr + dy * cr * cp;
}

/* the rotation C ({P} -> {I}, row-major n x n) and the body rates (3) of a frame row */
CG_INLINE void cg_frame_rotation(int dim, const double *restrict t, double *restrict c,
                                 double *restrict omega) {
    if (dim == 2) {
        c[0] = t[CG_F2_COS], c[1] = -t[CG_F2_SIN], c[2] = t[CG_F2_SIN], c[3] = t[CG_F2_COS];
        omega[0] = 0.0, omega[1] = 0.0, omega[2] = t[CG_F2_W];
        return;
    }
    for (int a = 0; a < 9; a++) c[a] = t[CG_F3_C + a];
    for (int a = 0; a < 3; a++) omega[a] = t[CG_F3_W + a];
}

/* ---------------------------------------------------------------------------- field */

/* The inertial command u (2) and chi_theta of a 2-D agent at x, theta w, on the frame row t,
 * from the path point (f, d) at w: u = C (chi_x(P X) - omega x P X) + Xdot_d. */
CG_INLINE void cg_field2(const double *restrict P, const double *restrict x,
                         const double *restrict t, const double *restrict f,
                         const double *restrict d, double *restrict u,
                         double *restrict chi_theta) {
    const double dx = x[0] - t[CG_F2_XD], dy = x[1] - t[CG_F2_XD + 1];
    const double c = t[CG_F2_COS], sn = t[CG_F2_SIN];
    const double px = c * dx + sn * dy, py = -sn * dx + c * dy;
    const double kp0 = CG_SET(P, 2, CG_BLOCK_K, 0) * (px - f[0]);
    const double kp1 = CG_SET(P, 2, CG_BLOCK_K, 1) * (py - f[1]);
    const double sg = P[CG_SET_SIGN];
    const double cx = sg * d[0] - CG_SET(P, 2, CG_BLOCK_GX, 0) * kp0;
    const double cy = sg * d[1] - CG_SET(P, 2, CG_BLOCK_GX, 1) * kp1;
    *chi_theta = sg + P[CG_SET_G] * (kp0 * d[0] + kp1 * d[1]);
    const double wz = t[CG_F2_W];
    const double vx = cx - wz * py, vy = cy + wz * px;
    u[0] = t[CG_F2_VD] + c * vx - sn * vy;
    u[1] = t[CG_F2_VD + 1] + sn * vx + c * vy;
}

/* the same in 3-D: P X = C^T (X - X_d) */
CG_INLINE void cg_field3(const double *restrict P, const double *restrict x,
                         const double *restrict t, const double *restrict f,
                         const double *restrict e, double *restrict u,
                         double *restrict chi_theta) {
    const double d0 = x[0] - t[0], d1 = x[1] - t[1], d2 = x[2] - t[2];
    const double *restrict C = t + CG_F3_C;
    const double p0 = C[0] * d0 + C[3] * d1 + C[6] * d2;
    const double p1 = C[1] * d0 + C[4] * d1 + C[7] * d2;
    const double p2 = C[2] * d0 + C[5] * d1 + C[8] * d2;
    const double kp0 = CG_SET(P, 3, CG_BLOCK_K, 0) * (p0 - f[0]);
    const double kp1 = CG_SET(P, 3, CG_BLOCK_K, 1) * (p1 - f[1]);
    const double kp2 = CG_SET(P, 3, CG_BLOCK_K, 2) * (p2 - f[2]);
    const double sg = P[CG_SET_SIGN];
    *chi_theta = sg + P[CG_SET_G] * (kp0 * e[0] + kp1 * e[1] + kp2 * e[2]);
    const double wx = t[CG_F3_W], wy = t[CG_F3_W + 1], wz = t[CG_F3_W + 2];
    const double v0 = sg * e[0] - CG_SET(P, 3, CG_BLOCK_GX, 0) * kp0 + wy * p2 - wz * p1;
    const double v1 = sg * e[1] - CG_SET(P, 3, CG_BLOCK_GX, 1) * kp1 + wz * p0 - wx * p2;
    const double v2 = sg * e[2] - CG_SET(P, 3, CG_BLOCK_GX, 2) * kp2 + wx * p1 - wy * p0;
    const double *restrict vd = t + CG_F3_VD;
    u[0] = vd[0] + C[0] * v0 + C[1] * v1 + C[2] * v2;
    u[1] = vd[1] + C[3] * v0 + C[4] * v1 + C[5] * v2;
    u[2] = vd[2] + C[6] * v0 + C[7] * v1 + C[8] * v2;
}

CG_INLINE void cg_field(int dim, const double *restrict P, const double *restrict x,
                        const double *restrict t, const double *restrict f,
                        const double *restrict d, double *restrict u,
                        double *restrict chi_theta) {
    if (dim == 2)
        cg_field2(P, x, t, f, d, u, chi_theta);
    else
        cg_field3(P, x, t, f, d, u, chi_theta);
}

/* The exact Jacobians of u on a rigid frame (coopgvf.model.vehicles.field_jacobians):
 * du/dX = C (A + [omega]x) C^T with A = -diag(g_x k), du/dtheta = C (s f'' + g_x k f'). */
CG_INLINE void cg_field_jacobians(int dim, const double *restrict P, const double *restrict t,
                                  const double *restrict d, const double *restrict d2,
                                  double *restrict dudx, double *restrict dudth) {
    double c[9], w[3], inner[9] = {0.0};
    cg_frame_rotation(dim, t, c, w);
    const int n = dim;
    for (int a = 0; a < n; a++)
        inner[a * n + a] = -(CG_SET(P, n, CG_BLOCK_GX, a) * CG_SET(P, n, CG_BLOCK_K, a));
    if (n == 2) {
        inner[1] -= w[2];
        inner[2] += w[2];
    } else {
        inner[1] -= w[2], inner[2] += w[1];
        inner[3] += w[2], inner[5] -= w[0];
        inner[6] -= w[1], inner[7] += w[0];
    }
    for (int a = 0; a < n; a++)
        for (int b = 0; b < n; b++) {
            double acc = 0.0;
            for (int p = 0; p < n; p++)
                for (int q = 0; q < n; q++) acc += c[a * n + p] * inner[p * n + q] * c[b * n + q];
            dudx[a * n + b] = acc;
        }
    const double sg = P[CG_SET_SIGN];
    for (int a = 0; a < n; a++) {
        double acc = 0.0;
        for (int b = 0; b < n; b++)
            acc += c[a * n + b] * (sg * d2[b] + CG_SET(P, n, CG_BLOCK_GX, b) *
                                                    CG_SET(P, n, CG_BLOCK_K, b) * d[b]);
        dudth[a] = acc;
    }
}

/* ---------------------------------------------------------------------------- consensus */

/* the running coupling sum after neighbour j: cons - a_ij (theta_i - theta_j - Delta_ij) */
CG_INLINE double cg_consensus_term(double cons, double theta_i, double theta_j, double delta,
                                   double weight) {
    return cons - weight * (theta_i - theta_j - delta);
}

/* ---------------------------------------------------------------------------- targets */

/* zetadot of a unicycle target (x, y, psi) driven at speed in[0], turn rate in[1] */
CG_INLINE void cg_unicycle_rate(const double *restrict z, const double *restrict in,
                                double *restrict out) {
    out[0] = in[0] * cos(z[2]);
    out[1] = in[0] * sin(z[2]);
    out[2] = in[1];
}

/* zetadot of an aircraft target (X, roll, pitch, yaw) with body velocity in[0..2] and body
 * rates in[3..5]; returns 0, or 1 when the pitch is within the limit of +-pi/2 (the Euler
 * rates are singular there; coopgvf.model.rotations.euler_rates_zyx names the error) */
CG_INLINE int cg_aircraft_rate(const double *restrict z, const double *restrict in,
                               double pitch_limit, double *restrict out) {
    const double pitch = atan2(sin(z[4]), cos(z[4]));
    if (fabs(pitch) > pitch_limit) return 1;
    const double cr = cos(z[3]), sr = sin(z[3]);
    const double cp = cos(z[4]), sp = sin(z[4]);
    const double cy = cos(z[5]), sy = sin(z[5]);
    const double u = in[0], v = in[1], w = in[2];
    out[0] = cy * cp * u + (cy * sp * sr - sy * cr) * v + (cy * sp * cr + sy * sr) * w;
    out[1] = sy * cp * u + (sy * sp * sr + cy * cr) * v + (sy * sp * cr - cy * sr) * w;
    out[2] = -sp * u + cp * sr * v + cp * cr * w;
    const double a = in[4] * sr + in[5] * cr;
    out[3] = in[3] + a * tan(z[4]);
    out[4] = in[4] * cr - in[5] * sr;
    out[5] = a / cp;
    return 0;
}

/* ---------------------------------------------------------------------------- laws */

CG_INLINE double cg_clip(double x, double lo, double hi) {
    const double y = x > lo ? x : lo;
    return y < hi ? y : hi;
}

/* h(e) of the heading law: sin e where cos e >= 0, else sign(sin e) (+1 at e = pi) */
CG_INLINE double cg_heading_correction(double e) {
    const double se = sin(e), ce = cos(e);
    return ce >= 0 ? se : (se >= 0 ? 1.0 : -1.0);
}

#define CG_SPEED_EPS 1e-9 /* coopgvf.model.vehicles.SPEED_EPS */

/* The command of one vehicle (coopgvf.model.vehicles.vehicle_laws for one agent) from the inertial
 * field u, chi_theta, the coupling k_c c_i, the Jacobians (dudx n x n row-major, dudth), the
 * field's rate in time dudt and the heading psi; the vehicle row vp; writes the cg_out row. */
CG_INLINE void cg_vehicle_law(int n, const double *restrict u, double chi_theta,
                              double coupling, const double *restrict dudx,
                              const double *restrict dudth, const double *restrict dudt,
                              double psi, const double *restrict vp, double *restrict out) {
    const double eps = CG_SPEED_EPS;
    const double code = vp[CG_V_CODE];
    const double v_lo = vp[CG_V_LO], v_hi = vp[CG_V_HI], v_const = vp[CG_V_CONST];
    double norm = 0.0;
    for (int a = 0; a < n; a++) norm += u[a] * u[a];
    norm = sqrt(norm);
    const double safe = norm > eps ? norm : eps;
    const int is_const = !isnan(v_const);
    const int fw = code == CG_MODEL_FIXED_WING;
    double xdot[3] = {0.0, 0.0, 0.0};
    double speed, thetadot, omega = NAN, roll = NAN, climb = NAN, psid_dot = NAN;
    const double psi_d = atan2(u[1], u[0]);
    if (code == CG_MODEL_INTEGRATOR) {
        const double r = v_hi / safe, scale = r < 1.0 ? r : 1.0;
        speed = 0.0;
        for (int a = 0; a < n; a++) {
            xdot[a] = u[a] * scale;
            speed += xdot[a] * xdot[a];
        }
        speed = sqrt(speed);
        thetadot = chi_theta + coupling;
    } else {
        const double v = is_const ? v_const : cg_clip(norm, v_lo, v_hi);
        thetadot = (is_const ? chi_theta * v_const / safe : chi_theta) + coupling;
        double vh = v;
        if (n == 3) {
            const double climb_max = vp[CG_V_CLIMB], cmax = climb_max < v ? climb_max : v;
            climb = cg_clip(u[2], -cmax, cmax);
            const double s = v * v - climb * climb;
            vh = sqrt(s > 0.0 ? s : 0.0);
            xdot[2] = climb;
        }
        xdot[0] = vh * cos(psi);
        xdot[1] = vh * sin(psi);
        double udot0 = dudx[0] * xdot[0] + dudx[1] * xdot[1];
        double udot1 = dudx[n] * xdot[0] + dudx[n + 1] * xdot[1];
        if (n == 3) {
            udot0 += dudx[2] * xdot[2];
            udot1 += dudx[n + 2] * xdot[2];
        }
        udot0 += dudth[0] * thetadot + dudt[0];
        udot1 += dudth[1] * thetadot + dudt[1];
        const double uh2 = u[0] * u[0] + u[1] * u[1];
        psid_dot = (u[0] * udot1 - u[1] * udot0) / (uh2 + eps * eps);
        double w_lim = vp[CG_V_WMAX];
        if (fw) {
            const double bank = vp[CG_V_G0] * tan(vp[CG_V_BANK]) / v;
            w_lim = w_lim < bank ? w_lim : bank;
        }
        omega = cg_clip(psid_dot + vp[CG_V_KPSI] * cg_heading_correction(psi_d - psi), -w_lim,
                        w_lim);
        if (fw) roll = atan(v * omega / vp[CG_V_G0]);
        speed = v;
    }
    for (int a = 0; a < n; a++) {
        out[CG_OUT_XDOT + a] = xdot[a];
        out[CG_OUT_U + a] = u[a];
    }
    out[CG_OUT_SPEED] = speed;
    out[CG_OUT_OMEGA] = omega;
    out[CG_OUT_ROLL] = roll;
    out[CG_OUT_CLIMB] = climb;
    out[CG_OUT_PSI_D] = psi_d;
    out[CG_OUT_THETADOT] = thetadot;
    out[CG_OUT_PSID_DOT] = psid_dot;
    out[CG_OUT_NORM] = norm;
    out[CG_OUT_CHI_THETA] = chi_theta;
}

/* A fixed-wing's command flown in the steady wind w (3, in {I}; coopgvf.engine.vehicle_system's
 * VehicleSystem.apply_wind for one agent): from the cg_out row of cg_vehicle_law, the ground
 * velocity (3) and the roll of the coordinated turn in wind; returns the airspeed V_a. The
 * law's horizontal velocity V_h e is the ground velocity wanted; the aircraft flies
 * V_a = sat(sqrt(|V_h e - w_h|^2 + hdot^2), v_min, v_max) with the heading that keeps its
 * course, and moves at G e + (0, 0, hdot + w_z), G = w_h.e + sqrt(V_ah^2 - (w_h x e)^2). */
CG_INLINE double cg_wind(const double *restrict out, const double *restrict vp,
                         const double *restrict w, double psi, double *restrict xdot,
                         double *restrict roll) {
    const double climb = out[CG_OUT_CLIMB], speed = out[CG_OUT_SPEED];
    const double e0 = cos(psi), e1 = sin(psi);
    const double s = speed * speed - climb * climb;
    const double vh = sqrt(s > 0.0 ? s : 0.0);
    const double a0 = vh * e0 - w[0], a1 = vh * e1 - w[1];
    const double va = cg_clip(sqrt((a0 * a0 + a1 * a1) + climb * climb), vp[CG_V_LO],
                              vp[CG_V_HI]);
    const double sa = va * va - climb * climb;
    const double vah = sqrt(sa > 0.0 ? sa : 0.0);
    const double along = e0 * w[0] + e1 * w[1];
    const double cross = e0 * w[1] - e1 * w[0];
    const double sg = vah * vah - cross * cross;
    const double g = along + sqrt(sg > 0.0 ? sg : 0.0);
    const double psi_a = atan2(g * e1 - w[1], g * e0 - w[0]);
    const double c = cos(psi - psi_a);
    const double r = atan(out[CG_OUT_OMEGA] * g / (vp[CG_V_G0] * (c > 0.5 ? c : 0.5)));
    *roll = cg_clip(r, -vp[CG_V_BANK], vp[CG_V_BANK]);
    xdot[0] = g * e0;
    xdot[1] = g * e1;
    xdot[2] = climb + w[2];
    return va;
}

#endif
