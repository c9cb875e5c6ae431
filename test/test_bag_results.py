"""ul_inverse.bag.results: an offline solve as a bag; ul_inverse.bag.cdr against rclpy."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ul_inverse.bag import BagExistsError, BagReader
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.bag.results import write_result_mcap

MODEL = SimpleNamespace(name='two_mass', q_names=('x1', 'x2'), v_names=('v1', 'v2'),
                        u_names=('F',), output_names=('x2',))


def result(n: int = 51) -> SimpleNamespace:
    t = np.linspace(0.0, 1.0, n)
    return SimpleNamespace(t=t, q=np.c_[t, t ** 2], v=np.c_[np.ones(n), 2 * t],
                           u=np.c_[np.sin(t)], status='success')


def decoded(path, topic):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    with BagReader(path) as reader:
        return [(m.log_time, deserialize_message(m.data, JointState))
                for m in reader.messages([topic])]


def test_each_step_is_one_predicted_state_and_one_control_message(tmp_path):
    path = write_result_mcap(tmp_path / 'r.mcap', MODEL, result())
    with BagReader(path) as reader:
        assert reader.topic_counts == {'/predicted_state': 51, '/control': 51}
        assert {t.type for t in reader.topics.values()} == {'sensor_msgs/msg/JointState'}


def test_predicted_state_holds_q_and_v_stamped_with_the_step_time(tmp_path):
    r = result()
    path = write_result_mcap(tmp_path / 'r.mcap', MODEL, r)
    states = decoded(path, '/predicted_state')
    log_time, msg = states[10]
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    assert stamp == log_time == round(r.t[10] * 1e9)
    assert list(msg.name) == ['x1', 'x2']
    np.testing.assert_array_equal(msg.position, r.q[10])
    np.testing.assert_array_equal(msg.velocity, r.v[10])


def test_control_holds_u_as_effort(tmp_path):
    r = result()
    path = write_result_mcap(tmp_path / 'r.mcap', MODEL, r)
    msgs = [m for _, m in decoded(path, '/control')]
    assert [list(m.name) for m in msgs[:1]] == [['F']]
    np.testing.assert_array_equal([m.effort[0] for m in msgs], r.u[:, 0])


def test_the_model_is_named_in_the_custom_data(tmp_path):
    path = write_result_mcap(tmp_path / 'r.mcap', MODEL, result())
    with BagReader(path) as reader:
        custom = reader.rosbag2_metadata()['custom_data']
    assert custom['ul_inverse.model'] == 'two_mass'
    assert custom['ul_inverse.u_names'] == 'F'


def test_a_result_bag_is_read_by_rosbags(tmp_path):
    from rosbags.highlevel import AnyReader
    path = write_result_mcap(tmp_path / 'r.mcap', MODEL, result(5))
    with AnyReader([path]) as reader:
        values = [reader.deserialize(raw, c.msgtype).effort[0]
                  for c, _, raw in reader.messages() if c.topic == '/control']
    np.testing.assert_allclose(values, np.sin(np.linspace(0, 1, 5)))


def test_a_shape_mismatch_names_the_array_and_both_shapes(tmp_path):
    r = result()
    r.u = np.zeros((51, 2))
    with pytest.raises(ValueError, match=r'result.u must have shape \(51, 1\).*got \(51, 2\)'):
        write_result_mcap(tmp_path / 'r.mcap', MODEL, r)


def test_an_existing_file_is_not_overwritten(tmp_path):
    (tmp_path / 'r.mcap').write_bytes(b'x')
    with pytest.raises(BagExistsError, match='already exists'):
        write_result_mcap(tmp_path / 'r.mcap', MODEL, result())


def test_encoded_joint_states_decode_to_the_same_values_in_rclpy():
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    data = encode_joint_state(7_000_000_009, ['ab', 'c'], [1.0, 2.0], [], [3.0], 'w')
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (7, 9, 'w')
    assert (list(msg.name), list(msg.position), list(msg.velocity), list(msg.effort)) == (
        ['ab', 'c'], [1.0, 2.0], [], [3.0])
