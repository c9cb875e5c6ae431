"""aircraft: rigid aircraft in prescribed trajectory flight, Navion data (paper Fig. 5).

doc/models.md, aircraft. Flat Earth, NED earth axes, body axes forward-right-down, Euler angles
3-2-1. q = [x, y, z, phi, theta, psi], v = [u, v, w, p, q, r] body velocities and rates,
u = [delta_a, delta_e, delta_r, T]. The kinematics are q' = A(q) v (the rotation for the
position, the Euler-rate matrix for the angles); the dynamics are the Newton-Euler equations
in body axes with linear aerodynamics in the speed-dependent dynamic pressure, so the inputs
enter Q nonlinearly (through alpha, beta, V) where they enter at all.

Outputs: the CG position [x, y, z] in time and the bank angle phi. The parameter
``control_forces`` (0/false: the inverse model, 1/true: the plant) multiplies the control
surfaces' forces CLde delta_e and CYdr delta_r: without them the surfaces make only moments,
p = rank(C M^-1 B^T) = 2 = 2m - n and the problem is flat (no internal dynamics); with them
p = 4 = m (orthogonal realization) and the pitch and yaw attitudes are internal dynamics.

Source of the data: Nelson, Flight Stability and Automatic Control (2nd ed.), Navion at sea
level, V0 = 53.64 m/s. The alpha-dot derivatives are left out.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..model import Margin, Equations, Model, Parameter, Symbols

G = 9.81
V_MIN = 1.0             # m/s: below this the speed in the aerodynamic terms is frozen
ALPHA_GUESS_MAX = 0.3   # rad: bound of the trim angle of attack used by ``nominal``

PARAMETERS = (
    Parameter('m', 1247.4, 'kg', 'mass', positive=True),
    Parameter('Ix', 1420.9, 'kg m^2', 'roll inertia', positive=True),
    Parameter('Iy', 4067.5, 'kg m^2', 'pitch inertia', positive=True),
    Parameter('Iz', 4786.0, 'kg m^2', 'yaw inertia', positive=True),
    Parameter('Ixz', 0.0, 'kg m^2', 'product of inertia'),
    Parameter('S', 17.09, 'm^2', 'wing area', positive=True),
    Parameter('b', 10.18, 'm', 'span', positive=True),
    Parameter('c', 1.737, 'm', 'mean aerodynamic chord', positive=True),
    Parameter('rho', 1.225, 'kg/m^3', 'air density', positive=True),
    Parameter('CL0', 0.41, '', 'lift coefficient at alpha = 0'),
    Parameter('CLa', 4.44, '1/rad', ''),
    Parameter('CLq', 3.8, '1/rad', ''),
    Parameter('CLde', 0.355, '1/rad', 'elevator lift (used when control_forces = 1)'),
    Parameter('CD0', 0.05, '', ''),
    Parameter('CDa', 0.33, '1/rad', ''),
    Parameter('Cm0', 0.0, '', ''),
    Parameter('Cma', -0.683, '1/rad', ''),
    Parameter('Cmq', -9.96, '1/rad', ''),
    Parameter('Cmde', -0.923, '1/rad', ''),
    Parameter('CYb', -0.564, '1/rad', ''),
    Parameter('CYdr', 0.157, '1/rad', 'rudder side force (used when control_forces = 1)'),
    Parameter('Clb', -0.074, '1/rad', ''),
    Parameter('Clp', -0.410, '1/rad', ''),
    Parameter('Clr', 0.107, '1/rad', ''),
    Parameter('Clda', -0.134, '1/rad', ''),
    Parameter('Cldr', 0.0107, '1/rad', ''),
    Parameter('Cnb', 0.0701, '1/rad', ''),
    Parameter('Cnp', -0.0575, '1/rad', ''),
    Parameter('Cnr', -0.125, '1/rad', ''),
    Parameter('Cnda', -0.0035, '1/rad', ''),
    Parameter('Cndr', -0.072, '1/rad', ''),
    Parameter('delta_max', 0.5, 'rad', 'control surface deflection limit (aileron, elevator, '
              'rudder; about 29 deg, added here: doc/models.md gives none)', positive=True),
    Parameter('control_forces', False, '', 'false: inverse model (control surfaces make '
              'moments only); true: the plant, CLde and CYdr included'),
)


def rotation(phi: Any, theta: Any, psi: Any) -> Any:
    """R = Rz(psi) Ry(theta) Rx(phi): body axes to NED earth axes."""
    cf, sf, ct, st, cp, sp = (ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta),
                              ca.cos(psi), ca.sin(psi))
    return ca.vertcat(
        ca.horzcat(ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        ca.horzcat(ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        ca.horzcat(-st, sf * ct, cf * ct))


def euler_rates(phi: Any, theta: Any) -> Any:
    """E with [phi', theta', psi'] = E [p, q, r] (3-2-1 Euler angles)."""
    cf, sf, ct, tt = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.tan(theta)
    return ca.vertcat(ca.horzcat(1, sf * tt, cf * tt),
                      ca.horzcat(0, cf, -sf),
                      ca.horzcat(0, sf / ct, cf / ct))


def aerodynamics(p: Mapping[str, Any], vlin: Any, omega: Any, u: Any) -> tuple[Any, Any]:
    """Aerodynamic force and moment in body axes (doc/models.md, aircraft)."""
    da, de, dr = u[0], u[1], u[2]
    V = ca.sqrt(ca.fmax(ca.sumsqr(vlin), V_MIN ** 2))
    alpha = ca.atan2(vlin[2], vlin[0])
    beta = ca.asin(vlin[1] / V)
    qbar = 0.5 * p['rho'] * V ** 2
    ph, qh, rh = (omega[0] * p['b'] / (2 * V), omega[1] * p['c'] / (2 * V),
                  omega[2] * p['b'] / (2 * V))
    cf = p['control_forces']
    CL = p['CL0'] + p['CLa'] * alpha + p['CLq'] * qh + cf * p['CLde'] * de
    CD = p['CD0'] + p['CDa'] * alpha
    CY = p['CYb'] * beta + cf * p['CYdr'] * dr
    Cl = p['Clb'] * beta + p['Clp'] * ph + p['Clr'] * rh + p['Clda'] * da + p['Cldr'] * dr
    Cm = p['Cm0'] + p['Cma'] * alpha + p['Cmq'] * qh + p['Cmde'] * de
    Cn = p['Cnb'] * beta + p['Cnp'] * ph + p['Cnr'] * rh + p['Cnda'] * da + p['Cndr'] * dr
    ca_, sa, cb, sb = ca.cos(alpha), ca.sin(alpha), ca.cos(beta), ca.sin(beta)
    C_bw = ca.vertcat(ca.horzcat(ca_ * cb, -ca_ * sb, -sa),
                      ca.horzcat(sb, cb, 0),
                      ca.horzcat(sa * cb, -sa * sb, ca_))
    force = ca.mtimes(C_bw, qbar * p['S'] * ca.vertcat(-CD, CY, -CL))
    moment = qbar * p['S'] * ca.vertcat(p['b'] * Cl, p['c'] * Cm, p['b'] * Cn)
    return force, moment


def equations(s: Symbols) -> Equations:
    p = s.p
    phi, theta, psi = s.q[3], s.q[4], s.q[5]
    vlin, omega = s.v[0:3], s.v[3:6]
    mass = p['m']
    I = ca.vertcat(ca.horzcat(p['Ix'], 0, -p['Ixz']),
                   ca.horzcat(0, p['Iy'], 0),
                   ca.horzcat(-p['Ixz'], 0, p['Iz']))
    force, moment = aerodynamics(p, vlin, omega, s.u)
    gravity = mass * G * ca.vertcat(-ca.sin(theta), ca.sin(phi) * ca.cos(theta),
                                    ca.cos(phi) * ca.cos(theta))      # m R^T [0, 0, g]
    thrust = ca.vertcat(s.u[3], 0, 0)
    Q = ca.vertcat(force + thrust + gravity - mass * ca.cross(omega, vlin),
                   moment - ca.cross(omega, ca.mtimes(I, omega)))
    M = ca.diagcat(mass * ca.SX.eye(3), I)
    A = ca.diagcat(rotation(phi, theta, psi), euler_rates(phi, theta))
    surfaces = ('delta_a', 'delta_e', 'delta_r')
    margins = tuple(
        Margin(f'{name}_limit', p['delta_max'] - ca.fabs(s.u[i]),
               f'the {name} deflection needed exceeds its limit delta_max')
        for i, name in enumerate(surfaces)) + (
        Margin('thrust', s.u[3], 'the thrust needed is not positive (the motion asks for braking)'),
        Margin('pitch', ca.cos(theta) - 0.05, 'pitch within 3 deg of +-90 deg: the Euler angles '
               'are singular there'),
    )
    return Equations(M=M, Q=Q, Phi=ca.vertcat(s.q[0], s.q[1], s.q[2], phi), A=A, margins=margins)


def nominal(p: Mapping[str, Any], y0: Any = None, yd: Any = None) -> np.ndarray:
    """Heading along the path, pitched to the flight-path angle plus a trim angle of
    attack, banked as the output phi says."""
    y0 = np.array([0.0, 0.0, -1000.0, 0.0]) if y0 is None else np.asarray(y0, dtype=float)
    psi = gamma = alpha = 0.0
    if yd is not None:
        yd = np.asarray(yd, dtype=float)
        horizontal = math.hypot(yd[0], yd[1])
        if horizontal > 0:
            psi = math.atan2(yd[1], yd[0])
        V = math.sqrt(horizontal ** 2 + yd[2] ** 2)
        if V > 0:
            gamma = math.atan2(-yd[2], horizontal)
            CL = p['m'] * G * math.cos(gamma) / (0.5 * p['rho'] * V ** 2 * p['S'])
            alpha = min(max((CL - p['CL0']) / p['CLa'], -ALPHA_GUESS_MAX), ALPHA_GUESS_MAX)
    return np.array([y0[0], y0[1], y0[2], y0[3], gamma + alpha, psi])


MODEL = Model(
    name='aircraft', q_names=('x', 'y', 'z', 'phi', 'theta', 'psi'),
    v_names=('u', 'v', 'w', 'p', 'q', 'r'), u_names=('delta_a', 'delta_e', 'delta_r', 'T'),
    output_names=('x', 'y', 'z', 'phi'), parameters=PARAMETERS, equations=equations,
    nominal=nominal,
    # trim: level at 1000 m, 53.64 m/s north (it cannot rest); the plant flies the full model
    steady_motion=((0.0, 0.0, -1000.0, 0.0), (53.64, 0.0, 0.0, 0.0)),
    plant_params={'control_forces': True},
    description='Navion light aircraft, linear aerodynamics; CG path in time and bank angle '
                'prescribed',
)
