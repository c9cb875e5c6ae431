"""``ul-inverse record [-o BAG] [TOPIC ...]``: the recorder node (name ``recorder``).

Subscribes, as their publishers appear, to the loop's topics (doc/interfaces.md, Topics;
relative names resolve in the node's namespace) or to the topics given, and writes each
message's bytes as received into an MCAP bag (:class:`~ul_inverse.bag.BagWriter`):
receive time as log time, the publisher's source time as publish time. Stops on
SIGINT/SIGTERM, ``--duration`` or ``--max-messages``, and finishes the file. Prints the
bag's path on stdout at start; ``recorder: recording TOPIC (TYPE)`` on stderr for each
topic as its subscription is made.

From Python: :func:`ul_inverse.loop.recording.start_recording` starts it as a process
(without loading rclpy into the caller).
"""
from __future__ import annotations

import argparse
import collections
import functools
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node

from ..bag.errors import BagError, DiskFullError
from ..bag.metadata import Topic
from ..bag.qos import DEEP_HISTORY, QosProfile, accepts, for_subscription
from ..bag.schemas import message_class
from ..bag.writer import FLUSH_PERIOD_S, BagSink, BagWriter, WriterOptions
from ..loop.recording import MATCHED_PREFIX, READY_PREFIX
from .common import StopFlag, make_executor, ros_session, spin, split_ros_args
from .qos import from_rclpy, to_rclpy

PROG = 'ul-inverse record'
NODE_NAME = 'recorder'
# the loop's topics (doc/interfaces.md, Topics), relative so that namespaces apply
DEFAULT_TOPICS: tuple[str, ...] = (
    'desired_outputs', 'control', 'predicted_state', 'plan', 'control_plan', 'joint_states',
    'outputs', 'applied_control', 'feedforward/status', 'plant/status', 'visualization',
    '/clock')
# how often the graph is polled for new publishers [s]
DISCOVERY_PERIOD_S = 0.2
# after a stop request, what was sent before it is taken before closing: at least DRAIN_S,
# then until DRAIN_QUIET_S pass with no message sent before the stop (the readers' queues
# hold no more of them: a spin returns at once while anything waits), at most DRAIN_MAX_S
# [s]. By what comes, not a fixed time: on a busy machine 0.3 s took only part of what the
# readers held (the last 17 of 300 messages, acknowledged by the reader, were lost)
# The quiet time grows with how late messages have been coming (sent -> received, the
# middleware's times): DRAIN_LATE_FACTOR times the latest of the last 2 to 4 s, at most
# DRAIN_QUIET_MAX_S (a lateness beyond it is taken for another host's clock, not counted).
# Beside another copy of the test suite 0.25 s of quiet lost the last 43 of 1508 messages
# sent before a stop, still on their way.
DRAIN_S = 0.3
DRAIN_QUIET_S = 0.25
DRAIN_LATE_FACTOR = 4.0
DRAIN_QUIET_MAX_S = 2.0
DRAIN_MAX_S = 10.0
# after the executor wakes for a message, the recorder waits this long and then takes every
# message waiting on any topic (RecorderNode.take_ready) [s]: an executor turn per message
# was most of its CPU, and the loop's nodes send 3-5 topics at each tick, 5 ms apart (a
# wall-clock crane loop, all its topics, idle: 0.57-0.62 of a core -> 0.20-0.21). The
# readers' queues (DEEP_HISTORY, 1000) hold 4 ms of any rate below 250 kHz; the log times
# are the middleware's receive times, not the take's. On the wall clock only: under sim
# time a message's log time is the clock when it is taken
BATCH_S = 0.004
# while a subscription is replaced (a publisher joined with a weaker QoS): messages
# remembered to write a sample that comes in through both subscriptions once
DEDUPE_MAX = 10_000


