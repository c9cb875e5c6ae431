"""Messages <-> arrays, for the nodes of the loop (doc/interfaces.md, Topics).

Times: ROS stamps are integer nanoseconds here; the planner works in seconds relative to a
fixed origin (``TimeAxis``) so that grid times k dt stay exact in floating point.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..loop.goals import Goal, GoalError, goal_digest

NS = 1_000_000_000
SEND_ID = 'send-id:'   # header.frame_id of a goal that may come again (send_id)
# the history the loop's streams keep (control, predicted_state, joint_states, outputs,
# applied_control, /clock; reliable): what a reliable reader that fell behind can still be
# given again. With 10, a recorder stopped for 0.4 s (SIGSTOP, a loop in lockstep) lost
# 33-76 control ticks in 2 of 3 runs; with 1000, none in 4
STREAM_DEPTH = 1000
STATUS_LEVEL = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
                'error': DiagnosticStatus.ERROR}


def publisher(node, msg_type: Any, topic: str, qos: Any):
    """``node.create_publisher`` without rclpy's default QoS event handlers (the warnings
    of a reader with an incompatible QoS or type): each is a waitable that every executor
    turn adds to its wait set, and the loop's nodes turn 200-1000 times a second. Measured
    idle here, a node with a 200 Hz timer and 8 publishers: 0.18-0.23 of a core with them,
    0.14 without; in a wall-clock crane loop the feedforward 0.39-0.40 -> 0.33-0.34. A
    reader that does not match is still warned on its own side (rclpy's and rclcpp's
    default), and our publishers offer reliable delivery (the latched ones transient local
    too), which every reader's request accepts."""
    from rclpy.event_handler import PublisherEventCallbacks
    return node.create_publisher(msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(
        use_default_callbacks=False))


