"""A minimal CDR (little-endian, XCDR1 plain) encoder for the messages written offline.

Only what :mod:`ul_inverse.bag.results` needs — ``sensor_msgs/msg/JointState`` — so that
writing a result bag needs neither rclpy nor a DDS. The bytes are exactly what Fast DDS
puts on the wire (tests compare them with rclpy's deserializer and rosbags').
"""
from __future__ import annotations

import struct
from typing import Sequence

ENCAPSULATION_CDR_LE = b'\x00\x01\x00\x00'


class CdrWriter:
    """Appends CDR primitives with their alignment (relative to the body start)."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def _align(self, size: int) -> None:
        self._buf.extend(b'\x00' * (-len(self._buf) % size))

    def uint32(self, value: int) -> None:
        self._align(4)
        self._buf.extend(struct.pack('<I', value))

    def int32(self, value: int) -> None:
        self._align(4)
        self._buf.extend(struct.pack('<i', value))

    def string(self, value: str) -> None:
        data = value.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self._buf.extend(data)

    def strings(self, values: Sequence[str]) -> None:
        self.uint32(len(values))
        for v in values:
            self.string(v)

    def float64s(self, values: Sequence[float]) -> None:
        self.uint32(len(values))
        if len(values):
            self._align(8)
            self._buf.extend(struct.pack(f'<{len(values)}d', *map(float, values)))

    def time(self, stamp_ns: int) -> None:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.int32(sec)
        self.uint32(nanosec)

    def getvalue(self) -> bytes:
        return ENCAPSULATION_CDR_LE + bytes(self._buf)


def encode_joint_state(stamp_ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = '') -> bytes:
    """A serialized ``sensor_msgs/msg/JointState``."""
    w = CdrWriter()
    w.time(stamp_ns)
    w.string(frame_id)
    w.strings(names)
    w.float64s(position)
    w.float64s(velocity)
    w.float64s(effort)
    return w.getvalue()
