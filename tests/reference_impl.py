"""Independent reference implementation of the paper's two CMPF simulations.

Written directly from ``docs/theory.md`` (sections 3-6), in plain numpy, so that the
tests can check the ``coopgvf`` package against a separate implementation of the same
equations.  It deliberately imports nothing but numpy and scipy.

Notation (docs/theory.md):
  phi         = P X - f(theta)
  s           = (-1)^n
  chi_x       = s f'(theta) - K phi                      (G_x = I)
  chi_theta   = s + g * sum_i k_i phi_i f_i'(theta)
  I Xdot      = I Xdot_d + C (omega x P X) + C chi_x     (rigid frame, P X = C^T (I X - I X_d))
  thetadot_i  = chi_theta_i + k_c c_i,  c_i = -sum_{j in N_i} (theta_i - theta_j - Delta_ij)
"""

import numpy as np
from scipy.integrate import solve_ivp

# ---------------------------------------------------------------------------------------------
# Paths
# ---------------------------------------------------------------------------------------------


def ellipse(theta):
    """2-D path f(theta) = (2 cos theta, sin theta)."""
    return np.array([2.0 * np.cos(theta), np.sin(theta)])


def ellipse_prime(theta):
    """f'(theta) of the ellipse."""
    return np.array([-2.0 * np.sin(theta), np.cos(theta)])


def lissajous(theta):
    """3-D path f(theta) = (2 cos theta, sin theta, cos(theta / 2))."""
    return np.array([2.0 * np.cos(theta), np.sin(theta), np.cos(theta / 2.0)])


def lissajous_prime(theta):
    """f'(theta) of the 3-D path."""
    return np.array([-2.0 * np.sin(theta), np.cos(theta), -0.5 * np.sin(theta / 2.0)])


# ---------------------------------------------------------------------------------------------
# Non-singular guiding vector field in {P}
# ---------------------------------------------------------------------------------------------


def field_in_P(p_x, theta, f, fprime, k, g=1.0):
    """Return (chi_x, chi_theta) at moving-frame position ``p_x`` and parameter ``theta``.

    chi_x = s f'(theta) - K phi, chi_theta = s + g sum_i k_i phi_i f_i'(theta), s = (-1)^n.
    """
    n = len(p_x)
    s = (-1.0) ** n
    phi = p_x - f(theta)
    fp = fprime(theta)
    chi_x = np.zeros(n)
    chi_theta = s
    for i in range(n):
        chi_x[i] = s * fp[i] - k[i] * phi[i]
        chi_theta = chi_theta + g * k[i] * phi[i] * fp[i]
    return chi_x, chi_theta


def consensus_terms(theta, edges):
    """c_i = -sum_{j in N_i} (theta_i - theta_j - Delta_ij), with Delta_ji = -Delta_ij.

    ``edges`` is a list of (i, j, Delta_ij) with 0-based agent indices.
    """
    c = np.zeros(len(theta))
    for i, j, delta in edges:
        c[i] -= theta[i] - theta[j] - delta
        c[j] -= theta[j] - theta[i] - (-delta)
    return c


def coordination_errors(theta, edges):
    """e_ij = theta_i - theta_j - Delta_ij, one per edge, in the order of ``edges``."""
    return np.array([theta[i] - theta[j] - delta for i, j, delta in edges])


# ---------------------------------------------------------------------------------------------
# Rotation matrices (written out by hand)
# ---------------------------------------------------------------------------------------------


def rot2(psi):
    """2-D rotation from {P} to {I}: [[cos, -sin], [sin, cos]]."""
    c = np.cos(psi)
    s = np.sin(psi)
    return np.array([[c, -s], [s, c]])


def rot_x(a):
    c = np.cos(a)
    s = np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    c = np.cos(a)
    s = np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    c = np.cos(a)
    s = np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def body_to_inertial(roll, pitch, yaw):
    """C = Rz(yaw) Ry(pitch) Rx(roll): rotation from the body frame {P} to {I}."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def euler_rates(roll, pitch, p, q, r):
    """Standard Z-Y-X Euler-angle kinematics (docs/theory.md section 7, item 4)."""
    if abs(np.cos(pitch)) < 1e-9:
        raise ValueError("Euler-angle singularity: pitch at +-pi/2")
    roll_dot = p + (q * np.sin(roll) + r * np.cos(roll)) * np.tan(pitch)
    pitch_dot = q * np.cos(roll) - r * np.sin(roll)
    yaw_dot = (q * np.sin(roll) + r * np.cos(roll)) / np.cos(pitch)
    return roll_dot, pitch_dot, yaw_dot


def cross(a, b):
    """a x b for 3-vectors, written out."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


