/* The compiled library of coopgvf (coopgvf.model._core): its entry points, called through ctypes.
 *
 *   coopgvf_rk4          the fixed-step RK4 over agents (_rk4.c; coopgvf.engine.compiled_rk4)
 *   coopgvf_command      the command of one agent on board (here; coopgvf.model.controller)
 *   coopgvf_target_rate  the rate of a built-in target (here; coopgvf.model.controller.target_rate)
 *
 * All three use the per-agent mathematics of _core.h, whose enums give the layout of every
 * row passed in or out (mirrored in coopgvf.model.compiled).
 *
 * Built by setuptools at install (see setup.py); it is a Python extension module only so that
 * the build is a standard one: coopgvf.model.compiled loads the shared object with ctypes.
 */
#include <Python.h>
#include <stdint.h>

#include "_core.h"

/* The target's state and rate at t, t + h and t - h (rows zs[j], zds[j]) from the cg_in row:
 * zeta(t +- h) = zeta +- h zetadot (+ h^2/2 zetaddot when measured), zetadot(t +- h) from the
 * target's model at zeta(t +- h) (or zetadot +- h zetaddot, or as given). Returns 0, or 1 + j
 * when the aircraft's pitch at time j is at the Euler-angle singularity. */
static int target_states(int64_t m, int64_t target, const double *restrict in,
                         double zs[3][CG_IN_SLOT], double zds[3][CG_IN_SLOT]) {
    const double h = in[CG_IN_H], limit = in[CG_IN_PITCH_LIMIT];
    const int64_t flags = (int64_t)in[CG_IN_FLAGS];
    const double *restrict zeta = in + CG_IN_ZETA;
    const double *restrict inputs = in + CG_IN_INPUTS;
    const int given = (flags & CG_FLAG_ZETADOT) || target == CG_TARGET_RATES;
    const int zdd = flags & CG_FLAG_ZDD;
    for (int a = 0; a < m; a++) zs[0][a] = zeta[a];
    for (int j = 0; j < 3; j++) {
        double *restrict rate = zds[j];
        if (j > 0) {
            for (int a = 0; a < m; a++) {
                zs[j][a] = j == 1 ? zeta[a] + h * zds[0][a] : zeta[a] - h * zds[0][a];
                if (zdd) zs[j][a] += (0.5 * h * h) * in[CG_IN_ZDD + a];
            }
            if (zdd) {
                for (int a = 0; a < m; a++)
                    rate[a] = j == 1 ? zds[0][a] + h * in[CG_IN_ZDD + a]
                                     : zds[0][a] - h * in[CG_IN_ZDD + a];
                continue;
            }
        } else if (given) {
            for (int a = 0; a < m; a++) rate[a] = in[CG_IN_ZETADOT + a];
            continue;
        }
        switch (target) {
        case CG_TARGET_UNICYCLE:
            cg_unicycle_rate(zs[j], inputs + CG_IN_SLOT * j, rate);
            break;
        case CG_TARGET_AIRCRAFT:
            if (cg_aircraft_rate(zs[j], inputs + CG_IN_SLOT * j, limit, rate)) return 1 + j;
            break;
        case CG_TARGET_RATES:
            for (int a = 0; a < m; a++)
                rate[a] = in[(j == 1 ? CG_IN_ZDS_PLUS : CG_IN_ZDS_MINUS) + a];
            break;
        default: /* static */
            for (int a = 0; a < m; a++) rate[a] = 0.0;
        }
    }
    return 0;
}

/* The command of one agent (dim 2 or 3) on a rigid frame: the field, its exact Jacobians,
 * its central difference in time (coopgvf.model.vehicles.field_time_derivative), the coupling over
 * the neighbours heard and the vehicle law. in: the cg_in row; set: the agent's parameter set
 * (cg_set); vp: its vehicle row (cg_vehicle); nbr: (CG_NB_ROWS, n_nbr); out: the cg_out row.
 * Returns 0, or 1 + j at an aircraft target's pitch singularity at time j (nothing written). */
int64_t coopgvf_command(int64_t dim, int64_t m, int64_t target, const double *restrict in, const double *restrict set,
                        const double *restrict vp, int64_t n_nbr, const double *restrict nbr,
                        double *restrict out) {
    double zs[3][CG_IN_SLOT], zds[3][CG_IN_SLOT], tp[3][CG_F3_SIZE];
    const int bad = target_states(m, target, in, zs, zds);
    if (bad) return bad;
    const int n = (int)dim;
    for (int j = 0; j < 3; j++) {
        if (n == 2)
            cg_frame2(zs[j], zds[j], tp[j]);
        else
            cg_frame3(zs[j], zds[j], tp[j]);
    }
    const double theta = in[CG_IN_THETA], h = in[CG_IN_H];
    const double *restrict x = in + CG_IN_X;
    double f[3], d[3], d2[3], u[3], up[3], um[3], dudx[9], dudth[3], dudt[3];
    double chi_theta, ignored;
    cg_path(set, n, theta, f, d, d2);
    cg_field(n, set, x, tp[0], f, d, u, &chi_theta);
    cg_field_jacobians(n, set, tp[0], d, d2, dudx, dudth);
    cg_field(n, set, x, tp[1], f, d, up, &ignored);
    cg_field(n, set, x, tp[2], f, d, um, &ignored);
    for (int a = 0; a < n; a++) dudt[a] = (up[a] - um[a]) / (2.0 * h);
    double coupling = 0.0;
    const double k_c = set[CG_SET_KC];
    if (k_c != 0.0 && n_nbr > 0) {
        double cons = 0.0;
        for (int64_t e = 0; e < n_nbr; e++)
            if (nbr[CG_NB_HEARD * n_nbr + e] != 0.0)
                cons = cg_consensus_term(cons, theta, nbr[CG_NB_THETA * n_nbr + e],
                                         nbr[CG_NB_DELTA * n_nbr + e],
                                         nbr[CG_NB_WEIGHT * n_nbr + e]);
        coupling = k_c * cons;
    }
    cg_vehicle_law(n, u, chi_theta, coupling, dudx, dudth, dudt, in[CG_IN_PSI], vp, out);
    return 0;
}

/* zetadot of a built-in target (cg_target: unicycle or aircraft) from its inputs; returns 0,
 * 1 at an aircraft's pitch singularity, -1 for another target. */
int64_t coopgvf_target_rate(int64_t target, const double *restrict zeta,
                            const double *restrict inputs, double pitch_limit,
                            double *restrict out) {
    if (target == CG_TARGET_UNICYCLE) {
        cg_unicycle_rate(zeta, inputs, out);
        return 0;
    }
    if (target == CG_TARGET_AIRCRAFT) return cg_aircraft_rate(zeta, inputs, pitch_limit, out);
    return -1;
}

/* A module with no Python functions: it exists so that setuptools builds this library like
 * any extension (coopgvf.model.compiled finds it by its module name and loads it with ctypes). */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_core",
                                    "The compiled core of coopgvf, called through ctypes.", -1,
                                    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__core(void) { return PyModule_Create(&module); }
