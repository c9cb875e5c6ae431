"""ul_inverse.bag.schemas, qos, metadata: the text rosbag2 writes and reads."""
from __future__ import annotations

import pytest
import yaml

from ul_inverse.bag.metadata import BagSummary, Topic, bag_metadata_node, serialized_metadata
from ul_inverse.bag.qos import (INFINITE, QosProfile, QosTime, dump_profiles, for_playback,
                                for_subscription, parse_profiles, yaml_text)
from ul_inverse.bag.schemas import (SEPARATOR, generated_msg_text, message_definition,
                                    msg_dependencies, msg_file_text, normalize_type, type_hash)

LOOP_TYPES = ('trajectory_msgs/msg/JointTrajectory', 'sensor_msgs/msg/JointState',
              'diagnostic_msgs/msg/DiagnosticArray', 'visualization_msgs/msg/MarkerArray',
              'rosgraph_msgs/msg/Clock')


def test_joint_state_definition_is_its_msg_file_then_each_dependency_once():
    expected = (msg_file_text('sensor_msgs/msg/JointState')
                + '\n' + SEPARATOR + 'MSG: std_msgs/Header\n' + msg_file_text('std_msgs/msg/Header')
                + '\n' + SEPARATOR + 'MSG: builtin_interfaces/Time\n'
                + msg_file_text('builtin_interfaces/msg/Time'))
    definition = message_definition('sensor_msgs/msg/JointState')
    assert (definition.type, definition.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
    assert definition.text == expected


def test_dependencies_come_depth_first_in_sorted_order():
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray').text
    heads = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert heads == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                     'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


def test_separators_are_80_equal_signs_on_their_own_line():
    text = message_definition('trajectory_msgs/msg/JointTrajectory').text
    seps = [line for line in text.splitlines() if line.startswith('=')]
    assert seps and all(line == '=' * 80 for line in seps)


@pytest.mark.parametrize('msgtype', LOOP_TYPES)
def test_every_loop_type_definition_parses_with_rosbags(msgtype):
    from rosbags.typesys import get_types_from_msg
    types = get_types_from_msg(message_definition(msgtype).text, msgtype)
    assert msgtype in types


@pytest.mark.parametrize('msgtype', LOOP_TYPES)
def test_every_loop_type_definition_gives_an_mcap_ros2_decoder(msgtype):
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    schema = Schema(id=1, name=msgtype, encoding='ros2msg',
                    data=message_definition(msgtype).text.encode())
    assert DecoderFactory().decoder_for('cdr', schema) is not None


def rihs01(msgtype):
    """REP 2011's type hash computed here: sha256 of the type description (the installed
    <pkg>/msg/<Type>.json's type_description_msg) without the default values, as JSON
    with ', ' and ': ' separators in the file's key order."""
    import copy
    import hashlib
    import json
    import os
    pkg, _, name = msgtype.split('/')
    share = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                         '.venv', 'share', pkg, 'msg', f'{name}.json')
    with open(share, encoding='utf-8') as f:
        described = copy.deepcopy(json.load(f)['type_description_msg'])
    for td in [described['type_description']] + described['referenced_type_descriptions']:
        for field in td['fields']:
            del field['default_value']
    text = json.dumps(described, separators=(', ', ': '), ensure_ascii=True, allow_nan=False)
    return 'RIHS01_' + hashlib.sha256(text.encode('utf-8')).hexdigest()


@pytest.mark.parametrize('msgtype', LOOP_TYPES)
def test_every_loop_type_has_its_installed_type_hash(msgtype):
    assert type_hash(msgtype) == rihs01(msgtype)
    assert len(type_hash(msgtype)) == 71


def test_dependencies_of_msg_text_skip_primitives_and_qualify_local_names():
    text = 'uint8 A=1\n# Point p\nHeader header\ngeometry_msgs/Point[] points\nfloat64[3] x\n'
    assert msg_dependencies(text, 'pkg') == ['geometry_msgs/Point', 'pkg/Header']


def test_generated_text_has_the_fields_of_the_type_support():
    assert generated_msg_text('sensor_msgs/msg/JointState') == (
        'std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n'
        'float64[] effort\n')


def test_a_type_name_without_package_is_refused():
    with pytest.raises(ValueError, match='must look like pkg/msg/Type'):
        normalize_type('JointState')


def test_short_type_names_get_msg_inserted():
    assert normalize_type('sensor_msgs/JointState') == 'sensor_msgs/msg/JointState'


# --- QoS --------------------------------------------------------------------------------

