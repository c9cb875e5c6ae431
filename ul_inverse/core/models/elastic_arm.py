"""elastic_arm: planar arm with elastic joints (Spong 1987 reduced model; paper Fig. 2).

links = 1: the flexible-joint benchmark (link inertia I, gravity torque MgL, rotor J,
stiffness K; q1 = 0 hanging down). links = 2: two uniform rods in a vertical plane, q1 from
the horizontal, q2 relative to link 1, gravity along -y. Motor torque tau_i acts on theta_i.
Sources: Spong (1987); De Luca & Book, Springer Handbook of Robotics, ch. 13.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..model import Equations, Model, Parameter, Symbols, lagrange

G = 9.81

ONE_LINK = (
    Parameter('I', 1.0, 'kg m^2', 'link inertia about the joint', positive=True),
    Parameter('MgL', 10.0, 'N m', 'gravity torque amplitude (V = -MgL cos q1)'),
    Parameter('J', 1.0, 'kg m^2', 'rotor inertia (reflected through the gear)', positive=True),
    Parameter('K', 100.0, 'N m/rad', 'joint stiffness', positive=True),
)
TWO_LINK = (
    Parameter('m', (1.0, 1.0), 'kg', 'link masses', positive=True),
    Parameter('l', (0.5, 0.5), 'm', 'link lengths', positive=True),
    Parameter('J', (0.05, 0.05), 'kg m^2', 'rotor inertias', positive=True),
    Parameter('K', (100.0, 100.0), 'N m/rad', 'joint stiffnesses', positive=True),
)


def one_link(s: Symbols) -> Equations:
    q1, th1 = s.q[0], s.q[1]
    I, MgL, J, K = (s.p[n] for n in ('I', 'MgL', 'J', 'K'))
    T = 0.5 * I * s.v[0] ** 2 + 0.5 * J * s.v[1] ** 2
    V = -MgL * ca.cos(q1) + 0.5 * K * (th1 - q1) ** 2
    M, Q = lagrange(s.q, s.v, T, V, ca.vertcat(0, s.u[0]))
    return Equations(M=M, Q=Q, Phi=ca.vertcat(q1))


def two_link(s: Symbols) -> Equations:
    q1, q2, th1, th2 = (s.q[i] for i in range(4))
    dq1, dq2, dth1, dth2 = (s.v[i] for i in range(4))
    m, l, J, K = (s.p[n] for n in ('m', 'l', 'J', 'K'))
    a1, a12 = q1, q1 + q2
    # link centres (uniform rods, centre at l_i / 2) and their velocities
    c1 = ca.vertcat(l[0] / 2 * ca.cos(a1), l[0] / 2 * ca.sin(a1))
    c2 = ca.vertcat(l[0] * ca.cos(a1) + l[1] / 2 * ca.cos(a12),
                    l[0] * ca.sin(a1) + l[1] / 2 * ca.sin(a12))
    qd = s.v[0:2]
    vc1 = ca.mtimes(ca.jacobian(c1, s.q[0:2]), qd)
    vc2 = ca.mtimes(ca.jacobian(c2, s.q[0:2]), qd)
    T = (0.5 * m[0] * ca.sumsqr(vc1) + 0.5 * m[0] * l[0] ** 2 / 12 * dq1 ** 2
         + 0.5 * m[1] * ca.sumsqr(vc2) + 0.5 * m[1] * l[1] ** 2 / 12 * (dq1 + dq2) ** 2
         + 0.5 * J[0] * dth1 ** 2 + 0.5 * J[1] * dth2 ** 2)
    V = (G * (m[0] * c1[1] + m[1] * c2[1])
         + 0.5 * K[0] * (th1 - q1) ** 2 + 0.5 * K[1] * (th2 - q2) ** 2)
    M, Q = lagrange(s.q, s.v, T, V, ca.vertcat(0, 0, s.u[0], s.u[1]))
    return Equations(M=M, Q=Q, Phi=ca.vertcat(q1, q2))


MODEL_1 = Model(
    name='elastic_arm', q_names=('q1', 'theta1'), v_names=('q1', 'theta1'),
    u_names=('tau1',), output_names=('q1',), parameters=ONE_LINK, equations=one_link,
    nominal=lambda p, y0=None, yd=None: np.zeros(2), structural={'links': 1},
    description='single elastic-joint link (flexible-joint benchmark)',
)
MODEL_2 = Model(
    name='elastic_arm', q_names=('q1', 'q2', 'theta1', 'theta2'),
    v_names=('q1', 'q2', 'theta1', 'theta2'), u_names=('tau1', 'tau2'),
    output_names=('q1', 'q2'), parameters=TWO_LINK, equations=two_link,
    nominal=lambda p, y0=None, yd=None: np.zeros(4), structural={'links': 2},
    description='two-link planar arm with elastic joints',
)


def variant(links: int) -> Model:
    return {1: MODEL_1, 2: MODEL_2}[links]
