"""ul-inverse animate: a recorded run becomes a GIF with one frame per 1/fps s (at most
--max-frames), the system told from the bag alone."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from ul_inverse.app import animate
from ul_inverse.app.animation.run import load_run
from ul_inverse.app.animation.scene import build_scene, columns_at, frame_count, frame_times
from ul_inverse.bag import BagWriter, Topic
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.bag.results import write_result_mcap
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

T0 = 1_700_000_000_000_000_000
JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
START, GOAL, MOVE = [0.0, 0.0, -4.0], [1.0, 0.5, -3.0], 2.0
FAST = ['--dpi', '30']        # small frames: the tests count frames, not pixels


@pytest.fixture(scope='module')
def crane_solve():
    problem = Problem(get_model('overhead_crane'), compiled=False)
    result = solve(problem, RestToRest(START, GOAL, 0.0, MOVE), Options(dt=0.02))
    assert result.success, result.message
    return problem, result


def goal_message(stamp_ns):
    """A desired_outputs JointTrajectory (start and goal) as CDR, via rosbags."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    points = [T['trajectory_msgs/msg/JointTrajectoryPoint'](
        positions=np.array(p), velocities=np.zeros(3), accelerations=np.zeros(3),
        effort=np.zeros(0), time_from_start=T['builtin_interfaces/msg/Duration'](sec=t, nanosec=0))
        for t, p in ((0, START), (int(MOVE), GOAL))]
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                      frame_id='')
    msg = T[JT](header=header, joint_names=['x', 'y', 'z'], points=points)
    return bytes(store.serialize_cdr(msg, JT))


@pytest.fixture(scope='module')
def crane_bag(crane_solve, tmp_path_factory):
    """A live-like bag: joint_states, outputs, applied_control (and the goal)."""
    problem, result = crane_solve
    model = problem.model
    path = tmp_path_factory.mktemp('bags') / 'overhead_crane-run.mcap'
    with BagWriter(path) as w:
        ids = {t: w.add_topic(Topic(t, JS)) for t in
               ('/joint_states', '/outputs', '/applied_control')}
        goal = w.add_topic(Topic('/desired_outputs', JT))
        w.write(goal, goal_message(T0), T0)
        for t, q, v, u in zip(result.t, result.q, result.v, result.u):
            stamp = T0 + int(round(t * 1e9))
            w.write(ids['/joint_states'], encode_joint_state(stamp, model.q_names, q, v), stamp)
            w.write(ids['/outputs'], encode_joint_state(stamp, model.output_names,
                                                        problem.Phi(q)), stamp)
            w.write(ids['/applied_control'], encode_joint_state(stamp, model.u_names,
                                                                effort=u), stamp)
    return path


def frames_of(gif):
    with Image.open(gif) as im:
        return im.n_frames


def test_the_gif_has_one_frame_per_1_over_fps_seconds(crane_bag, tmp_path):
    out = tmp_path / 'run.gif'
    assert animate.main([str(crane_bag), '-o', str(out), '--fps', '3', *FAST]) == 0
    assert frame_count(MOVE, 3, animate.DEFAULT_MAX_FRAMES) == 7
    assert frames_of(out) == 7


def test_max_frames_caps_the_frames_spread_over_the_run(crane_bag, tmp_path, capsys):
    from ul_inverse.app.cli import main
    out = tmp_path / 'capped.gif'
    assert main(['animate', str(crane_bag), '-o', str(out), '--fps', '30',
                 '--max-frames', '3', *FAST]) == 0
    assert frames_of(out) == 3
    assert capsys.readouterr().out.strip() == str(out)
    np.testing.assert_allclose(frame_times(0.0, MOVE, 30, 3), [0.0, 1.0, 2.0])


def test_frames_are_real_time_unless_capped():
    np.testing.assert_allclose(frame_times(1.0, 2.0, 4, 100), [1, 1.25, 1.5, 1.75, 2])
    assert frame_count(2.1, 10, 100) == 22 and frame_count(0.0, 10, 5) == 1


def test_the_system_and_the_series_come_from_the_bag_alone(crane_bag, crane_solve):
    problem, result = crane_solve
    run = load_run(crane_bag)
    assert run.system == 'overhead_crane' and run.state_topic == 'joint_states'
    assert run.input_topic == 'applied_control' and run.desired_source == 'desired_outputs'
    np.testing.assert_allclose(run.t, result.t, atol=1e-9)
    np.testing.assert_allclose(run.q, result.q)
    np.testing.assert_allclose(run.targets, [START, GOAL])
    np.testing.assert_allclose(run.u, result.u)