# ---------------------------------------------------------------------------------------------
# Simulation 1 (2-D)
# ---------------------------------------------------------------------------------------------

P2D = {
    "v_d": 1.0,
    "target0": np.array([0.0, 0.0]),
    "psi0": np.pi / 4.0,
    "agents0": np.array([[2.0, 1.0], [1.0, -2.0]]),
    "theta0": np.array([0.0, 0.0]),
    "edges": [(0, 1, np.pi / 4.0)],
    "k": np.array([1.0, 1.0]),
    "k_c": 1.0,
    "g": 1.0,
    "t_final": 15.0,
}


def omega_d_2d(t):
    """Target turn rate omega_d = 0.5 sin t."""
    return 0.5 * np.sin(t)


def rhs_2d(t, y):
    """State: [x_d, y_d, psi_d, (x_i, y_i, theta_i) for each agent]."""
    par = P2D
    n_agents = len(par["theta0"])
    x_d = y[0:2]
    psi = y[2]
    w = omega_d_2d(t)
    xdot_d = np.array([par["v_d"] * np.cos(psi), par["v_d"] * np.sin(psi)])
    C = rot2(psi)

    thetas = np.array([y[3 + 3 * a + 2] for a in range(n_agents)])
    c = consensus_terms(thetas, par["edges"])

    dy = np.zeros_like(y)
    dy[0:2] = xdot_d
    dy[2] = w
    for a in range(n_agents):
        i_x = y[3 + 3 * a : 3 + 3 * a + 2]
        theta = thetas[a]
        p_x = C.T @ (i_x - x_d)
        chi_x, chi_theta = field_in_P(p_x, theta, ellipse, ellipse_prime, par["k"], par["g"])
        omega_cross_px = w * np.array([-p_x[1], p_x[0]])  # omega e_z x P X
        dy[3 + 3 * a : 3 + 3 * a + 2] = xdot_d + C @ omega_cross_px + C @ chi_x
        dy[3 + 3 * a + 2] = chi_theta + par["k_c"] * c[a]
    return dy


def paper2d(t_eval, rtol=1e-11, atol=1e-12):
    """Simulation 1 of the paper (2-D CMPF), sampled at ``t_eval``."""
    par = P2D
    t_eval = np.asarray(t_eval, dtype=float)
    n_agents = len(par["theta0"])
    y0 = [par["target0"][0], par["target0"][1], par["psi0"]]
    for a in range(n_agents):
        y0 += [par["agents0"][a, 0], par["agents0"][a, 1], par["theta0"][a]]
    y0 = np.array(y0)
    t_end = max(par["t_final"], float(np.max(t_eval)))
    sol = solve_ivp(
        rhs_2d, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=atol, dense_output=True
    )
    if not sol.success:
        raise RuntimeError(sol.message)
    Y = sol.sol(t_eval)  # (n_state, n_t)

    n_t = len(t_eval)
    out = {
        "t": t_eval.copy(),
        "position": np.zeros((n_t, n_agents, 2)),
        "position_moving": np.zeros((n_t, n_agents, 2)),
        "theta": np.zeros((n_t, n_agents)),
        "path_error": np.zeros((n_t, n_agents)),
        "coordination_error": np.zeros((n_t, len(par["edges"]))),
        "target_position": np.zeros((n_t, 2)),
        "target_attitude": np.zeros(n_t),
        "field_norm": np.zeros((n_t, n_agents)),
    }
    for m in range(n_t):
        y = Y[:, m]
        x_d = y[0:2]
        psi = y[2]
        C = rot2(psi)
        out["target_position"][m] = x_d
        out["target_attitude"][m] = psi
        for a in range(n_agents):
            i_x = y[3 + 3 * a : 3 + 3 * a + 2]
            theta = y[3 + 3 * a + 2]
            p_x = C.T @ (i_x - x_d)
            chi_x, chi_theta = field_in_P(p_x, theta, ellipse, ellipse_prime, par["k"], par["g"])
            out["position"][m, a] = i_x
            out["position_moving"][m, a] = p_x
            out["theta"][m, a] = theta
            out["path_error"][m, a] = np.linalg.norm(p_x - ellipse(theta))
            out["field_norm"][m, a] = np.sqrt(np.sum(chi_x**2) + chi_theta**2)
        out["coordination_error"][m] = coordination_errors(out["theta"][m], par["edges"])
    return out


# ---------------------------------------------------------------------------------------------
# Simulation 2 (3-D)
# ---------------------------------------------------------------------------------------------

