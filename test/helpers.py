"""Shared test helpers: analytic trajectories, error measures, order fits."""
from __future__ import annotations

import numpy as np


class Sinusoid:
    """gamma_j(t) = c_j + b_j t + a_j sin(w_j t + phi_j): exact derivatives of every order."""

    def __init__(self, c, b, a, w, phi, t0=0.0, t_end=3.0):
        self.c, self.b, self.a, self.w, self.phi = (np.atleast_1d(np.asarray(x, float))
                                                    for x in (c, b, a, w, phi))
        self.t0, self.t_end, self.m = float(t0), float(t_end), len(self.c)

    def derivative(self, t, order):
        t = np.atleast_1d(np.asarray(t, float))[:, None]
        arg = self.w * t + self.phi
        wave = self.a * self.w ** order * np.sin(arg + order * np.pi / 2)
        if order == 0:
            return self.c + self.b * t + wave
        if order == 1:
            return self.b + wave
        return wave


def derivs(traj, t):
    """(5, N, m): gamma .. gamma'''' at the times t."""
    return np.array([traj.derivative(t, k) for k in range(5)])


def rel_max_error(x, ref):
    """max |x - ref| / max |ref| per column."""
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    return np.max(np.abs(x - ref), axis=0) / scale


def fitted_order(dts, errors):
    """Slope of log(error) against log(dt), least squares."""
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


def cubic_output_model():
    """two_mass whose output is x2^3: C = [0, 3 x2^2] is singular where x2 = 0."""
    import casadi as ca
    from ul_inverse.core.model import Equations, Model
    from ul_inverse.core.models import get_model
    base = get_model('two_mass')

    def equations(s):
        eq = base.equations(s)
        return Equations(M=eq.M, Q=eq.Q, Phi=ca.vertcat(s.q[1] ** 3))
    return Model(name='cubic', q_names=base.q_names, v_names=base.v_names,
                 u_names=base.u_names, output_names=('s3',), parameters=base.parameters,
                 equations=equations, nominal=lambda p, y0=None, yd=None: np.array([0.5, 1.0]))