def test_the_scene_puts_the_payload_at_the_recorded_outputs(crane_bag):
    run = load_run(crane_bag)
    frames = frame_times(run.t[0], run.t[-1], 2, 100)
    scene = build_scene(run, frames)
    for k, parts in enumerate(scene.parts):
        payload = next(p for p in parts if p.name == 'payload')
        y = columns_at(run.y_t, run.y, frames[k:k + 1])[0]
        np.testing.assert_allclose(payload.center, y, atol=1e-6)   # interpolated q vs y


def test_a_solve_bag_is_animated_from_its_predicted_states(crane_solve, tmp_path):
    problem, result = crane_solve
    bag = write_result_mcap(tmp_path / 'solve.mcap', problem.model, result, start_time_ns=T0)
    run = load_run(bag)
    assert (run.system, run.state_topic, run.input_topic) == ('overhead_crane',
                                                              'predicted_state', 'control')
    assert run.desired_source == 'predicted_state'


def test_a_bag_of_unknown_joints_asks_for_the_system(tmp_path, capsys):
    bag = tmp_path / 'other.mcap'
    with BagWriter(bag) as w:
        ch = w.add_topic(Topic('/joint_states', JS))
        w.write(ch, encode_joint_state(T0, ['wheel_left', 'wheel_right'], [0.0, 0.0]), T0)
    assert animate.main([str(bag), '-o', str(tmp_path / 'x.gif')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1
    assert "joint names ['wheel_left', 'wheel_right'] are no model's coordinates; pass " \
           "--system" in err


def test_mp4_without_ffmpeg_is_one_clear_line(crane_bag, tmp_path, capsys, monkeypatch):
    from matplotlib import animation as mpl_animation
    monkeypatch.setattr(mpl_animation.writers, 'is_available', lambda name: False)
    assert animate.main([str(crane_bag), '-o', str(tmp_path / 'run.mp4')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'writing MP4 needs ffmpeg, which is not installed' in err
    assert not (tmp_path / 'run.mp4').exists()


def test_other_formats_and_bad_options_are_refused(crane_bag, tmp_path, capsys):
    assert animate.main([str(crane_bag), '-o', str(tmp_path / 'run.avi')]) == 2
    assert "must end in .gif or .mp4, not '.avi'" in capsys.readouterr().err
    assert animate.main([str(crane_bag), '--fps', '0']) == 2
    assert '--fps must be a positive number' in capsys.readouterr().err


SYNTHETIC = {   # system, links: q at the start and at the end of a 1 s run
    ('two_mass', None): ([-0.5, 0.0], [0.5, 1.0]),
    ('elastic_arm', 1): ([0.0, 0.0], [1.0, 1.1]),
    ('elastic_arm', 2): ([0.0, 0.0, 0.0, 0.0], [0.8, -0.5, 0.85, -0.45]),
    ('rotary_crane', None): ([0.0, 4.0, 4.0, 0.0, 0.0], [1.0, 2.0, 2.0, 0.1, -0.1]),
    ('ship', None): ([0.0, 0.0, 0.0], [100.0, 20.0, 0.4]),
    ('aircraft', None): ([0.0, 0.0, -1000.0, 0.0, 0.05, 0.0],
                         [50.0, 5.0, -1005.0, 0.3, 0.05, 0.1]),
}


@pytest.mark.parametrize('system,links', list(SYNTHETIC))
def test_every_system_is_told_from_its_joint_names_and_drawn(system, links, tmp_path):
    model = get_model(system, {'links': links} if links else {})
    a, b = (np.array(x, dtype=float) for x in SYNTHETIC[(system, links)])
    bag = tmp_path / f'{system}.mcap'
    with BagWriter(bag) as w:
        ch = w.add_topic(Topic('/joint_states', JS))
        for k in range(11):
            stamp = T0 + k * 100_000_000
            w.write(ch, encode_joint_state(stamp, model.q_names, a + (b - a) * k / 10), stamp)
    out = tmp_path / f'{system}.gif'
    assert animate.main([str(bag), '-o', str(out), '--fps', '1', '--dpi', '20']) == 0
    assert frames_of(out) == 2
    run = load_run(bag)
    assert (run.system, run.model.n, run.desired_source) == (system, len(a), '')