P3D = {
    "target0": np.array([0.0, 0.0, 1.0]),
    "euler0": np.array([0.0, 0.0, np.pi / 4.0]),  # (roll, pitch, yaw)
    "agents0": np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 2.0]]),
    "theta0": np.array([0.0, 0.0, 0.0, 0.0]),
    "edges": [(0, 1, np.pi / 6.0), (1, 2, np.pi / 6.0), (2, 3, np.pi / 6.0)],
    "k": np.array([1.0, 1.0, 1.0]),
    "k_c": 5.0,
    "g": 1.0,
    "t_final": 20.0,
}


def body_velocity(t):
    """(u, v, w) of the aircraft in {P}."""
    return np.array([1.0 + 0.1 * np.sin(t), 0.1 * np.cos(t), 0.1 * np.sin(t)])


def body_rates(t):
    """(p, q, r) of the aircraft in {P}."""
    w = (0.01 * np.pi / 180.0) * np.sin(t)
    return np.array([w, w, w])


def rhs_3d(t, y):
    """State: [x_d, y_d, z_d, roll, pitch, yaw, (x_i, y_i, z_i, theta_i) for each agent]."""
    par = P3D
    n_agents = len(par["theta0"])
    x_d = y[0:3]
    roll, pitch, yaw = y[3], y[4], y[5]
    C = body_to_inertial(roll, pitch, yaw)
    xdot_d = C @ body_velocity(t)
    omega = body_rates(t)
    roll_dot, pitch_dot, yaw_dot = euler_rates(roll, pitch, omega[0], omega[1], omega[2])

    thetas = np.array([y[6 + 4 * a + 3] for a in range(n_agents)])
    c = consensus_terms(thetas, par["edges"])

    dy = np.zeros_like(y)
    dy[0:3] = xdot_d
    dy[3] = roll_dot
    dy[4] = pitch_dot
    dy[5] = yaw_dot
    for a in range(n_agents):
        i_x = y[6 + 4 * a : 6 + 4 * a + 3]
        theta = thetas[a]
        p_x = C.T @ (i_x - x_d)
        chi_x, chi_theta = field_in_P(p_x, theta, lissajous, lissajous_prime, par["k"], par["g"])
        dy[6 + 4 * a : 6 + 4 * a + 3] = xdot_d + C @ cross(omega, p_x) + C @ chi_x
        dy[6 + 4 * a + 3] = chi_theta + par["k_c"] * c[a]
    return dy


def paper3d(t_eval, rtol=1e-11, atol=1e-12):
    """Simulation 2 of the paper (3-D CMPF), sampled at ``t_eval``."""
    par = P3D
    t_eval = np.asarray(t_eval, dtype=float)
    n_agents = len(par["theta0"])
    y0 = list(par["target0"]) + list(par["euler0"])
    for a in range(n_agents):
        y0 += [*par["agents0"][a], par["theta0"][a]]
    y0 = np.array(y0, dtype=float)
    t_end = max(par["t_final"], float(np.max(t_eval)))
    sol = solve_ivp(
        rhs_3d, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=atol, dense_output=True
    )
    if not sol.success:
        raise RuntimeError(sol.message)
    Y = sol.sol(t_eval)

    n_t = len(t_eval)
    out = {
        "t": t_eval.copy(),
        "position": np.zeros((n_t, n_agents, 3)),
        "position_moving": np.zeros((n_t, n_agents, 3)),
        "theta": np.zeros((n_t, n_agents)),
        "path_error": np.zeros((n_t, n_agents)),
        "coordination_error": np.zeros((n_t, len(par["edges"]))),
        "target_position": np.zeros((n_t, 3)),
        "target_attitude": np.zeros((n_t, 3)),
        "field_norm": np.zeros((n_t, n_agents)),
    }
    for m in range(n_t):
        y = Y[:, m]
        x_d = y[0:3]
        C = body_to_inertial(y[3], y[4], y[5])
        out["target_position"][m] = x_d
        out["target_attitude"][m] = y[3:6]
        for a in range(n_agents):
            i_x = y[6 + 4 * a : 6 + 4 * a + 3]
            theta = y[6 + 4 * a + 3]
            p_x = C.T @ (i_x - x_d)
            chi_x, chi_theta = field_in_P(
                p_x, theta, lissajous, lissajous_prime, par["k"], par["g"]
            )
            out["position"][m, a] = i_x
            out["position_moving"][m, a] = p_x
            out["theta"][m, a] = theta
            out["path_error"][m, a] = np.linalg.norm(p_x - lissajous(theta))
            out["field_norm"][m, a] = np.sqrt(np.sum(chi_x**2) + chi_theta**2)
        out["coordination_error"][m] = coordination_errors(out["theta"][m], par["edges"])
    return out
