"""ul_inverse.ros.common, recorder and replay options: the parts that need no DDS."""
from __future__ import annotations

import os
import signal

import pytest

from ul_inverse.ros.common import StopFlag, prepare_environment, split_ros_args
from ul_inverse.ros.recorder import DEFAULT_TOPICS, build_parser
from ul_inverse.ros.replay import ReplayOptions, select_topics


def test_ros_arguments_are_split_from_our_own():
    own, ros = split_ros_args(['a', '--ros-args', '-r', '__ns:=/x', '--', 'b',
                               '--ros-args', '-p', 'use_sim_time:=true'])
    assert own == ['a', 'b']
    assert ros == ['--ros-args', '-r', '__ns:=/x', '--ros-args', '-p', 'use_sim_time:=true']


def test_discovery_defaults_to_localhost_with_the_quick_discovery_profile():
    env: dict[str, str] = {}
    prepare_environment(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('config/fastdds_discovery.xml')
    assert os.path.isfile(env['FASTRTPS_DEFAULT_PROFILES_FILE'])


@pytest.mark.parametrize('key, value', [('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET'),
                                        ('ROS_LOCALHOST_ONLY', '0'),
                                        ('FASTRTPS_DEFAULT_PROFILES_FILE', '/my/profiles.xml'),
                                        ('FASTDDS_DEFAULT_PROFILES_FILE', '/my/profiles.xml')])
def test_a_discovery_setting_of_the_user_is_kept(key, value):
    env = {key: value}
    prepare_environment(env)
    assert env[key] == value
    assert ('FASTRTPS_DEFAULT_PROFILES_FILE' in env) == (key != 'FASTDDS_DEFAULT_PROFILES_FILE')


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_sets_the_flag_instead_of_ending_the_process(signum):
    stop = StopFlag()
    stop.install()
    try:
        os.kill(os.getpid(), signum)
        assert stop.wait(2.0)
        assert stop.signal == signum
    finally:
        stop.restore()


def test_the_recorder_defaults_to_the_loop_topics():
    assert build_parser().parse_args([]).topics == []
    assert DEFAULT_TOPICS == ('desired_outputs', 'control', 'predicted_state', 'plan',
                              'control_plan', 'joint_states', 'outputs', 'applied_control',
                              'feedforward/status', 'plant/status', 'visualization',
                              '/clock')


def test_replay_selects_topics_by_relative_or_absolute_name():
    assert select_topics(['/a', '/b', '/clock'], ['a', '/clock'], clock=False) == ['/a', '/clock']


def test_replay_with_its_own_clock_leaves_the_recorded_one_out():
    assert select_topics(['/a', '/clock'], [], clock=True) == ['/a']


def test_replay_names_the_topics_missing_from_the_bag():
    with pytest.raises(ValueError, match=r'not in the bag: /c \(the bag has /a, /b\)'):
        select_topics(['/a', '/b'], ['c'], clock=False)


@pytest.mark.parametrize('kwargs, message', [({'rate': 0}, 'rate must be > 0, got 0'),
                                             ({'clock_hz': -1}, 'clock must be > 0 Hz'),
                                             ({'delay': -1}, 'delay must be >= 0')])
def test_replay_options_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ReplayOptions(**kwargs)
