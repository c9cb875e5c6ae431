"""Inverse simulation: the servo-constraint DAE (paper eq. 5.2) solved over a whole
trajectory.

A solver is a stepper plus a driver (as in scipy.integrate): the stepper
(``stepper.InverseStepper``) advances the discrete solution in the compiled kernel;
``solve`` is the driver: the consistent start (``start.consistent_start``), the whole
trajectory with its restarts at rests (``start.restarts``), a ``Result``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kernel import STATUS_OK
from .problem import Problem
from .start import StartError, consistent_start, restart_state, restarts
from .stepper import (Counters, InverseStepper, Options, SolveError, motion_message,
                      motion_violation, violated_margin)
from .trajectory import Trajectory


@dataclass(frozen=True)
class Result:
    """Outcome of an inverse simulation. Rows are time steps; ``t[0]`` is the start.

    status: 'success', 'infeasible' (a feasibility margin failed: slack rope, limits) or
    'failed' (Newton, singular Jacobian, non-finite values). On failure the arrays hold
    the part solved before ``t_fail``.
    """
    status: str
    message: str
    t_fail: float | None
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    mu: np.ndarray
    a: np.ndarray
    iterations: np.ndarray
    counters: Counters
    method: str
    dt: float

    @property
    def success(self) -> bool:
        return self.status == 'success'


def solve(problem: Problem, traj: Trajectory, options: Options | None = None, *,
          t_end: float | None = None) -> Result:
    """Inverse simulation of ``traj`` from its start to ``t_end`` (default: its end).

    Where the motion comes to rest or leaves it (a hold in a trajectory file: the
    trajectory's ``rests()``), the solution is the static equilibrium exactly, and the
    method restarts there (``restart_state``): u' jumps at such a join, which would cost
    BDF-k its order for k steps."""
    options = options or Options()
    t0 = traj.t0
    t_end = traj.t_end if t_end is None else t_end
    steps = int(math.floor((t_end - t0) / options.dt + 1e-9))
    if steps < 1:
        raise SolveError(f'the trajectory ({t_end - t0:.6g} s) is shorter than one step '
                         f'(dt = {options.dt:g} s)')
    L = problem.sym.layout
    hit = motion_violation(problem, traj, np.array([t0])) if options.check_margins else None
    if hit is not None:
        _, mg, value = hit
        return _result(problem, options, 'infeasible', motion_message(t0, mg, value), t0,
                       np.array([t0]), np.zeros((0, L.nz)), np.zeros(0, int), Counters())
    try:
        start = consistent_start(problem, traj, options)
    except StartError as exc:
        return _result(problem, options, 'failed', str(exc), t0, np.array([t0]),
                       np.full((1, L.nz), np.nan)[:0], np.zeros(0, int), Counters())
    if options.check_margins:
        violated = violated_margin(problem, start.z0)
        if violated is not None:
            mg, value = violated
            return _result(problem, options, 'infeasible', f'infeasible at t={t0:.6g} s: '
                           f'{mg.meaning} ({mg.name} = {value:.4g})', t0, np.array([t0]),
                           np.zeros((0, L.nz)), np.zeros(0, int), Counters())
    stepper = InverseStepper(problem, options, start.state)
    counters = stepper.counters
    times, rows, iters = [np.array([t0])], [start.z0[None]], [np.zeros(1, int)]
    done = 0
    for k, event in restarts(traj, t0, steps, options.dt) + [(steps, None)]:
        t, z, out = stepper.advance(traj, k - done)
        times.append(t[:out.steps])
        rows.append(z[:out.steps])
        iters.append(out.iters[:out.steps])
        if out.status != STATUS_OK:
            status = 'infeasible' if stepper.infeasible else 'failed'
            return _result(problem, options, status, stepper.message, stepper.t_fail,
                           np.concatenate(times), np.vstack(rows), np.concatenate(iters),
                           counters)
        done = k
        if event is not None:
            state, z_k = restart_state(problem, traj, options, t0 + k * options.dt, event)
            rows[-1][-1] = z_k
            stepper = InverseStepper(problem, options, state)
            stepper.counters = counters
    return _result(problem, options, 'success', f'solved {steps} steps', None,
                   np.concatenate(times), np.vstack(rows), np.concatenate(iters), counters)

def _result(problem, options, status, message, t_fail, t, rows, iters, counters) -> Result:
    L = problem.sym.layout
    rows = rows.reshape(-1, L.nz)
    return Result(status=status, message=message, t_fail=t_fail, t=t[:len(rows)],
                  q=rows[:, L.q], v=rows[:, L.v], u=rows[:, L.u], mu=rows[:, L.mu],
                  a=rows[:, L.w], iterations=iters, counters=counters,
                  method=options.method, dt=options.dt)
