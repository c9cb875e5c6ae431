"""QoS profiles between rclpy and the bags: :func:`from_rclpy` turns what a publisher
offers (``TopicEndpointInfo.qos_profile``) into the bag's :class:`~ul_inverse.bag.qos.QosProfile`
of words, :func:`to_rclpy` the profile the recorder or replay chose back into rclpy's."""
from __future__ import annotations

from typing import Any

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, ReliabilityPolicy
from rclpy.qos import QoSProfile as RclpyProfile

from ..bag.qos import DURABILITY, HISTORY, LIVELINESS, RELIABILITY, QosProfile, QosTime


def from_rclpy(profile: Any) -> QosProfile:
    """From an rclpy ``QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``)."""
    def t(d: Any) -> QosTime:
        return QosTime(*divmod(int(d.nanoseconds), 1_000_000_000))
    return QosProfile(
        history=HISTORY.get(int(profile.history), 'unknown'),
        depth=int(profile.depth),
        reliability=RELIABILITY.get(int(profile.reliability), 'unknown'),
        durability=DURABILITY.get(int(profile.durability), 'unknown'),
        deadline=t(profile.deadline), lifespan=t(profile.lifespan),
        liveliness=LIVELINESS.get(int(profile.liveliness), 'unknown'),
        liveliness_lease_duration=t(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def to_rclpy(profile: QosProfile) -> RclpyProfile:
    """An rclpy ``QoSProfile``: history system_default or unknown becomes keep_last,
    liveliness manual_by_node (gone from rclpy) manual_by_topic, another unknown the
    default."""
    def number(words: dict[int, str], word: str, default: int) -> int:
        found = [k for k, w in words.items() if w == word != 'unknown']
        return found[0] if found else default

    def duration(t: QosTime) -> Any:
        return Duration(nanoseconds=t.nanoseconds)
    liveliness = profile.liveliness.replace('manual_by_node', 'manual_by_topic')
    return RclpyProfile(
        history=HistoryPolicy(number(HISTORY, profile.history, 0) or 1),
        depth=max(profile.depth, 1),
        reliability=ReliabilityPolicy(number(RELIABILITY, profile.reliability, 1)),
        durability=DurabilityPolicy(number(DURABILITY, profile.durability, 2)),
        deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
        liveliness=LivelinessPolicy(number(LIVELINESS, liveliness, 0)),
        liveliness_lease_duration=duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)
