"""Property-based tests of the goal path, JointTrajectory -> desired outputs -> plan:
whatever a sender puts in a desired_outputs message, the feedforward either takes it (and
everything it would publish is finite) or refuses it with one clear line; no other
exception ever escapes, and a refused goal leaves the plan as it was.

The path is the node's own: ``messages.goal_from_msg`` (message -> Goal), then
``Planner.submit`` (``online.check_goal``, then the solve that checks the motion)."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.files import MAX_OUTPUT_VALUE
from ul_inverse.loop.goals import GoalError
from ul_inverse.loop.planner import Planner, PlannerConfig

trajectory_msgs = pytest.importorskip('trajectory_msgs.msg')
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from ul_inverse.ros import messages as msgs  # noqa: E402

SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
NS = 1_000_000_000
AXIS = msgs.TimeAxis.make(0.0, 0.01)
# a small, quick planner: two_mass (one output, s), 10 ms steps, a 0.5 s window
CONFIG = PlannerConfig(dt=0.01, horizon=0.5, check_horizon=5.0)

VALUES = st.one_of(
    st.floats(-10.0, 10.0),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e20, 5e-324, 0.0]))
NAMES = st.one_of(
    st.just(['s']),
    st.lists(st.sampled_from(['s', 'x', 'y', '', 'S', 's ', 'x1']), max_size=3))
TIMES = st.one_of(
    st.tuples(st.integers(0, 20), st.integers(0, NS - 1)),
    st.tuples(st.integers(0, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1)))


@st.composite
def points(draw, width: int):
    """A point whose arrays have ``width`` entries, mostly; sometimes ragged or empty."""
    def array(optional: bool):
        n = draw(st.one_of(st.just(width), st.integers(0, width + 2)) if not optional else
                 st.one_of(st.just(0), st.just(width), st.integers(0, width + 2)))
        return draw(st.lists(VALUES, min_size=n, max_size=n))
    p = JointTrajectoryPoint()
    p.positions = array(False)
    p.velocities = array(True)
    p.accelerations = array(True)
    sec, nanosec = draw(TIMES)
    p.time_from_start.sec, p.time_from_start.nanosec = sec, nanosec
    return p


@st.composite
def trajectories(draw):
    msg = JointTrajectory()
    msg.joint_names = draw(NAMES)
    width = draw(st.one_of(st.just(len(msg.joint_names)), st.integers(0, 4)))
    msg.points = draw(st.lists(points(width), max_size=5))
    if draw(st.booleans()):
        msg.header.stamp.sec, msg.header.stamp.nanosec = draw(TIMES)
    return msg


@pytest.fixture(scope='module')
def problem():
    return Problem(get_model('two_mass'))


def planner_for(problem) -> Planner:
    return Planner(problem, CONFIG, t_now=0.0)


def all_finite(planner: Planner) -> bool:
    _, rows = planner.window(0.0)
    return bool(np.all(np.isfinite(rows)))


def submit_message(planner: Planner, msg, t_now: float = 0.0):
    """The node's path for one message: the report, or the GoalError it was refused with."""
    try:
        try:
            goal = msgs.goal_from_msg(msg, AXIS)
        except GoalError as exc:
            planner.refused(exc)
            raise
        return planner.submit(goal, t_now)
    except GoalError as exc:
        return exc


def assert_one_line(exc: GoalError) -> None:
    text = str(exc)
    assert text and '\n' not in text and len(text) < 400, text


@SETTINGS
@given(msg=trajectories())
def test_any_desired_outputs_message_is_taken_or_refused_in_one_line(problem, msg):
    planner = planner_for(problem)
    before = planner.window(0.0)[1].copy()
    result = submit_message(planner, msg)
    if isinstance(result, GoalError):
        assert_one_line(result)
        assert np.array_equal(planner.window(0.0)[1], before)     # the plan as it was
        assert planner.counters.goals_refused == 1
    else:
        assert planner.counters.goals_accepted == 1
    assert all_finite(planner)


@SETTINGS
@given(values=st.lists(VALUES, min_size=1, max_size=4),
       times=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=4))
def test_non_finite_or_huge_values_are_never_planned(problem, values, times):
    n = min(len(values), len(times))
    goal = msgs.goal_msg(['s'], times[:n], np.array(values[:n])[:, None])
    planner = planner_for(problem)
    result = submit_message(planner, goal)
    if isinstance(result, GoalError):
        assert_one_line(result)
    else:
        assert all(math.isfinite(v) and abs(v) <= MAX_OUTPUT_VALUE for v in values[:n])
    assert all_finite(planner)


