"""The consistent start of an inverse simulation, and its restarts at rests (doc/method.md).

At rest (all derivatives 1..8 of gamma vanish at t0), the history is the static
equilibrium Q(q, 0, u) = 0, Phi(q) = gamma(t0). Otherwise the history is made by a run-in:
the same method runs over [t0 - T, t0] (T = 0.1 s, at least 30 steps) along the Taylor
polynomial of gamma at t0 (degree 8), starting from a consistent point there
(``consistent_point``: for a flat system q and v are right there, and the index-3
structure settles u within a few steps; slow internal modes, like the ship's heading, rely
on that point being consistent, not on the run-in). The state at t0 is then the discrete
solution itself (no (v1 - v0)/h = q''/2 jump at the first step), and the history before
t0 is the smooth continuation of the motion, so BDF-k keeps its order from the first step
(u needs gamma in C^(k+4) across t0). A move that leaves rest at t0 (derivatives 1..4
zero, higher ones not: a rest-to-rest move) has a run-in of 10 steps only, from the
equilibrium: internal dynamics, where a system has them, then start at rest.

Where the motion comes to rest or leaves it inside the trajectory (``restarts``), the
method restarts from the equilibrium (``restart_state``) the same way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .equilibrium import consistent_point, steady_state
from .kernel import PREDICTOR_DEPTH, STATUS_OK
from .problem import Problem
from .stepper import METHODS, InverseStepper, Options, State
from .trajectory import JOIN_ORDER, MAX_ORDER, Taylor, Trajectory, derivatives_at

REST_TOL = 1e-12        # |gamma^(k)(t0)| below this (k = 1..8): a start at rest
RUN_IN_MIN_STEPS = 30   # the run-in has at least this many steps
RUN_IN_REST_STEPS = 10  # run-in steps for a motion that leaves rest at t0


def is_at_rest(traj: Trajectory, t0: float, upto: int = MAX_ORDER) -> bool:
    """Derivatives 1..upto vanish at t0 (upto = 4: state and input are the equilibrium).
    A trajectory that knows its own rest (samples: at rest within their rounding, see
    ``Sampled.at_rest``) answers for the orders up to 4; beyond, its ``jet`` is used."""
    d = derivatives_at(traj, t0, upto)
    scale = 1.0 + np.max(np.abs(d[0]))
    at_rest = getattr(traj, 'at_rest', None)
    if at_rest is not None:
        if not at_rest(t0):
            return False
        d = d[5:]
    else:
        d = d[1:]
    return bool(np.all(np.abs(d) <= REST_TOL * scale))

def rest_state(problem: Problem, options: Options, t0: float, q, u) -> State:
    k, L = METHODS[options.method], problem.sym.layout
    z = np.zeros(L.nz)
    z[L.q], z[L.u] = q, u
    return State(t=t0, qh=np.tile(q, (k, 1)), vh=np.zeros((k, L.n)),
                 zp=np.tile(z, (PREDICTOR_DEPTH, 1)), npred=1)


def steady_history(problem: Problem, options: Options, t: float, q, v, u) -> State:
    k, L = METHODS[options.method], problem.sym.layout
    qdot = problem.A(q) @ v
    h = options.dt
    qh = np.array([q - j * h * qdot for j in range(k)])
    z = np.zeros(L.nz)
    z[L.q], z[L.v], z[L.u] = q, v, u
    zp = np.array([z] * PREDICTOR_DEPTH)
    for j in range(PREDICTOR_DEPTH):
        zp[j, L.q] = q - j * h * qdot
    return State(t=t, qh=qh, vh=np.tile(v, (k, 1)), zp=zp, npred=PREDICTOR_DEPTH)


@dataclass(frozen=True)
class Start:
    state: State
    z0: np.ndarray          # the solution row at t0 (q, v, u, mu, w)
    at_rest: bool
    run_in: InverseStepper | None = None


def first_motion(d: np.ndarray) -> np.ndarray | None:
    """The first derivative of gamma (order >= 1) that is not zero: where the motion goes."""
    scale = 1.0 + np.max(np.abs(d[0]))
    for row in d[1:]:
        if np.any(np.abs(row) > REST_TOL * scale):
            return row
    return None


def consistent_start(problem: Problem, traj: Trajectory, options: Options,
                     t0: float | None = None) -> Start:
    """The discrete history at t0 that continues the motion without a start-up jump."""
    t0 = traj.t0 if t0 is None else t0
    d = derivatives_at(traj, t0, JOIN_ORDER)
    direction = first_motion(d)
    if is_at_rest(traj, t0):
        q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=direction)
        state = rest_state(problem, options, t0, q, u)
        return Start(state=state, z0=state.zp[0].copy(), at_rest=True)
    leaves_rest = is_at_rest(traj, t0, 4)
    if leaves_rest:
        # leaves rest at t0: start from the equilibrium a few steps before, so that internal
        # dynamics (if any) see rest, and BDF sees the smooth continuation of the motion
        tries = [RUN_IN_REST_STEPS]
    else:
        T = max(options.run_in, RUN_IN_MIN_STEPS * options.dt)
        steps = int(math.ceil(T / options.dt - 1e-9))
        # shorter run-ins if the Taylor continuation leaves the feasible region backwards
        tries = [steps] + [s for s in (steps // 3, steps // 9) if s >= 2 * METHODS[options.method] + 2]
    for attempt, steps in enumerate(tries):
        ts = t0 - steps * options.dt
        continuation = Taylor(t0, d, t_start=ts)
        ds = derivatives_at(continuation, ts, 3)
        if leaves_rest:
            q, _, u = steady_state(problem, ds[0], np.zeros_like(ds[0]), direction=direction)
            history = rest_state(problem, options, ts, q, u)
        else:
            history = steady_history(problem, options, ts, *consistent_point(problem, ds))
        stepper = InverseStepper(problem, options, history)
        _, z, out = stepper.advance(continuation, steps, check_margins=False)
        if out.status == STATUS_OK:
            break
    else:
        raise StartError(f'no consistent start at t={t0:.6g} s: the run-in '
                         f'{stepper.message.split(":", 1)[-1].strip()}')
    stepper.state.t = t0
    z0 = z[-1].copy()
    if leaves_rest:
        # state and input at t0 are the equilibrium exactly (derivatives 1..4 vanish); the
        # run-in only gives BDF the smooth history through t0
        q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=direction)
        z0 = rest_state(problem, options, t0, q, u).zp[0].copy()
    return Start(state=stepper.state, z0=z0, at_rest=False, run_in=stepper)


class StartError(RuntimeError):
    pass


def restarts(traj: Trajectory, t0: float, steps: int, dt: float
             ) -> list[tuple[int, tuple[str, float]]]:
    """(step, ('arrive' | 'leave', time)): the grid steps inside the trajectory's rests where
    it comes to rest (the first step at or after the arrival) or leaves it (the last step at
    or before the departure); one per step, a departure before an arrival."""
    rests = getattr(traj, 'rests', None)
    if rests is None:
        return []
    out: dict[int, tuple[str, float]] = {}
    for ta, tb in rests():
        # (an end at infinity: a rest that has no arrival or no departure)
        ka = int(math.ceil((ta - t0) / dt - 1e-9)) if math.isfinite(ta) else -1
        kb = int(math.floor((tb - t0) / dt + 1e-9)) if math.isfinite(tb) else steps
        if kb < ka:
            continue                # no step inside the rest
        if 0 < ka < steps:
            out.setdefault(ka, ('arrive', ta))
        if 0 < kb < steps:
            out[kb] = ('leave', tb)
    return sorted(out.items())


def restart_state(problem: Problem, traj: Trajectory, options: Options, t_k: float,
                  event: tuple[str, float]) -> tuple[State, np.ndarray]:
    """The history at the grid time t_k inside a rest, and the solution row there (the
    static equilibrium): at rest behind it after an arrival; before a departure at t_b,
    the run-in along the Taylor continuation of the motion that follows (as at a start
    that leaves rest)."""
    kind, t_b = event
    d = derivatives_at(traj, t_b, JOIN_ORDER, side=1)     # the motion's side of the join
    q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=first_motion(d))
    rest = rest_state(problem, options, t_k, q, u)
    if kind == 'arrive':
        return rest, rest.zp[0].copy()
    steps = RUN_IN_REST_STEPS
    ts = t_k - steps * options.dt
    continuation = Taylor(t_b, d, t_start=ts)
    ds = derivatives_at(continuation, ts, 0)
    qs, _, us = steady_state(problem, ds[0], np.zeros_like(ds[0]), direction=first_motion(d))
    run_in = InverseStepper(problem, options, rest_state(problem, options, ts, qs, us))
    _, _, out = run_in.advance(continuation, steps, check_margins=False)
    if out.status != STATUS_OK:         # keep the plain rest history
        return rest, rest.zp[0].copy()
    run_in.state.t = t_k
    return run_in.state, rest.zp[0].copy()

