"""An independent inverse of the aircraft's inverse model (doc/models.md, "aircraft",
control_forces false), on the numpy transcription ``airframe`` of test_aircraft.py, sharing
no code with ul_inverse.

The outputs are the CG path P = [x, y, z] (NED) and the bank phi. With the body velocity
v_b = R^T P' the translational equations m (v_b' + w x v_b) = F_aero + [T, 0, 0] +
m g R^T e_z read m R^T (P'' - g e_z) = F_aero(v_b, q) + [T, 0, 0]: three equations in
(psi, q, T) at a given (theta, t) -- w enters the forces only through the pitch rate q (CLq)
once w x v_b cancels. The body-x and body-z rows are linear in (q, T) and give them; the
body-y row has neither (the side force depends on beta alone): g(theta, psi, t) = 0, a
constraint, whose time derivative with the pitch rate closes the internal dynamics,

    g_theta theta' + g_psi psi' + g_t = 0,   cos(phi) theta' + sin(phi) cos(theta) psi' = q,

an ODE in (theta, psi) on g = 0 (one fast decaying pitch mode), integrated from the trim
(``independent_trim``) with LSODA. The surfaces then follow
from the rotational equations: w = E^-1 [phi', theta', psi'], w' by central differences
along the solution, and the moments are affine in (delta_a, delta_e, delta_r): solved with
the thrust as a least-squares fit of all six rows of airframe(x, u) = [.., v_b', w'], whose
residual (the translational rows again) is returned as a check.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from test_aircraft import airframe, cross, elementary, independent_trim

H_T = 1e-5        # s, central differences in t of psi(theta, t)
H_THETA = 1e-6    # rad, and in theta
H_W = 1e-3        # s, central differences of the rates along the solution


def _rotation(phi, theta, psi):
    Rx, Ry = elementary('x', phi), elementary('y', theta)
    return elementary('z', psi) @ Ry @ Rx


def _E_inv(phi, theta):
    """w = E^-1 [phi', theta', psi']."""
    s, c = math.sin(phi), math.cos(phi)
    return np.array([[1.0, 0.0, -math.sin(theta)],
                     [0.0, c, s * math.cos(theta)],
                     [0.0, -s, c * math.cos(theta)]])


class Inverse:
    def __init__(self, traj):
        self.traj = traj
        alpha, _, _ = independent_trim(0)
        d1 = traj.derivative(traj.t0, 1)[0]
        self.start = [alpha, math.atan2(d1[1], d1[0])]      # theta, psi
        self._paths = {}

    def path(self, t):
        """P, phi and their first two derivatives at t (cached: t repeats)."""
        key = float(t)
        if key not in self._paths:
            if len(self._paths) > 4096:
                self._paths.clear()
            self._paths[key] = [self.traj.derivative(key, k)[0] for k in range(3)]
        return self._paths[key]

    def translational(self, theta, psi, q, T, t):
        """(F_aero + T e_x)/m + g R^T e_z - R^T P'' through airframe (w x v_b cancelled)."""
        Y = self.path(t)
        phi = Y[0][3]
        R = _rotation(phi, theta, psi)
        vb = R.T @ Y[1][:3]
        w = np.array([0.0, q, 0.0])
        x = np.r_[Y[0][:3], phi, theta, psi, vb, w]
        vdot = airframe(x, [0.0, 0.0, 0.0, T], 0)[6:9] + cross(w, vb)
        return vdot - R.T @ Y[2][:3]

    def q_and_T(self, theta, psi, t):
        """The body-x and body-z rows, affine in (q, T): solved exactly."""
        r0 = self.translational(theta, psi, 0.0, 0.0, t)
        rq = self.translational(theta, psi, 1.0, 0.0, t) - r0
        rT = self.translational(theta, psi, 0.0, 1.0, t) - r0
        A = np.array([[rq[0], rT[0]], [rq[2], rT[2]]])
        q, T = np.linalg.solve(A, -r0[[0, 2]])
        return q, T

    def side(self, theta, psi, t):
        return self.translational(theta, psi, 0.0, 0.0, t)[1]

    def rates(self, theta, psi, t):
        """(q, T, theta', psi') at (theta, psi, t)."""
        q, T = self.q_and_T(theta, psi, t)
        g_th = (self.side(theta + H_THETA, psi, t) - self.side(theta - H_THETA, psi, t)) \
            / (2 * H_THETA)
        g_ps = (self.side(theta, psi + H_THETA, t) - self.side(theta, psi - H_THETA, t)) \
            / (2 * H_THETA)
        t_lo, t_hi = max(t - H_T, self.traj.t0), min(t + H_T, self.traj.t_end)
        g_t = (self.side(theta, psi, t_hi) - self.side(theta, psi, t_lo)) / (t_hi - t_lo)
        phi = self.path(t)[0][3]
        A = np.array([[g_th, g_ps], [math.cos(phi), math.sin(phi) * math.cos(theta)]])
        theta_dot, psi_dot = np.linalg.solve(A, [-g_t, q])
        return q, T, theta_dot, psi_dot

    def integrate(self, t_end=None, rtol=1e-9):
        t_end = self.traj.t_end if t_end is None else t_end
        sol = solve_ivp(lambda t, y: self.rates(y[0], y[1], t)[2:], (self.traj.t0, t_end),
                        self.start, method='LSODA', rtol=rtol, atol=rtol, dense_output=True)
        assert sol.success, sol.message
        self.sol = sol
        return sol

    def state(self, t):
        """q = [P, phi, theta, psi], v = [v_b, w] and T at t on the solution."""
        theta, psi = (float(a) for a in self.sol.sol(t))
        q, T, thd, psd = self.rates(theta, psi, t)
        Y = self.path(t)
        phi, phid = Y[0][3], Y[1][3]
        vb = _rotation(phi, theta, psi).T @ Y[1][:3]
        w = _E_inv(phi, theta) @ np.array([phid, thd, psd])
        return np.r_[Y[0][:3], phi, theta, psi], np.r_[vb, w], T

    def inputs(self, times):
        """[(q, v, u, residual, T)] at the times: u = [delta_a, delta_e, delta_r, T] from all
        six rows of airframe(x, u) = [v_b', w'] (v' by central differences along the
        solution, one-sided of second order at the ends); the residual checks the rows
        that u does not enter (the translational ones, solved above)."""
        t0, t1 = self.traj.t0, float(self.sol.t[-1])
        out = []
        for t in times:
            qs, vs, T = self.state(t)
            if t - H_W < t0:
                vdot = (-3 * vs + 4 * self.state(t + H_W)[1] - self.state(t + 2 * H_W)[1]) \
                    / (2 * H_W)
            elif t + H_W > t1:
                vdot = (3 * vs - 4 * self.state(t - H_W)[1] + self.state(t - 2 * H_W)[1]) \
                    / (2 * H_W)
            else:
                vdot = (self.state(t + H_W)[1] - self.state(t - H_W)[1]) / (2 * H_W)
            x = np.r_[qs, vs]
            f0 = airframe(x, np.zeros(4), 0)[6:]
            A = np.column_stack([airframe(x, e, 0)[6:] - f0 for e in np.eye(4)])
            u, *_ = np.linalg.lstsq(A, vdot - f0, rcond=None)
            out.append((qs, vs, u, A @ u + f0 - vdot, T))
        return out