@pytest.mark.parametrize('times, value, match', [
    ([1.0], 1e20, r"point 0: positions of 's' is 1e\+20, beyond \+-1e\+07"),
    ([1.0], -1e300, r"point 0: positions of 's' is -1e\+300, beyond"),
    ([2.0 ** 31], 1.0, r'time_from_start 2.14748e\+09 s is beyond 1e\+07 s'),
])
def test_values_far_out_of_range_are_refused_by_name(problem, times, value, match):
    goal = msgs.goal_msg(['s'], times, np.array([[value]]))
    with pytest.raises(GoalError, match=match):
        planner_for(problem).submit(msgs.goal_from_msg(goal, AXIS), 0.0)


@pytest.mark.parametrize('names, match', [
    ([], 'joint_names is empty'),
    (['x'], r"joint_names \[x\] are not the outputs of the model \[s\]"),
    (['s', 's'], "joint_names lists 's' twice"),
    (['s', 'x'], r'are not the outputs of the model'),
])
def test_wrong_or_missing_names_are_refused_by_name(problem, names, match):
    goal = msgs.goal_msg(names, [1.0], np.ones((1, len(names))))
    with pytest.raises(GoalError, match=match):
        planner_for(problem).submit(msgs.goal_from_msg(goal, AXIS), 0.0)


@pytest.mark.parametrize('times, match', [
    ([1.0, 0.5], r'strictly increasing \(point 1: 0.5 s after 1 s\)'),
    ([1.0, 1.0], r'strictly increasing \(point 1: 1 s after 1 s\)'),
])
def test_unsorted_or_repeated_times_are_refused(problem, times, match):
    goal = msgs.goal_msg(['s'], times, np.zeros((2, 1)))
    with pytest.raises(GoalError, match=match):
        planner_for(problem).submit(msgs.goal_from_msg(goal, AXIS), 0.0)


def test_an_empty_goal_is_refused(problem):
    msg = JointTrajectory()
    msg.joint_names = ['s']
    with pytest.raises(GoalError, match='the goal has no points'):
        planner_for(problem).submit(msgs.goal_from_msg(msg, AXIS), 0.0)


def test_ragged_points_are_refused_with_the_point(problem):
    goal = msgs.goal_msg(['s'], [0.5, 1.0], np.zeros((2, 1)))
    goal.points[1].positions = [0.0, 1.0]
    with pytest.raises(GoalError, match=r'point 1: 2 positions for 1 joint names'):
        msgs.goal_from_msg(goal, AXIS)


def take(problem, points):
    """(seconds, planner, report): a goal of ``points`` samples of one 10 s motion, from the
    message to the checked plan."""
    t = np.linspace(0.0, 10.0, points)
    y = 0.2 * np.sin(t)[:, None]
    planner = Planner(problem, PlannerConfig(dt=0.001, horizon=1.0), t_now=0.0)
    tic = time.perf_counter()
    report = planner.submit(msgs.goal_from_msg(msgs.goal_msg(['s'], t, y), AXIS), 0.0)
    return time.perf_counter() - tic, planner, report


def test_a_goal_of_100000_points_is_taken_in_time_linear_in_its_points(problem):
    """Against a baseline of the same run (the same motion in 10000 points, the median of
    three): measured 2.0-2.2 s against 0.16 s, 12.6-13.6x for 10x the points (and 11-13 s
    on a loaded machine, where the baseline slows down alike); bound 40x."""
    baseline = float(np.median([take(problem, 10_000)[0] for _ in range(3)]))
    elapsed, planner, report = take(problem, 100_000)
    print(f'100000 points: taken in {elapsed:.2f} s, 10000 in {baseline:.3f} s, '
          f'{report.check.steps} steps checked')
    assert elapsed <= 40 * baseline
    assert all_finite(planner) and planner.counters.goals_accepted == 1


# --- the overhead crane: a rope can only pull ----------------------------------------------

@pytest.fixture(scope='module')
def crane():
    return Problem(get_model('overhead_crane'))


def test_a_drop_faster_than_gravity_is_refused_and_the_plan_kept(crane):
    planner = Planner(crane, PlannerConfig(dt=0.001, horizon=0.5, check_horizon=5.0),
                      t_now=0.0)
    y0 = planner.start_outputs
    ok = msgs.goal_msg(['x', 'y', 'z'], [2.0], (y0 + [0.5, 0.0, -0.5])[None, :])
    planner.submit(msgs.goal_from_msg(ok, AXIS), 0.0)
    before = planner.window(0.0)[1].copy()
    # then 1.5 m down in 0.5 s: more than 9.81 m/s^2 downwards, the rope would go slack
    drop = msgs.goal_msg(['x', 'y', 'z'], [0.5], (y0 + [0.5, 0.0, -1.5])[None, :])
    with pytest.raises(GoalError, match='the solver cannot follow it: infeasible at t=.* '
                                        'slack rope'):
        planner.submit(msgs.goal_from_msg(drop, AXIS), 2.5)     # once at rest there
    assert np.array_equal(planner.window(0.0)[1], before)
    assert planner.counters.goals_refused == 1 and planner.counters.goals_accepted == 1
