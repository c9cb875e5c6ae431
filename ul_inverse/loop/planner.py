"""The receding-window planner of the feedforward node, without ROS (unit-testable).

The planner keeps two things: the desired outputs gamma(t) (a ``Piecewise``: pieces spliced one
after another) and the discrete solution of the servo-constraint DAE (Blajer &
Kolodziejczyk 2008, eq. 5.2) on a fixed grid t_k = k dt: solution rows z_k = [q, v, u, mu,
w] from a little before the current root to the end of the window.

* ``replan(t)`` re-roots the window at the last grid time <= t and solves ``horizon``
  seconds from there, warm-started from the previous window's rows (``State.from_rows``:
  the BDF history and the Newton predictor come from the rows just before the root; the
  solve itself: ``window.solve_window``).
  Samples of gamma are taken at exactly k dt (``OnGrid``), and the first window starts
  from padded rest rows, so a row depends only on its grid index and the goals received:
  re-rooting reproduces the previous window bit for bit, and a replay of the same goals
  reproduces the same controls.
* ``submit(goal, t)`` splices a new goal into gamma (``splice.GoalSplicing``: the
  joins, transitions, limits and retiming of goals).

Vehicles (a planner that starts in steady motion: ``start_velocity`` not 0, the default of
models with a ``steady_motion`` such as the ship and the aircraft) hold steady straight
motion instead of rest: gamma(t) = y0 + y0' (t - t0), the bank angle held (their goals:
``splice.py``). A window that fails goes on straight at the current velocity instead of
stopping.

Times here are seconds on the planner's time axis (the node subtracts a fixed origin from
ROS time so that k dt stays exact in floating point).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.analysis import can_rest
from ..core.kernel import PREDICTOR_DEPTH, STATUS_OK
from ..core.limits import Limits
from ..core.problem import Problem
from ..core.start import consistent_start
from ..core.stepper import METHODS, InverseStepper, Options
from ..core.trajectory import JOIN_ORDER, Hold, Join, OnGrid, Piecewise, Steady, derivatives_at
from .goals import GoalError
from .settings import FEEDFORWARD, defaults
from .splice import (MATCH_TOL, SETTLE, TRANSITION_ACCEL, TRANSITION_TRIES, GoalReport,
                     GoalSplicing, moving)
from .start_point import default_rest, start_motion
from .window import WindowReport, solve_window

_FF = defaults(FEEDFORWARD)
GRID_TOL = 1e-6             # fraction of dt: a time this close to a grid time is on it
STOP_TIME = 1.0             # s, first try of the stop inserted when a window fails
PAST_KEPT = 2.0             # s of the plan kept before the root: measured outputs that
                            # arrive late are compared with what was planned for their time


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """Settings of the planner (seconds): the feedforward node's (``settings.FEEDFORWARD``,
    where they are described), and three of the planner's own (module constants)."""
    dt: float = _FF['dt']
    horizon: float = _FF['horizon']
    method: str = _FF['method']
    splice_lead: float = _FF['splice_lead']
    transition_time: float = _FF['transition_time']
    check_horizon: float = _FF['check_horizon']
    full_resolve: bool = _FF['full_resolve']
    limits: Limits | None = None    # a goal's plan must stay within them (goal_limits.py)
    retime: bool = _FF['retime']    # a goal beyond them is retimed, not refused
    transition_accel: float = TRANSITION_ACCEL
    settle: float = SETTLE
    match_tol: float = MATCH_TOL

    def __post_init__(self):
        for name in ('dt', 'horizon', 'transition_time', 'transition_accel', 'check_horizon'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number of seconds, got {value!r}')
        if self.horizon < 10 * self.dt:
            raise ValueError(f'horizon ({self.horizon:g} s) must hold at least 10 steps of '
                             f'dt = {self.dt:g} s')
        if self.method not in METHODS:
            raise ValueError(f'unknown method {self.method!r} (one of: {", ".join(METHODS)})')
        if self.splice_lead < 0 or self.settle < 0:
            raise ValueError('splice_lead and settle must not be negative')


@dataclass
class PlannerCounts:
    """Windows and goals so far (the solver's own counts are ``stepper.Counters``)."""
    windows: int = 0
    failed_windows: int = 0
    goals_accepted: int = 0
    goals_refused: int = 0
    solve_time: float = 0.0
    steps: int = 0
    newton_iterations: int = 0
    max_window_time: float = 0.0


class Planner(GoalSplicing):
    """Receding-window inverse dynamics for one problem (see the module docstring)."""

    def __init__(self, problem: Problem, config: PlannerConfig, *, t_now: float,
                 start_outputs: Sequence[float] | None = None,
                 start_velocity: Sequence[float] | None = None):
        self.problem, self.config = problem, config
        self.model = problem.model
        self.layout = problem.sym.layout
        self.dt = config.dt
        self.options = Options(dt=config.dt, method=config.method)
        self.k_bdf = METHODS[config.method]
        self.need = max(self.k_bdf, PREDICTOR_DEPTH)
        self.n_window = int(round(config.horizon / config.dt))
        self.n_past = max(int(round(PAST_KEPT / config.dt)), self.need - 1)
        self.counters = PlannerCounts()
        self.last_window: WindowReport | None = None
        self.last_goal: GoalReport | None = None
        self.last_error: str = ''
        self.last_limit: str = ''           # the limit the last refused plan broke
        y0, v0 = start_motion(self.model, start_outputs, start_velocity, self.default_outputs)
        self.start_outputs, self.start_velocity = y0, v0
        self.under_way = moving(v0)
        self.can_rest = can_rest(problem, y0)
        if not self.under_way and not self.can_rest:
            raise ValueError(f'{self.model.name} cannot rest at the outputs {y0.tolist()} (no '
                             'static equilibrium within its margins): give a start_velocity '
                             '(it holds the steady motion at that velocity)')
        k0 = self.grid_floor(t_now)
        if not self.under_way:
            self.plan = Piecewise((Hold(y0),), (-math.inf,))
            start = consistent_start(problem, Hold(y0, t0=k0 * self.dt), self.options)
            # padded rest history: the window kernel state is then the same for every root
            self._k0 = k0 - self.need + 1
            self._rows = np.tile(start.z0, (self.need, 1))
        else:
            # steady motion through y0 at t_k0; its history: the discrete solution itself
            self.plan = Piecewise((Steady(y0, v0, t0=k0 * self.dt),), (-math.inf,))
            self._k0 = k0 - self.need + 1
            try:
                start = consistent_start(problem, OnGrid(self.plan, self.dt), self.options,
                                         t0=self._k0 * self.dt)
            except Exception as exc:
                raise ValueError(f'no consistent steady motion through {y0.tolist()} at '
                                 f'{v0.tolist()}/s: {exc}') from None
            stepper = InverseStepper(problem, self.options, start.state)
            _, z, out = stepper.advance(OnGrid(self.plan, self.dt), self.need - 1)
            if out.status != STATUS_OK:
                raise ValueError(f'cannot hold the steady motion through {y0.tolist()} at '
                                 f'{v0.tolist()}/s: {stepper.message}')
            self._rows = np.vstack([start.z0, z[:self.need - 1]])
        self.k_root = k0
        report = self._extend(k0, k0 + self.n_window)
        if not report.ok:
            what = f'the steady motion at {v0.tolist()}/s through' if self.under_way else \
                'the start outputs'
            raise ValueError(f'cannot hold {what} {list(y0)}: {report.message}')

    # --- grid ------------------------------------------------------------------------------
    def default_outputs(self) -> np.ndarray:
        """Where the planner rests by default (``default_rest``)."""
        return default_rest(self.problem)

    def grid_floor(self, t: float) -> int:
        x = t / self.dt
        k = round(x)
        return int(k) if abs(x - k) <= GRID_TOL else int(math.floor(x))

    def grid_ceil(self, t: float) -> int:
        x = t / self.dt
        k = round(x)
        return int(k) if abs(x - k) <= GRID_TOL else int(math.ceil(x))

    @property
    def k_first(self) -> int:
        """Grid index of the first row held (``PAST_KEPT`` before the root, once there)."""
        return self._k0

    @property
    def k_last(self) -> int:
        return self._k0 + len(self._rows) - 1

    @property
    def t_last(self) -> float:
        return self.k_last * self.dt

    def snapshot(self) -> tuple[int, np.ndarray]:
        """(grid index of the first row, rows): a consistent view for another thread."""
        return self._k0, self._rows

    def row(self, k: int) -> np.ndarray:
        """The solution row at grid index k (clamped to the rows held)."""
        i = min(max(k - self._k0, 0), len(self._rows) - 1)
        return self._rows[i]

    def sample(self, t: float) -> np.ndarray:
        """The solution at time t: the row on the grid, linear in between."""
        x = t / self.dt
        k = round(x)
        if abs(x - k) <= GRID_TOL:
            return self.row(int(k)).copy()
        k = int(math.floor(x))
        a = x - k
        return (1 - a) * self.row(k) + a * self.row(k + 1)

    def window(self, t_from: float, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(grid indices, rows) of the plan from the grid time at or before t_from to the
        end of the window, every ``stride`` rows (the last row always included)."""
        k_from = min(max(self.grid_floor(t_from), self._k0), self.k_last)
        ks = np.arange(k_from, self.k_last + 1, max(int(stride), 1))
        if ks[-1] != self.k_last:
            ks = np.append(ks, self.k_last)
        return ks, self._rows[ks - self._k0]

    def _solve(self, plan: Piecewise, k_start: int, k_end: int
               ) -> tuple[WindowReport, np.ndarray]:
        """Solve ``plan`` from the held row at k_start to k_end: (report, new rows)
        (``window.solve_window``)."""
        return solve_window(self.problem, self.options, plan, self._rows, self._k0, k_start,
                            k_end, self.need)

    def _commit(self, k_start: int, new_rows: np.ndarray, keep_from: int) -> None:
        """Rows: the held ones from ``keep_from`` (minus ``n_past`` rows of the plan's past,
        which hold the method's history) to k_start, then new_rows."""
        lo = max(min(keep_from, k_start) - self.n_past - self._k0, 0)
        hi = k_start - self._k0 + 1
        self._rows = np.vstack([self._rows[lo:hi], new_rows])
        self._k0 += lo

    def _count(self, report: WindowReport) -> None:
        c = self.counters
        c.windows += 1
        c.failed_windows += not report.ok
        c.solve_time += report.solve_time
        c.steps += report.steps
        c.newton_iterations += report.newton_iterations
        c.max_window_time = max(c.max_window_time, report.solve_time)
        self.last_window = report

    def _extend(self, k_root: int, k_end: int, *, full: bool = True) -> WindowReport:
        """Solve from the root (``full``) or from the last held row (the rows between are
        the same bit for bit either way: see the module docstring) up to k_end."""
        k_start = min(k_root, self.k_last) if full else self.k_last
        if k_start >= k_end:
            report = WindowReport(t_root=k_root * self.dt, t_end=self.t_last, steps=0,
                                  status='success', message='window already solved',
                                  newton_iterations=0, solve_time=0.0)
            self._commit(self.k_last, self._rows[:0], keep_from=k_root)
            self.k_root = k_root
            return report
        report, rows = self._solve(self.plan, k_start, k_end)
        self._count(report)
        if report.ok:
            self._commit(k_start, rows, keep_from=k_root)
            self.k_root = k_root
        return report

    def replan(self, t_now: float) -> WindowReport:
        """Re-root the window at the last grid time <= t_now and solve ``horizon`` on."""
        k_root = max(self.grid_floor(t_now), self.k_root)
        self.plan = self.plan.trimmed(k_root * self.dt - self.need * self.dt)
        report = self._extend(k_root, k_root + self.n_window, full=self.config.full_resolve)
        if not report.ok:
            self.last_error = f'window from t={report.t_root:.6g} s: {report.message}'
            self._stop(k_root)
        return report

    def _stop(self, k_root: int) -> None:
        """After a failed window: bring the outputs to rest, if that can be solved (a
        vehicle: to steady straight motion at the current velocity)."""
        stopped = self._stop_from(min(k_root, self.k_last))
        if stopped is None:
            self.last_error += '; no stop could be solved either: holding the last valid row'
            return
        self.last_error += (f'; going on straight at {np.round(stopped[1], 6).tolist()}/s'
                            if self.under_way else
                            f'; stopping at {np.round(stopped[1], 6).tolist()}')

    def stop(self, t_now: float) -> float:
        """Stop as soon as the plan allows (a cancelled goal): from the first grid time
        ``splice_lead`` after ``t_now``, a join to rest where the motion can come to rest
        (a vehicle: to steady straight motion at its velocity) that solves, the shortest
        of 1, 2, 4, 8 s. Returns the time it is at rest; GoalError (the plan unchanged) if
        no stop solves."""
        k_s = max(self.grid_ceil(t_now + self.config.splice_lead), self.k_root)
        stopped = self._stop_from(min(k_s, self.k_last))
        if stopped is None:
            raise GoalError('no stop within 8 s could be solved from '
                            f't={k_s * self.dt:.6g} s')
        return stopped[0]

    def _stop_from(self, k_s: int) -> tuple[float, np.ndarray] | None:
        """Splice a stop at grid index ``k_s`` into the plan if one solves: (the time it
        ends, where it ends: the outputs or, under way, the velocity), else None."""
        t_s = k_s * self.dt
        d = derivatives_at(self.plan, t_s, JOIN_ORDER)
        T = STOP_TIME
        for _ in range(TRANSITION_TRIES):
            target = np.zeros_like(d)
            if self.under_way:
                target[0], target[1] = d[0] + d[1] * T, d[1]
                after = Steady(target[0], d[1], t0=t_s + T)
            else:
                target[0] = d[0] + d[1] * T / 2
                after = Hold(target[0])
            plan = self.plan.spliced(t_s, [t_s, t_s + T], [Join(t_s, d, t_s + T, target),
                                                          after])
            report, rows = self._solve(plan, k_s, k_s + max(self.n_window,
                                                          self.grid_ceil(T + SETTLE)))
            if report.ok:
                self.plan = plan
                self._commit(k_s, rows, keep_from=self.k_root)
                return t_s + T, (d[1] if self.under_way else target[0])
            T *= 2
        return None

    # --- status ----------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        c = self.counters
        w = self.last_window
        return {
            'windows': c.windows,
            'failed_windows': c.failed_windows,
            'goals_accepted': c.goals_accepted,
            'goals_refused': c.goals_refused,
            'last_window_ms': 1e3 * w.solve_time if w else 0.0,
            'max_window_ms': 1e3 * c.max_window_time,
            'mean_us_per_step': 1e6 * c.solve_time / max(c.steps, 1),
            'full_window_ms': 1e3 * c.solve_time / max(c.steps, 1) * self.n_window,
            'newton_iterations_per_step': c.newton_iterations / max(c.steps, 1),
            'last_error': self.last_error,
        }
