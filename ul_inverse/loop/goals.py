"""Goals as the feedforward receives them: checked, and turned into a trajectory.

A goal is the content of a trajectory_msgs/JointTrajectory of the model's outputs (names,
times from start, positions and optionally velocities and accelerations, a start time);
``check_goal`` refuses what cannot be followed with a one-line ``GoalError`` that names the
point and the field, and ``goal_shape`` is the motion it describes (on time_from_start).
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.files import MAX_OUTPUT_VALUE
from ..core.sampled import Sampled
from ..core.trajectory import Hold

MAX_GOAL_TIME = 1e7         # s (~4 months): a longer time_from_start is refused
END_REST_TOL = 1e-10        # last rates this small relative to the column's peak: at rest


class GoalError(ValueError):
    """A goal that cannot be followed; the message says why (one line)."""


@dataclass(frozen=True)
class Goal:
    """A desired-output trajectory as received (trajectory_msgs/JointTrajectory content).

    names: output names; time_from_start (N,) s; positions (N, m); velocities and
    accelerations (N, m) or None; start: planner time of header.stamp, None for "now".
    """
    names: tuple[str, ...]
    time_from_start: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    start: float | None = None


def check_goal(goal: Goal, output_names: Sequence[str], *, moving_end: bool = False) -> Goal:
    """The goal with its columns in the model's output order; GoalError if unusable.
    ``moving_end``: the last point may be in motion (a vehicle; accelerations 0 there)."""
    outputs = tuple(output_names)
    names = _checked_names(goal.names, outputs)
    t = _checked_times(goal.time_from_start)
    order = [names.index(n) for n in outputs]
    cols = {what: _checked_column(getattr(goal, what), what, t.size, names, order)
            for what in ('positions', 'velocities', 'accelerations')}
    if cols['positions'] is None:
        raise GoalError('the points have no positions')
    if cols['accelerations'] is not None and cols['velocities'] is None:
        raise GoalError('accelerations given without velocities')
    for what in ('accelerations',) if moving_end else ('velocities', 'accelerations'):
        if cols[what] is not None and not _zero_within_rounding(cols[what]):
            if moving_end:
                raise GoalError('the last point must be in steady motion (accelerations 0): '
                                'the plan continues it at its final velocity')
            raise GoalError(f'the last point must be at rest ({what} 0): the plan holds it')
    if goal.start is not None and not math.isfinite(goal.start):
        raise GoalError('header.stamp is not a finite time')
    return Goal(names=outputs, time_from_start=t, positions=cols['positions'],
                velocities=cols['velocities'], accelerations=cols['accelerations'],
                start=goal.start)


def _checked_names(given: Sequence[str], outputs: tuple[str, ...]) -> tuple[str, ...]:
    """The goal's joint names: each of the model's outputs once, in any order."""
    names = tuple(given)
    if not names:
        raise GoalError(f'joint_names is empty (expected the outputs {", ".join(outputs)})')
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise GoalError(f'joint_names lists {dup!r} twice')
    if set(names) != set(outputs):
        raise GoalError(f'joint_names [{", ".join(names)}] are not the outputs of the model '
                        f'[{", ".join(outputs)}]')
    return names


def _checked_times(time_from_start) -> np.ndarray:
    """time_from_start: finite, from 0 or later, strictly increasing, within MAX_GOAL_TIME."""
    t = np.asarray(time_from_start, dtype=float).ravel()
    if t.size == 0:
        raise GoalError('the goal has no points')
    if not np.all(np.isfinite(t)):
        raise GoalError('time_from_start is not finite')
    if t[0] < 0:
        raise GoalError(f'time_from_start must not be negative (point 0: {t[0]:g} s)')
    if t[-1] > MAX_GOAL_TIME:
        raise GoalError(f'time_from_start {t[-1]:g} s is beyond {MAX_GOAL_TIME:g} s')
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise GoalError(f'time_from_start must be strictly increasing (point {i}: '
                        f'{t[i]:g} s after {t[i - 1]:g} s)')
    return t


def _checked_column(arr, what: str, points: int, names: tuple[str, ...],
                    order: list[int]) -> np.ndarray | None:
    """One of positions/velocities/accelerations: a finite value of sane size per joint name
    and point, its columns put in the model's output order (None when not given)."""
    if arr is None:
        return None
    arr = np.asarray(arr, dtype=float)
    if arr.shape != (points, len(names)):
        raise GoalError(f'{what} has shape {arr.shape}, expected ({points}, {len(names)}) '
                        '(one value per joint name and point)')
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = bad[0]
        raise GoalError(f'point {i}: {what} of {names[j]!r} is {arr[i, j]} (not finite)')
    big = np.argwhere(np.abs(arr) > MAX_OUTPUT_VALUE)
    if big.size:
        i, j = big[0]
        raise GoalError(f'point {i}: {what} of {names[j]!r} is {arr[i, j]:g}, beyond '
                        f'+-{MAX_OUTPUT_VALUE:g} (far out of any working range)')
    return arr[:, order]


def _zero_within_rounding(column: np.ndarray) -> bool:
    """The last row of ``column`` is 0 within what evaluating a curve leaves of it (a dense
    goal sampled from a curve that comes to rest ends with rates like 1e-13)."""
    scale = np.max(np.abs(column), axis=0)
    return bool(np.all(np.abs(column[-1]) <= END_REST_TOL * scale))


def goal_shape(goal: Goal, free_ends: bool = False) -> Any:
    """The goal's points as a trajectory on time_from_start (before any shift).

    One point: held there. Otherwise the samples as ``solve`` reads a trajectory file
    (``Sampled``: the smoothest C4 curve through them within their rounding; an end whose
    velocities and accelerations are 0 is at rest to the 4th derivative). Positions only:
    at rest at both ends, unless ``free_ends`` (a vehicle)."""
    t, y = goal.time_from_start, goal.positions
    if len(t) == 1:
        return Hold(y[0], t0=t[0])
    return Sampled(t, y, goal.velocities, goal.accelerations,
                   rest_ends=goal.velocities is None and not free_ends)


def goal_digest(msg: Any) -> str:
    """A short digest of a goal message's content (names, stamp, times, values), from an
    rclpy message or any decoded one: the feedforward's status names the last goal by it,
    so that a sender (or a bag's reader) can see whether that goal was taken."""
    def ns(t: Any) -> int:
        return int(t.sec) * 1_000_000_000 + int(t.nanosec)
    h = hashlib.sha1()
    h.update(repr(([str(n) for n in msg.joint_names], ns(msg.header.stamp))).encode())
    for p in msg.points:
        h.update(repr((ns(p.time_from_start), [float(x) for x in p.positions],
                       [float(x) for x in p.velocities],
                       [float(x) for x in p.accelerations])).encode())
    return h.hexdigest()[:12]
