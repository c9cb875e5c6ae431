"""The ``rosbag2`` metadata record of an MCAP bag (rosbag2_storage_mcap ``update_metadata``).

Name ``rosbag2``, one key ``serialized_metadata``: the bag's ``BagMetadata`` (version 9) as
YAML, keys as rosbag2_storage ``yaml.hpp`` has them. ``ros2 bag info`` reads it with
``YAML::Load``, then takes the counts and times from the MCAP statistics; PyYAML's layout
does as well as yaml-cpp's.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .qos import QosProfile, yaml_text

METADATA_NAME = 'rosbag2'
METADATA_KEY = 'serialized_metadata'
METADATA_VERSION = 9
STORAGE_IDENTIFIER = 'mcap'
DEFAULT_ROS_DISTRO = 'jazzy'
# rosbag2's starting time of a bag without messages (time_point::max)
NO_START_TIME = 2**63 - 1


@dataclass(frozen=True)
class Topic:
    """A recorded topic: absolute ``name``, ``type`` as ``pkg/msg/Type``, the QoS profiles
    its publishers offered, the type hash (``RIHS01_...`` or '')."""
    name: str
    type: str
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_hash: str = ''
    serialization_format: str = 'cdr'

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError('Topic: name must not be empty')
        if not isinstance(self.offered_qos_profiles, tuple):
            object.__setattr__(self, 'offered_qos_profiles', tuple(self.offered_qos_profiles))


@dataclass(frozen=True)
class BagSummary:
    """What the metadata states: counts and times in nanoseconds since the epoch."""
    file_name: str
    start_time: int
    end_time: int
    message_count: int
    topics: Sequence[tuple[Topic, int]] = ()
    compression_format: str = ''
    custom_data: Mapping[str, str] = field(default_factory=dict)


def ros_distro() -> str:
    return os.environ.get('ROS_DISTRO') or DEFAULT_ROS_DISTRO


def bag_metadata_node(summary: BagSummary) -> dict[str, Any]:
    """The ``BagMetadata`` mapping, keys in rosbag2's order."""
    duration = max(summary.end_time - summary.start_time, 0) if summary.message_count else 0
    start = summary.start_time if summary.message_count else NO_START_TIME
    return {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': summary.message_count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': topic.name,
                'type': topic.type,
                'serialization_format': topic.serialization_format,
                'offered_qos_profiles': [p.as_yaml_node() for p in topic.offered_qos_profiles],
                'type_description_hash': topic.type_hash,
            }, 'message_count': count}
            for topic, count in summary.topics],
        'compression_format': summary.compression_format,
        'compression_mode': '',
        'relative_file_paths': [summary.file_name],
        'files': [{
            'path': summary.file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': summary.message_count,
        }],
        'custom_data': dict(summary.custom_data) or None,
        'ros_distro': ros_distro(),
    }


def serialized_metadata(summary: BagSummary) -> str:
    """The text stored under ``serialized_metadata``."""
    return yaml_text(bag_metadata_node(summary))
