"""Motions given as samples, the way users produce them, and the closed forms to check them.

Each motion is analytic (exact derivatives of every order); ``samples`` writes it as a user's
planner would — t, y, y', y'' every ``spacing`` seconds at full precision — optionally after
a hold at its start position. ``exact`` gives the closed-form inputs of the same motion
(systems with a flat parametrization: two_mass eq. 4.4, one elastic link, the cranes).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from helpers import Sinusoid, derivs
import flat
import flat_cranes
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import Hold, Piecewise, RestToRest


@dataclass(frozen=True)
class Case:
    system: str
    params: tuple
    motion: object
    hold: float = 0.0          # s at rest at the start position before the motion
    structural: tuple = ()

    def model(self):
        return get_model(self.system, dict(self.structural))

    def analytic(self):
        """The motion (after the hold, if any) as an analytic trajectory."""
        if not self.hold:
            return self.motion
        return Piecewise([Hold(self.motion.derivative(np.array([self.motion.t0]), 0)[0],
                               t0=0.0), Shifted(self.motion, self.hold)], [0.0, self.hold])

    def samples(self, spacing: float) -> Sampled:
        traj = self.analytic()
        t0, t_end = traj.t0, traj.t_end
        t = t0 + spacing * np.arange(int(round((t_end - t0) / spacing)) + 1)
        return Sampled(t, traj.derivative(t, 0), traj.derivative(t, 1), traj.derivative(t, 2))

    def exact_u(self, t: np.ndarray) -> np.ndarray:
        traj, p = self.analytic(), dict(self.params)
        if self.system == 'two_mass':
            return flat.two_mass(derivs(traj, t)[..., 0], **{**TWO_MASS, **p})[2]
        if self.system == 'elastic_arm':
            return flat.elastic_arm_1(derivs(traj, t)[..., 0], **{**ONE_LINK, **p})[2]
        oracle = {'overhead_crane': flat_cranes.overhead_crane,
                  'rotary_crane': flat_cranes.rotary_crane}[self.system]
        return oracle(traj, t, p).u


class Shifted:
    """An analytic motion delayed by ``shift`` seconds."""

    def __init__(self, traj, shift):
        self.traj, self.shift = traj, float(shift)
        self.t0, self.t_end, self.m = traj.t0 + shift, traj.t_end + shift, traj.m

    def derivative(self, t, order):
        return self.traj.derivative(np.asarray(t, dtype=float) - self.shift, order)


TWO_MASS = dict(m1=1.0, m2=1.0, k=100.0, d=0.5)
ONE_LINK = dict(I=1.0, MgL=10.0, J=1.0, K=100.0)
HEAVY_CRANE = (('m_g', 300.0), ('m_t', 40.0), ('m', 500.0), ('J_w', 0.5), ('rho', 0.2))

CASES = {
    'two_mass_rest_to_rest_after_a_hold':
        Case('two_mass', (), RestToRest([0.5], [1.5], 0.0, 2.0), hold=0.7),
    'two_mass_other_parameters_from_rest':
        Case('two_mass', (('m1', 2.0), ('m2', 0.5), ('k', 400.0), ('d', 0.3)),
             RestToRest([0.0], [-0.8], 0.0, 1.5)),
    'two_mass_in_motion':
        Case('two_mass', (), Sinusoid(c=[0.1], b=[0.3], a=[0.2], w=[2.0], phi=[0.4],
                                      t_end=2.5)),
    'elastic_link_rest_to_rest_after_a_hold':
        Case('elastic_arm', (), RestToRest([0.0], [1.2], 0.0, 2.0), hold=0.5,
             structural=(('links', 1),)),
    'elastic_link_stiff_in_motion':
        Case('elastic_arm', (('I', 0.5), ('MgL', 4.0), ('J', 0.2), ('K', 400.0)),
             Sinusoid(c=[0.3], b=[0.5], a=[0.4], w=[3.0], phi=[1.0], t_end=2.5),
             structural=(('links', 1),)),
    'overhead_crane_rest_to_rest_after_a_hold':
        Case('overhead_crane', (), RestToRest([0, 0, -4], [3, 2, -2], 0.0, 5.0), hold=0.5),
    'overhead_crane_heavy_in_motion':
        Case('overhead_crane', HEAVY_CRANE,
             Sinusoid(c=[0.5, 0.2, -4], b=[0.3, -0.2, 0.0], a=[1.0, 0.6, 0.8],
                      w=[0.9, 1.3, 0.7], phi=[0.0, 0.5, 1.0], t_end=3.0)),
    'rotary_crane_rest_to_rest':
        Case('rotary_crane', (), RestToRest([4, 1, -4], [2, 4, -2], 0.0, 5.0)),
    'rotary_crane_slewing_in_motion':
        Case('rotary_crane', (), Sinusoid(c=[4, 1, -4], b=[0.0, 0.0, 0.1], a=[1.0, 1.0, 0.8],
                                          w=[0.6, 0.8, 0.7], phi=[0.0, 0.5, 1.0],
                                          t_end=3.0)),
}


@functools.lru_cache(maxsize=None)
def problem(system: str, params: tuple, structural: tuple) -> Problem:
    return Problem(get_model(system, dict(structural)), dict(params))


@functools.lru_cache(maxsize=None)
def errors(name: str, spacing: float | None, dt: float, method: str) -> tuple[float, float, float]:
    """(max error, error over the first 5 rows, peak) of u against the closed form, over all
    inputs relative to each input's peak; spacing None: the analytic motion itself."""
    case = CASES[name]
    traj = case.analytic() if spacing is None else case.samples(spacing)
    result = solve(problem(case.system, case.params, case.structural), traj,
                   Options(dt=dt, method=method))
    assert result.success, result.message
    exact = case.exact_u(result.t).reshape(len(result.t), -1)
    peak = np.max(np.abs(exact), axis=0)
    rel = np.abs(result.u - exact) / peak
    return float(np.max(rel)), float(np.max(rel[:5])), float(np.max(peak))


