"""The recorder under stress, as real processes over DDS (each test in a domain of its own).

Already shown elsewhere, so not repeated here: SIGINT and SIGTERM after a burst (every
message in the bag: ``test_bag_ros.py``), ``recover`` after SIGKILL (all but at most the
last second: ``test_bag_ros.py``, ``test_bag_recover.py``), a full disk (one line, the bag
kept: ``test_bag_ros.py``, ``test_bag_writer.py``), never overwriting (``test_bag_ros.py``,
``test_bag_writer.py``, ``test_bag_recover.py``). Here: a stop signal while messages are
still coming, simulated time with the clock standing still, a sender that joins a topic
already recorded, and one whose QoS the recorder's subscription did not accept."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from reliability_support import recorded, sent, start_helper
from ul_inverse.loop.processes import Loop

pytestmark = pytest.mark.ros

START = 30.0        # s: generous, for process start-up on a loaded machine


@pytest.fixture
def domain(tmp_path):
    """A :class:`Loop` (a private domain; its processes stopped at the end) without the
    discovery settings of the loop's runs: the nodes' own defaults (ros/common.py) apply."""
    with Loop(tmp_path / 'logs') as loop:
        for key in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                    'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY'):
            loop.env.pop(key, None)
        yield loop


def record(loop: Loop, tmp_path: Path, *args: str) -> tuple:
    """``ul-inverse record -o run.mcap ARGS``; (the process, the bag, its log)."""
    bag = tmp_path / 'run.mcap'
    proc = loop.start('recorder', ['record', '-o', str(bag), *args])
    assert loop.wait_for_log('recorder', str(bag), START), proc.tail()
    return proc, bag, proc.log


def publisher(loop: Loop, tmp_path: Path, tag: str, **spec):
    """The ``publish`` helper as ``tag``; (the process, the log of what it sent)."""
    spec = {'topic': 'control', 'tag': tag, 'durability': 'volatile', 'period': 0.001,
            'log': str(tmp_path / f'{tag}.sent'), **spec}
    return start_helper(loop, tag, 'publish', spec), Path(spec['log'])


def wait_for_lines(path: Path, n: int, timeout: float = START) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.read_text().count('\n') >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f'{path}: fewer than {n} lines after {timeout:g} s')


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_mid_stream_loses_nothing_published_before_it(domain, tmp_path,
                                                                    signum):
    rec, bag, log = record(domain, tmp_path, 'control')
    pub, sent_log = publisher(domain, tmp_path, 'a', count=6000, wait=START)
    wait_for_lines(sent_log, 1500)                  # 1.5 s into a 1 kHz stream
    signalled = time.time_ns()
    os.kill(rec.pid, signum)
    assert rec.wait(20) == 0, log.read_text()
    before = [i for i, t in sent(sent_log) if t < signalled]
    numbers = recorded(bag, 'control')['a']
    print(f'{signal.Signals(signum).name} at message {len(before)}: {len(numbers)} in the '
          f'bag, {len(numbers) - len(before)} of them sent after the signal')
    assert numbers == list(range(len(numbers)))     # in order, no gap, no duplicate
    assert len(numbers) >= len(before) > 1000


def test_under_sim_time_topics_are_found_while_the_clock_stands_still(domain, tmp_path):
    rec, bag, log = record(domain, tmp_path, 'control', '--ros-args', '-p',
                           'use_sim_time:=true')
    pub, sent_log = publisher(domain, tmp_path, 'a', count=300, period=0.002, wait=START)
    assert pub.wait(START + 10) == 0, pub.tail()
    os.kill(rec.pid, signal.SIGINT)
    assert rec.wait(20) == 0, log.read_text()
    assert recorded(bag, 'control')['a'] == list(range(300))


def test_a_volatile_sender_after_a_latched_one_is_recorded_and_nothing_twice(domain,
                                                                           tmp_path):
    rec, bag, log = record(domain, tmp_path, 'desired_outputs', 'control')
    latched, _ = publisher(domain, tmp_path, 'latched', durability='transient_local',
                           count=3, period=0.01, wait=START, hold=60.0)
    assert domain.wait_for_log('latched', 'published', START), latched.tail()
    volatile, _ = publisher(domain, tmp_path, 'volatile', count=500, period=0.002,
                            wait=START)
    assert volatile.wait(START + 10) == 0, volatile.tail()
    os.kill(rec.pid, signal.SIGINT)
    assert rec.wait(20) == 0, log.read_text()
    got = recorded(bag, 'control')
    assert got['volatile'] == list(range(500))
    assert got['latched'] == [0, 1, 2]
    assert 'subscribed again' in log.read_text()


def test_a_sender_joining_a_recorded_topic_is_recorded_within_seconds(domain, tmp_path):
    """The sender publishes at once, without waiting for the recorder to see it: what is
    lost is what it sent before discovery matched the two (the discovery profile that
    nodes/common.py sets by default keeps that short). Against the sender's own half of
    the same discovery (when it first saw the recorder's subscription), not against the
    clock alone: the recorder took its messages no later than 1 s after that."""
    import re
    rec, bag, log = record(domain, tmp_path, 'control')
    first, _ = publisher(domain, tmp_path, 'first', count=800, period=0.01, wait=START)
    assert domain.wait_for_log('recorder', 'recording /control', START), rec.tail()
    time.sleep(1.0)
    joining, sent_log = publisher(domain, tmp_path, 'joining', count=3000, period=0.001)
    assert joining.wait(START + 10) == 0, joining.log.read_text()
    os.kill(rec.pid, signal.SIGINT)
    assert rec.wait(20) == 0, log.read_text()
    numbers = recorded(bag, 'control')['joining']
    times = dict(sent(sent_log))
    lost_s = (times[numbers[0]] - times[0]) / 1e9
    m = re.search(r'subscriber seen at (\d+)', joining.log.read_text())
    assert m, joining.log.read_text()
    seen_s = (int(m.group(1)) - times[0]) / 1e9
    print(f'joining sender: the first {numbers[0]} messages ({lost_s:.2f} s) before the '
          f'recorder matched it, all the rest recorded; it saw the recorder after '
          f'{seen_s:.2f} s')
    assert numbers == list(range(numbers[0], 3000))
    assert lost_s <= seen_s + 1.0


def test_the_drain_waits_as_long_as_messages_have_been_late():
    """The recorder's quiet time after a stop: 4x the latest lateness of the last 2-4 s,
    0.25 s at least, 2 s at most; a lateness past 2 s or negative is another host's clock."""
    from ul_inverse.ros.recorder import DRAIN_LATE_FACTOR, Lateness
    s = 1_000_000_000
    late = Lateness()
    assert late.latest() == 0.0
    late.add(1 * s, 1 * s + 5_000_000)
    late.add(2 * s, 2 * s + 300_000_000)                   # a window from here
    assert late.latest() == 0.3
    late.add(3 * s + 500_000_000, 3 * s + 501_000_000)
    late.add(5 * s, 5 * s + 1_000_000)                     # the next window: 0.3 s kept
    assert late.latest() == 0.3
    late.add(7 * s, 7 * s + 1_000_000)                     # 4.7 s on: forgotten
    assert late.latest() == 0.001
    late.add(8 * s, 8 * s + 5 * s)                         # 5 s: a clock, not a delay
    late.add(8 * s, 8 * s - 1_000)
    late.add(None, 8 * s)
    assert late.latest() == 0.001
    assert DRAIN_LATE_FACTOR * 0.3 > 0.25
