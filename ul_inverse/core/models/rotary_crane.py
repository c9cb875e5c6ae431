"""rotary_crane: a slewing jib, a radial trolley, drum and a point payload (paper Fig. 4).

World frame x, y horizontal, z up (doc/models.md, rotary_crane). The jib (inertia J_b) slews about
the vertical z axis through the origin; the trolley (m_t) moves radially on the jib at
height 0; the rope hangs from the trolley, wound on a drum (J_w, rho) as for the overhead
crane. Coordinates q = [phi, s, l, theta1, theta2]; with e_r = [cos phi, sin phi, 0],
e_t = [-sin phi, cos phi, 0], e_z = [0, 0, 1], the suspension point is p = s e_r and the
payload (point mass m)

    r = p + l (sin(theta1) cos(theta2) e_r + sin(theta2) e_t - cos(theta1) cos(theta2) e_z).

Inputs u = [Mb, F, Mw]: Mb on phi, F on s, -Mw/rho on l (positive Mw hoists). Outputs: the
payload position [x, y, z] (Blajer & Kolodziejczyk 2008, section 4). Feasible while the rope
is taut (S > 0), has a positive length, and the trolley stays off the mast (s > 0).
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..model import Equations, Margin, Model, Parameter, Symbols, lagrange
from .overhead_crane import (G, ROPE_LENGTH, SLACK_ROPE, TROLLEY_AND_HOIST, payload_margins,
                             rope_tension)

PARAMETERS = (
    Parameter('J_b', 500.0, 'kg m^2', 'jib inertia about the slewing axis', positive=True),
    *TROLLEY_AND_HOIST,
)

TROLLEY_AT_MAST = ('trolley at the mast: the trolley radius is not positive (the motion '
                   'would need the suspension point at or past the slewing axis)')


def frame(phi: Any) -> tuple[Any, Any, Any]:
    """e_r, e_t, e_z of the jib."""
    return (ca.vertcat(ca.cos(phi), ca.sin(phi), 0), ca.vertcat(-ca.sin(phi), ca.cos(phi), 0),
            ca.vertcat(0, 0, 1))


def suspension(q: Any) -> Any:
    e_r, _, _ = frame(q[0])
    return q[1] * e_r


def payload(q: Any) -> Any:
    """Payload position r(q) (3,)."""
    phi, s, l, th1, th2 = (q[i] for i in range(5))
    e_r, e_t, e_z = frame(phi)
    return s * e_r + l * (ca.sin(th1) * ca.cos(th2) * e_r + ca.sin(th2) * e_t
                          - ca.cos(th1) * ca.cos(th2) * e_z)


def equations(s: Symbols) -> Equations:
    q, v, u = s.q, s.v, s.u
    J_b, m_t, m, J_w, rho = (s.p[n] for n in ('J_b', 'm_t', 'm', 'J_w', 'rho'))
    p_susp, r = suspension(q), payload(q)
    p_dot = ca.mtimes(ca.jacobian(p_susp, q), v)
    r_dot = ca.mtimes(ca.jacobian(r, q), v)
    T = (0.5 * J_b * v[0] ** 2 + 0.5 * m_t * ca.sumsqr(p_dot)
         + 0.5 * (J_w / rho ** 2) * v[2] ** 2 + 0.5 * m * ca.sumsqr(r_dot))
    V = m * G * r[2]
    forces = ca.vertcat(u[0], u[1], -u[2] / rho, 0, 0)
    M, Q = lagrange(q, v, T, V, forces)
    margins = (
        Margin('rope_tension', rope_tension(q, v, s.a, r, p_susp, m), SLACK_ROPE),
        Margin('rope_length', q[2], ROPE_LENGTH),
        Margin('trolley_radius', q[1], TROLLEY_AT_MAST),
    )
    return Equations(M=M, Q=Q, Phi=r, margins=margins)


def nominal(p: Mapping[str, Any], y0: Any = None, yd: Any = None) -> np.ndarray:
    """Rope vertical under the payload at y0 = [x, y, z]: phi = atan2(y, x), s = hypot(x, y),
    l = -z."""
    if y0 is None:
        return np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    x, y, z = (float(c) for c in np.asarray(y0, dtype=float).ravel()[:3])
    return np.array([math.atan2(y, x), math.hypot(x, y), -z if z < 0 else 1.0, 0.0, 0.0])


MODEL = Model(
    name='rotary_crane', q_names=('phi', 's', 'l', 'theta1', 'theta2'),
    v_names=('phi', 's', 'l', 'theta1', 'theta2'), u_names=('Mb', 'F', 'Mw'),
    output_names=('x', 'y', 'z'), parameters=PARAMETERS, equations=equations,
    nominal=nominal, rest_outputs=(4.0, 1.0, -4.0), motion_margins=payload_margins(),
    description='rotary crane: slewing jib, radial trolley, drum, point payload on a rope',
)
