"""ul_inverse.app.bagplot: a PNG of desired vs actual outputs, inputs and states."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ul_inverse.bag import BagError, BagWriter, Topic
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.app.bagplot import collect, plot_bag
from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.bag.results import write_result_mcap

T0 = 1_700_000_000_000_000_000
JS = 'sensor_msgs/msg/JointState'


def live_bag(path):
    with BagWriter(path) as w:
        ids = {t: w.add_topic(Topic(t, JS)) for t in
               ('/outputs', '/control', '/applied_control', '/joint_states')}
        for k in range(20):
            stamp = T0 + k * 10_000_000
            w.write(ids['/outputs'], encode_joint_state(stamp, ['y'], [0.1 * k]), stamp)
            w.write(ids['/control'], encode_joint_state(stamp, ['F'], effort=[1.0]), stamp)
            w.write(ids['/applied_control'], encode_joint_state(stamp, ['F'], effort=[1.1]),
                    stamp)
            w.write(ids['/joint_states'], encode_joint_state(0, ['x1'], [0.2 * k]), stamp)
    return path


def test_collect_reads_actual_outputs_inputs_and_states(tmp_path):
    series = collect(read_loop_bag(live_bag(tmp_path / 'a.mcap')))
    times, values = series['actual'].data['y']
    assert len(times) == 20 and values[3] == pytest.approx(0.3)
    assert series['applied'].data['F'][1][0] == 1.1
    assert series['state'].data['x1'][0][5] == T0 + 50_000_000   # stamp 0: receive time


def test_plot_bag_writes_a_png_beside_the_bag(tmp_path):
    out = plot_bag(live_bag(tmp_path / 'a.mcap'))
    assert out == str(tmp_path / 'a.plot.png')        # not over the demo's a.png
    assert (tmp_path / 'a.plot.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_plot_bag_plots_a_solve_result(tmp_path):
    model = SimpleNamespace(name='m', q_names=('x',), v_names=('v',), u_names=('F',),
                            output_names=('x',))
    t = np.linspace(0, 1, 11)
    r = SimpleNamespace(t=t, q=t[:, None], v=np.ones((11, 1)), u=t[:, None] ** 2)
    path = write_result_mcap(tmp_path / 'r.mcap', model, r)
    assert plot_bag(path, tmp_path / 'out.png') == str(tmp_path / 'out.png')


def test_a_bag_without_loop_topics_cannot_be_plotted(tmp_path):
    with BagWriter(tmp_path / 'x.mcap') as w:
        w.write(w.add_topic(Topic('/other', JS)), encode_joint_state(0, [], []), T0)
    with pytest.raises(BagError, match='nothing to plot'):
        plot_bag(tmp_path / 'x.mcap')


def trajectory_cdr(stamp_ns: int, names, points) -> bytes:
    """A trajectory_msgs/msg/JointTrajectory serialized by rosbags (exact CDR)."""
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    Time, Duration = ts.types['builtin_interfaces/msg/Time'], ts.types[
        'builtin_interfaces/msg/Duration']
    Header = ts.types['std_msgs/msg/Header']
    Traj = ts.types['trajectory_msgs/msg/JointTrajectory']
    Point = ts.types['trajectory_msgs/msg/JointTrajectoryPoint']
    empty = np.array([], dtype=np.float64)
    msg = Traj(header=Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                             frame_id=''), joint_names=list(names),
               points=[Point(positions=np.array(p, dtype=np.float64), velocities=empty,
                             accelerations=empty, effort=empty,
                             time_from_start=Duration(sec=int(t), nanosec=int(t % 1 * 1e9)))
                       for t, p in points])
    return bytes(ts.serialize_cdr(msg, 'trajectory_msgs/msg/JointTrajectory'))


def test_a_new_desired_trajectory_replaces_the_rest_of_the_old_one(tmp_path):
    with BagWriter(tmp_path / 'd.mcap') as w:
        cid = w.add_topic(Topic('/desired_outputs', 'trajectory_msgs/msg/JointTrajectory'))
        w.write(cid, trajectory_cdr(T0, ['y'], [(0, [0.0]), (1, [1.0]), (2, [2.0])]), T0)
        w.write(cid, trajectory_cdr(T0 + 1_500_000_000, ['y'], [(0, [5.0]), (1, [6.0])]),
                T0 + 1)
    times, values = collect(read_loop_bag(tmp_path / 'd.mcap'))['desired'].data['y']
    assert values == [0.0, 1.0, 5.0, 6.0]
    assert [t - T0 for t in times] == [0, 10**9, 1_500_000_000, 2_500_000_000]


def test_topics_of_different_types_are_each_decoded_with_their_own_schema(tmp_path):
    with BagWriter(tmp_path / 'm.mcap') as w:
        traj = w.add_topic(Topic('/desired_outputs', 'trajectory_msgs/msg/JointTrajectory'))
        outs = w.add_topic(Topic('/outputs', JS))
        w.write(traj, trajectory_cdr(T0, ['y'], [(0, [1.0])]), T0)
        w.write(outs, encode_joint_state(T0, ['y'], [2.0]), T0)
    series = collect(read_loop_bag(tmp_path / 'm.mcap'))
    assert series['desired'].data['y'][1] == [1.0]
    assert series['actual'].data['y'][1] == [2.0]
