"""The cranes' forward dynamics from their energies alone (doc/models.md, overhead_crane and
rotary_crane), in numpy, sharing no code with ul_inverse (no CasADi, no model code): T and
V are written from the document, and Lagrange's equations are formed numerically,

    M(q) = d^2 T / dv^2   (T is quadratic in v: M_ij = T(e_i + e_j) - T(e_i) - T(e_j)),
    Q = dT/dq - (d/dq (M(q) v)) v - dV/dq + B u,

the payload's velocity by the complex step (exact to rounding, so M is), the q-derivatives
by central differences (step 1e-6: relative errors ~1e-9, far below what the tests
compare)."""
from __future__ import annotations

import numpy as np

G = 9.81
H = 1e-6
OVERHEAD = dict(m_g=100.0, m_t=10.0, m=100.0, J_w=0.1, rho=0.1)
ROTARY = dict(J_b=500.0, m_t=10.0, m=100.0, J_w=0.1, rho=0.1)


def _rope(q):
    l, th1, th2 = q[..., 2], q[..., 3], q[..., 4]
    return l[..., None] * np.stack([np.sin(th1) * np.cos(th2), np.sin(th2),
                                    -np.cos(th1) * np.cos(th2)], axis=-1)


def overhead_payload(q):
    """x = s1 + l sin th1 cos th2, y = s2 + l sin th2, z = -l cos th1 cos th2."""
    return np.stack([q[..., 0], q[..., 1], np.zeros_like(q[..., 0])], axis=-1) + _rope(q)


def rotary_payload(q):
    """r = s e_r + l (sin th1 cos th2 e_r + sin th2 e_t - cos th1 cos th2 e_z)."""
    phi, s = q[..., 0], q[..., 1]
    zero = np.zeros_like(phi)
    er = np.stack([np.cos(phi), np.sin(phi), zero], axis=-1)
    et = np.stack([-np.sin(phi), np.cos(phi), zero], axis=-1)
    c = _rope(q)
    return ((s + c[..., 0])[..., None] * er + c[..., 1:2] * et
            + np.stack([zero, zero, c[..., 2]], axis=-1))


def _velocity(position, q, v):
    """d position / dt = (d position / dq) v, by the complex step (exact to rounding)."""
    return np.imag(position(q + 1e-30j * v)) / 1e-30


class Crane:
    """T, V, M, Q and q'' of a crane; q, v, u of shape (5,), (5,), (3,) or, for N states at
    once, (N, 5), (N, 5), (N, 3) (the results then have the leading N too)."""

    def __init__(self, system, params=None):
        self.system = system
        if system == 'overhead_crane':
            self.p = dict(OVERHEAD, **(params or {}))
            self.payload = overhead_payload
        else:
            self.p = dict(ROTARY, **(params or {}))
            self.payload = rotary_payload

    def kinetic(self, q, v):
        p = self.p
        q, v = np.broadcast_arrays(q, v)
        r_dot = _velocity(self.payload, q, v)
        drum = 0.5 * (p['J_w'] / p['rho'] ** 2) * v[..., 2] ** 2
        if self.system == 'overhead_crane':
            machine = 0.5 * (p['m_g'] + p['m_t']) * v[..., 0] ** 2 + 0.5 * p['m_t'] * v[..., 1] ** 2
        else:        # the trolley at p = s e_r: |p'|^2 = s'^2 + s^2 phi'^2
            machine = 0.5 * p['J_b'] * v[..., 0] ** 2 + 0.5 * p['m_t'] * (
                v[..., 1] ** 2 + (q[..., 1] * v[..., 0]) ** 2)
        return machine + drum + 0.5 * p['m'] * np.sum(r_dot * r_dot, axis=-1)

    def potential(self, q):
        return self.p['m'] * G * self.payload(q)[..., 2]

    def mass_matrix(self, q):
        q = np.asarray(q, dtype=float)
        n, E = 5, np.eye(5)
        Ti = [self.kinetic(q, E[i]) for i in range(n)]
        M = np.empty(q.shape[:-1] + (n, n))
        for i in range(n):
            M[..., i, i] = 2 * Ti[i]
            for j in range(i + 1, n):
                M[..., i, j] = M[..., j, i] = self.kinetic(q, E[i] + E[j]) - Ti[i] - Ti[j]
        return M

    def forces(self, q, v, u):
        q, v, u = (np.asarray(x, dtype=float) for x in (q, v, u))
        E = np.eye(5)
        dT = np.stack([(self.kinetic(q + H * e, v) - self.kinetic(q - H * e, v)) / (2 * H)
                       for e in E], axis=-1)
        dV = np.stack([(self.potential(q + H * e) - self.potential(q - H * e)) / (2 * H)
                       for e in E], axis=-1)
        dM = self.mass_matrix(q + H * v) - self.mass_matrix(q - H * v)
        Mv_dot = np.einsum('...ij,...j->...i', dM, v) / (2 * H)
        zero = np.zeros_like(u[..., 0])
        Bu = np.stack([u[..., 0], u[..., 1], -u[..., 2] / self.p['rho'], zero, zero], axis=-1)
        return dT - Mv_dot - dV + Bu

    def accel(self, q, v, u):
        M, F = self.mass_matrix(q), self.forces(q, v, u)
        return np.linalg.solve(M, F[..., None])[..., 0]
