"""goal: send a desired-output trajectory to the feedforward, then exit.

    ul-inverse goal SYSTEM --to Y1 Y2 ... [--duration T]      rest-to-rest to a target
    ul-inverse goal SYSTEM --file TRAJ.csv [--offset T]       a trajectory file (CSV/YAML)
    options: [--at T | --after S] [--wait] [--timeout S] [--ros-args ...]

``--to``: one point, the target at rest at ``--duration`` seconds from the start; the
feedforward joins to it from wherever its plan is (a smooth rest-to-rest move when it
rests). ``--file``: the file's rows (t, outputs, optionally _dot and _ddot columns), times
counted from the first row, plus ``--offset``. ``--at T``: header.stamp = T (ROS time in
seconds, simulated time under sim time): the goal starts then, which makes runs repeatable;
``--after S``: the goal starts S seconds after it is sent (stamped once a feedforward has
subscribed), so that it is planned before it is due however long discovery took; without
either the stamp is 0, "start now".

The message is published reliable and transient-local (a late recorder still gets it) once
a feedforward has subscribed (within --timeout). Discovery is not symmetric: the
feedforward's reader may match this publisher after the sample was sent and miss it, so
without an answer within RESEND_S the same message is sent again (up to RESENDS times);
its copies carry one send id in ``header.frame_id`` and the feedforward takes the first
(messages.send_id). The command exits when the feedforward's status names the goal as accepted (exit 0) or refused (exit
1, with the reason), plus --linger seconds for late latched subscribers (recorders); with
no answer it exits 0 after --linger, or with --wait 1 after --timeout.
"""
from __future__ import annotations

import argparse
import sys
import time
import uuid
from typing import Sequence

import numpy as np

PROG = 'ul-inverse goal'
FEEDFORWARD_NODE = 'feedforward'   # the node whose subscription the goal waits for
MATCH_SETTLE = 0.5                 # s after the match before publishing (see main)
LINGER = 3.0                       # s to wait for the answer, then to stay (see --linger)
RESEND_S = 1.0                     # s without an answer: the goal is sent again,
RESENDS = 3                        # at most this many times


def parse(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description='Send a desired-output '
                                     'trajectory to the feedforward node.')
    parser.add_argument('system', help='the machine (names the outputs), or a model file')
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument('--to', nargs='+', type=float, metavar='Y',
                      help='target outputs, in the order of the model\'s outputs')
    what.add_argument('--file', help='trajectory file: t, outputs [, _dot, _ddot columns]')
    parser.add_argument('--duration', type=float, default=5.0,
                        help='seconds to the target (--to; default 5)')
    parser.add_argument('--offset', type=float, default=0.0,
                        help='added to the file\'s times (--file; default 0)')
    when = parser.add_mutually_exclusive_group()
    when.add_argument('--at', type=float, default=None,
                      help='start time (header.stamp, ROS time in s); default: now')
    when.add_argument('--after', type=float, default=None, metavar='S',
                      help='start S seconds after it is sent (header.stamp = the time '
                           'it is sent + S), so that the feedforward plans it before it '
                           'is due, however long finding the feedforward took')
    parser.add_argument('--wait', action='store_true',
                        help='wait for the feedforward to accept or refuse it')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for a subscriber (and with --wait, the answer)')
    parser.add_argument('--linger', type=float, default=LINGER,
                        help=f'without --wait: wait this long for the answer; then stay '
                             f'this long for late (transient-local) subscribers such as a '
                             f'recorder (default {LINGER:g} s)')
    parser.add_argument('--links', type=int, default=None, help='elastic_arm: 1 or 2 links')
    parser.add_argument('--topic', default='desired_outputs')
    parser.add_argument('--no-check', action='store_true',
                        help='send the goal without checking it here (to test the '
                             'feedforward\'s own checks)')
    return parser.parse_args(argv)


def build_goal(args: argparse.Namespace):
    """(output names, time_from_start, positions, velocities, accelerations) checked
    against the model (raises ValueError with the reason)."""
    from ..core.files import read_trajectory
    from ..core.models import get_model
    from ..loop.goals import Goal, check_goal
    model = get_model(args.system, {'links': args.links} if args.links else {})
    names = model.output_names
    if args.to is not None:
        if len(args.to) != len(names) and not args.no_check:
            raise ValueError(f'--to needs {len(names)} values ({", ".join(names)}), '
                             f'got {len(args.to)}')
        if not args.duration > 0:
            raise ValueError(f'--duration must be > 0, got {args.duration}')
        t = np.array([args.duration])
        y = np.array([args.to], dtype=float)
        yd = ydd = np.zeros_like(y)
    else:
        data = read_trajectory(args.file, names)
        t = data.t - data.t[0] + args.offset
        y, yd, ydd = data.y, data.yd, data.ydd
    if args.after is not None and not 0.0 <= args.after < 1e9:
        raise ValueError(f'--after must be >= 0 s, got {args.after}')
    if not args.no_check:
        # a vehicle's goal may end in motion (the feedforward continues it; whether it may
        # end at rest is for the feedforward to say: the aircraft cannot rest)
        check_goal(Goal(names=names, time_from_start=t, positions=y, velocities=yd,
                        accelerations=ydd), names, moving_end=model.steady_motion is not None)
    return names, t, y, yd, ydd


