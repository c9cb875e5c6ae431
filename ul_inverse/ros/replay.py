"""``ul-inverse replay BAG [--rate R] [--topics ...] [--clock [HZ]]``: the replay node.

Publishes a bag's messages as recorded (the raw CDR bytes, the original types, a QoS
adapted from the recorded offers like ``ros2 bag play``) with the original timing scaled
by ``1/rate``. ``--clock`` also publishes ``/clock`` (rosgraph_msgs/Clock) with the bag
time, and leaves out the bag's own ``/clock``. Stops on SIGINT/SIGTERM.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

from ..bag.errors import BagError
from ..bag.metadata import Topic
from ..bag.qos import DEEP_HISTORY, for_playback
from ..bag.schemas import message_class
from ..bag.reader import BagMessage, BagReader
from .common import StopFlag, ros_session, split_ros_args
from .qos import to_rclpy

PROG = 'ul-inverse replay'
NODE_NAME = 'replay'
CLOCK_TOPIC = '/clock'
# /clock publication rate with --clock and no value [Hz] (ros2 bag play's --clock default)
DEFAULT_CLOCK_HZ = 40.0
# longest single sleep: bounds the reaction time to a signal [s]
MAX_SLEEP_S = 0.05
# at the end: how long to wait for reliable subscribers to acknowledge everything [s]
ACK_TIMEOUT_S = 5.0
# after that: how long the middleware's teardown may take before the process just exits [s]
TEARDOWN_S = 10.0
# with --wait-for-subscribers: once every publisher sees a subscriber, wait this long more
# so that the subscribers have matched the publishers too (discovery is not symmetric: a
# volatile reader that matches late skips what was sent before) [s]
MATCH_SETTLE_S = 0.5


@dataclass(frozen=True)
class ReplayOptions:
    rate: float = 1.0
    topics: tuple[str, ...] = ()           # empty: all
    clock_hz: float | None = None          # None: no /clock
    delay: float = 0.0
    wait_for_subscribers: float | None = None   # seconds to wait, None: do not wait
    depth: int = DEEP_HISTORY

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise ValueError(f'--rate must be > 0, got {self.rate}')
        if self.clock_hz is not None and not self.clock_hz > 0:
            raise ValueError(f'--clock must be > 0 Hz, got {self.clock_hz}')
        if self.delay < 0:
            raise ValueError(f'--delay must be >= 0, got {self.delay}')


def select_topics(bag_topics: Iterable[str], wanted: Sequence[str], *, clock: bool) -> list[str]:
    """The bag's topics to play: ``wanted`` (``x`` means ``/x``) or all; ``/clock`` left out
    when replay makes its own."""
    names = list(bag_topics)
    if wanted:
        absolute = {w if w.startswith('/') else '/' + w for w in wanted}
        missing = sorted(absolute - set(names))
        if missing:
            raise ValueError(f'--topics: not in the bag: {", ".join(missing)} '
                             f'(the bag has {", ".join(sorted(names))})')
        names = [n for n in names if n in absolute]
    if clock:
        names = [n for n in names if n != CLOCK_TOPIC]
    return names


class ReplayNode(Node):
    """The ``replay`` node: one publisher per topic of the bag (and ``/clock``)."""

    def __init__(self, topics: Sequence[Topic], options: ReplayOptions) -> None:
        super().__init__(NODE_NAME)
        self.publishers_by_topic: dict[str, Any] = {}
        for topic in topics:
            qos = to_rclpy(for_playback(topic.offered_qos_profiles, depth=options.depth))
            self.publishers_by_topic[topic.name] = self.create_publisher(
                message_class(topic.type), topic.name, qos)
        self.clock_publisher = None
        if options.clock_hz is not None:
            self.clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC,
                                                         QoSProfile(depth=100))

    def publish_clock(self, bag_time_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(bag_time_ns, 1_000_000_000)
        self.clock_publisher.publish(msg)

    def all_subscribed(self) -> bool:
        publishers = list(self.publishers_by_topic.values())
        if self.clock_publisher is not None:     # (a reader of the clock too)
            publishers.append(self.clock_publisher)
        return all(p.get_subscription_count() > 0 for p in publishers)

    def wait_for_acks(self, timeout: float) -> None:
        end = time.monotonic() + timeout
        for p in self.publishers_by_topic.values():
            p.wait_for_all_acked(Duration(seconds=max(end - time.monotonic(), 0.0)))


def play(node: Any, messages: Iterable[BagMessage], options: ReplayOptions,
         stop: StopFlag) -> int:
    """Publish ``messages`` (log-time order) at their times scaled by the rate; the count."""
    count = 0
    start_wall: int | None = None
    start_bag = 0
    clock_period = (1e9 / options.clock_hz) if options.clock_hz else None
    next_clock = 0.0

    def bag_now(now: int) -> int:
        return start_bag + int((now - start_wall) * options.rate)

    for message in messages:
        if start_wall is None:
            start_wall = time.monotonic_ns() + int(options.delay * 1e9)
            start_bag = message.log_time
            next_clock = float(start_wall)
        due = start_wall + (message.log_time - start_bag) / options.rate
        while True:
            now = time.monotonic_ns()
            if clock_period is not None and now >= next_clock:
                node.publish_clock(max(bag_now(now), start_bag))
                next_clock += clock_period * max(1, int((now - next_clock) // clock_period) + 1)
            wait = due - now
            if wait <= 0:
                break
            horizon = min(wait, next_clock - now) if clock_period is not None else wait
            if stop.wait(max(min(horizon / 1e9, MAX_SLEEP_S), 0.0)):
                return count
        publisher = node.publishers_by_topic.get(message.topic)
        if publisher is not None:
            publisher.publish(message.data)
            count += 1
    return count


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description='Play a bag back on its topics.')
    p.add_argument('bag')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    p.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                   help='play only these topics')
    p.add_argument('--clock', nargs='?', type=float, const=DEFAULT_CLOCK_HZ, default=None,
                   metavar='HZ', help=f'publish /clock from the bag time (default '
                   f'{DEFAULT_CLOCK_HZ:g} Hz)')
    p.add_argument('--delay', type=float, default=0.0, metavar='S',
                   help='wait S seconds after creating the publishers')
    p.add_argument('--wait-for-subscribers', type=float, nargs='?', const=10.0, default=None,
                   metavar='S', help='first wait (at most S s, default 10) until every topic '
                   'has a subscriber (/clock too, with --clock)')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    own, ros_args = split_ros_args(list(sys.argv[1:] if argv is None else argv))
    args = build_parser().parse_args(own)
    try:
        options = ReplayOptions(rate=args.rate, topics=tuple(args.topics), clock_hz=args.clock,
                                delay=args.delay, wait_for_subscribers=args.wait_for_subscribers)
        with BagReader(args.bag) as reader:
            names = select_topics(reader.topics, options.topics,
                                  clock=options.clock_hz is not None)
            return replay(reader, names, options, ros_args)
    except (BagError, ValueError) as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 1


def replay(reader: BagReader, names: Sequence[str], options: ReplayOptions,
           ros_args: Sequence[str] = ()) -> int:
    with ros_session(ros_args, program=NODE_NAME) as stop:
        node = ReplayNode([reader.topics[n] for n in names], options)
        try:
            if options.wait_for_subscribers is not None:
                end = time.monotonic() + options.wait_for_subscribers
                while not node.all_subscribed() and time.monotonic() < end:
                    if stop.wait(0.02):
                        break
                stop.wait(MATCH_SETTLE_S)
            count = play(node, reader.messages(names), options, stop) if names else 0
            if not stop.requested:
                node.wait_for_acks(ACK_TIMEOUT_S)
            print(f'{PROG}: {count} messages on {len(names)} topics from {reader.path}'
                  + (' (stopped)' if stop.requested else ''), file=sys.stderr, flush=True)
            guard = _teardown_guard()
        finally:
            node.destroy_node()
    guard.cancel()
    return 0


def _teardown_guard() -> threading.Timer:
    """Everything is played (and acknowledged, or past ACK_TIMEOUT_S) before this: a
    teardown of the middleware that takes longer than TEARDOWN_S (destroy_node hung in Fast
    DDS, rarely, after a subscriber left: seen 2 in ~200 runs) ends the process at once,
    with exit status 0 and a line saying so, instead of hanging."""
    def give_up() -> None:
        print(f'{PROG}: the middleware did not shut down within {TEARDOWN_S:g} s; exiting',
              file=sys.stderr, flush=True)
        os._exit(0)
    timer = threading.Timer(TEARDOWN_S, give_up)
    timer.daemon = True
    timer.start()
    return timer


if __name__ == '__main__':
    sys.exit(main())
