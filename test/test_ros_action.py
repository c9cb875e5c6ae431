"""The action ~/follow_outputs of the feedforward, driven by the real ``ros2 action
send_goal --feedback`` (and an rclpy client in its own process, to cancel), with the plant
closing the loop on the wall clock: an accepted goal gets feedback at >= 10 Hz (by its
stamps; on a busy machine, scaled by the share of its rate the control got meanwhile) and
a result; a goal the feedforward cannot follow is rejected, its reason in the
log and the status; a goal replaced by a newer one gets an aborted result naming it; a
cancelled goal comes to rest and ends CANCELED."""
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ul_inverse.loop.processes import Loop
from ul_inverse.paths import config_dir

from ros2_tools import ROS2, echo_once, require_interfaces, require_ros2, ros2, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ACTION = '/feedforward/follow_outputs'
TYPE = 'ul_inverse_interfaces/action/FollowOutputs'
STATUS_EXECUTING, STATUS_CANCELED, STATUS_ABORTED = 2, 5, 6     # action_msgs/GoalStatus
# the feedforward's control rate [Hz], as the node reads it (config/two_mass.yaml)
PUBLISH_RATE = float(yaml.safe_load((config_dir() / 'two_mass.yaml').read_text())
                     ['/**']['ros__parameters']['publish_rate'])


def goal(to: float, seconds: int, names=('s',), **extra) -> str:
    g = {'trajectory': {'joint_names': list(names),
                        'points': [{'positions': [to], 'time_from_start': {'sec': seconds}}]},
         **extra}
    return yaml.safe_dump(g, default_flow_style=True).strip()


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    require_ros2()
    require_interfaces()
    with Loop(tmp_path_factory.mktemp('action')) as lp:
        lp.start('feedforward', ['feedforward', 'two_mass'])
        lp.start('plant', ['plant', 'two_mass'])
        for name, text in (('feedforward', 'holding'), ('plant', 'start at outputs')):
            assert lp.wait_for_log(name, text, 120), lp.tail(name)
        yield lp


def send(loop, goal_yaml, timeout=120):
    return ros2(loop, 'action', 'send_goal', '--feedback', ACTION, TYPE, goal_yaml,
                timeout=timeout)


def feedbacks(text):
    """The feedback messages in send_goal's output, as dicts."""
    out = []
    for chunk in text.split('Feedback:')[1:]:
        body = chunk.split('Result:')[0].split('Goal finished')[0].strip()
        body = body.replace('\n', '\n  ', 0)    # (the first line comes indented by 4)
        lines = body.splitlines()
        if lines:
            lines[0] = lines[0].strip()
        body = '\n'.join(lines)
        try:
            out.append(yaml.safe_load(body))
        except yaml.YAMLError:
            pass
    return [f for f in out if isinstance(f, dict)]


def test_a_goal_gets_feedback_at_10_hz_and_a_result(loop):
    """Feedback comes from the feedforward's 25 Hz timer (ul_inverse/ros/follow.py), in the
    executor of its 200 Hz control: idle, >= 10 Hz; on a busy machine the executor gets
    fewer turns, and the bound is 10 Hz scaled by the share of its 200 Hz ticks the control
    timer got over the same time (the baseline of this run: both timers wait for the same
    executor). Measured idle: 24-25 Hz feedback, the control at 99 % of its rate."""
    before = feedforward_status(loop)
    # 5 s: under load the client's feedback reader may take seconds to match the server
    out = send(loop, goal(0.5, 5, goal_tolerance=[0.02], goal_time_tolerance=3.0))
    after = feedforward_status(loop)
    text = out.stdout + out.stderr
    assert 'Goal accepted' in text, text[-2000:]
    assert 'error_code: 0' in text and 'SUCCEEDED' in text, text[-2000:]
    fb = feedbacks(text)
    assert len(fb) >= 10, text[-1500:] + loop.tail('feedforward')
    stamps = [f['stamp']['sec'] + f['stamp']['nanosec'] * 1e-9 for f in fb]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    control_share = (int(after['published']) - int(before['published'])) / \
        (float(after['t']) - float(before['t'])) / PUBLISH_RATE
    print(f'\nfeedback {rate:.1f} Hz, control at {control_share:.0%} of its rate')
    assert 0.0 < control_share < 1.1, (before, after)
    assert rate >= 10.0 * min(1.0, control_share), (rate, control_share)
    last = fb[-1]
    assert last['output_names'] == ['s'] and len(last['actual']) == 1
    assert abs(last['actual'][0] - last['desired'][0] - last['error'][0]) < 1e-9
    assert abs(last['actual'][0] - 0.5) < 0.02


@pytest.mark.parametrize('bad, reason', [
    (goal(0.5, 2, names=('y',)), 'joint_names [y] are not the outputs'),
    (goal(0.5, 2, goal_tolerance=[0.1, 0.1]), 'goal_tolerance must be empty or 1 numbers'),
    (goal(50.0, 1), 'refused'),     # far beyond the limits in 1 s
])
def test_a_goal_that_cannot_be_followed_is_rejected_with_its_reason(loop, bad, reason):
    out = send(loop, bad)
    assert 'Goal was rejected' in out.stdout + out.stderr, out.stdout[-2000:]
    assert wait_until(lambda: reason in loop.procs['feedforward'].log.read_text(), 10), \
        loop.tail('feedforward')
    status = echo_once(loop, '/feedforward/status', 'diagnostic_msgs/msg/DiagnosticArray')
    assert 'goal refused' in status and 'value: refused' in status, status[-2000:]