def _matched(node, pub) -> bool:
    """A feedforward subscribes (by node name, so that a recorder does not count) and the
    publisher has matched every subscription the graph shows."""
    infos = node.get_subscriptions_info_by_topic(pub.topic_name)
    has_ff = any(i.node_name == FEEDFORWARD_NODE for i in infos)
    return has_ff and pub.get_subscription_count() >= len(infos)


def main(argv: Sequence[str] | None = None) -> int:
    from .common import ros_session, split_ros_args
    argv = list(sys.argv[1:] if argv is None else argv)
    own, ros_args = split_ros_args(argv)
    args = parse(own)
    try:
        names, t, y, yd, ydd = build_goal(args)
    except ValueError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 2
    with ros_session(ros_args, program='goal') as stop:
        return _send(args, names, t, y, yd, ydd, stop)


def _send(args, names, t, y, yd, ydd, stop) -> int:
    """Publish the goal, wait for the feedforward's answer; the command's exit status."""
    from rclpy.node import Node

    from . import messages as msgs
    msg = msgs.goal_msg(names, t, y, yd, ydd,
                        stamp_ns_=0 if args.at is None else int(round(args.at * 1e9)))
    msg.header.frame_id = f'{msgs.SEND_ID}{uuid.uuid4().hex}'
    node = Node('goal')
    try:
        sender = _Sender(node, args.topic, msgs.goal_digest(msg), stop)
        deadline = time.monotonic() + args.timeout
        if not sender.spin_until(args.timeout, sender.matched):
            print(f'{PROG}: no feedforward subscribed to {sender.pub.topic_name} within '
                  f'{args.timeout:g} s (is it running, in this ROS_DOMAIN_ID?)', file=sys.stderr)
            return 1
        if args.after is not None:      # stamped now: it is sent after MATCH_SETTLE
            ns = node.get_clock().now().nanoseconds + int(round((MATCH_SETTLE + args.after)
                                                                * 1e9))
            msg.header.stamp = msgs.time_msg(ns)
            sender.digest = msgs.goal_digest(msg)
        sender.deliver(msg, deadline, f'({len(t)} points, {t[-1]:g} s)')
        wait = max(deadline - time.monotonic(), 1.0) if args.wait else args.linger
        answer = sender.answer_within(msg, wait)
        if not answer:
            if args.wait:
                print(f'{PROG}: no answer from the feedforward within {args.timeout:g} s',
                      file=sys.stderr)
                return 1
            print(f'{PROG}: no answer from the feedforward yet', file=sys.stderr)
            return 0
        accepted = answer.get('goal_status') == 'accepted'
        print(f'{PROG}: {"accepted" if accepted else "refused"}: '
              f'{answer.get("goal_note", "")}', file=sys.stderr, flush=True)
        sender.spin_until(args.linger, lambda: False)     # for late latched readers (recorders)
        return 0 if accepted else 1
    finally:
        node.destroy_node()


class _Sender:
    """The goal's publisher and the subscription to the feedforward's (latched) status,
    which names the goal by its digest once it has taken or refused it."""

    def __init__(self, node, topic: str, digest: str, stop) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from trajectory_msgs.msg import JointTrajectory
        self.node, self.digest, self.stop = node, digest, stop
        latched = dict(reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = node.create_publisher(JointTrajectory, topic, QoSProfile(depth=1, **latched))
        node.create_subscription(DiagnosticArray, 'feedforward/status', self._on_status,
                                 QoSProfile(depth=5, **latched))
        self.answer: dict[str, str] = {}
        self.sent: list[float] = []
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)

    def _on_status(self, status) -> None:
        from . import messages as msgs
        values = msgs.status_values(status)
        if self.sent and values.get('goal') == self.digest \
                and values.get('goal_status') in ('accepted', 'refused'):
            self.answer.update(values)

    def matched(self) -> bool:
        return _matched(self.node, self.pub)

    def spin_until(self, seconds: float, done) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not self.stop.requested:
            if done():
                return True
            self.executor.spin_once(timeout_sec=min(0.05, max(end - time.monotonic(), 0.0)))
        return done()

    def publish(self, msg) -> None:
        self.pub.publish(msg)
        self.sent.append(time.monotonic())

    def deliver(self, msg, deadline: float, what: str) -> None:
        """Publish once the subscriber has had time to match this publisher too (discovery is
        not symmetric; should it still miss the sample, answer_within sends it again)."""
        from rclpy.duration import Duration
        self.spin_until(MATCH_SETTLE, lambda: False)
        self.publish(msg)
        self.pub.wait_for_all_acked(Duration(seconds=max(1.0, deadline - time.monotonic())))
        print(f'{PROG}: sent goal {self.digest} {what} to {self.pub.topic_name}', file=sys.stderr)

    def answer_within(self, msg, wait: float) -> dict[str, str]:
        """The feedforward's answer within ``wait`` seconds ({} if none), sending the goal
        again every RESEND_S without one, at most RESENDS times."""
        end = time.monotonic() + wait
        while not self.spin_until(min(RESEND_S, end - time.monotonic()), lambda: bool(self.answer)) \
                and len(self.sent) <= RESENDS and time.monotonic() < end:
            print(f'{PROG}: no answer yet: sending goal {self.digest} again', file=sys.stderr)
            self.publish(msg)
        self.spin_until(end - time.monotonic(), lambda: bool(self.answer))
        return self.answer
