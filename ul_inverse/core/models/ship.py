"""ship: linear manoeuvring model of Clarke et al. (1983), after Fossen (paper Fig. 6).

doc/models.md, ship. q = [x, y, psi] (north, east, heading), v = [u, v, r] body velocities
(surge, sway, yaw rate), u = [delta, T] (rudder angle, propeller thrust). The kinematics are
q' = A(q) v with A the rotation about the vertical; the dynamics M v' + N(U) v = tau(u, U),
with M not symmetric (added mass Yrdot != Nvdot) and the damping N(U) and the rudder forces
growing with the speed U = max(|[u, v]|, U_MIN). The output is the point P on the centre
line x_P ahead of the CG, [x + x_P cos psi, y + x_P sin psi].

Default x_P: the point whose lateral acceleration the rudder alone does not change,
[0, 1, x_P] M^-1 [0, Yd, Nd]^T = 0. Yd and Nd both scale with U^2, so x_P depends on the hull
(M) and the rudder geometry (Nd/Yd) only, not on U. With it p = rank(C M^-1 B^T) = 1 (the
paper's mixed realization; the velocity-dependent hull forces still leave one slow decaying
mode, the heading about P); with x_P = 0 (the CG) p = 2 and the yaw motion is left as
internal dynamics, which is unstable for this hull (``ul-inverse analyze`` reports both).
M and Q are written per unit mass (the same equations, numbers of order 1 for the solver).

Sources: Clarke, Gedling & Hine (1983), Trans. RINA 125, 45-68; Fossen, Handbook of Marine
Craft Hydrodynamics and Motion Control (2021), the linear model of ``clarke83``.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..model import Equations, Margin, Model, ModelError, Parameter, Symbols

U_MIN = 0.1              # m/s, the speed below which the speed-dependent terms are frozen
R66 = 0.25               # radius of gyration in yaw / L
XUDOT = -0.1             # surge added mass / m
T_DEDUCTION = 0.1        # thrust deduction t_d: surge force (1 - t_d) T
RUDDER_ASPECT = 0.7      # rudder aspect ratio; span 0.7 draft, area span^2 / aspect
A_H = 0.4                # hull-rudder interaction a_H
X_R = -0.45              # rudder position x_R / L
X_H = -1.0               # position of the hull's share of the rudder force x_H / L

PARAMETERS = (
    Parameter('L', 50.0, 'm', 'length between perpendiculars', positive=True),
    Parameter('B', 7.0, 'm', 'beam', positive=True),
    Parameter('draft', 5.0, 'm', 'draft (T in the formulas of doc/models.md)', positive=True),
    Parameter('Cb', 0.7, '', 'block coefficient', positive=True),
    Parameter('rho', 1025.0, 'kg/m^3', 'water density', positive=True),
    Parameter('T_surge', 50.0, 's', 'surge time constant: Xu = -(m - Xudot)/T_surge',
              positive=True),
    Parameter('x_P', None, 'm', 'output point ahead of the CG; null: the point where the '
              'rudder alone makes no lateral acceleration'),
    Parameter('delta_max', math.radians(35.0), 'rad', 'rudder limit |delta| <= delta_max',
              positive=True),
)


def hull(L: Any, B: Any, T: Any, Cb: Any, rho: Any) -> dict[str, Any]:
    """Mass, added mass and the damping derivatives per unit speed (Clarke 1983, prime
    system made dimensional as in doc/models.md). Works on floats and on CasADi symbols."""
    m = rho * Cb * L * B * T
    S = math.pi * (T / L) ** 2
    h = 0.5 * rho
    prime = {
        'Yvdot': -S * (1 + 0.16 * Cb * B / T - 5.1 * (B / L) ** 2),
        'Yrdot': -S * (0.67 * B / L - 0.0033 * (B / T) ** 2),
        'Nvdot': -S * (1.1 * B / L - 0.041 * B / T),
        'Nrdot': -S * (1 / 12 + 0.017 * Cb * B / T - 0.33 * B / L),
        'Yv': -S * (1 + 0.4 * Cb * B / T),
        'Yr': -S * (-1 / 2 + 2.2 * B / L - 0.08 * B / T),
        'Nv': -S * (1 / 2 + 2.4 * T / L),
        'Nr': -S * (1 / 4 + 0.039 * B / T - 0.56 * B / L),
    }
    return {
        'm': m, 'Iz': m * (R66 * L) ** 2, 'Xudot': XUDOT * m,
        'Yvdot': h * L ** 3 * prime['Yvdot'], 'Yrdot': h * L ** 4 * prime['Yrdot'],
        'Nvdot': h * L ** 4 * prime['Nvdot'], 'Nrdot': h * L ** 5 * prime['Nrdot'],
        # per unit speed: Yv = U * Yv_U and so on
        'Yv_U': h * L ** 2 * prime['Yv'], 'Yr_U': h * L ** 3 * prime['Yr'],
        'Nv_U': h * L ** 3 * prime['Nv'], 'Nr_U': h * L ** 4 * prime['Nr'],
    }


def mass_matrix(c: Mapping[str, Any]) -> list[list[Any]]:
    """M = M_RB + M_A (rows surge, sway, yaw), not symmetric."""
    return [[c['m'] - c['Xudot'], 0, 0],
            [0, c['m'] - c['Yvdot'], -c['Yrdot']],
            [0, -c['Nvdot'], c['Iz'] - c['Nrdot']]]


def rudder(L: Any, T: Any, rho: Any) -> tuple[Any, Any]:
    """(Yd, Nd) per unit U^2: rudder sway force and yaw moment per radian at speed 1 m/s."""
    area = (0.7 * T) ** 2 / RUDDER_ASPECT
    CN = 6.13 * RUDDER_ASPECT / (RUDDER_ASPECT + 2.25)
    Yd = 0.5 * (1 + A_H) * rho * area * CN
    Nd = 0.5 * (X_R * L + A_H * X_H * L) * rho * area * CN
    return Yd, Nd


def neutral_point(p: Mapping[str, Any]) -> float:
    """x_P where the rudder alone causes no lateral acceleration of P:
    [0, 1, x_P] M^-1 [0, Yd, Nd]^T = 0 (independent of U: Yd, Nd both scale with U^2)."""
    c = hull(p['L'], p['B'], p['draft'], p['Cb'], p['rho'])
    M2 = np.array(mass_matrix(c), dtype=float)[1:, 1:]
    Yd, Nd = rudder(p['L'], p['draft'], p['rho'])
    a_sway, a_yaw = np.linalg.solve(M2, [Yd, Nd])
    if abs(a_yaw) < 1e-12 * abs(a_sway):
        raise ModelError('parameters: the rudder makes no yaw acceleration; give x_P explicitly')
    return float(-a_sway / a_yaw)


def derive(values: dict[str, Any]) -> dict[str, Any]:
    if values.get('x_P') is None:
        values = dict(values, x_P=neutral_point(values))
    return values


def speed(u: Any, v: Any) -> Any:
    """U = max(sqrt(u^2 + v^2), U_MIN), written as sqrt(max(u^2 + v^2, U_MIN^2)): the same
    value, and a finite exact derivative everywhere (sqrt is never differentiated at 0)."""
    return ca.sqrt(ca.fmax(u ** 2 + v ** 2, U_MIN ** 2))


def equations(s: Symbols) -> Equations:
    x, y, psi = s.q[0], s.q[1], s.q[2]
    su, sv, r = s.v[0], s.v[1], s.v[2]
    delta, thrust = s.u[0], s.u[1]
    p = s.p
    c = hull(p['L'], p['B'], p['draft'], p['Cb'], p['rho'])
    U = speed(su, sv)
    Yd1, Nd1 = rudder(p['L'], p['draft'], p['rho'])
    Yd, Nd = Yd1 * U ** 2, Nd1 * U ** 2
    Xu = -(c['m'] - c['Xudot']) / p['T_surge']
    M = ca.vertcat(*[ca.horzcat(*row) for row in mass_matrix(c)])
    # Q = tau - N(U) v, N(U) = [[-Xu, 0, 0], [0, -Yv, -Yr], [0, -Nv, -Nr]]
    Q = ca.vertcat(
        (1 - T_DEDUCTION) * thrust + Xu * su,
        Yd * delta + U * (c['Yv_U'] * sv + c['Yr_U'] * r),
        Nd * delta + U * (c['Nv_U'] * sv + c['Nr_U'] * r),
    )
    # Both sides per unit mass (the same equations): forces of 1e5 N and moments of 1e8 N m
    # put the multipliers' rounding noise above the solver's absolute Newton tolerance.
    M, Q = M / c['m'], Q / c['m']
    cs, sn = ca.cos(psi), ca.sin(psi)
    A = ca.vertcat(ca.horzcat(cs, -sn, 0), ca.horzcat(sn, cs, 0), ca.horzcat(0, 0, 1))
    Phi = ca.vertcat(x + p['x_P'] * cs, y + p['x_P'] * sn)
    margins = (Margin('delta_max - |delta|', p['delta_max'] - ca.fabs(delta),
                      'the rudder angle needed exceeds its limit delta_max'),)
    return Equations(M=M, Q=Q, Phi=Phi, A=A, margins=margins)


def nominal(p: Mapping[str, Any], y0: Any = None, yd: Any = None) -> np.ndarray:
    """Heading along the path (along +x when the output is at rest), CG behind P."""
    y0 = np.zeros(2) if y0 is None else np.asarray(y0, dtype=float)
    psi = 0.0
    if yd is not None and np.hypot(yd[0], yd[1]) > 0:
        psi = math.atan2(yd[1], yd[0])
    xp = p['x_P']
    return np.array([y0[0] - xp * math.cos(psi), y0[1] - xp * math.sin(psi), psi])


MODEL = Model(
    name='ship', q_names=('x', 'y', 'psi'), v_names=('surge', 'sway', 'yaw_rate'),
    u_names=('delta', 'T'), output_names=('x_P', 'y_P'), parameters=PARAMETERS,
    equations=equations, nominal=nominal, derive=derive,
    steady_motion=((0.0, 0.0), (3.0, 0.0)),         # under way: 3 m/s, heading north
    description='surface ship, Clarke (1983) linear manoeuvring model; a point of the centre '
                'line follows a path in time',
)