def drain(executor: Any, node: Any) -> None:
    """Take what was sent before the stop (see DRAIN_S): spin until no such message came
    for DRAIN_QUIET_S, after at least DRAIN_S and for at most DRAIN_MAX_S."""
    import rclpy
    node.stop_ns = time.time_ns()
    start = last_change = time.monotonic()
    last = node.received_before_stop
    while rclpy.ok(context=executor.context):
        now = time.monotonic()
        quiet = max(DRAIN_QUIET_S, min(DRAIN_LATE_FACTOR * node.lateness.latest(),
                                       DRAIN_QUIET_MAX_S))
        if now - start >= DRAIN_MAX_S or (now - start >= DRAIN_S
                                          and now - last_change >= quiet):
            return
        executor.spin_once(timeout_sec=0.01)
        node.take_ready()
        if node.received_before_stop != last:
            last, last_change = node.received_before_stop, time.monotonic()


class Lateness:
    """The latest sent -> received time [s] of the messages of the last 2 to 4 s (two
    windows of 2 s, the current and the one before); one beyond DRAIN_QUIET_MAX_S or
    negative is left out (the sender's clock is another host's)."""

    WINDOW_NS = 2_000_000_000
    MAX_NS = int(DRAIN_QUIET_MAX_S * 1e9)

    def __init__(self) -> None:
        self.start_ns, self.now_max, self.before_max = 0, 0, 0

    def add(self, sent_ns: int | None, received_ns: int | None) -> None:
        if not sent_ns or not received_ns or not 0 <= received_ns - sent_ns <= self.MAX_NS:
            return
        if received_ns - self.start_ns >= self.WINDOW_NS:
            gone = received_ns - self.start_ns >= 2 * self.WINDOW_NS
            self.start_ns, self.before_max = received_ns, 0 if gone else self.now_max
            self.now_max = 0
        self.now_max = max(self.now_max, received_ns - sent_ns)

    def latest(self) -> float:
        return max(self.now_max, self.before_max) / 1e9


@dataclass
class Recorded:
    """A topic being recorded: its channel, what its subscription requests, and the
    subscriptions being retired after a resubscription (kept until the new one has
    matched every publisher they had, so that nothing is lost in between)."""
    cls: Any
    channel: int
    request: QosProfile
    subscription: Any
    retiring: list = field(default_factory=list)
    seen: collections.OrderedDict = field(default_factory=collections.OrderedDict)
    matched: bool = False           # said once that its subscription matched a publisher


@dataclass(frozen=True)
class RecorderOptions:
    """What to record and when to stop (None: no limit)."""
    topics: tuple[str, ...] = DEFAULT_TOPICS
    all_topics: bool = False
    duration: float | None = None
    max_messages: int | None = None


