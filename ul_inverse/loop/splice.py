"""Goals spliced into the planner's desired outputs (``GoalSplicing``, a part of ``Planner``).

``submit(goal, t)`` splices a new goal into gamma at the splice time t_s (a grid time:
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

Vehicles (a planner under way: see planner.py) hold steady straight motion. A goal may then
end in motion (it is continued at its final velocity, accelerations 0 there) or at rest (only
where the model can rest: ``analysis.can_rest``; the aircraft cannot), and a goal of
positions only is the curve through them as ``solve`` reads a file (free ends, not at
rest). A vehicle cannot wait for a goal: one whose first point is "now" but not exactly
where the plan is is first blended into as it runs (a Join to where the goal is
``transition_time`` later), and a transition is timed from when the steady motion passes the
first point.

``GoalSplicing`` holds the planner's goal methods; it uses the planner's grid, rows and
solves (``Planner``: ``plan``, ``_solve``, ``_commit``, ``grid_ceil``, ``row``), so it is not
used on its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..core.trajectory import (JOIN_ORDER, Join, Piecewise, Shifted, Steady, derivatives_at,
                               rest_at)
from .goal_limits import Fitted, LimitError, check_plan, fit_goal, refusal
from .goals import Goal, GoalError, check_goal, goal_shape
from .window import WindowReport

MIN_JOIN = 0.02             # s, a first point closer than this to t_s counts as "now"
MATCH_TOL = 1e-6            # a first point this close (derivatives 0..2) continues the plan
TRANSITION_ACCEL = 0.5      # output units/s^2: longer transitions for larger distances
TRANSITION_TRIES = 4        # doublings of the transition time before the goal is refused
SETTLE = 0.5                # s, solved past a goal's last point when it is checked
MAX_JOIN_FACTOR = 64.0      # retime: the longest join to a point, in times the one asked
JOIN_RTOL = 0.02            # retime: the join's duration is bisected to this share
MOVING_TOL = 1e-9           # output rates above this (relative): in motion


def moving(velocity: np.ndarray, scale: np.ndarray | None = None) -> bool:
    """Output rates that are not zero (relative to 1 + |outputs|)."""
    ref = 1.0 + (np.max(np.abs(scale)) if scale is not None else 0.0)
    return bool(np.any(np.abs(np.asarray(velocity, float)) > MOVING_TOL * ref))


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


class GoalSplicing:
    """The goal methods of ``Planner`` (module docstring)."""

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

    def _pieces(self, g: Goal, t_s: float, shape: Any, goal_traj: Shifted, d_plan: np.ndarray,
                transition: float | None, blend_to: float | None) -> tuple[list, list]:
        """The new plan's pieces from ``t_s`` (and their start times): the goal alone when it
        continues the plan; else a Join from the plan's derivatives ``d_plan`` to the goal,
        at ``blend_to`` or at its first point."""
        if transition == 0.0:               # continues the plan: no bridge
            return [t_s], [goal_traj]
        if blend_to is not None:
            return [t_s, blend_to], [Join(t_s, d_plan, blend_to,
                                          derivatives_at(goal_traj, blend_to, JOIN_ORDER)),
                                     goal_traj]
        d_goal = np.zeros_like(d_plan)
        if len(g.time_from_start) == 1 or rest_at(shape, shape.t0):
            # to rest there (to the 8th derivative; a goal that leaves rest joins it
            # C4, as at a start): its 5th..8th derivatives at the start are those of its
            # departure, which a Join would carry back over the whole transition as
            # swings of the inputs before the goal has begun
            d_goal[0] = g.positions[0]
        else:
            d_goal[:] = derivatives_at(shape, shape.t0, JOIN_ORDER)
        return [t_s, goal_traj.t0], [Join(t_s, d_plan, goal_traj.t0, d_goal), goal_traj]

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
        starts, pieces = self._pieces(g, t_s, shape, goal_traj, d_plan, transition, blend_to)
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