def subscription(node, msg_type: Any, topic: str, callback: Any, qos: Any, **kwargs: Any):
    """``node.create_subscription`` without rclpy's default QoS event handlers, as
    :func:`publisher`, for the streams the loop's own nodes send each other (each handler a
    waitable in every executor turn). Not for what users send (``desired_outputs``): there
    the reader's warning of an incompatible offer is kept."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    return node.create_subscription(msg_type, topic, callback, qos,
                                    event_callbacks=SubscriptionEventCallbacks(
                                        use_default_callbacks=False), **kwargs)


# --- time ------------------------------------------------------------------------------

def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces Time or Duration -> integer nanoseconds."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def time_msg(ns: int) -> Time:
    ns = int(ns)
    return Time(sec=ns // NS, nanosec=ns % NS)


def duration_msg(ns: int) -> Duration:
    ns = int(ns)
    return Duration(sec=ns // NS, nanosec=ns % NS)


@dataclass(frozen=True)
class TimeAxis:
    """Planner seconds <-> ROS nanoseconds: t = (ns - origin_ns) / 1e9; grid k dt <-> ns
    exactly (dt a whole number of nanoseconds)."""
    origin_ns: int
    dt_ns: int

    @classmethod
    def make(cls, origin_s: float, dt: float) -> 'TimeAxis':
        dt_ns = int(round(dt * NS))
        if dt_ns <= 0 or abs(dt_ns - dt * NS) > 1e-3:
            raise ValueError(f'dt must be a whole number of nanoseconds, got {dt!r}')
        return cls(int(round(origin_s * NS)), dt_ns)

    def seconds(self, ns: int) -> float:
        return (int(ns) - self.origin_ns) / NS

    def grid_ns(self, k: int) -> int:
        return self.origin_ns + int(k) * self.dt_ns

    def ns(self, t: float) -> int:
        return self.origin_ns + int(round(t * NS))


# --- goals -----------------------------------------------------------------------------

def goal_from_msg(msg: JointTrajectory, axis: TimeAxis) -> Goal:
    """A desired_outputs message as a planner Goal (GoalError for ragged points)."""
    names = tuple(msg.joint_names)
    m = len(names)
    pts = list(msg.points)
    tfs = np.array([stamp_ns(p.time_from_start) / NS for p in pts], dtype=float)
    cols: dict[str, np.ndarray | None] = {}
    for what in ('positions', 'velocities', 'accelerations'):
        lengths = {len(getattr(p, what)) for p in pts}
        if lengths <= {0}:
            cols[what] = None
            continue
        if lengths != {m}:
            i = next(i for i, p in enumerate(pts) if len(getattr(p, what)) != m)
            raise GoalError(f'point {i}: {len(getattr(pts[i], what))} {what} for {m} joint '
                            'names (give one per name, or none at all)')
        cols[what] = np.array([list(getattr(p, what)) for p in pts], dtype=float)
    if pts and m and cols['positions'] is None:      # (no names: check_goal says so)
        raise GoalError('the points have no positions')
    start_ns = stamp_ns(msg.header.stamp)
    start = None if start_ns == 0 else axis.seconds(start_ns)
    positions = cols['positions'] if cols['positions'] is not None else np.zeros((0, m))
    return Goal(names=names, time_from_start=tfs, positions=positions,
                velocities=cols['velocities'], accelerations=cols['accelerations'],
                start=start)


def goal_msg(names: Sequence[str], time_from_start: Sequence[float], positions: np.ndarray,
             velocities: np.ndarray | None = None, accelerations: np.ndarray | None = None,
             *, stamp_ns_: int = 0) -> JointTrajectory:
    """A desired_outputs message (stamp 0: start now)."""
    msg = JointTrajectory()
    msg.header.stamp = time_msg(stamp_ns_)
    msg.joint_names = list(names)
    for i, t in enumerate(time_from_start):
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in positions[i]]
        if velocities is not None:
            pt.velocities = [float(x) for x in velocities[i]]
        if accelerations is not None:
            pt.accelerations = [float(x) for x in accelerations[i]]
        pt.time_from_start = duration_msg(int(round(float(t) * NS)))
        msg.points.append(pt)
    return msg


def send_id(msg: JointTrajectory) -> str | None:
    """The send id of a goal (``header.frame_id`` starting with ``SEND_ID``), or None.
    A sender that may send a goal again until it is answered puts one id in all its copies;
    the feedforward takes the first copy of each id."""
    frame = str(msg.header.frame_id)
    return frame if frame.startswith(SEND_ID) and len(frame) > len(SEND_ID) else None


def joint_state(ns: int, names: Sequence[str], *, position: Any = None, velocity: Any = None,
                effort: Any = None) -> JointState:
    msg = JointState()
    msg.header.stamp = time_msg(ns)
    msg.name = list(names)
    if position is not None:
        msg.position = [float(x) for x in position]
    if velocity is not None:
        msg.velocity = [float(x) for x in velocity]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg


def joint_state_arrays(msg: JointState, names: Sequence[str]
                       ) -> tuple[int, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """(stamp ns, position, velocity, effort) in the order of ``names`` (None: missing)."""
    idx = _index(list(msg.name), names)
    out = []
    for field_ in (msg.position, msg.velocity, msg.effort):
        if idx is None or len(field_) != len(msg.name):
            out.append(None)
        else:
            arr = np.asarray(field_, dtype=float)[idx]
            out.append(arr if np.all(np.isfinite(arr)) else None)
    return stamp_ns(msg.header.stamp), out[0], out[1], out[2]


def _index(have: list[str], want: Sequence[str]) -> list[int] | None:
    try:
        return [have.index(n) for n in want]
    except ValueError:
        return None


def trajectory_msg(ns0: int, times_ns: Sequence[int], names: Sequence[str], *,
                   positions: np.ndarray | None = None, velocities: np.ndarray | None = None,
                   efforts: np.ndarray | None = None) -> JointTrajectory:
    """A plan message: header.stamp = ns0, points at times_ns (absolute, >= ns0)."""
    msg = JointTrajectory()
    msg.header.stamp = time_msg(ns0)
    msg.joint_names = list(names)
    pts = []
    for i, t in enumerate(times_ns):
        pt = JointTrajectoryPoint()
        if positions is not None:
            pt.positions = positions[i].tolist()
        if velocities is not None:
            pt.velocities = velocities[i].tolist()
        if efforts is not None:
            pt.effort = efforts[i].tolist()
        pt.time_from_start = duration_msg(int(t) - ns0)
        pts.append(pt)
    msg.points = pts
    return msg


def trajectory_arrays(msg: JointTrajectory, names: Sequence[str]) -> dict[str, Any] | None:
    """{'t_ns': (N,), 'positions', 'velocities', 'efforts': (N, len(names)) or None} of a
    plan message, columns in the order of ``names``; None if the names do not fit."""
    idx = _index(list(msg.joint_names), names)
    if idx is None or not msg.points:
        return None
    ns0 = stamp_ns(msg.header.stamp)
    out: dict[str, Any] = {'t_ns': np.array([ns0 + stamp_ns(p.time_from_start)
                                             for p in msg.points], dtype=np.int64)}
    k = len(msg.joint_names)
    for what in ('positions', 'velocities', 'effort'):
        rows = [getattr(p, what) for p in msg.points]
        if all(len(r) == k for r in rows):
            arr = np.asarray(rows, dtype=float)[:, idx]
            out[what if what != 'effort' else 'efforts'] = arr if np.all(np.isfinite(arr)) else None
        else:
            out[what if what != 'effort' else 'efforts'] = None
    return out


# --- status ----------------------------------------------------------------------------

def status_msg(ns: int, name: str, level: str, message: str, values: Mapping[str, Any],
               hardware_id: str = '') -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = time_msg(ns)
    st = DiagnosticStatus()
    st.level = STATUS_LEVEL[level]
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    """The key-value pairs of the first status (empty if none)."""
    if not msg.status:
        return {}
    out = {kv.key: kv.value for kv in msg.status[0].values}
    out['_level'] = str(int.from_bytes(msg.status[0].level, 'little')
                        if isinstance(msg.status[0].level, bytes) else msg.status[0].level)
    out['_message'] = msg.status[0].message
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.6g}' if math.isfinite(v) else str(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_fmt(float(x)) if isinstance(x, (float, np.floating)) else str(x)
                               for x in v) + ']'
    return str(v)


def system_override(system: str | None) -> list:
    """``parameter_overrides`` for a node started as ``ul-inverse NODE SYSTEM``."""
    if not system:
        return []
    from rclpy.parameter import Parameter
    return [Parameter('system', Parameter.Type.STRING, system)]


class StatusPublisher:
    """A node's status, published twice: the detailed one on ``~/status`` (latched, so a
    late reader gets the latest; follows a rename of the node) and the same on
    ``/diagnostics`` (where diagnostic_aggregator and rqt_robot_monitor look). The
    status's name is the node's (with its namespace) and the system's; ``hardware_id``
    names the machine."""

    def __init__(self, node, hardware_id: str):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.status = publisher(node, DiagnosticArray, '~/status', latched)
        self.diagnostics = publisher(node, DiagnosticArray, '/diagnostics', 10)
        self.name = f'{node.get_fully_qualified_name().lstrip("/")}: {hardware_id}'
        self.hardware_id = hardware_id

    def publish(self, ns: int, level: str, message: str, values: Mapping[str, Any]) -> None:
        msg = status_msg(ns, self.name, level, message, values, self.hardware_id)
        self.status.publish(msg)
        self.diagnostics.publish(msg)
