"""The action's feedback when the plant lags its clock: outputs that arrive stamped well
in the past are compared with the plan made for their time (the planner keeps 2 s of the
plan's past, ``planner.PAST_KEPT``); outputs older than that are not compared, and the
feedback then carries the plan at the present alone. Either way the feedback keeps coming.
Driven by the real ``ros2 action send_goal --feedback``; the lagging plant is
``late_outputs.py`` (at rest at 0, stamps LAG seconds old)."""
import sys
from pathlib import Path

import pytest

from ul_inverse.loop.planner import PAST_KEPT
from ul_inverse.loop.processes import Loop

from ros2_tools import require_interfaces, require_ros2
from test_ros_action import feedbacks, goal, send

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCRIPT = Path(__file__).with_name('late_outputs.py')


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    require_ros2()
    require_interfaces()
    with Loop(tmp_path_factory.mktemp('action_late')) as lp:
        lp.start('feedforward', ['feedforward', 'two_mass'])
        assert lp.wait_for_log('feedforward', 'holding', 120), lp.tail('feedforward')
        yield lp


def lagging_plant(loop, lag: float):
    proc = loop.start_command('late', [sys.executable, str(SCRIPT), str(lag)])
    assert proc.wait_for_line(lambda line: 'publishing' in line, 60) is not None, \
        '\n'.join(proc.lines())
    return proc


def stamp(f) -> float:
    return f['stamp']['sec'] + f['stamp']['nanosec'] * 1e-9


def test_outputs_a_second_late_are_compared_with_the_plan_for_their_time(loop):
    lagging_plant(loop, 1.0)
    try:
        out = send(loop, goal(0.3, 3))
    finally:
        loop.stop('late')
    text = out.stdout + out.stderr
    assert 'SUCCEEDED' in text, text[-2000:] + loop.tail('feedforward')
    fb = feedbacks(text)
    measured = [f for f in fb if f['actual']]
    # (before the plan's past was kept, none came: the 1 s old outputs were off the plan)
    assert len(measured) >= 10, (len(fb), len(measured), text[-1500:])
    for f in measured:
        assert f['actual'] == [0.0]
        assert abs(f['error'][0] - (f['actual'][0] - f['desired'][0])) < 1e-12
    # the stamps are the outputs' (at least 1 s behind the plan's present): the plan there
    # was the one before the goal, s = 0, for the first second after the goal's start. Its
    # first point is 3 s after the start (time_from_start -3 at the start), so an output
    # fed back before time_from_start -2 is from before the start, however late the first
    # feedback came (on a busy machine it came 0.2 s after the start; counting the second
    # from then, outputs from after the start were counted in, and the test failed)
    present = [f['time_from_start'] for f in measured]
    # (at rest at s = 0 to rounding: the planner's rest after an earlier goal of this
    # module's loop came as -2e-170 m once, beside two copies of the suite)
    early = [f for f, tp in zip(measured, present) if tp < -3.0 + 1.0 - 0.02]
    assert early and all(abs(f['desired'][0]) <= 1e-12 for f in early), \
        [(f['time_from_start'], f['desired']) for f in early]
    late = [f for f, tp in zip(measured, present) if tp > -1.0]
    assert late and any(f['desired'][0] > 0.0 for f in late), late[-3:]
    # and the stamps advance with the present, 1 s behind it
    span = stamp(measured[-1]) - stamp(measured[0])
    assert abs(span - (present[-1] - present[0])) < 0.25, (span, present[0], present[-1])


def test_outputs_older_than_the_kept_plan_leave_the_feedback_to_the_plan(loop):
    lag = PAST_KEPT + 3.0
    lagging_plant(loop, lag)
    try:
        out = send(loop, goal(0.0, 2, goal_tolerance=[0.02], goal_time_tolerance=1.0))
    finally:
        loop.stop('late')
    text = out.stdout + out.stderr
    fb = feedbacks(text)
    assert len(fb) >= 10, text[-1500:]
    assert all(not f['actual'] and not f['error'] for f in fb), fb[:3]
    stamps = [stamp(f) for f in fb]
    times = [f['time_from_start'] for f in fb]
    assert abs((stamps[-1] - stamps[0]) - (times[-1] - times[0])) < 0.25
    assert 'error_code: -5' in text, text[-2000:]         # GOAL_TOLERANCE_VIOLATED
    assert 'before the plan kept' in text, text[-2000:]
