"""overhead_crane: girder, trolley, drum and a point payload on a rope (paper Fig. 3).

World frame x, y horizontal, z up (doc/models.md, overhead_crane). The girder (mass m_g) runs along x
on rails at height 0 and carries the trolley (m_t), which runs along the girder in y; the
rope hangs from the trolley and is wound on a drum (inertia J_w, radius rho). Coordinates
q = [s1, s2, l, theta1, theta2]: girder and trolley positions, rope length, rope angles.
Payload (point mass m):

    x = s1 + l sin(theta1) cos(theta2),  y = s2 + l sin(theta2),  z = -l cos(theta1) cos(theta2)

Inputs u = [F1, F2, Mw]: F1 on s1, F2 on s2, the drum torque Mw acting as -Mw/rho on l
(positive Mw hoists). Outputs: the payload position [x, y, z] (Blajer & Kolodziejczyk 2008,
section 4; Blajer & Kolodziejczyk 2007). Feasible only while the rope is taut (tension S > 0,
that is z'' > -g for a vertical rope) and has a positive length.
"""
from __future__ import annotations

from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..model import Equations, Margin, Model, MotionMargin, Parameter, Symbols, lagrange

G = 9.81

# the trolley, the payload and the hoist's drum: the same in the rotary crane
TROLLEY_AND_HOIST = (
    Parameter('m_t', 10.0, 'kg', 'trolley mass', positive=True),
    Parameter('m', 100.0, 'kg', 'payload mass (point mass)', positive=True),
    Parameter('J_w', 0.1, 'kg m^2', 'drum inertia'),
    Parameter('rho', 0.1, 'm', 'drum radius', positive=True),
)
PARAMETERS = (
    Parameter('m_g', 100.0, 'kg', 'girder mass (moves in x only)', positive=True),
    *TROLLEY_AND_HOIST,
)

SLACK_ROPE = "slack rope: the rope tension is not positive (the payload would need z'' <= -g)"
ROPE_LENGTH = ('rope length not positive: the payload would have to reach the trolley or '
               'rise above it')


def payload_margins() -> tuple[MotionMargin, ...]:
    """On the desired payload motion alone (doc/cranes.md, limits of the margins): the rope
    pulls the payload towards its suspension point at height 0, m (r'' + g e_z) = S e with
    S > 0 and e pointing up, so z'' + g > 0 (else the rope would go slack); and the payload
    below that height, z < 0 (the rope length l = -z |r'' + g e_z| / (z'' + g) > 0). Near
    z'' + g = 0 with a sideways move the rope turns horizontal and l grows without bound:
    Newton fails there before the solution's own margins could, and these name the cause."""
    return (MotionMargin("z'' + g", lambda y, yd, ydd, p: ydd[:, 2] + G, SLACK_ROPE),
            MotionMargin('-z', lambda y, yd, ydd, p: -y[:, 2], ROPE_LENGTH))


def payload(q: Any) -> Any:
    """Payload position r(q) (3,)."""
    s1, s2, l, th1, th2 = (q[i] for i in range(5))
    return ca.vertcat(s1 + l * ca.sin(th1) * ca.cos(th2),
                      s2 + l * ca.sin(th2),
                      -l * ca.cos(th1) * ca.cos(th2))


def suspension(q: Any) -> Any:
    """The rope's suspension point on the trolley (3,)."""
    return ca.vertcat(q[0], q[1], 0)


def rope_tension(q: Any, v: Any, a: Any, r: Any, p_susp: Any, m: Any) -> Any:
    """S = m (r'' + g e_z) . e, e the unit vector from the payload to the suspension point;
    r'' from q, v, a by differentiating r(q) (A = I)."""
    Jr = ca.jacobian(r, q)
    r_dot = ca.mtimes(Jr, v)
    r_ddot = ca.mtimes(Jr, a) + ca.mtimes(ca.jacobian(r_dot, q), v)
    e = (p_susp - r) / q[2]
    return m * ca.dot(r_ddot + ca.vertcat(0, 0, G), e)


def equations(s: Symbols) -> Equations:
    q, v, u = s.q, s.v, s.u
    m_g, m_t, m, J_w, rho = (s.p[n] for n in ('m_g', 'm_t', 'm', 'J_w', 'rho'))
    r = payload(q)
    r_dot = ca.mtimes(ca.jacobian(r, q), v)
    T = (0.5 * (m_g + m_t) * v[0] ** 2 + 0.5 * m_t * v[1] ** 2
         + 0.5 * (J_w / rho ** 2) * v[2] ** 2 + 0.5 * m * ca.sumsqr(r_dot))
    V = m * G * r[2]
    forces = ca.vertcat(u[0], u[1], -u[2] / rho, 0, 0)
    M, Q = lagrange(q, v, T, V, forces)
    margins = (
        Margin('rope_tension', rope_tension(q, v, s.a, r, suspension(q), m), SLACK_ROPE),
        Margin('rope_length', q[2], ROPE_LENGTH),
    )
    return Equations(M=M, Q=Q, Phi=r, margins=margins)


def nominal(p: Mapping[str, Any], y0: Any = None, yd: Any = None) -> np.ndarray:
    """Rope vertical under the payload at y0 = [x, y, z]: s1 = x, s2 = y, l = -z."""
    if y0 is None:
        return np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    x, y, z = (float(c) for c in np.asarray(y0, dtype=float).ravel()[:3])
    return np.array([x, y, -z if z < 0 else 1.0, 0.0, 0.0])


MODEL = Model(
    name='overhead_crane', q_names=('s1', 's2', 'l', 'theta1', 'theta2'),
    v_names=('s1', 's2', 'l', 'theta1', 'theta2'), u_names=('F1', 'F2', 'Mw'),
    output_names=('x', 'y', 'z'), parameters=PARAMETERS, equations=equations,
    nominal=nominal, rest_outputs=(0.0, 0.0, -4.0), motion_margins=payload_margins(),
    description='overhead trolley crane: girder, trolley, drum, point payload on a rope',
)
