"""two_mass: two masses joined by a spring, force on mass 1, output x2 (paper Fig. 1, eq. 4.3)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..model import Equations, Model, Parameter, Symbols

PARAMETERS = (
    Parameter('m1', 1.0, 'kg', 'mass 1 (driven)', positive=True),
    Parameter('m2', 1.0, 'kg', 'mass 2 (output)', positive=True),
    Parameter('k', 100.0, 'N/m', 'spring stiffness', positive=True),
    Parameter('d', 0.5, 'm', 'spring rest length'),
)


def equations(s: Symbols) -> Equations:
    x1, x2 = s.q[0], s.q[1]
    m1, m2, k, d = (s.p[n] for n in ('m1', 'm2', 'k', 'd'))
    spring = k * (x2 - x1 - d)
    M = ca.diag(ca.vertcat(m1, m2))
    Q = ca.vertcat(spring + s.u[0], -spring)
    return Equations(M=M, Q=Q, Phi=ca.vertcat(x2))


def nominal(p, y0=None, yd=None) -> np.ndarray:
    return np.array([-p['d'], 0.0])


MODEL = Model(
    name='two_mass', q_names=('x1', 'x2'), v_names=('x1', 'x2'), u_names=('F',),
    output_names=('s',), parameters=PARAMETERS, equations=equations, nominal=nominal,
    description='two masses and a spring; force on mass 1, mass 2 position prescribed',
)
