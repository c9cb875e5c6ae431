"""Goals against what the machine can give: checked on the solved plan, retimed on request.

The feedforward and the plant read the same ``Limits`` (``core/limits.py``): the node
setting ``limits_file`` names a limits file; empty, the system's shipped
``config/limits/<system>.yaml`` (none for a model without one); ``none``, no limits.

The feedforward plans within the limits less ``feedback_reserve`` (``with_reserve``): the
plant's feedback needs room above the feedforward, or a plan that runs along a limit
saturates the drives at the first disturbance.

* ``check_plan``: the rows the planner solved for a new goal (from its splice on) against
  the limits, as ``retime`` checks a solved motion (``limits.evaluate``: inputs, their
  rates by differences on the grid, the margins with their safety); a goal that breaks one
  is refused with ``LimitError`` naming the limit, its value and when.
* ``fit_goal`` (setting ``retime``): before the goal is spliced, its shape is retimed
  (``core/retime.retime``: the shortest time law within the limits, solved and checked;
  unchanged when it is within them already) and becomes a goal of samples every
  ``GOAL_SPACING`` (positions, velocities and accelerations of the retimed motion, the
  same start stamp and first time), so that it is spliced like any goal. A vehicle's goal
  is retimed through its velocity (the limits' ``retime.rate_outputs``): the same speeds,
  more slowly. A path no timing can make feasible is refused with the reason.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.files import InputError
from ..core.limits import Evaluation, Limits, default_limits, evaluate, load_limits
from ..core.problem import Problem
from ..core.quasistatic import margin_reference
from ..core.retime import PathInfeasible, RetimeOptions, Retiming, retime
from .goals import Goal, GoalError, goal_shape

NO_LIMITS = 'none'          # limits_file: no limits at all
GOAL_SPACING = 0.01         # s, samples of a retimed goal
RETIME_DT = 0.01            # s, solver step of the retiming search (checked again on the
                            # planner's grid when the goal is spliced)


class LimitError(GoalError):
    """A goal (or its transition) that needs more than the limits allow."""


def node_limits(model, spec: str) -> Limits | None:
    """The limits a node applies: ``spec`` is the ``limits_file`` setting (module
    docstring). None when there are none; InputError naming the file."""
    spec = (spec or '').strip()
    if spec.lower() == NO_LIMITS:
        return None
    limits = load_limits(spec, model) if spec else default_limits(model)
    if not (limits.inputs or limits.rates or limits.margins):
        return None
    return limits


def saturation_phrase(limits: Limits | None) -> str:
    """What the plant saturates, for its start-up line."""
    if limits is None or not limits.inputs:
        return 'inputs not limited'
    return 'inputs saturated at ' + ', '.join(
        f'{name} [{lo:g}, {hi:g}]' for name, (lo, hi) in limits.inputs.items())


def newly_saturated(names, counts, counts_before, limits: Limits | None) -> str | None:
    """The plant's status message when inputs saturated since the last status (their
    saturated-step counts grew), else None."""
    cut = [name for name, now, then in zip(names, counts, counts_before) if now > then]
    if not cut:
        return None
    return (f'inputs saturated since the last status: {", ".join(cut)} (at the limits of '
            f'{limits.where if limits is not None else "?"})')


def with_reserve(limits: Limits | None, share: float) -> Limits | None:
    """The limits the feedforward plans within: each input range narrowed by ``share`` of
    its span at both ends and each rate limit by ``share`` of it, so that the plant's
    feedback has that much left before it saturates (the plant keeps the full limits)."""
    if limits is None or share <= 0:
        return limits
    inputs = {name: (lo + share * (hi - lo), hi - share * (hi - lo))
              for name, (lo, hi) in limits.inputs.items()}
    rates = {name: (1.0 - share) * r for name, r in limits.rates.items()}
    return replace(limits, inputs=inputs, rates=rates,
                   where=f'{limits.where} less {100 * share:g} % for the feedback')


@dataclass(frozen=True)
class PlanRows:
    """Solved rows on the planner's grid, in the form ``limits.evaluate`` reads."""
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    a: np.ndarray
    success: bool = True


class _Span:
    """A trajectory seen over [t0, t_end] only (the plan holds its ends outside)."""

    def __init__(self, traj, t0: float, t_end: float):
        self.traj, self.t0, self.t_end, self.m = traj, float(t0), float(t_end), traj.m

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        return self.traj.derivative(t, order)


def check_plan(problem: Problem, limits: Limits, plan, t: np.ndarray, rows: np.ndarray
               ) -> Evaluation:
    """The rows (at the times t, on the planner's grid) of ``plan`` against the limits."""
    L = problem.sym.layout
    solved = PlanRows(t=t, q=rows[:, L.q], v=rows[:, L.v], u=rows[:, L.u], a=rows[:, L.w])
    static = margin_reference(problem, _Span(plan, t[0], t[-1]), limits) \
        if limits.needs_static else None
    return evaluate(problem, solved, limits, static=static)


def refusal(evaluation: Evaluation, retiming: bool) -> LimitError:
    """The one-line refusal of a goal whose plan breaks a limit."""
    hint = '' if retiming else ' (retime:=true would slow it down to fit)'
    return LimitError(f'it needs more than the machine has: {evaluation.worst.describe()}'
                      f'{hint}')


@dataclass(frozen=True)
class Fitted:
    """A goal as it will be followed: ``goal`` (the given one, or its retimed samples),
    ``retiming`` (None when it was not looked at) and a note for the status."""
    goal: Goal
    retiming: Retiming | None = None

    @property
    def changed(self) -> bool:
        return self.retiming is not None and self.retiming.changed

    @property
    def note(self) -> str:
        r = self.retiming
        if r is None or not r.changed:
            return ''
        active = '; '.join(c.describe() for c in r.active[:2])
        return (f'retimed to {r.duration:.4g} s (given {r.original_duration:.4g} s: '
                f'{r.original.worst.describe()}; now tightest: {active})')


def fit_goal(problem: Problem, limits: Limits, goal: Goal, *, free_ends: bool,
             method: str) -> Fitted:
    """The goal retimed to the limits (module docstring); GoalError if no timing helps."""
    if len(goal.time_from_start) < 2:
        return Fitted(goal)            # a point to hold: its transition is checked later
    shape = goal_shape(goal, free_ends=free_ends)
    options = RetimeOptions(dt=RETIME_DT, method=method, spacing=GOAL_SPACING, orders=3)
    try:
        out = retime(problem, shape, limits, options)
    except (PathInfeasible, InputError) as exc:
        raise LimitError(str(exc)) from None
    if not out.changed:
        return Fitted(goal, out)
    s = out.samples
    return Fitted(Goal(names=tuple(s.names), time_from_start=s.t, positions=s.y,
                       velocities=s.yd, accelerations=s.ydd, start=goal.start), out)
