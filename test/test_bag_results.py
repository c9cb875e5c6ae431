"""ul_inverse.bag.results: an offline solve as a bag; ul_inverse.bag.cdr (rosbags) against the
former hand-written encoder, rclpy and what Fast DDS put on the wire."""
from __future__ import annotations

import base64
import zlib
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


# --- CDR: rosbags gives today's bytes ---------------------------------------------------

# (arguments, keyword arguments, the bytes the hand-written encoder wrote before rosbags)
FORMER_ENCODER = [
    ((0, []), {}, '000100000000000000000000010000000000000000000000000000000000000000000000'),
    ((7_000_000_009, ['ab', 'c'], [1.0, 2.0], [], [3.0], 'w'), {},
     '0001000007000000090000000200000077000000020000000300000061620000020000006300000002'
     '000000000000000000f03f000000000000004000000000010000000000000000000840'),
    ((1_700_000_000_123_456_789, ['s1', 's2', 'l', 'theta1', 'theta2'],
      [0.1, -0.2, 1.5, 1e-3, -1e300], [1, 2, 3, 4, 5]), {},
     '0001000000f1536515cd5b0701000000000000000500000003000000733100000300000073320000020000'
     '006c000000070000007468657461310000070000007468657461320000050000009a9999999999b93f9a99'
     '99999999c9bf000000000000f83ffca9f1d24d62503f9c7500883ce437fe05000000000000000000000000'
     '00f03f000000000000004000000000000008400000000000001040000000000000144000000000'),
    ((5, ['F1', 'F2', 'Mw']), {'effort': np.array([1.0, np.inf, -0.0])},
     '00010000000000000500000001000000000000000300000003000000463100000300000046320000030000'
     '004d770000000000000000000003000000000000000000f03f000000000000f07f0000000000000080'),
    ((3, ['ä'], (2.5,)), {'frame_id': 'world/base_link'},
     '00010000000000000300000010000000776f726c642f626173655f6c696e6b000100000003000000c3a400'
     '00010000000000000000000000000004400000000000000000'),
]


@pytest.mark.parametrize('args, kwargs, former', FORMER_ENCODER)
def test_encoded_joint_states_are_the_bytes_of_the_former_encoder(args, kwargs, former):
    assert encode_joint_state(*args, **kwargs).hex() == former


