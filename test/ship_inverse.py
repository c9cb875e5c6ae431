"""An independent inverse of the ship (doc/models.md, "ship"), in numpy and scipy, sharing no
code with ul_inverse: the heading is integrated as an ODE and the inputs follow from the
linear manoeuvring equations, written from the document (``clarke`` below).

With the body velocities w = R(psi)^T P' of the output point P = [x, y] + x_P [cos, sin] psi
and a_b = R(psi)^T P'', the kinematics give

    u = w_1,   v = w_2 - x_P r,   u' = a_b1 + (v + x_P r) r,   v' = a_b2 - r u - x_P r'

and the sway and yaw rows of M v' + N(U) v = tau are two linear equations in r' and delta:

    [[-(m - Yvdot) x_P - Yrdot, -Yd U^2], [Nvdot x_P + Iz - Nrdot, -Nd U^2]] [r', delta]
        = -[s_sway, s_yaw],   s_sway = (m - Yvdot)(a_b2 - r u) - U (Yv v + Yr r),
                              s_yaw = -Nvdot (a_b2 - r u) - U (Nv v + Nr r).

* Output point at the CG or anywhere the matrix is regular (x_P = 0): an ODE in (psi, r).
* The default point, where the rudder makes no lateral acceleration of P, is where that
  matrix is singular: its left null vector [Nd, -Yd] gives an algebraic equation
  g(psi, r, t) = Nd s_sway - Yd s_yaw = 0 for r, and psi' = r is an ODE of dimension 1
  (the paper's mixed case). r' is then the derivative of r along the solution (central
  differences of the dense output), delta follows from the sway row.

Thrust from the surge row: (m - Xudot) u' - Xu u = (1 - t_d) T. The start is the solver's
documented one: the straight run (psi = course, r = 0) at t0.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def clarke(L=50.0, B=7.0, T=5.0, Cb=0.7, rho=1025.0, T_surge=50.0):
    """The hull and rudder coefficients of doc/models.md, "ship" (SI units)."""
    m = rho * Cb * L * B * T
    S = math.pi * (T / L) ** 2
    k3, k4, k5 = 0.5 * rho * L ** 3, 0.5 * rho * L ** 4, 0.5 * rho * L ** 5
    c = dict(
        m=m, Iz=m * (0.25 * L) ** 2, Xudot=-0.1 * m,
        Yvdot=-S * (1 + 0.16 * Cb * B / T - 5.1 * (B / L) ** 2) * k3,
        Yrdot=-S * (0.67 * B / L - 0.0033 * (B / T) ** 2) * k4,
        Nvdot=-S * (1.1 * B / L - 0.041 * B / T) * k4,
        Nrdot=-S * (1 / 12 + 0.017 * Cb * B / T - 0.33 * B / L) * k5,
        Yv1=-S * (1 + 0.4 * Cb * B / T) * 0.5 * rho * L ** 2,        # Yv / U
        Yr1=-S * (-0.5 + 2.2 * B / L - 0.08 * B / T) * k3,           # Yr / U
        Nv1=-S * (0.5 + 2.4 * T / L) * k3,                           # Nv / U
        Nr1=-S * (0.25 + 0.039 * B / T - 0.56 * B / L) * k4)         # Nr / U
    c['Xu'] = -(c['m'] - c['Xudot']) / T_surge
    area, CN = (0.7 * T) ** 2 / 0.7, 6.13 * 0.7 / (0.7 + 2.25)
    c['Yd1'] = 0.5 * (1 + 0.4) * rho * area * CN                   # Yd / U^2
    c['Nd1'] = 0.5 * (-0.45 * L + 0.4 * -L) * rho * area * CN       # Nd / U^2
    return c


C = clarke()


def neutral_point(c=C):
    """x_P where [0, 1, x_P] M^-1 [0, Yd, Nd] = 0 (independent of the speed)."""
    a = np.linalg.solve([[c['m'] - c['Yvdot'], -c['Yrdot']], [-c['Nvdot'], c['Iz'] - c['Nrdot']]],
                        [c['Yd1'], c['Nd1']])
    return -a[0] / a[1]


def _body(traj, t, psi):
    cp, sp = math.cos(psi), math.sin(psi)
    d1, d2 = traj.derivative(t, 1)[0], traj.derivative(t, 2)[0]
    w = np.array([cp * d1[0] + sp * d1[1], -sp * d1[0] + cp * d1[1]])
    a = np.array([cp * d2[0] + sp * d2[1], -sp * d2[0] + cp * d2[1]])
    return w, a


def _rows(c, x_P, w, a, r):
    """U, v and the input-free parts of the sway and yaw rows."""
    u, v = w[0], w[1] - x_P * r
    U = max(math.hypot(u, v), 0.1)
    lat = a[1] - r * u
    s_sway = (c['m'] - c['Yvdot']) * lat - U * (c['Yv1'] * v + c['Yr1'] * r)
    s_yaw = -c['Nvdot'] * lat - U * (c['Nv1'] * v + c['Nr1'] * r)
    return U, v, s_sway, s_yaw


def yaw_rate(c, x_P, traj, t, psi, r0=0.0):
    """The default point: r from g(psi, r, t) = Nd s_sway - Yd s_yaw = 0 (secant Newton)."""
    w, a = _body(traj, t, psi)

    def g(r):
        _, _, s1, s2 = _rows(c, x_P, w, a, r)
        return (c['Nd1'] * s1 - c['Yd1'] * s2) / (c['m'] * max(abs(w[0]), 0.1) ** 2)

    r, h = r0, 1e-7
    for _ in range(50):
        gr = g(r)
        step = gr * h / (g(r + h) - gr)
        r -= step
        if abs(step) <= 1e-15 + 1e-13 * abs(r):
            return r
    raise RuntimeError('yaw rate did not converge')


def solve_ship(traj, times, x_P=None, c=C, rtol=1e-11, t_stop=None):
    """(psi, r, delta, T) at ``times`` (within [traj.t0, t_stop]) by the equations above."""
    neutral = x_P is None
    x_P = neutral_point(c) if neutral else float(x_P)
    t0 = traj.t0
    d1 = traj.derivative(t0, 1)[0]
    psi0 = math.atan2(d1[1], d1[0])
    t1 = traj.t_end if t_stop is None else t_stop
    times = np.asarray(times, float)
    if neutral:
        sol = solve_ivp(lambda t, x: [yaw_rate(c, x_P, traj, t, x[0])], (t0, t1), [psi0],
                        method='DOP853', rtol=rtol, atol=rtol, dense_output=True)
        psi_of = lambda t: sol.sol(t)[0]
        r_of = lambda t: yaw_rate(c, x_P, traj, t, psi_of(t))
    else:
        def rhs(t, x):
            rdot, _ = rdot_delta(c, x_P, traj, t, x[0], x[1])
            return [x[1], rdot]
        sol = solve_ivp(rhs, (t0, t1), [psi0, 0.0], method='DOP853', rtol=rtol, atol=rtol,
                        dense_output=True)
        psi_of = lambda t: sol.sol(t)[0]
        r_of = lambda t: sol.sol(t)[1]
    assert sol.success, sol.message
    out = []
    for t in times:
        psi, r = psi_of(t), r_of(t)
        w, a = _body(traj, t, psi)
        if neutral:    # r' along the solution: central differences, one-sided at the ends
            h = 1e-3
            if t - h < t0:
                rdot = (-3 * r + 4 * r_of(t + h) - r_of(t + 2 * h)) / (2 * h)
            elif t + h > t1:
                rdot = (3 * r - 4 * r_of(t - h) + r_of(t - 2 * h)) / (2 * h)
            else:
                rdot = (r_of(t + h) - r_of(t - h)) / (2 * h)
            U, v, s1, _ = _rows(c, x_P, w, a, r)
            a11 = -(c['m'] - c['Yvdot']) * x_P - c['Yrdot']
            delta = (a11 * rdot + s1) / (c['Yd1'] * U ** 2)
        else:
            rdot, delta = rdot_delta(c, x_P, traj, t, psi, r)
            U, v, _, _ = _rows(c, x_P, w, a, r)
        udot = a[0] + (v + x_P * r) * r
        thrust = ((c['m'] - c['Xudot']) * udot - c['Xu'] * w[0]) / 0.9
        out.append((psi, r, delta, thrust))
    return np.array(out)


def rdot_delta(c, x_P, traj, t, psi, r):
    w, a = _body(traj, t, psi)
    U, _, s1, s2 = _rows(c, x_P, w, a, r)
    A = np.array([[-(c['m'] - c['Yvdot']) * x_P - c['Yrdot'], -c['Yd1'] * U ** 2],
                  [c['Nvdot'] * x_P + c['Iz'] - c['Nrdot'], -c['Nd1'] * U ** 2]])
    rdot, delta = np.linalg.solve(A, [-s1, -s2])
    return rdot, delta
