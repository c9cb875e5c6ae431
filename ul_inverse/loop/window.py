"""One window of the receding-window planner: the servo-constraint DAE (Blajer &
Kolodziejczyk 2008, eq. 5.2) solved on the grid t_k = k dt from rows already held.

``solve_window`` continues the held solution rows z_k = [q, v, u, mu, w] from a grid index
to another along a plan: the BDF history and the Newton predictor come from the rows just
before it (``State.from_rows``), and where the plan comes to rest or leaves it
(``Piecewise.rests``) the method restarts from the equilibrium (``start.restart_state``),
as ``solver.solve`` does. ``WindowReport`` says how the solve went.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..core.kernel import STATUS_OK
from ..core.problem import Problem
from ..core.start import restart_state, restarts
from ..core.stepper import METHODS, InverseStepper, Options, State
from ..core.trajectory import OnGrid, Piecewise


@dataclass(frozen=True)
class WindowReport:
    """One solve: from grid time t_root over ``steps`` steps."""
    t_root: float
    t_end: float
    steps: int
    status: str                 # 'success', 'infeasible', 'failed'
    message: str
    newton_iterations: int
    solve_time: float           # s, wall time of the solve

    @property
    def ok(self) -> bool:
        return self.status == 'success'

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.solve_time / max(self.steps, 1)


def solve_window(problem: Problem, options: Options, plan: Piecewise, rows: np.ndarray,
                 k0: int, k_start: int, k_end: int, need: int
                 ) -> tuple[WindowReport, np.ndarray]:
    """Solve ``plan`` from the held row at k_start to k_end: (report, new rows). ``rows``
    are the rows held, the first at grid index k0; ``need`` rows of history are used.

    Where the plan comes to rest or leaves it (``Piecewise.rests``: a goal's holds, its
    arrival at rest, the rest it leaves) the method restarts, as ``solver.solve`` does
    (u' jumps there; BDF-k would ring for k steps). A restart less than ``need`` steps
    before k_start is solved again from there (its history is its own), so that every
    root gives the same rows bit for bit."""
    dt = options.dt
    i = k_start - k0
    if i < need - 1 or i >= len(rows):
        raise ValueError(f'no history at grid index {k_start} (rows {k0}..'
                         f'{k0 + len(rows) - 1})')
    k_lo = k_start - need
    events = [(k_lo + k, e) for k, e in restarts(plan, k_lo * dt, k_end - k_lo, dt)]
    behind = [(k, e) for k, e in events if k <= k_start]
    tic = time.perf_counter()
    if behind:
        k_from, event = behind[-1]
        state, _ = restart_state(problem, plan, options, k_from * dt, event)
    else:
        k_from = k_start
        hist = rows[i - need + 1:i + 1]
        state = State.from_rows(k_start * dt, hist, METHODS[options.method],
                                problem.sym.layout)
    stepper = InverseStepper(problem, options, state)
    grid = OnGrid(plan, dt)
    parts, iterations, k, out = [], 0, k_from, None
    for k_event, event in [(k, e) for k, e in events if k > k_start] + [(k_end, None)]:
        _, z, out = stepper.advance(grid, k_event - k)
        parts.append(np.array(z[:out.steps]))
        iterations += out.newton_iterations
        if out.status != STATUS_OK:
            break
        k = k_event
        if event is not None:       # (the row there stays the one solved, as a
            # restart behind k_start leaves the held row: the same either way)
            state, _ = restart_state(problem, plan, options, k_event * dt, event)
            stepper = InverseStepper(problem, options, state)
    elapsed = time.perf_counter() - tic
    z = np.vstack(parts)[k_start - k_from:]
    steps = k_end - k_start
    if out.status == STATUS_OK and not np.all(np.isfinite(z)):
        status, message = 'failed', 'non-finite values in the solution'
    elif out.status == STATUS_OK:
        status, message = 'success', f'solved {steps} steps'
    else:
        status = 'infeasible' if stepper.infeasible else 'failed'
        message = stepper.message
    report = WindowReport(t_root=k_start * dt, t_end=k_end * dt, steps=steps,
                          status=status, message=message,
                          newton_iterations=iterations, solve_time=elapsed)
    return report, z
