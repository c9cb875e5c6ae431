"""CDR bytes of the messages written without ROS (an offline solve's JointStates), by rosbags.

rosbags' ``serialize_cdr`` (little-endian, XCDR1 plain, ROS 2 Jazzy types) gives byte for
byte what the hand-written encoder this module held before gave (test_bag_results keeps
those bytes). It costs about 2 µs more a message (13 against 11 µs of CPU for a 5-joint
state from numpy rows), 40 ms on a 10 000-step solve, whose bag takes about 0.5 s of CPU
in all. The typestore is loaded on first use (about 0.3 s), so importing this module
stays cheap.
"""
from __future__ import annotations

import functools
from typing import Any, Sequence

import numpy as np

JOINT_STATE = 'sensor_msgs/msg/JointState'


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags' typestore of the ROS 2 Jazzy messages."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def encode_joint_state(stamp_ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = '') -> bytes:
    """A serialized ``sensor_msgs/msg/JointState``."""
    store = typestore()
    types = store.types
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id=frame_id)
    message = types[JOINT_STATE](
        header=header, name=list(names), position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64))
    return bytes(store.serialize_cdr(message, JOINT_STATE, little_endian=True))