ROSBAG2_QOS_TEXT = (
    '- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n'
    '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
    '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n'
    '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
    '  avoid_ros_namespace_conventions: false')


def test_offered_qos_profiles_read_as_what_rosbag2_jazzy_writes():
    """The same YAML nodes, keys in the same order (the layout is PyYAML's, not yaml-cpp's:
    rosbag2 parses any YAML), and the same profiles for rosbags' parser."""
    from rosbags.rosbag2.metadata import parse_qos
    ours = dump_profiles([QosProfile()])
    assert yaml.safe_load(ours) == yaml.safe_load(ROSBAG2_QOS_TEXT)
    assert list(yaml.safe_load(ours)[0]) == list(yaml.safe_load(ROSBAG2_QOS_TEXT)[0])
    assert parse_qos(ours) == parse_qos(ROSBAG2_QOS_TEXT)


def test_no_profiles_are_an_empty_yaml_list():
    assert dump_profiles([]) == '[]' and parse_profiles('[]') == ()


def test_offered_qos_profiles_round_trip():
    profiles = (QosProfile(history='unknown', depth=0, durability='transient_local',
                           lifespan=QosTime(10, 0)), QosProfile(reliability='best_effort'))
    assert parse_profiles(dump_profiles(profiles)) == profiles


def test_version_8_integer_profiles_are_read_as_words():
    v8 = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n'
          '    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 10\n    nsec: 0\n  liveliness: 1\n'
          '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
          '  avoid_ros_namespace_conventions: false')
    (p,) = parse_profiles(v8)
    assert (p.history, p.reliability, p.durability, p.liveliness) == (
        'unknown', 'reliable', 'transient_local', 'automatic')
    assert p.lifespan == QosTime(10, 0)


def test_a_bad_policy_word_is_refused():
    with pytest.raises(ValueError, match="reliability must be one of"):
        QosProfile(reliability='sometimes')


def test_subscription_is_reliable_only_when_every_offer_is():
    mixed = (QosProfile(), QosProfile(reliability='best_effort'))
    assert for_subscription(mixed).reliability == 'best_effort'
    assert for_subscription((QosProfile(),)).reliability == 'reliable'
    assert for_subscription((QosProfile(durability='transient_local'),)).durability == \
        'transient_local'


def test_playback_offers_the_recorded_policies_with_a_deep_history():
    offer = for_playback((QosProfile(history='unknown', depth=0,
                                     durability='transient_local'),), depth=500)
    assert (offer.history, offer.depth, offer.reliability, offer.durability) == (
        'keep_last', 500, 'reliable', 'transient_local')


def test_rclpy_profiles_convert_both_ways():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ul_inverse.ros.qos import from_rclpy, to_rclpy
    ros = QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ours = from_rclpy(ros)
    assert (ours.history, ours.depth, ours.reliability, ours.durability) == (
        'keep_last', 7, 'best_effort', 'transient_local')
    back = to_rclpy(ours)
    assert (back.depth, back.reliability, back.durability) == (7, ros.reliability, ros.durability)


# --- YAML and the rosbag2 metadata record ------------------------------------------------

def test_yaml_text_reads_back_as_the_same_values_in_key_order():
    doc = {'z': 1, 'b': {'c': ''}, 'd': [{'e': None, 'f': True}], 'g': [], 'h': 'x y',
           'strings': ['true', '12', '1e3', 'null', '~', 'yes', '/a/b_c', 'ä', '- x', 'a: b'],
           'long': 'w ' * 100}
    text = yaml_text(doc)
    assert yaml.safe_load(text) == doc and list(yaml.safe_load(text)) == list(doc)
    assert not text.endswith('\n') and len(text.splitlines()) == 20     # none folded


def test_serialized_metadata_parses_back_to_the_same_mapping():
    summary = BagSummary(file_name='x.mcap', start_time=5, end_time=9, message_count=3,
                         topics=[(Topic('/control', 'sensor_msgs/msg/JointState',
                                        (QosProfile(),), 'RIHS01_ab'), 3)])
    assert yaml.safe_load(serialized_metadata(summary)) == bag_metadata_node(summary)


def test_an_empty_bag_starts_at_the_end_of_time_like_rosbag2():
    node = bag_metadata_node(BagSummary(file_name='x.mcap', start_time=0, end_time=0,
                                        message_count=0))
    assert node['starting_time']['nanoseconds_since_epoch'] == 2**63 - 1
    assert node['duration']['nanoseconds'] == 0


def test_infinite_is_rmw_duration_infinite():
    assert INFINITE.nanoseconds == 2**63 - 1