class RecorderNode(Node):
    """The ``recorder`` node writing into a bag: polls the graph for publishers of the
    wanted topics, subscribes raw with a QoS that every offer matches, writes what
    arrives."""

    def __init__(self, writer: BagSink, options: RecorderOptions) -> None:
        super().__init__(NODE_NAME)
        self.writer = writer
        self.options = options
        self.wanted = {self.resolve_topic_name(t) for t in options.topics}
        self.received = 0
        self.stop_ns: int | None = None       # set by drain(): wall time of the stop
        self.received_before_stop = 0         # messages sent before it, taken after it
        self.lateness = Lateness()            # how late messages come (the drain's quiet)
        self.skipped: set[str] = set()
        self.recording: dict[str, Recorded] = {}
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        # on the steady clock: under use_sim_time a timer on the node's clock stands
        # still while /clock does (before the plant starts it, or while it is held)
        self.discovery_timer = self.create_timer(
            DISCOVERY_PERIOD_S, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.discover()

    @property
    def full(self) -> bool:
        m = self.options.max_messages
        return m is not None and self.received >= m

    def wants(self, name: str) -> bool:
        if self.options.all_topics:
            return not any(part.startswith('_') for part in name.split('/'))
        return name in self.wanted

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.recording:
                self.follow(name)
                self.say_matched(name)
                continue
            if name in self.skipped or not self.wants(name):
                continue
            if len(types) != 1:
                self.skip(name, f'more than one type ({", ".join(types)})')
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if publishers:         # only subscribers so far: wait for a publisher
                self.subscribe(name, types[0], publishers)

    def take_ready(self) -> None:
        """Write every message waiting in any recorded subscription, not only the one the
        executor woke for (see BATCH_S). Order within a topic is kept (one queue, taken in
        order). At most a queue's depth from each (a sender faster than the takes does not
        hold the executor off: the discovery and the stop). Not under sim time, where a
        message's log time is the clock when it is taken: one by one, as they come."""
        if self.sim_time:
            return
        for rec in list(self.recording.values()):
            for sub in (rec.subscription, *rec.retiring):
                for _ in range(DEEP_HISTORY):
                    try:
                        with sub.handle:
                            got = sub.handle.take_message(sub.msg_type, sub.raw)
                    except InvalidHandle:       # destroyed meanwhile (a retired one)
                        break
                    if got is None:
                        break
                    sub.callback(*got)

    def say_matched(self, name: str) -> None:
        """``recorder: matched TOPIC``, once, when its subscription has a publisher matched
        (what comes from then on is recorded; before, a volatile sample is not sent to it):
        the positive signal that a run can start (ul_inverse/app/loop_run.py waits for it)."""
        rec = self.recording[name]
        if not rec.matched and rec.subscription.get_publisher_count() > 0:
            rec.matched = True
            print(f'{MATCHED_PREFIX}{name}', file=sys.stderr, flush=True)

    def skip(self, name: str, why: str) -> None:
        self.skipped.add(name)
        print(f'recorder: not recording {name}: {why}', file=sys.stderr, flush=True)

    def subscribe(self, name: str, msgtype: str, publishers: list) -> None:
        try:
            cls = message_class(msgtype)
        except ValueError as exc:
            self.skip(name, str(exc))
            return
        offers = tuple(from_rclpy(p.qos_profile) for p in publishers)
        hashes = {str(p.topic_type_hash) for p in publishers if p.topic_type_hash.version > 0}
        topic = Topic(name=name, type=msgtype, offered_qos_profiles=offers,
                      type_hash=hashes.pop() if len(hashes) == 1 else '')
        channel = self.writer.add_topic(topic)
        request = for_subscription(offers)
        self.recording[name] = Recorded(cls, channel, request,
                                        self._subscription(name, cls, channel, request))
        print(f'{READY_PREFIX}{name} ({msgtype})', file=sys.stderr, flush=True)

    def _subscription(self, name: str, cls: Any, channel: int, request: QosProfile) -> Any:
        return self.create_subscription(
            cls, name, functools.partial(self.on_message, channel, name), to_rclpy(request),
            raw=True)

    def follow(self, name: str) -> None:
        """A recorded topic: resubscribe if a publisher joined whose QoS the subscription
        does not accept (a volatile sender after a transient-local one, best effort after
        reliable); retire the old subscription once the new one has its publishers."""
        rec = self.recording[name]
        if rec.retiring:
            have = rec.subscription.get_publisher_count()
            if have >= max(old.get_publisher_count() for old in rec.retiring):
                for old in rec.retiring:
                    self.destroy_subscription(old)
                rec.retiring.clear()
                rec.seen.clear()
        offers = tuple(from_rclpy(p.qos_profile) for p in self.get_publishers_info_by_topic(name))
        if all(accepts(rec.request, o) for o in offers):
            return
        request = for_subscription(offers)
        rec.retiring.append(rec.subscription)
        rec.request = request
        rec.subscription = self._subscription(name, rec.cls, rec.channel, request)
        print(f'recorder: {name}: a publisher offers {request.reliability}, '
              f'{request.durability}: subscribed again with that', file=sys.stderr, flush=True)

    def on_message(self, channel: int, name: str, data: bytes, info: dict) -> None:
        if self.full or self.writer.failed is not None:
            return
        rec = self.recording.get(name)
        if rec is not None and rec.retiring:        # the same sample may come twice
            key = (info.get('source_timestamp'), info.get('publication_sequence_number'),
                   hash(data))
            if key in rec.seen:
                return
            rec.seen[key] = None
            if len(rec.seen) > DEDUPE_MAX:
                rec.seen.popitem(last=False)
        self.lateness.add(info.get('source_timestamp'), info.get('received_timestamp'))
        if self.sim_time:
            log_time = self.get_clock().now().nanoseconds
        else:
            log_time = info.get('received_timestamp') or time.time_ns()
        self.writer.write(channel, data, log_time, info.get('source_timestamp') or log_time)
        self.received += 1
        if self.stop_ns is not None and (info.get('source_timestamp') or 0) <= self.stop_ns:
            self.received_before_stop += 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description='Record topics into an MCAP bag '
                                '(rosbag2 / Foxglove compatible). Stops on Ctrl-C or SIGTERM.')
    p.add_argument('topics', nargs='*', metavar='TOPIC',
                   help='topics to record (default: the loop\'s topics: '
                        + ' '.join(DEFAULT_TOPICS) + ')')
    p.add_argument('-o', '--output', metavar='BAG',
                   help='bag file to create (never overwritten; default: a new '
                        'bags/<prefix>-<time>.mcap); an existing folder: a new name inside')
    p.add_argument('-a', '--all', action='store_true', help='record every topic')
    p.add_argument('--prefix', default='recording', help='name prefix of a default bag name')
    p.add_argument('--duration', type=float, metavar='S', help='stop after S seconds')
    p.add_argument('--max-messages', type=int, metavar='N', help='stop after N messages')
    p.add_argument('--flush-period', type=float, default=FLUSH_PERIOD_S, metavar='S',
                   help=f'write the open chunk out at least this often (default {FLUSH_PERIOD_S})')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    own, ros_args = split_ros_args(list(sys.argv[1:] if argv is None else argv))
    args = build_parser().parse_args(own)
    if args.duration is not None and args.duration <= 0:
        raise SystemExit(f'{PROG}: --duration must be > 0, got {args.duration}')
    if args.max_messages is not None and args.max_messages <= 0:
        raise SystemExit(f'{PROG}: --max-messages must be > 0, got {args.max_messages}')
    options = RecorderOptions(topics=tuple(args.topics) or DEFAULT_TOPICS,
                              all_topics=args.all, duration=args.duration,
                              max_messages=args.max_messages)
    stop = StopFlag()
    stop.install()          # from here on, a signal ends the recording, never the process
    try:
        try:
            writer = BagWriter(args.output, prefix=args.prefix,
                               options=WriterOptions(flush_period=args.flush_period))
        except (BagError, ValueError) as exc:
            print(f'{PROG}: {exc}', file=sys.stderr)
            return 1
        print(writer.path, flush=True)
        error: BagError | None = None
        try:
            error = record(writer, options, ros_args, stop=stop)
        finally:
            try:
                writer.close()
            except BagError as exc:
                error = error or exc
    finally:
        stop.restore()
    counts = writer.topic_counts()
    print(f'{PROG}: {writer.message_count} messages on {sum(1 for n in counts.values() if n)} '
          f'topics in {writer.path}' + ('' if writer.complete else
                                        f' (incomplete: run ul-inverse recover {writer.path})'),
          file=sys.stderr)
    if error is not None:
        print(f'{PROG}: {error}', file=sys.stderr)
        return 1
    return 0


def record(writer: BagSink, options: RecorderOptions, ros_args: Sequence[str] = (), *,
           stop: StopFlag | None = None) -> BagError | None:
    """Run the recorder node into ``writer`` until a stop; the error that ended it, if any.

    Does not close ``writer``.
    """
    with ros_session(ros_args, program=NODE_NAME, stop=stop) as stop:
        node = RecorderNode(writer, options)
        executor = make_executor([node])
        deadline = None if options.duration is None else time.monotonic() + options.duration

        def done() -> bool:
            return node.full or (deadline is not None and time.monotonic() >= deadline)

        try:
            def on_tick() -> None:
                if not node.sim_time:
                    time.sleep(BATCH_S)     # let the rest of a tick's messages come
                node.take_ready()
                writer.maybe_flush()

            reason = spin(executor, stop, until=done, on_tick=on_tick)
            if reason == 'signal' and not node.full:
                drain(executor, node)
        except DiskFullError as exc:
            return exc
        except BagError as exc:
            return exc
        finally:
            executor.remove_node(node)
            node.destroy_node()
    return None


if __name__ == '__main__':
    sys.exit(main())
