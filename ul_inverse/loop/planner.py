"""The receding-window planner of the feedforward node, without ROS (unit-testable).

The planner keeps two things: the desired outputs gamma(t) (a ``Piecewise``: pieces spliced one
after another) and the discrete solution of the servo-constraint DAE (Blajer &
Kolodziejczyk 2008, eq. 5.2) on a fixed grid t_k = k dt: solution rows z_k = [q, v, u, mu,
w] from a little before the current root to the end of the window.

* ``replan(t)`` re-roots the window at the last grid time <= t and solves ``horizon``
  seconds from there, warm-started from the previous window's rows (``State.from_rows``:
  the BDF history and the Newton predictor come from the rows just before the root).
  Samples of gamma are taken at exactly k dt (``OnGrid``), and the first window starts
  from padded rest rows, so a row depends only on its grid index and the goals received:
  re-rooting reproduces the previous window bit for bit, and a replay of the same goals
  reproduces the same controls.
* ``submit(goal, t)`` splices a new goal into gamma at the splice time t_s (a grid time:
  the goal's stamp, or now, plus ``splice_lead``). The part of gamma before t_s is kept,
  so the solution before t_s is unchanged and the state at t_s is consistent. From t_s
  a ``Join`` (Hermite bridge matching derivatives 0..JOIN_ORDER of gamma at t_s and of
  the goal at its first point) leads to the goal's first point at its time
  (joint_trajectory_controller semantics). A goal whose first point is "now" (or late)
  continues the plan directly if it starts where the plan is (derivatives 0..2 match);
  otherwise it is delayed by a transition time chosen so that the transition solves
  (reported in the note). The new plan is solved before it is accepted, from t_s to the
  goal's end plus ``settle`` (capped at ``check_horizon``); a goal the solver cannot
  follow ('infeasible' or 'failed' status) is refused with ``GoalError`` and the plan
  stays as it was.

Limits (``PlannerConfig.limits``, ``goal_limits.py``): the solved plan of a goal, from its
splice on, must keep every input, input rate and margin within them, else the goal is
refused naming the limit (``LimitError``; a transition is lengthened first, as for a
solver failure). With ``retime``, ``fit`` first retimes a goal of several points to the
shortest timing within the limits, and a single point whose join breaks a limit is reached
by the shortest join that does not (doubling, then bisection of its duration).

Vehicles (a planner that starts in steady motion: ``start_velocity`` not 0, the default of
models with a ``steady_motion`` such as the ship and the aircraft) hold steady straight
motion instead of rest: gamma(t) = y0 + y0' (t - t0), the bank angle held. A goal may then
end in motion (it is continued at its final velocity, accelerations 0 there) or at rest (only
where the model can rest: ``analysis.can_rest``; the aircraft cannot), and a goal of
positions only is the curve through them as ``solve`` reads a file (free ends, not at
rest). A vehicle cannot wait for a goal: one whose first point is "now" but not exactly
where the plan is is first blended into as it runs (a Join to where the goal is
``transition_time`` later), and a transition is timed from when the steady motion passes the
first point. A window that fails goes on straight at the current velocity instead of
stopping.

Times here are seconds on the planner's time axis (the node subtracts a fixed origin from
ROS time so that k dt stays exact in floating point).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from ..core.analysis import can_rest
from ..core.kernel import PREDICTOR_DEPTH, STATUS_MARGIN, STATUS_OK
from ..core.solver import (METHODS, InverseStepper, Options, Problem, State,
                           consistent_start)
from ..core.trajectory import (JOIN_ORDER, Hold, Join, OnGrid, Piecewise, Shifted, Steady,
                               derivatives_at, rest_at)
from ..core.limits import Limits
from .goal_limits import Fitted, LimitError, check_plan, fit_goal, refusal
from .goals import Goal, GoalError, check_goal, goal_shape
from .settings import FEEDFORWARD, defaults

_FF = defaults(FEEDFORWARD)
GRID_TOL = 1e-6             # fraction of dt: a time this close to a grid time is on it
MIN_JOIN = 0.02             # s, a first point closer than this to t_s counts as "now"
MATCH_TOL = 1e-6            # a first point this close (derivatives 0..2) continues the plan
MOVING_TOL = 1e-9           # output rates above this (relative): in motion
TRANSITION_ACCEL = 0.5      # output units/s^2: longer transitions for larger distances
TRANSITION_TRIES = 4        # doublings of the transition time before the goal is refused
SETTLE = 0.5                # s, solved past a goal's last point when it is checked
STOP_TIME = 1.0             # s, first try of the stop inserted when a window fails
MAX_JOIN_FACTOR = 64.0      # retime: the longest join to a point, in times the one asked
JOIN_RTOL = 0.02            # retime: the join's duration is bisected to this share


# --- the planner ----------------------------------------------------------------------------

def moving(velocity: np.ndarray, scale: np.ndarray | None = None) -> bool:
    """Output rates that are not zero (relative to 1 + |outputs|)."""
    ref = 1.0 + (np.max(np.abs(scale)) if scale is not None else 0.0)
    return bool(np.any(np.abs(np.asarray(velocity, float)) > MOVING_TOL * ref))


def default_rest(problem: Problem) -> np.ndarray:
    """The outputs where a planner or a plant rests by default: those of the model's
    nominal configuration, or its ``rest_outputs`` where it cannot rest there (the rotary
    crane's nominal trolley is at the mast)."""
    y = problem.Phi(problem.nominal(np.zeros(problem.model.m)))
    rest = problem.model.rest_outputs
    if rest is not None and not can_rest(problem, y):
        return np.asarray(rest, dtype=float)
    return y


def start_motion(model, start_outputs, start_velocity, default_outputs
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(y0, y0') where a planner or a plant starts: the arguments where given, else the
    model's ``steady_motion`` (a vehicle under way), else ``default_outputs()`` at rest."""
    steady = model.steady_motion
    if start_outputs is not None and len(start_outputs):
        y0 = np.asarray(start_outputs, dtype=float).ravel()
    elif steady is not None:
        y0 = np.asarray(steady[0], dtype=float)
    else:
        y0 = np.asarray(default_outputs(), dtype=float)
    if start_velocity is not None and len(start_velocity):
        v0 = np.asarray(start_velocity, dtype=float).ravel()
    elif steady is not None:
        v0 = np.asarray(steady[1], dtype=float)
    else:
        v0 = np.zeros(model.m)
    for name, arr in (('start_outputs', y0), ('start_velocity', v0)):
        if arr.shape != (model.m,) or not np.all(np.isfinite(arr)):
            raise ValueError(f'{name} must be {model.m} finite numbers '
                             f'({", ".join(model.output_names)}), got {list(arr)}')
    return y0, v0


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


@dataclass(frozen=True)
class GoalReport:
    """How an accepted goal was spliced in."""
    t_splice: float
    t_first: float              # when the plan reaches the goal's first point
    t_end: float                # when it reaches the last one
    transition: float | None    # s, transition inserted before a goal that started elsewhere
    delay: float                # s, the goal runs this much later than its times say
    note: str
    check: WindowReport


@dataclass
class Counters:
    windows: int = 0
    failed_windows: int = 0
    goals_accepted: int = 0
    goals_refused: int = 0
    solve_time: float = 0.0
    steps: int = 0
    newton_iterations: int = 0
    max_window_time: float = 0.0


class Planner:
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
        self.counters = Counters()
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

    # --- solving ---------------------------------------------------------------------------
    def _solve(self, plan: Piecewise, k_start: int, k_end: int
               ) -> tuple[WindowReport, np.ndarray]:
        """Solve ``plan`` from the held row at k_start to k_end: (report, new rows)."""
        i = k_start - self._k0
        if i < self.need - 1 or i >= len(self._rows):
            raise ValueError(f'no history at grid index {k_start} (rows {self._k0}..'
                             f'{self.k_last})')
        hist = self._rows[i - self.need + 1:i + 1]
        state = State.from_rows(k_start * self.dt, hist, self.k_bdf, self.layout)
        stepper = InverseStepper(self.problem, self.options, state)
        steps = k_end - k_start
        tic = time.perf_counter()
        _, z, out = stepper.advance(OnGrid(plan, self.dt), steps)
        elapsed = time.perf_counter() - tic
        if out.status == STATUS_OK and not np.all(np.isfinite(z)):
            status, message = 'failed', 'non-finite values in the solution'
        elif out.status == STATUS_OK:
            status, message = 'success', f'solved {steps} steps'
        else:
            status = 'infeasible' if out.status == STATUS_MARGIN else 'failed'
            message = stepper.message
        report = WindowReport(t_root=k_start * self.dt, t_end=k_end * self.dt, steps=steps,
                              status=status, message=message,
                              newton_iterations=out.newton_iterations, solve_time=elapsed)
        return report, z[:out.steps]

    def _commit(self, k_start: int, new_rows: np.ndarray, keep_from: int) -> None:
        """Rows: the held ones from ``keep_from`` (minus history) to k_start, then new_rows."""
        lo = max(min(keep_from, k_start) - self.need + 1 - self._k0, 0)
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

    # --- goals -----------------------------------------------------------------------------
    def fit(self, goal: Goal) -> Fitted:
        """The goal as it will be followed: with ``retime`` and limits, retimed to them
        (``goal_limits.fit_goal``; takes a few solves), else as it is. Call before
        ``submit`` (which needs the time after this); GoalError if no timing helps."""
        cfg = self.config
        if cfg.limits is None or not cfg.retime:
            return Fitted(goal)
        try:
            g = check_goal(goal, self.model.output_names, moving_end=self.under_way)
            fitted = fit_goal(self.problem, cfg.limits, g, free_ends=self.under_way,
                              method=cfg.method)
            return fitted if fitted.changed else replace(fitted, goal=goal)
        except GoalError as exc:
            self.refused(exc)
            raise

    def submit(self, goal: Goal, t_now: float, note: str = '') -> GoalReport:
        """Splice ``goal`` into the plan (see the module docstring); GoalError if refused.
        ``note`` (what ``fit`` did) leads the report's note."""
        try:
            report = self._submit(goal, t_now)
        except GoalError as exc:
            self.refused(exc)
            raise
        if note:
            report = replace(report, note=f'{note}; {report.note}')
        self.counters.goals_accepted += 1
        self.last_goal = report
        return report

    def refused(self, exc: Exception) -> None:
        """Count a goal refused here or before it got here (e.g. a ragged message)."""
        self.counters.goals_refused += 1
        self.last_error = f'goal refused: {exc}'

    def _submit(self, goal: Goal, t_now: float) -> GoalReport:
        cfg = self.config
        g = check_goal(goal, self.model.output_names, moving_end=self.under_way)
        earliest = t_now + cfg.splice_lead
        start = t_now if g.start is None else g.start
        k_s = max(self.grid_ceil(max(start, earliest)), self.k_root)
        t_s = k_s * self.dt
        notes = []
        if g.start is not None and g.start < earliest:
            notes.append(f'stamp {g.start - t_now:+.3g} s from now: spliced at now')
        shape = goal_shape(g, free_ends=self.under_way)    # on time_from_start
        t_first = start + g.time_from_start[0]
        d_plan = derivatives_at(self.plan, t_s, JOIN_ORDER)
        if t_first >= t_s + MIN_JOIN:
            try:
                return self._try(g, t_s, k_s, shape, d_plan, shift=start, transition=None,
                                 notes=notes)
            except LimitError:
                if not (cfg.retime and len(g.time_from_start) == 1):
                    raise
            return self._slowest_join(g, t_s, k_s, shape, d_plan, start, t_first, notes)
        d_first = derivatives_at(shape, shape.t0, 2)
        if self._matches(d_plan[:3], d_first):
            return self._try(g, t_s, k_s, shape, d_plan, shift=t_s - shape.t0,
                             transition=0.0, notes=notes + ['continues the plan'])
        if self.under_way and len(g.time_from_start) > 1:
            # a vehicle cannot wait for a goal: first try to blend into the goal as it runs,
            # over transition_time from the splice (the goal not delayed); it solves where
            # the goal starts about where the plan is (within a spline's ringing, say)
            t_b = self.grid_ceil(t_s + cfg.transition_time) * self.dt
            if t_b < start + g.time_from_start[-1]:
                try:
                    return self._try(g, t_s, k_s, shape, d_plan, shift=start,
                                     transition=None, blend_to=t_b, notes=notes + [
                                         f'blended into it over {t_b - t_s:.3g} s (its first '
                                         'point is not exactly where the plan is)'])
                except GoalError:
                    pass
        T = self._transition_guess(d_plan, g.positions[0])
        last: GoalError | None = None
        for _ in range(TRANSITION_TRIES):
            try:
                return self._try(g, t_s, k_s, shape, d_plan, shift=t_s + T - shape.t0,
                                 transition=T, notes=list(notes))
            except GoalError as exc:
                last = exc
                T *= 2
        raise GoalError(f'{last} (also with transitions up to {T / 2:.3g} s)')

    def _check_limits(self, plan: Piecewise, k_s: int, k_start: int, rows: np.ndarray
                      ) -> None:
        """The new rows from the splice on (with the row before it, for the rates) within
        the limits, else LimitError naming the limit."""
        both = np.vstack([self.row(k_start)[None, :], rows])
        t = (k_start + np.arange(len(both))) * self.dt
        i = max(k_s - k_start - 1, 0)
        evaluation = check_plan(self.problem, self.config.limits, plan, t[i:], both[i:])
        if not evaluation.feasible:
            self.last_limit = evaluation.worst.describe()
            raise refusal(evaluation, self.config.retime)

    def _slowest_join(self, g: Goal, t_s: float, k_s: int, shape: Any, d_plan: np.ndarray,
                      start: float, t_first: float, notes: list[str]) -> GoalReport:
        """A point to reach at t_first whose join breaks a limit (``retime``): the shortest
        join within the limits, its duration doubled, then bisected to JOIN_RTOL (a join
        from a motion bulges more the longer it is: a longer one may fail otherwise)."""
        D = t_first - t_s

        def attempt(factor: float, commit: bool) -> GoalReport | None:
            shift = start + self.dt * self.grid_ceil((factor - 1.0) * D)
            try:
                return self._try(g, t_s, k_s, shape, d_plan, shift=shift, transition=None,
                                 notes=list(notes), commit=commit)
            except GoalError:       # a limit, or a longer join the solver cannot follow
                return None

        lo, hi = 1.0, 2.0
        while attempt(hi, commit=False) is None:
            lo, hi = hi, 2.0 * hi
            if hi > MAX_JOIN_FACTOR:
                raise LimitError(f'even a join {lo:g} times longer ({lo * D:.4g} s) needs '
                                 f'more than the machine has: {self.last_limit}')
        while hi - lo > JOIN_RTOL * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if attempt(mid, commit=False) is not None else (mid, hi)
        report = attempt(hi, commit=True)
        return replace(report, note=f'retimed: reaches the point {hi * D:.4g} s after the '
                                    f'splice (asked {D:.4g} s); ' + report.note)

    def _matches(self, d_plan: np.ndarray, d_first: np.ndarray) -> bool:
        tol = self.config.match_tol
        return bool(np.all(np.abs(d_plan - d_first) <= tol * (1.0 + np.abs(d_first))))

    def _transition_guess(self, d_plan: np.ndarray, y_first: np.ndarray) -> float:
        accel = self.config.transition_accel
        if self.under_way:
            # when the steady motion passes the first point, and time to make up the
            # distance across the motion (a point behind the vehicle: the shortest
            # transition, which the solver will likely refuse: it cannot wait there)
            gap, v = y_first - d_plan[0], d_plan[1]
            T_pass = float(gap @ v) / float(v @ v)
            across = float(np.max(np.abs(gap - v * T_pass)))
            T = max(self.config.transition_time, T_pass, math.sqrt(6.0 * across / accel))
            return self.dt * math.ceil(T / self.dt)
        dist = float(np.max(np.abs(y_first - d_plan[0]) + np.abs(d_plan[1])))
        # a rest-to-rest join of length T over a distance D peaks near 3 D / T^2 .. 6 D / T^2
        T = math.sqrt(6.0 * dist / accel)
        return max(self.config.transition_time, self.dt * math.ceil(T / self.dt))

    def _try(self, g: Goal, t_s: float, k_s: int, shape: Any, d_plan: np.ndarray, *,
             shift: float, transition: float | None, notes: list[str],
             blend_to: float | None = None, commit: bool = True) -> GoalReport:
        """Build the spliced plan, solve it through the goal, accept it or raise.
        ``blend_to``: join the goal where it is at that time (not at its first point)."""
        cfg = self.config
        single = len(g.time_from_start) == 1
        goal_traj = Shifted(shape, shift)
        t_first = goal_traj.t0
        t_end = t_first if single else goal_traj.t_end
        if transition == 0.0:               # continues the plan: no bridge
            starts, pieces = [t_s], [goal_traj]
        elif blend_to is not None:
            starts = [t_s, blend_to]
            pieces = [Join(t_s, d_plan, blend_to, derivatives_at(goal_traj, blend_to,
                                                                 JOIN_ORDER)), goal_traj]
        else:
            d_goal = np.zeros_like(d_plan)
            if single or rest_at(shape, shape.t0):
                # to rest there (to the 8th derivative; a goal that leaves rest joins it
                # C4, as at a start): its 5th..8th derivatives at the start are those of its
                # departure, which a Join would carry back over the whole transition as
                # swings of the inputs before the goal has begun
                d_goal[0] = g.positions[0]
            else:
                d_goal[:] = derivatives_at(shape, shape.t0, JOIN_ORDER)
            starts = [t_s, t_first]
            pieces = [Join(t_s, d_plan, t_first, d_goal), goal_traj]
        # the end's rates from the shape itself (the shifted time may round past its end)
        d_end = derivatives_at(shape, shape.t0 if single else shape.t_end, 1)
        if moving(d_end[1], d_end[0]):           # ends in motion: continued straight
            starts, pieces = starts + [t_end], pieces + [Steady(d_end[0], d_end[1], t0=t_end)]
            notes.append(f'continues at {np.round(d_end[1], 6).tolist()}/s after its end')
        elif not self.can_rest:
            raise GoalError(f'it ends at rest, but {self.model.name} cannot rest (no static '
                            'equilibrium within its margins): end it in steady motion')
        plan = self.plan.spliced(t_s, starts, pieces)
        k_start = min(k_s, self.k_last)
        k_goal_end = self.grid_ceil(t_end + cfg.settle)
        k_end = max(k_s + self.n_window, k_goal_end)
        k_end = min(k_end, k_start + self.grid_ceil(cfg.check_horizon))
        report, rows = self._solve(plan, k_start, k_end)
        if not report.ok:
            raise GoalError(f'the solver cannot follow it: {report.message}')
        if cfg.limits is not None:
            self._check_limits(plan, k_s, k_start, rows)
        if transition:
            notes.append(f'its first point (time_from_start {g.time_from_start[0]:g} s) is '
                         f'not where the plan is: transition of {transition:.3g} s inserted')
        if k_goal_end > k_end:
            notes.append(f'checked up to t={k_end * self.dt:.6g} s only (check_horizon)')
        if not commit:
            return GoalReport(t_splice=t_s, t_first=t_first, t_end=t_end, transition=None,
                              delay=0.0, note='', check=report)
        self.plan = plan
        keep = min(len(rows), max(k_s - k_start, 0) + self.n_window)
        self._commit(k_start, rows[:keep], keep_from=self.k_root)
        delay = shift - (g.start if g.start is not None else 0.0) if transition is not None \
            else 0.0
        return GoalReport(t_splice=t_s, t_first=t_first, t_end=t_end,
                          transition=transition or None, delay=float(delay),
                          note='; '.join(notes) or 'joined', check=report)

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