def goal_states(loop) -> list[int]:
    """The states of the action's goals, from its status topic (``ros2 topic echo``)."""
    out = echo_once(loop, f'{ACTION}/_action/status', 'action_msgs/msg/GoalStatusArray')
    doc = yaml.safe_load(out[out.index('status_list'):].split('---')[0])
    return [int(s['status']) for s in doc['status_list'] or []]


def test_a_goal_replaced_by_a_newer_one_gets_an_aborted_result(loop):
    # 60 s: far longer than the second client takes to start and send on a busy machine
    # (with 6 s the first goal was seen to end before the second came, at load 10)
    first = loop.start_command('first', [ROS2, 'action', 'send_goal', '--feedback', ACTION,
                                         TYPE, goal(1.0, 60)])
    # its own client says so (the feedforward's log may still end with the line of an
    # earlier test's goal while this client starts on a busy machine)
    assert first.wait_for_line(lambda line: 'Goal accepted' in line, 120) is not None, \
        '\n'.join(first.lines())
    # while it runs the goal is EXECUTING (as control_msgs' servers show it)
    assert wait_until(lambda: STATUS_EXECUTING in goal_states(loop), 20), goal_states(loop)
    second = send(loop, goal(0.2, 3))
    assert 'SUCCEEDED' in second.stdout, second.stdout[-2000:]
    first.wait(60)
    out = '\n'.join(first.lines())
    assert 'error_code: -6' in out and 'preempted by goal' in out, out[-2000:]
    assert 'ABORTED' in out


def test_a_cancelled_goal_comes_to_rest_and_ends_canceled(loop):
    script = Path(__file__).with_name('action_cancel.py')
    proc = subprocess.run([sys.executable, str(script), ACTION, goal(1.5, 5), '1.5'],
                          env=loop.env, capture_output=True, text=True, timeout=180)
    assert 'accepted' in proc.stdout and 'cancel answer: 1 canceling' in proc.stdout, \
        proc.stdout + proc.stderr
    assert f'result: status {STATUS_CANCELED} error_code -7 cancelled: at rest' in \
        proc.stdout, proc.stdout + loop.tail('feedforward')
    echoed = echo_once(loop, '/plan', 'trajectory_msgs/msg/JointTrajectory')
    plan = yaml.safe_load(echoed[echoed.index('header:'):].split('---')[0])
    speeds = [abs(v) for p in plan['points'] for v in p['velocities']]
    assert max(speeds) < 1e-6, max(speeds)


def feedforward_status(loop) -> dict:
    """The values of the feedforward's latest ~/status (``ros2 topic echo --once``)."""
    out = echo_once(loop, '/feedforward/status', 'diagnostic_msgs/msg/DiagnosticArray')
    doc = yaml.safe_load(out[out.index('header:'):].split('---')[0])
    return {kv['key']: kv['value'] for kv in doc['status'][0]['values']}


def goals_taken(loop) -> int:
    """The feedforward's count of goals received (its latched ~/status)."""
    return int(feedforward_status(loop)['goals_received'])


def publish(loop, position: float, times: int, frame_id: str = ''):
    """``ros2 topic pub`` of a goal with the default QoS, ``times`` times, 1 s apart. It
    waits for the feedforward's subscription to match its publisher, not for the
    subscription's side of the match: on a busy machine the first copy can come before the
    feedforward has matched it, and is lost (volatile), as for any user of the tool."""
    header = f"header: {{frame_id: '{frame_id}'}}, " if frame_id else ''
    return ros2(loop, 'topic', 'pub', '-t', str(times), '-r', '1', '-w', '1',
                '/desired_outputs', 'trajectory_msgs/msg/JointTrajectory',
                f"{{{header}joint_names: [s], points: [{{positions: [{position}], "
                f"time_from_start: {{sec: 2}}}}]}}")


def test_a_default_publisher_of_goals_gets_no_qos_warning_and_is_heard(loop):
    before = goals_taken(loop)
    out = publish(loop, 0.3, 4)
    said = out.stdout + out.stderr
    assert 'publishing #4' in said, said
    assert 'incompatible' not in said.lower(), said     # (a transient-local reader warns)
    # copies without a send id are goals each: the control for the test below (of 4, the
    # first may be lost before the feedforward matched the publisher; see publish)
    assert wait_until(lambda: goals_taken(loop) >= before + 3, 30), \
        (before, goals_taken(loop), loop.tail('feedforward'))
    assert goals_taken(loop) <= before + 4


def _published_until_taken(loop, position: float, frame_id: str, taken: int) -> None:
    """Three copies with one send id, again until the feedforward has taken ``taken`` goals
    (all three can be lost on a busy machine; see publish)."""
    for _ in range(3):
        publish(loop, position, 3, frame_id=frame_id)
        if wait_until(lambda: goals_taken(loop) >= taken, 10):
            return
    raise AssertionError(f'{frame_id}: not taken after 9 copies\n' + loop.tail('feedforward'))


def test_copies_with_one_send_id_are_taken_once(loop):
    before = goals_taken(loop)
    _published_until_taken(loop, 0.35, 'send-id:0123abcd', before + 1)   # copies of one goal
    _published_until_taken(loop, 0.3, 'send-id:4567ef01', before + 2)    # then another goal
    assert goals_taken(loop) == before + 2, loop.tail('feedforward')