# one message of each type the loop publishes, as the recorder got it from Fast DDS
# (ul-inverse demo, overhead crane), zlib-compressed
RECORDED = {
    'sensor_msgs/msg/JointState': (
        'eNpjYGSAAxiTGYrdDKG0EYT2LUeoZYazEoxhrPQ0IGiLcAAAasYFdQ=='
    ),
    'trajectory_msgs/msg/JointTrajectory': (
        'eNpjYGSAgNSzsjAmMxAzAXEFlK6E0lVAzAiVRwIOEOqDPYTmOIAmjwEIyYMAG5QGADcyBQ0='
    ),
    'diagnostic_msgs/msg/DiagnosticArray': (
        'eNp1j8EOwiAQRKkX46mJB71y8AM8+zNkpUtqStkGVg1/7xJrxSaSvCyZYWaDatRymmoWDsLkIfBF0wNjj9AZ'
        'GyGg6CchkLYUOJLXLtKouUftEDtH8Qmx0xl56dwJWyHlxDgq1cp9XboRjdV7nufMvCCpSi9ZB95fwQ5G6qb0'
        '9faCJzsU2fBtRLpzUr/+3Gk8MAabTVh1lz/X5sc7Vtl/b9p6f2SuvRd+800U'
    ),
    'visualization_msgs/msg/MarkerArray': (
        'eNrd1gs8VdkeB/B98jwIicQt1Mh41FyD0fOsvztOKaQ8elOEkh6KXlRIKZrehVQjPaSnV0KFdfK8TQ8qYaim'
        '9H6Y9jlD4Uqz91rMrTu63c/93M/n9ml9Pud87d9e1mf999pr78MIGEaV6Ww7OwwUOVYEBS/w49TgPkHL/YMD'
        '/H38ZvkG+yzyp90EzPutBa5e4Vs7zjOIfuGalwbMv20szCFN3472L4QuuZOwRKQCexP1uL8jux1H8JHjT+WC'
        '7gb7D+oVdFMvnb+63ZdYbw8uk+vs3rWuXdJUUdJ5OrJr2CsjI+YkJT/GV6lgTVrxH9Jefew+x3rl3quXzre3'
        '3Zdcr3w369t1P3+J9Sp0s75fcr2K7/3v1vZMe6VHqfCOtFdg5rmtqNn0yiefV3sT+Xap87nVx67r2No6BF66'
        'DuOf96LPpV6lbuoty590N+Pu+AKaSj5ZL90Htzvrre7sX8kf8+fQ51SvMkP38H/f2M73T9Kf6uHr7Pr8a709'
        'Pnp9GcZC1zetpC0LGG+fRGFHQv4Qzzd1wT1Y/P+4PsLOuX5qXp9+X1f/SW6fI2vrM9z94PzZ7HeV/8H9sEo7'
        'zeF+2JFu74c5c0z4WhG/F94/5//x8TAjmWnVJhozimFmcdqO+iO3a470zbk1ipnIWzpKoSs3dVwyaLmZiKon'
        'utyVB1hdL0z3E1E9RFNVOnNnm/4Hru4UUaNEw5w6cyO3AVdO5oqoqaKCMAHNF2UrFhvWiKjlIlm5As3ldNu/'
        'LpaJqA0ii2ItmjenONXNV0HMa942UXaNDc1LCnv7HzJCkURNZNY7muah05VkA6wR9Sv0laGVgOSDvYSF88WI'
        'aoMkK7b04PNIv/6PLFZ6IKoYtaoYKPC5XbGXq3aIL2KI7sh80zkh6V85dGZlyhJE9UHTK1N6kfG/Dh1zozgc'
        'RZrwLkL2N4oNyDhlLU+uNMQiSSlvKLqWWGpNxtmctum7fnFI8gNvNDKuXuzB5/csMoykBcnIiLgdvY15Fc3n'
        'EpfwFSqPjyNmPG8iOuNuWUHGv55/Yk3cGSSp4D2MEuumDBdwudH0pcaO8gWIeho5HBJX8rmk2mnjd3qlKJl4'
        'Fj3PMDncg5+PfaK2j9k1RC1EcQMHl8rx85Hdv6c+/BaSEEuRbZ69iwI/Tqq/1s9BdxD1Ktorfj1Dicu9IWZq'
        'uvFDNJFYhRxOTdFS4eej+KzdcMQLxBDrUUiHxo89uVxzqFPraksZYogNiP/W4sfpeKbzUqUFUZ+iRu67L5dn'
        '3P+VaVz2DlFfoUbu25DL2ZXKOnd95YHahLTM88tN+fHlgxbOtlIBhtiG7taV+Nnw9b50jXLJ0AQqAw7CERe/'
        '5+c5o3ZoZl8dMCUqwKxfSmZ7cHmlJLdxx0p9kBBV4G6OQ8M8Lle+dmhtzhojoGqCbs/sxnVcXpsTPhTNMwaq'
        'NjRdkI47zOUx9QWZe/XNgKoHjVtuVf2dv3/yfj74MOMbYHN5DaBSfdDGZi63TD3oEZhqBUbEgaDnmLLcXMBd'
        'n4p4w3VbbCGAaAILWr+tDeDyif84ktrfaCRQLcA1rE6QxeVPxQ09A0baAdUSHPIFC5W45+/6HUekxZPsIYZo'
        'DTttwvMCuXyxl1XOpMYxQLUF57KcE3e4/N7+/Zd/7OUEtcSRsDvknPVsORZv35AlDrs5AWKIABPixwa1cXn7'
        'y+EL9x1yA6aR93tY7VJ/9Jg8i9VKDYa6FEwC6mjIKt/iHqTA4hb54jcR4mnQRBwHEvatoasiV5fstfiYvRfY'
        'EcdDgajX84lK3LoLjexiH3hDE3EiKGomlyxRZnHV1ApF2UJfqCS6w8m5cq05Qhb3Te4n12vsHKBOBteta5WN'
        'VVnsuaNt8IzQeeBNnAaOa+JP56uxeLAw3ey8cCEYEb0gqkb7znp1FluFBvYrj1wMtkRvCOPR5NYRjXtQkx0M'
        'HSLe2QA8WiwOqMxzyRu0DPyI/nCTR4fFpsnO01xqVwB1Lhzg0WXxgg2F9gXXwyCAGAixPPoszlcTbfXXDYc8'
        '4iLoyWPAYn0NDc/gmkgwIC6G/gZ5D9MGsNhgcs/ZKhVRMJAYDKf0S7STBrE4KSEPRzevB+pSsFwSofrCjMUb'
        'wsSlai4bIYq4AppiNunt/4bF6i5vtj+sjwVNYijs/3XApVxr7vo4+rgvOrQZTImrIaHo6G3xcO754NcWbJKy'
        'DUqIEVDe9MjZEVj8sveq8ushO4C6Fia87O9QMZrFdWcPZPxkuwtqieugNrzIvN6Zm/+UWuzTPw76EaNhps+7'
        'Dcs8WPzTUu+OaLMEKCNuhBtrW3WPerKYe/82WXolAjUWBExl8VJ/FjdELa7xP78PqD+AsMgr4dkiFudVDU+3'
        'tE+CHOJWcH+SX6QWyuJEk+zMG6uTYQ9xO9gc3BL3eB2LX5938H716iC0EHdAlajHqohtLJ6z0iWnY9VhmEvc'
        'BeUhWc2/7GPxjZtKc3sPTIHrxDhIRsP2aR5ncXzcX37724OjEEeMh5O392jo53LrOCZBI1lyDKh7wOb8akah'
        'jLtuk82VxBdOAHUv5LoNN6q7xeLlOsI+4qpTsJS4H46PzTA69JjbR8aPJGfV0uE18QBYmCml+bewGI/O21Wd'
        'lQFlxGSYvn7kvCGqUqxgGGJmwGaCCvEgPP82oUFgKMUi181259AZGEs8DL1LlXe/sJbiyvTROUMOZAP1CLyd'
        '7lcvGyfFD8W9xr3rlQOPiUfBTXtHk6GPFDvEho1IT8iFMcRU2H0s9bewUClW1AlkL1ieA+pxGH9QEavukuIZ'
        'QvX45DvnwZN4Avbc8xbWnZbiqItZ+VVJ+UA9BX0HX3ZqvCTFDS617ZeXFsI9Yho8X38VOz+RYpP2p5fb/ioB'
        'agbEGK6Z9k5BhrUzDXrOtLwI1EwYWH34oqqJDC+Iq4goGlkE84lZcELWOmGlgwxXu52zmOpWDDXEM+BtvkLB'
        'KVD2z9/V3Pp+8HuSW9cuP8i5df1Abn272u+C7wkQ'
    ),
    'rosgraph_msgs/msg/Clock': (
        'eNpjYGSAAwAAFwAC'
    ),
}


@pytest.mark.parametrize('msgtype', sorted(RECORDED))
def test_rosbags_encodes_recorded_messages_again_as_they_were_up_to_padding(msgtype):
    """Byte for byte, except the alignment padding that Fast DDS leaves uninitialized
    (zero in rosbags' bytes) and its padding of the end to 4 bytes; rclpy reads the
    same message from both."""
    from rclpy.serialization import deserialize_message
    from ul_inverse.bag.cdr import typestore
    from ul_inverse.bag.schemas import message_class
    wire = zlib.decompress(base64.b64decode(''.join(RECORDED[msgtype])))
    store = typestore()
    again = bytes(store.serialize_cdr(store.deserialize_cdr(wire, msgtype), msgtype,
                                      little_endian=True))
    assert len(wire) - 3 <= len(again) <= len(wire) and not any(wire[len(again):])
    assert all(a == 0 for a, w in zip(again, wire) if a != w)
    if msgtype in ('sensor_msgs/msg/JointState', 'trajectory_msgs/msg/JointTrajectory',
                   'rosgraph_msgs/msg/Clock'):
        assert again == wire
    cls = message_class(msgtype)
    assert deserialize_message(again, cls) == deserialize_message(wire, cls)
