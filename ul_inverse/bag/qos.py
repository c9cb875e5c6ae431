"""QoS profiles as rosbag2 (Jazzy, metadata version 9) stores them, and how the recorder and
replay adapt theirs to what publishers offered (rosbag2's rules).

A channel's ``offered_qos_profiles`` metadata is the YAML list of the profiles the
publishers offered, enums as lower-case words (``keep_last``, ``reliable``, ...), times as
``{sec, nsec}``, keys in rosbag2's order. PyYAML writes it: rosbag2 reads it with
``YAML::Load``, so yaml-cpp's own layout is not needed (rosbags reads it back,
test_bag_writer). Older bags (version <= 8) used integers; :func:`parse_profiles` reads both.
The words and their numbers (those of rmw/types.h) are rosbags' QoS enums.

:class:`QosProfile` is a value of words rather than an rclpy ``QoSProfile``: bags are
written and read without ROS; ``ul_inverse.ros.qos`` converts at the boundary.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, NamedTuple, Sequence

import yaml
from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability


def _words(enum: Any) -> dict[int, str]:
    return {member.value: member.name.lower() for member in enum}


HISTORY = _words(QosHistory)
RELIABILITY = _words(QosReliability)
DURABILITY = _words(QosDurability)
LIVELINESS = _words(QosLiveliness)
# history depth of the publishers replay creates and of the recorder's subscriptions: deep
# enough that a burst does not overwrite samples not yet acknowledged
DEEP_HISTORY = 1000


class QosTime(NamedTuple):
    """A QoS duration (deadline, lifespan, lease) in seconds and nanoseconds."""
    sec: int
    nsec: int

    @property
    def nanoseconds(self) -> int:
        return self.sec * 1_000_000_000 + self.nsec


# RMW_DURATION_INFINITE, as endpoints report "no deadline" in Jazzy
INFINITE = QosTime(9223372036, 854775807)
# RMW_DURATION_UNSPECIFIED: "use the default"
UNSPECIFIED = QosTime(0, 0)


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile; field names and words as in rosbag2's YAML."""
    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: QosTime = field(default=INFINITE)
    lifespan: QosTime = field(default=INFINITE)
    liveliness: str = 'automatic'
    liveliness_lease_duration: QosTime = field(default=INFINITE)
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, words in (('history', HISTORY), ('reliability', RELIABILITY),
                            ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, name) not in words.values():
                raise ValueError(f'QosProfile: {name} must be one of '
                                 f'{sorted(words.values())}, got {getattr(self, name)!r}')
        if self.depth < 0:
            raise ValueError(f'QosProfile: depth must be >= 0, got {self.depth}')

    def as_yaml_node(self) -> dict[str, Any]:
        """The mapping rosbag2 writes, in its key order."""
        def time(t: QosTime) -> dict[str, int]:
            return {'sec': t.sec, 'nsec': t.nsec}
        return {'history': self.history, 'depth': self.depth, 'reliability': self.reliability,
                'durability': self.durability, 'deadline': time(self.deadline),
                'lifespan': time(self.lifespan), 'liveliness': self.liveliness,
                'liveliness_lease_duration': time(self.liveliness_lease_duration),
                'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions}


def yaml_text(node: Any) -> str:
    """``node`` as block-style YAML, keys in their order, no line folding, no final newline."""
    return yaml.safe_dump(node, sort_keys=False, allow_unicode=True,
                          width=float('inf')).rstrip('\n')


def dump_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` text (``serialize_rclcpp_qos_vector``, version 9)."""
    return yaml_text([p.as_yaml_node() for p in profiles])


def _word(value: Any, words: dict[int, str], name: str) -> str:
    if isinstance(value, bool):
        raise ValueError(f'offered_qos_profiles: {name} must be a word or an integer')
    if isinstance(value, int):
        return words.get(value, 'unknown')
    text = str(value).lower()
    return text if text in words.values() else 'unknown'


def _time(value: Any) -> QosTime:
    if not isinstance(value, dict):
        return UNSPECIFIED
    return QosTime(int(value.get('sec', 0)), int(value.get('nsec', 0)))


def profile_from_node(node: dict[str, Any]) -> QosProfile:
    """A profile from one mapping of the YAML list (version 9 words or version 8 ints);
    what is missing gets rosbag2's "unknown" or zero."""
    return QosProfile(
        history=_word(node.get('history', 3), HISTORY, 'history'),
        depth=int(node.get('depth', 0)),
        reliability=_word(node.get('reliability', 3), RELIABILITY, 'reliability'),
        durability=_word(node.get('durability', 3), DURABILITY, 'durability'),
        deadline=_time(node.get('deadline')),
        lifespan=_time(node.get('lifespan')),
        liveliness=_word(node.get('liveliness', 4), LIVELINESS, 'liveliness'),
        liveliness_lease_duration=_time(node.get('liveliness_lease_duration')),
        avoid_ros_namespace_conventions=bool(node.get('avoid_ros_namespace_conventions', False)),
    )


def parse_profiles(text: str | Sequence[dict[str, Any]]) -> tuple[QosProfile, ...]:
    """The profiles of an ``offered_qos_profiles`` value (YAML text or parsed list)."""
    if isinstance(text, str):
        if not text.strip():
            return ()
        try:
            nodes = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f'offered_qos_profiles: not YAML ({exc})') from exc
    else:
        nodes = text
    if nodes is None:
        return ()
    if not isinstance(nodes, list) or not all(isinstance(n, dict) for n in nodes):
        raise ValueError('offered_qos_profiles: expected a list of mappings')
    return tuple(profile_from_node(n) for n in nodes)


# --- the adaptation rules (rosbag2's, as the recorder and replay apply them) ----------------

def _compatible_core(p: QosProfile) -> tuple:
    return (p.reliability, p.durability, p.deadline, p.liveliness, p.liveliness_lease_duration)


def accepts(request: QosProfile, offer: QosProfile) -> bool:
    """Whether a subscription requesting ``request`` matches a publisher offering
    ``offer``, in reliability and durability (what ``for_subscription`` adapts)."""
    reliable_ok = request.reliability != 'reliable' or offer.reliability == 'reliable'
    latched_ok = request.durability != 'transient_local' or \
        offer.durability == 'transient_local'
    return reliable_ok and latched_ok


def for_subscription(offers: Sequence[QosProfile], *, depth: int = DEEP_HISTORY) -> QosProfile:
    """What to request so that every offer matches (rosbag2 ``adapt_request_to_offers``):
    reliable only if all offer reliable, transient_local only if all offer it."""
    reliable = bool(offers) and all(p.reliability == 'reliable' for p in offers)
    latched = bool(offers) and all(p.durability == 'transient_local' for p in offers)
    return QosProfile(history='keep_last', depth=depth,
                      reliability='reliable' if reliable else 'best_effort',
                      durability='transient_local' if latched else 'volatile',
                      deadline=UNSPECIFIED, lifespan=UNSPECIFIED, liveliness='system_default',
                      liveliness_lease_duration=UNSPECIFIED)


def for_playback(offers: Sequence[QosProfile], *, depth: int = DEEP_HISTORY) -> QosProfile:
    """What replay offers (rosbag2 ``adapt_offer_to_recorded_offers``): the recorded offer
    when all agree on what affects compatibility, else the default; history keep_last."""
    if offers and all(_compatible_core(p) == _compatible_core(offers[0]) for p in offers):
        p = offers[0]
        reliability = p.reliability if p.reliability in ('reliable', 'best_effort') else 'reliable'
        durability = p.durability if p.durability in ('volatile', 'transient_local') else 'volatile'
        return QosProfile(history='keep_last', depth=depth, reliability=reliability,
                          durability=durability, deadline=_finite_or_unspecified(p.deadline),
                          lifespan=_finite_or_unspecified(p.lifespan),
                          liveliness=(p.liveliness if p.liveliness in ('automatic',
                                      'manual_by_topic') else 'system_default'),
                          liveliness_lease_duration=_finite_or_unspecified(
                              p.liveliness_lease_duration),
                          avoid_ros_namespace_conventions=p.avoid_ros_namespace_conventions)
    return QosProfile(history='keep_last', depth=depth, deadline=UNSPECIFIED,
                      lifespan=UNSPECIFIED, liveliness='system_default',
                      liveliness_lease_duration=UNSPECIFIED)


def _finite_or_unspecified(t: QosTime) -> QosTime:
    return UNSPECIFIED if t == INFINITE else t