class LaneChange:
    """The ship's point P at U = 3 m/s north, moving ``width`` east in ``duration`` s."""

    def __init__(self, U=3.0, width=5.0, t1=5.0, duration=40.0, t_end=50.0):
        self.U, self.width, self.t1, self.T = U, width, t1, duration
        self.shape = RestToRest([0.0], [width], t1, duration)
        self.t0, self.t_end, self.m = 0.0, t_end, 2

    def derivative(self, t, order):
        t = np.atleast_1d(np.asarray(t, float))
        x = self.U * t if order == 0 else np.full_like(t, self.U) if order == 1 else 0 * t
        y = self.shape.derivative(t, order)[:, 0]
        if order == 0:
            y = np.where(t < self.t1, 0.0, np.where(t > self.t1 + self.T, self.width, y))
        return np.column_stack([x, y])


class Climb:
    """The aircraft at V0 north, climbing 30 m from 1000 m in 10 s from t = 2 s, wings level."""
    V = 53.64

    def __init__(self):
        self.climb = RestToRest([-1000.0], [-1030.0], 2.0, 10.0)
        self.t0, self.t_end, self.m = 0.0, 14.0, 4

    def derivative(self, t, order):
        t = np.atleast_1d(np.asarray(t, float))
        x = self.V * t if order == 0 else np.full_like(t, self.V) if order == 1 else 0 * t
        z = self.climb.derivative(t, order)[:, 0]
        if order == 0:
            z = np.where(t < 2.0, -1000.0, np.where(t > 12.0, -1030.0, z))
        return np.column_stack([x, 0 * t, z, 0 * t])


def sampled(motion, spacing):
    """The motion as samples of y, y', y'' every ``spacing`` seconds."""
    t = motion.t0 + spacing * np.arange(int(round((motion.t_end - motion.t0) / spacing)) + 1)
    return Sampled(t, motion.derivative(t, 0), motion.derivative(t, 1), motion.derivative(t, 2))
