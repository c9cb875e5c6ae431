"""The machine as a ``visualization_msgs/MarkerArray`` on ``visualization`` (frame ``world``).

The plant owns a :class:`MarkerPublisher` and calls :meth:`MarkerPublisher.publish` each
cycle::

    # in PlantNode.__init__, after self.problem exists:
    from .markers import MarkerPublisher
    self.markers = MarkerPublisher(self, self.model, self.problem.params)
    # in publish_state(ns, u), after joint_states:
    self.markers.publish(self.sim.q, ns)
    # in on_plan (optional), the desired path through the plan's coordinates (N, n):
    self.markers.set_planned_path(a['positions'])

The parts come from ``ul_inverse.loop.drawing.Machine``. Every array is complete: one marker per
part, the same ids (a part's index) in the namespace of the system (the model's name) in
every array, all with action ADD; the first array starts with one DELETEALL, so that
markers of an earlier run on the topic go. The desired path (``set_desired_path`` with
outputs (N, m), ``set_planned_path`` with coordinates, or ``publish(..., desired_path=)``)
stays until the next one; none yet: the path marker is a strip of length zero at the
current output point.
Arrays are sent at most every ``period`` seconds of the stamps (``PUBLISH_PERIOD_S``;
0: every call), since the plant's cycle (5 ms) is faster than a viewer needs, and only
while something subscribes to the topic.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..loop.drawing import Machine
from ..loop.drawing.parts import Part, quaternion
from .messages import publisher

FRAME = 'world'
TOPIC = 'visualization'
PUBLISH_PERIOD_S = 0.04     # at most 25 arrays per second of stamp time
PATH_POINTS = 200           # set_planned_path keeps at most this many points
QOS_DEPTH = 10
MARKER_TYPE = {'sphere': Marker.SPHERE, 'box': Marker.CUBE, 'cylinder': Marker.CYLINDER,
               'line': Marker.LINE_STRIP, 'points': Marker.SPHERE_LIST}
NS = 1_000_000_000


def stamp_msg(stamp: Any) -> Time:
    """A ``builtin_interfaces/Time`` from a Time (returned as it is) or integer nanoseconds."""
    if isinstance(stamp, Time):
        return stamp
    if hasattr(stamp, 'to_msg'):        # rclpy.time.Time
        return stamp.to_msg()
    ns = int(stamp)
    if ns < 0:
        raise ValueError(f'stamp must not be negative, got {ns} ns')
    return Time(sec=ns // NS, nanosec=ns % NS)


def _ns(stamp: Time) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


def part_marker(part: Part, marker_id: int, namespace: str, stamp: Time,
                frame_id: str = FRAME, into: Marker | None = None) -> Marker:
    """The ADD marker of one part (``into``: that marker rewritten, not a new one: building a
    Marker costs ~0.5 ms in Python, a fifth of the plant's time at 25 arrays a second). A
    line or point list whose points are those ``into`` already holds keeps its Point
    messages (the desired path: up to PATH_POINTS of them, new only with a new plan)."""
    m = into if into is not None else Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns = namespace
    m.id = int(marker_id)
    m.type = MARKER_TYPE[part.kind]
    m.action = Marker.ADD
    x, y, z, w = quaternion(part.rotation)
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z = x, y, z
    m.pose.orientation.w = w
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(c) for c in part.center)
    if part.kind == 'line':
        m.scale.x = float(part.size[0])
    elif part.kind == 'points':
        m.scale.x = m.scale.y = m.scale.z = float(part.size[0])
    else:
        m.scale.x, m.scale.y, m.scale.z = (float(s) for s in part.size)
    if part.kind in ('line', 'points') and not _same_points(m.points, part.points):
        m.points = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in part.points]
    r, g, b, a = part.color
    m.color = ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
    return m


def _same_points(points: Sequence[Point], xyz: Any) -> bool:
    """Whether the Point messages hold exactly the rows of ``xyz`` (N, 3)."""
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    if len(points) != len(xyz):
        return False
    if not len(points):
        return True
    held = np.array([(p.x, p.y, p.z) for p in points], dtype=float)
    return bool(np.array_equal(held, xyz))


def delete_all(namespace: str, stamp: Time, frame_id: str = FRAME) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns = namespace
    m.action = Marker.DELETEALL
    return m


def marker_array(parts: Sequence[Part], namespace: str, stamp: Time, *,
                 clear: bool = False, frame_id: str = FRAME,
                 reuse: Sequence[Marker] = ()) -> MarkerArray:
    """One ADD marker per part, id = its index; ``clear``: a DELETEALL before them;
    ``reuse``: markers of an earlier array to rewrite (one per part, in order)."""
    markers = [delete_all(namespace, stamp, frame_id)] if clear else []
    old = list(reuse) if len(reuse) == len(parts) else [None] * len(parts)
    markers += [part_marker(p, i, namespace, stamp, frame_id, into=o)
                for i, (p, o) in enumerate(zip(parts, old))]
    return MarkerArray(markers=markers)


class MarkerPublisher:
    """Publishes the drawing of ``model`` with parameter values ``params`` on ``topic``
    (relative: follows the node's namespace). See the module docstring for the calls."""

    def __init__(self, node: Any, model: Any, params: Mapping[str, Any] | None = None,
                 topic: str = TOPIC, *, period: float = PUBLISH_PERIOD_S,
                 frame_id: str = FRAME) -> None:
        if not period >= 0:
            raise ValueError(f'MarkerPublisher: period must be >= 0 s, got {period!r}')
        self.machine = Machine(model, params)
        self.namespace = self.machine.system
        self.frame_id = frame_id
        self.period_ns = int(round(period * NS))
        self.publisher = publisher(node, MarkerArray, topic, QOS_DEPTH)
        self.desired_path: np.ndarray | None = None
        self.sent = 0
        self._last_ns: int | None = None
        self._parts: list[Marker] = []      # the last array's part markers, rewritten next

    def set_desired_path(self, outputs: Any) -> None:
        """The desired path from now on: outputs (N, m) in the model's output order."""
        y = np.atleast_2d(np.asarray(outputs, dtype=float))
        if len(y) and y.shape[1] != len(self.machine.model.output_names):
            raise ValueError(f'desired_path must have {len(self.machine.model.output_names)} '
                             f'columns ({", ".join(self.machine.model.output_names)}), got '
                             f'shape {y.shape}')
        self.desired_path = y

    def set_planned_path(self, positions: Any, *, max_points: int = PATH_POINTS) -> None:
        """The desired path through the outputs of planned coordinates (N, n), e.g. the
        ``plan`` positions; at most ``max_points`` of them (evenly, both ends kept)."""
        qs = np.atleast_2d(np.asarray(positions, dtype=float))
        if len(qs) > max_points:
            qs = qs[np.unique(np.linspace(0, len(qs) - 1, max_points).round().astype(int))]
        self.set_desired_path(self.machine.outputs_of_rows(qs))

    def build(self, q: Any, stamp: Any, desired_path: Any = None) -> MarkerArray:
        """The array for ``q`` at ``stamp`` (int ns or a Time), without sending it."""
        if desired_path is not None:
            self.set_desired_path(desired_path)
        parts = self.machine.parts(q, self.desired_path)
        array = marker_array(parts, self.namespace, stamp_msg(stamp), clear=self.sent == 0,
                             frame_id=self.frame_id, reuse=self._parts)
        self._parts = [m for m in array.markers if m.action == Marker.ADD]
        return array

    def publish(self, q: Any, stamp: Any, desired_path: Any = None) -> bool:
        """Send the array for ``q`` unless one went less than ``period`` before ``stamp``
        (a path given then is kept for the next one). True if an array was sent."""
        t = stamp_msg(stamp)
        ns = _ns(t)
        if desired_path is not None:
            self.set_desired_path(desired_path)
        due = (self._last_ns is None or ns < self._last_ns
               or ns - self._last_ns >= self.period_ns)
        if not due:
            return False
        if self.publisher.get_subscription_count() == 0:
            return False        # nobody to draw for: building the array is most of the cost
        self.publisher.publish(self.build(q, t))
        self.sent += 1
        self._last_ns = ns
        return True
