"""Closed-form (differentially flat) solutions, the test oracles (paper eq. 4.4 and the
single elastic joint). Each takes D = [gamma, gamma', .., gamma''''] as arrays (5, N) and
returns q, v, u as (N, n), (N, n), (N, m). Written from the equations, not from the DAE code.
"""
from __future__ import annotations

import numpy as np


def two_mass(D: np.ndarray, *, m1: float, m2: float, k: float, d: float):
    """Paper eq. (4.4): x1 = m2/k s'' + s - d, v1 = m2/k s''' + s', F = m1 m2/k s'''' + (m1+m2) s''."""
    s, s1, s2, s3, s4 = D
    x1 = m2 / k * s2 + s - d
    v1 = m2 / k * s3 + s1
    F = m1 * m2 / k * s4 + (m1 + m2) * s2
    return np.column_stack([x1, s]), np.column_stack([v1, s1]), F[:, None]


def elastic_arm_1(D: np.ndarray, *, I: float, MgL: float, J: float, K: float):
    """theta = y + (I y'' + MgL sin y)/K, tau = J theta'' + K (theta - y)."""
    y, y1, y2, y3, y4 = D
    th = y + (I * y2 + MgL * np.sin(y)) / K
    th1 = y1 + (I * y3 + MgL * np.cos(y) * y1) / K
    th2 = y2 + (I * y4 + MgL * (np.cos(y) * y2 - np.sin(y) * y1 ** 2)) / K
    tau = J * th2 + K * (th - y)
    return np.column_stack([y, th]), np.column_stack([y1, th1]), tau[:, None]


class _Jet:
    """A function of time to second order: value, first and second derivative (exact
    product and chain rules), for the two-link arm's link torques and their t''."""

    def __init__(self, f0, f1, f2):
        self.d = (np.asarray(f0, float), np.asarray(f1, float), np.asarray(f2, float))

    def __add__(self, o):
        o = o if isinstance(o, _Jet) else _Jet(o, 0.0, 0.0)
        return _Jet(*(a + b for a, b in zip(self.d, o.d)))

    __radd__ = __add__

    def __mul__(self, o):
        if not isinstance(o, _Jet):
            return _Jet(*(o * a for a in self.d))
        (a0, a1, a2), (b0, b1, b2) = self.d, o.d
        return _Jet(a0 * b0, a1 * b0 + a0 * b1, a2 * b0 + 2 * a1 * b1 + a0 * b2)

    __rmul__ = __mul__

    def sin(self):
        f0, f1, f2 = self.d
        return _Jet(np.sin(f0), np.cos(f0) * f1, np.cos(f0) * f2 - np.sin(f0) * f1 ** 2)

    def cos(self):
        f0, f1, f2 = self.d
        return _Jet(np.cos(f0), -np.sin(f0) * f1, -np.sin(f0) * f2 - np.cos(f0) * f1 ** 2)


def elastic_arm_2(D: np.ndarray, *, m=(1.0, 1.0), l=(0.5, 0.5), J=(0.05, 0.05),
                  K=(100.0, 100.0), g=9.81):
    """Two uniform rods (doc/models.md, elastic_arm links 2), D (5, N, 2) = q .. q''''.

    The links alone are the textbook two-link arm, tau_link = M(q) q'' + c(q, q') + G(q)
    (q1 from the horizontal, gravity along -y), and the springs carry it:
    theta = q + tau_link / K, tau = J theta'' + K (theta - q), with theta'' = q'' +
    tau_link'' / K from the same expressions in second-order jets (q up to q'''')."""
    m1, m2 = m
    l1, l2 = l
    c1, c2 = l1 / 2, l2 / 2
    I1, I2 = m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12
    q1, q2 = (_Jet(*D[0:3, :, j]) for j in range(2))
    w1, w2 = (_Jet(*D[1:4, :, j]) for j in range(2))
    a1, a2 = (_Jet(*D[2:5, :, j]) for j in range(2))
    cq2, sq2 = q2.cos(), q2.sin()
    M11 = m1 * c1 ** 2 + I1 + m2 * l1 ** 2 + m2 * c2 ** 2 + I2 + 2 * m2 * l1 * c2 * cq2
    M12 = m2 * c2 ** 2 + I2 + m2 * l1 * c2 * cq2
    M22 = m2 * c2 ** 2 + I2
    hs = -m2 * l1 * c2 * sq2                       # the Coriolis/centrifugal coefficient
    G1 = g * (m1 * c1 + m2 * l1) * q1.cos() + g * m2 * c2 * (q1 + q2).cos()
    G2 = g * m2 * c2 * (q1 + q2).cos()
    t1 = M11 * a1 + M12 * a2 + hs * (2.0 * w1 * w2 + w2 * w2) + G1
    t2 = M12 * a1 + M22 * a2 + (-1.0) * hs * (w1 * w1) + G2
    q = D[0]
    th = np.column_stack([q[:, 0] + t1.d[0] / K[0], q[:, 1] + t2.d[0] / K[1]])
    th1 = np.column_stack([D[1][:, 0] + t1.d[1] / K[0], D[1][:, 1] + t2.d[1] / K[1]])
    th2 = np.column_stack([D[2][:, 0] + t1.d[2] / K[0], D[2][:, 1] + t2.d[2] / K[1]])
    tau = np.array(J) * th2 + np.array(K) * (th - q)
    return np.column_stack([q, th]), np.column_stack([D[1], th1]), tau
