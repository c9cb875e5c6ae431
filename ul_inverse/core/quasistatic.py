"""The quasi-static motion along a path: the state of infinitely slow motion, and whether
it meets the limits (step 1 of ``retime``).

Infinitely slow, the path is followed through rest (``steady_state`` at each point: the
static equilibrium Q(q, 0, u) = 0, Phi(q) = gamma(s)) or, for the outputs retimed through
their velocity (the limits' ``retime.rate_outputs``: a vehicle), through steady motion at
the path's velocity. ``StaticProfile`` holds that state at ``STATIC_POINTS`` points, each
continued from the last; where it breaks a limit (a payload above the rails, a torque
beyond the limit even at rest, a speed the thrust cannot hold) no timing helps
(``static_violation``). Its margins are also the reference of the limits' ``fraction``
bounds (``margin_reference``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .equilibrium import steady_state
from .limits import Limits
from .problem import Problem
from .trajectory import Trajectory

STATIC_POINTS = 41      # points of the quasi-static check along the path
STATIC_RESERVE = 0.005  # the quasi-static state must keep this share of each limit's scale


def rate_mask(problem: Problem, limits: Limits) -> np.ndarray:
    names = problem.model.output_names
    return np.array([n in limits.rate_outputs for n in names], dtype=bool)


@dataclass(frozen=True)
class StaticProfile:
    """The state of infinitely slow motion along the path: rest, or for the rate outputs
    steady motion at the path's velocity. Rows at the path times ``s``."""
    s: np.ndarray
    q: np.ndarray
    u: np.ndarray
    margins: np.ndarray
    moving: bool

    def margins_at(self, s: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.column_stack([np.interp(s, self.s, self.margins[:, j])
                                for j in range(self.margins.shape[1])]) \
            if self.margins.shape[1] else np.zeros((len(s), 0))


def static_profile(problem: Problem, path: Trajectory, rate: np.ndarray,
                   points: int = STATIC_POINTS) -> StaticProfile:
    """Rest (or steady motion) along the path, each point continued from the last."""
    s = np.linspace(path.t0, path.t_end, points)
    y, yd = path.derivative(s, 0), path.derivative(s, 1) * rate[None, :]
    n, m = problem.model.n, problem.model.m
    Q, U, G = np.zeros((points, n)), np.zeros((points, m)), []
    guess = None
    for i in range(points):
        direction = yd[i] if np.any(yd[i]) else None
        q, v, u = steady_state(problem, y[i], yd[i], guess_q=guess, direction=direction)
        a = problem.accel(q, v, u)
        G.append(problem.margins(q, v, u, a) if problem.sym.margins else np.zeros(0))
        Q[i], U[i], guess = q, u, q
    return StaticProfile(s, Q, U, np.array(G).reshape(points, -1), bool(rate.any()))


def margin_reference(problem: Problem, path: Trajectory, limits: Limits):
    """t -> (N, margins): the margins' quasi-static values along ``path`` at its times t,
    what ``limits.evaluate(..., static=...)`` needs for the ``fraction`` bounds."""
    profile = static_profile(problem, path, rate_mask(problem, limits))
    return profile.margins_at


def static_violation(problem: Problem, profile: StaticProfile, limits: Limits) -> str | None:
    """Why the quasi-static motion along the path breaks a limit, or None."""
    model = problem.model
    state = 'the steady motion' if profile.moving else 'the rest'
    for i, s in enumerate(profile.s):
        for name, (lo, hi) in limits.inputs.items():
            u = profile.u[i, model.u_names.index(name)]
            reserve = STATIC_RESERVE * (hi - lo)
            if not lo + reserve <= u <= hi - reserve:
                return (f'input {name} must be {u:.5g} to hold {state} at t = {s:.4g} s of '
                        f'the path, outside its limits [{lo:g}, {hi:g}]')
        for j, mg in enumerate(problem.sym.margins):
            g = profile.margins[i, j]
            spec = limits.margins.get(mg.name)
            bound = max(spec.minimum, spec.fraction * g) if spec else 0.0
            if g <= 0:
                return (f'{mg.meaning} ({mg.name} = {g:.4g} in {state} at t = {s:.4g} s '
                        f'of the path)')
            if g - bound < STATIC_RESERVE * max(abs(g), abs(bound)):
                return (f'{mg.name} = {g:.4g} in {state} at t = {s:.4g} s of the path, '
                        f'below the {bound:.4g} that {limits.where} requires (the margin '
                        f'against: {mg.meaning})')
    return None
