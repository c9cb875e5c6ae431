"""record, recover and replay as real processes over real DDS (one domain per test).

A small publisher and a small subscriber, written below, run as their own processes; the
recorder and replay are the installed ``ul-inverse`` command.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from ul_inverse.bag import BagReader, BagWriter, QosProfile, Topic
from ul_inverse.bag.cdr import encode_joint_state
from ul_inverse.bag.qos import parse_profiles
from ul_inverse.bag.schemas import message_definition
from ul_inverse.loop.processes import Loop, LoopError, Proc

pytestmark = pytest.mark.ros

UL = str(Path(sys.executable).with_name('ul-inverse'))
START_TIMEOUT = 20.0
HANG_GUARD = 120.0      # s: only against a hang (a replay ends by itself within ~25 s)

PUBLISHER = r'''
"""Publishes numbered messages once every topic has a subscriber; logs each one."""
import json, sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.signals import SignalHandlerOptions

spec = json.loads(sys.argv[1])
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosgraph_msgs.msg import Clock
TYPES = {'joint_state': JointState, 'trajectory': JointTrajectory,
         'diagnostic': DiagnosticArray, 'clock': Clock}

def make(kind, i, now):
    if kind == 'joint_state':
        m = JointState(name=['a'], position=[float(i)] + [0.5] * spec.get('extra', 0))
    elif kind == 'trajectory':
        m = JointTrajectory(joint_names=['y'], points=[JointTrajectoryPoint(positions=[float(i)])])
    elif kind == 'diagnostic':
        m = DiagnosticArray(status=[DiagnosticStatus(name=str(i))])
    else:
        m = Clock()
        m.clock.sec = i
        return m
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(now, 10**9)
    return m

rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('test_publisher')
pubs = [(name, kind, node.create_publisher(TYPES[kind], name, 10)) for name, kind in spec['topics']]
t0 = time.monotonic()
while any(p.get_subscription_count() == 0 for _, _, p in pubs):
    if time.monotonic() - t0 > spec.get('wait', 20):
        print('no subscriber', flush=True)
        sys.exit(3)
    time.sleep(0.01)
time.sleep(0.5)     # let the subscribers match this side too before the first message
print('matched', flush=True)
log = open(spec['log'], 'w')
count, i, start = 0, 0, time.monotonic()
while True:
    if spec.get('count') is not None and i >= spec['count']:
        break
    if spec.get('duration') is not None and time.monotonic() - start >= spec['duration']:
        break
    for name, kind, p in pubs:
        now = time.time_ns()
        p.publish(make(kind, i, now))
        log.write(f'{name} {i} {now}\n')
        count += 1
    i += 1
    time.sleep(spec.get('period', 0.001))
log.close()
for _, _, p in pubs:
    p.wait_for_all_acked(Duration(seconds=spec.get('ack', 5.0)))
print('published', count, flush=True)
node.destroy_node()
rclpy.shutdown()
'''

SUBSCRIBER = r'''
"""Subscribes raw to topics; writes what arrived (hex) as JSON when done."""
import json, os, sys, time
import rclpy
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from ul_inverse.bag.schemas import message_class

spec = json.loads(sys.argv[1])
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('test_subscriber')
got = {name: [] for name, _ in spec['topics']}
times = {name: [] for name, _ in spec['topics']}
def keep(name):
    def callback(data):
        got[name].append(data.hex())
        times[name].append(time.monotonic())
    return callback
subs = [node.create_subscription(message_class(t), name, keep(name), QoSProfile(depth=1000),
                                 raw=True) for name, t in spec['topics']]
print('ready', flush=True)
expect = spec.get('expect', {})
# ends when everything expected came, or once told that the sender is done (the file
# spec['stop_file'] exists: what it sent is acknowledged or lost by then); the timeout is
# only a guard against a hang
stop = spec.get('stop_file')
end = time.monotonic() + spec.get('timeout', 120)
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
    if expect and all(len(got[k]) >= n for k, n in expect.items()):
        break
    if stop and os.path.exists(stop):
        break
linger = time.monotonic() + spec.get('linger', 0.0)
while time.monotonic() < linger:
    rclpy.spin_once(node, timeout_sec=0.05)
json.dump({'got': got, 'times': times}, open(spec['out'], 'w'))
node.destroy_node()
rclpy.shutdown()
'''


# --- helpers ---------------------------------------------------------------------------

@pytest.fixture
def procs(tmp_path):
    """The processes of one test: a :class:`Loop` (a ROS domain of its own, reserved on
    this machine; each process logs to tmp_path/logs; all stopped at the end, SIGINT
    first: a participant killed outright can leave Fast DDS's shared-memory ports locked
    for the processes of the tests after it)."""
    with bag_loop(tmp_path) as loop:
        yield loop


def bag_loop(folder: Path) -> Loop:
    loop = Loop(folder / 'logs')
    loop.env.pop('UL_INVERSE_BAGS', None)
    loop.env['PYTHONFAULTHANDLER'] = '1'    # a hung child killed by SIGABRT prints its stacks
    return loop


def start(loop: Loop, base: str, cmd: list, cwd: Path) -> Proc:
    """``cmd`` as ``base`` (or base2, base3, .. if taken) in ``loop``, run in ``cwd``."""
    name = next(f'{base}{i or ""}' for i in range(len(loop.procs) + 1)
                if f'{base}{i or ""}' not in loop.procs)
    return loop.start_command(name, cmd, cwd=cwd)


def ended(proc: Proc, timeout: float = 15.0) -> int:
    """``proc``'s exit code once it ended by itself; if it does not within ``timeout``,
    the test fails with its output and its threads' stacks (native by gdb where installed,
    then Python's: SIGABRT with faulthandler on)."""
    try:
        return proc.wait(timeout)
    except LoopError:
        native = native_stacks(proc.pid)
        proc.popen.send_signal(signal.SIGABRT)
        try:
            proc.popen.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.popen.kill()
        output = '\n'.join(proc.lines()[-80:])
        raise AssertionError(f'{proc.name} did not end within {timeout:g} s; output:\n'
                             f'{output}\n{native}') from None


def native_stacks(pid: int) -> str:
    """The native stacks of ``pid``'s threads (gdb's backtrace, where gdb is installed)."""
    if shutil.which('gdb') is None:
        return ''
    try:
        out = subprocess.run(['gdb', '-p', str(pid), '-batch', '-ex', 'thread apply all bt 25'],
                             capture_output=True, text=True, timeout=60).stdout
    except subprocess.TimeoutExpired:
        return 'gdb: no backtrace within 60 s'
    return '\n'.join(line for line in out.splitlines() if line.startswith(('#', 'Thread')))


def line_of(proc: Proc, pred, timeout: float = START_TIMEOUT) -> str:
    line = proc.wait_for_line(pred, timeout)
    assert line is not None, f'{proc.name}: no such line in {proc.lines()[-10:]}'
    return line


def start_recorder(loop: Loop, tmp_path: Path, *args: str) -> tuple[Proc, Path]:
    """``ul-inverse record ARGS`` in tmp_path; (it, the bag it prints on stdout)."""
    rec = start(loop, 'record', [UL, 'record', *args], tmp_path)
    line = line_of(rec, lambda s: s.endswith('.mcap') and ' ' not in s)
    return rec, (tmp_path / line) if not os.path.isabs(line) else Path(line)


def start_publisher(loop: Loop, tmp_path: Path, **spec) -> Proc:
    script = tmp_path / 'publisher.py'
    script.write_text(PUBLISHER)
    spec.setdefault('log', str(tmp_path / 'published.log'))
    return start(loop, 'publisher', [sys.executable, script, json.dumps(spec)], tmp_path)


def start_subscriber(loop: Loop, tmp_path: Path, **spec) -> Proc:
    script = tmp_path / 'subscriber.py'
    script.write_text(SUBSCRIBER)
    spec.setdefault('out', str(tmp_path / 'received.json'))
    spec.setdefault('stop_file', spec['out'] + '.sender-done')
    sub = start(loop, 'subscriber', [sys.executable, script, json.dumps(spec)], tmp_path)
    line_of(sub, lambda s: s == 'ready')
    sub.stop_file = Path(spec['stop_file'])
    return sub


def replay_into(loop: Loop, tmp_path: Path, sub: Proc, *args: str) -> Proc:
    """``ul-inverse replay ARGS`` to its end, then the subscriber ``sub`` to its end (told
    that the replay is done, so it does not wait on a clock of its own for what did not
    come). The timeouts only guard against a hang: on a busy machine the start of a
    process alone took seconds."""
    play = start(loop, 'replay', [UL, 'replay', *args], tmp_path)
    assert ended(play, HANG_GUARD) == 0, play.lines()
    sub.stop_file.touch()
    assert ended(sub, HANG_GUARD) == 0, sub.lines()
    return play


def published(tmp_path: Path) -> list[tuple[str, int, int]]:
    rows = (line.split() for line in (tmp_path / 'published.log').read_text().splitlines())
    return [(name if name.startswith('/') else '/' + name, int(i), int(t))
            for name, i, t in rows]


def index_of(msg) -> int:
    """The message number the publisher put in, for every kind it publishes."""
    if hasattr(msg, 'position'):
        return int(msg.position[0])
    if hasattr(msg, 'points'):
        return int(msg.points[0].positions[0])
    if hasattr(msg, 'status'):
        return int(msg.status[0].name)
    return int(msg.clock.sec)


def numbers_by_topic(path: Path) -> dict[str, list[int]]:
    """Per topic, the message numbers in bag order, decoded by rosbags."""
    from rosbags.highlevel import AnyReader
    out: dict[str, list[int]] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(index_of(reader.deserialize(raw, conn.msgtype)))
    return out


def mcap_counts(path: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with open(path, 'rb') as f:
        for _, channel, _ in make_reader(f, validate_crcs=True).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


LOOP_SAMPLE = [['control', 'joint_state'], ['joint_states', 'joint_state'],
               ['plan', 'trajectory'], ['feedforward/status', 'diagnostic'],
               ['/clock', 'clock']]
N = 300


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A recording of the default topics, stopped with SIGINT after N messages each."""
    tmp_path = tmp_path_factory.mktemp('recorded')
    with bag_loop(tmp_path) as loop:
        rec, bag = start_recorder(loop, tmp_path)
        pub = start_publisher(loop, tmp_path, topics=LOOP_SAMPLE, count=N, period=0.001)
        assert ended(pub, 40) == 0, pub.lines()
        rec.popen.send_signal(signal.SIGINT)
        rc = ended(rec)
        yield {'bag': bag, 'rc': rc, 'rec': rec, 'tmp': tmp_path,
               'published': published(tmp_path)}


# --- record ------------------------------------------------------------------------------

def test_the_recorder_prints_a_new_bag_under_bags(recorded):
    assert recorded['bag'].parent == recorded['tmp'] / 'bags'
    assert recorded['bag'].name.startswith('recording-')


def test_sigint_ends_the_recording_cleanly(recorded):
    assert recorded['rc'] == 0
    assert any('messages on 5 topics' in line for line in recorded['rec'].lines())


def test_every_published_message_is_in_the_bag(recorded):
    counts = mcap_counts(recorded['bag'])
    expected = {}
    for name, _, _ in recorded['published']:
        expected[name] = expected.get(name, 0) + 1
    assert counts == expected == {t if t.startswith('/') else '/' + t: N for t, _ in LOOP_SAMPLE}


def test_rosbags_reads_every_message_in_publication_order(recorded):
    numbers = numbers_by_topic(recorded['bag'])
    assert all(numbers[name] == list(range(N)) for name in numbers)
    assert len(numbers) == len(LOOP_SAMPLE)


def test_recorded_schemas_are_the_full_definitions(recorded):
    with open(recorded['bag'], 'rb') as f:
        summary = make_reader(f).get_summary()
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == message_definition(schema.name).text
    assert {s.name for s in summary.schemas.values()} == {
        'sensor_msgs/msg/JointState', 'trajectory_msgs/msg/JointTrajectory',
        'diagnostic_msgs/msg/DiagnosticArray', 'rosgraph_msgs/msg/Clock'}


def test_recorded_channels_carry_the_offered_qos_and_type_hash(recorded):
    with open(recorded['bag'], 'rb') as f:
        summary = make_reader(f).get_summary()
    for channel in summary.channels.values():
        (offer,) = parse_profiles(channel.metadata['offered_qos_profiles'])
        assert (offer.reliability, offer.durability) == ('reliable', 'volatile')
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        assert channel.message_encoding == 'cdr'


def test_recorded_bag_has_the_rosbag2_metadata_record(recorded):
    with BagReader(recorded['bag']) as reader:
        meta = reader.rosbag2_metadata()
    assert meta['version'] == 9 and meta['message_count'] == N * len(LOOP_SAMPLE)
    assert meta['relative_file_paths'] == [recorded['bag'].name]


def test_log_times_are_receive_times_after_publication(recorded):
    sent = {(n, i): t for n, i, t in recorded['published']}
    with BagReader(recorded['bag']) as reader:
        from rosbags.typesys import Stores, get_typestore
        ts = get_typestore(Stores.ROS2_JAZZY)
        for m in reader.messages(['/control']):
            i = index_of(ts.deserialize_cdr(m.data, m.type))
            assert 0 <= m.log_time - sent[('/control', i)] < 5_000_000_000


def test_sigterm_also_finishes_the_bag(tmp_path, procs):
    rec, bag = start_recorder(procs, tmp_path, 'control', '-o', 'term.mcap')
    pub = start_publisher(procs, tmp_path, topics=[['control', 'joint_state']], count=50)
    assert ended(pub, 30) == 0
    rec.popen.send_signal(signal.SIGTERM)
    assert ended(rec) == 0
    with BagReader(bag) as reader:
        assert reader.message_count == 50


def test_a_second_recording_never_overwrites_the_first(tmp_path, procs):
    first, path1 = start_recorder(procs, tmp_path, '--duration', '0.5')
    second, path2 = start_recorder(procs, tmp_path, '--duration', '0.5')
    assert ended(first) == 0 and ended(second) == 0
    assert path1 != path2 and path1.parent == path2.parent == tmp_path / 'bags'
    before = path1.read_bytes()
    again = start(procs, 'record', [UL, 'record', '-o', str(path1)], tmp_path)
    assert ended(again) == 1
    assert any('already exists' in line for line in again.lines())
    assert path1.read_bytes() == before
    for path in (path1, path2):
        BagReader(path).close()


def test_max_messages_stops_the_recorder_by_itself(tmp_path, procs):
    rec, bag = start_recorder(procs, tmp_path, 'control', '--max-messages', '20')
    start_publisher(procs, tmp_path, topics=[['control', 'joint_state']], count=200,
                    period=0.005, ack=1.0)
    assert ended(rec, 30) == 0
    assert mcap_counts(bag) == {'/control': 20}
    assert numbers_by_topic(bag)['/control'] == list(range(20))


# --- killed, then recover ----------------------------------------------------------------

def messages_before_the_break(path: Path) -> int:
    """Independently of recover: the messages mcap's stream reader gets before the file
    breaks off. A file cut anywhere ends in mcap's EndOfFile or, inside a record's fixed
    fields, struct.error (every cut of a small chunked file, tried: nothing else); a CRC
    error, a bad magic or a clean end would mean something else is wrong and fails."""
    n = 0
    with pytest.raises((EndOfFile, struct.error)):
        with open(path, 'rb') as f:
            for record in StreamReader(f, validate_crcs=True).records:
                n += type(record).__name__ == 'Message'
    return n


def test_after_sigkill_recover_gets_back_all_but_at_most_the_last_second(tmp_path, procs):
    rec, bag = start_recorder(procs, tmp_path, 'control', '-o', 'killed.mcap')
    pub = start_publisher(procs, tmp_path, topics=[['control', 'joint_state']],
                          duration=4.0, period=0.004, ack=1.0)
    line_of(pub, lambda s: s == 'matched')
    time.sleep(2.5)
    rec.popen.send_signal(signal.SIGKILL)
    killed_at = time.time_ns()
    ended(rec, 5)
    assert ended(pub, 30) == 0
    done = subprocess.run([UL, 'recover', str(bag), '-o', str(tmp_path / 'fixed.mcap')],
                          env=procs.env, capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    fixed = Path(done.stdout.strip())
    numbers = numbers_by_topic(fixed)['/control']
    assert numbers == list(range(len(numbers)))          # a prefix, nothing missing
    assert len(numbers) == messages_before_the_break(bag)
    sent_long_before = [i for _, i, t in published(tmp_path) if t < killed_at - 1_000_000_000]
    sent_before = [i for _, i, t in published(tmp_path) if t < killed_at]
    sent_at = {i: t for _, i, t in published(tmp_path)}
    lost_s = (killed_at - sent_at[len(numbers)]) / 1e9 if len(numbers) in sent_at else 0.0
    print(f'SIGKILL after {len(sent_before)} messages: {len(numbers)} recovered; lost what '
          f'was sent in the last {lost_s:.2f} s')
    assert len(numbers) >= len(sent_long_before) > 0
    assert sum(mcap_counts(fixed).values()) == len(numbers)


# --- replay ------------------------------------------------------------------------------

def made_bag(path: Path, topics=('/control', '/joint_states'), n: int = 40,
             spacing_ns: int = 25_000_000) -> dict[str, list[bytes]]:
    """A bag of n JointStates per topic over n * spacing; the bytes per topic."""
    t0 = time.time_ns()
    data: dict[str, list[bytes]] = {t: [] for t in topics}
    with BagWriter(path) as w:
        ids = {t: w.add_topic(Topic(t, 'sensor_msgs/msg/JointState', (QosProfile(),)))
               for t in topics}
        for i in range(n):
            for t in topics:
                raw = encode_joint_state(t0 + i * spacing_ns, ['a'], [float(i)])
                w.write(ids[t], raw, t0 + i * spacing_ns)
                data[t].append(raw)
    return data


def test_replay_reproduces_the_recorded_stream_byte_for_byte(recorded, tmp_path, procs):
    with BagReader(recorded['bag']) as reader:
        expected: dict[str, list[str]] = {}
        for m in reader.messages():
            expected.setdefault(m.topic, []).append(m.data.hex())
        topics = [[name, t.type] for name, t in reader.topics.items()]
    sub = start_subscriber(procs, tmp_path, topics=topics,
                           expect={k: len(v) for k, v in expected.items()})
    replay_into(procs, tmp_path, sub, str(recorded['bag']), '--wait-for-subscribers', '15')
    got = json.loads((tmp_path / 'received.json').read_text())['got']
    assert {k: len(v) for k, v in got.items()} == {k: len(v) for k, v in expected.items()}
    assert got == expected


def test_replay_topics_plays_only_those(tmp_path, procs):
    data = made_bag(tmp_path / 'two.mcap', n=20, spacing_ns=5_000_000)
    sub = start_subscriber(procs, tmp_path,
                           topics=[['/control', 'sensor_msgs/msg/JointState'],
                                   ['/joint_states', 'sensor_msgs/msg/JointState']],
                           linger=0.5)
    # no count to stop at: the subscriber ends once the replay has ended, which it does
    # after every subscriber acknowledged what it sent (a /joint_states sent would be in)
    replay_into(procs, tmp_path, sub, str(tmp_path / 'two.mcap'), '--topics', 'control',
                '--wait-for-subscribers', '15')
    got = json.loads((tmp_path / 'received.json').read_text())['got']
    assert got['/control'] == [d.hex() for d in data['/control']]
    assert got['/joint_states'] == []


def replay_span(procs, tmp_path, bag, rate) -> float:
    """Seconds between the first and the last of the bag's 41 messages as received."""
    out = tmp_path / f'received-{rate}.json'
    sub = start_subscriber(procs, tmp_path, out=str(out),
                           topics=[['/control', 'sensor_msgs/msg/JointState']],
                           expect={'/control': 41})
    replay_into(procs, tmp_path, sub, str(bag), '--rate', str(rate),
                '--wait-for-subscribers', '15')
    times = json.loads(out.read_text())['times']['/control']
    assert len(times) == 41
    return times[-1] - times[0]


def test_replay_rate_scales_the_timing(tmp_path, procs):
    """1 s of bag at rate 4 against the same bag at rate 1 in the same run (not against
    the clock alone): the span scales by 1/4."""
    made_bag(tmp_path / 'one.mcap', topics=('/control',), n=41, spacing_ns=25_000_000)
    at_1 = replay_span(procs, tmp_path, tmp_path / 'one.mcap', 1)
    at_4 = replay_span(procs, tmp_path, tmp_path / 'one.mcap', 4)
    print(f'replay of 1 s of bag: {at_1:.3f} s at rate 1, {at_4:.3f} s at rate 4')
    assert at_1 >= 0.95                              # the bag's own timing is kept
    assert 0.15 <= at_4 / at_1 <= 0.45, (at_1, at_4)


def test_replay_clock_publishes_the_bag_time(tmp_path, procs):
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    made_bag(tmp_path / 'one.mcap', topics=('/control',), n=41, spacing_ns=25_000_000)
    with BagReader(tmp_path / 'one.mcap') as reader:
        start, end = reader.start_time, reader.end_time
    sub = start_subscriber(procs, tmp_path,
                           topics=[['/control', 'sensor_msgs/msg/JointState'],
                                   ['/clock', 'rosgraph_msgs/msg/Clock']],
                           expect={'/control': 41})
    replay_into(procs, tmp_path, sub, str(tmp_path / 'one.mcap'), '--clock', '50',
                '--wait-for-subscribers', '15')
    raw = json.loads((tmp_path / 'received.json').read_text())['got']['/clock']
    clocks = [deserialize_message(bytes.fromhex(h), Clock).clock for h in raw]
    ns = [c.sec * 10**9 + c.nanosec for c in clocks]
    assert len(ns) >= 10
    assert ns == sorted(ns) and start <= ns[0] and ns[-1] <= end + 100_000_000


# --- full disk (small_disk: conftest.py, a tmpfs and a file size limit) ----------------

def test_a_full_disk_ends_the_recording_with_one_line_and_keeps_the_bag(tmp_path, procs,
                                                                       small_disk):
    rec, bag = start_recorder(procs, tmp_path, 'control', '-o',
                              str(small_disk.path / 'f.mcap'), '--flush-period', '0.05')
    small_disk.limit(rec.pid)
    start_publisher(procs, tmp_path, topics=[['control', 'joint_state']], count=200,
                    period=0.005, extra=1000, ack=1.0)
    assert ended(rec, 30) == 1
    errors = [line for line in rec.lines() if 'disk full' in line]
    assert len(errors) == 1 and errors[0].startswith('ul-inverse record: ')
    with BagReader(bag) as reader:
        assert reader.message_count > 0
    numbers = numbers_by_topic(bag)['/control']
    assert numbers == list(range(len(numbers)))


def test_start_recording_from_python_waits_for_topics_and_stops_cleanly(tmp_path, procs):
    from ul_inverse.loop.recording import start_recording
    rec = start_recording(tmp_path / 'api.mcap', ['control'], env=procs.env)
    try:
        pub = start_publisher(procs, tmp_path, topics=[['control', 'joint_state']],
                              count=30)
        assert rec.wait_for_topics(['/control'], timeout=15)
        assert rec.topics['/control'] == 'sensor_msgs/msg/JointState'
        assert ended(pub, 30) == 0
        assert rec.stop() == 0
    finally:
        if rec.process.poll() is None:
            rec.process.kill()
    assert rec.path == tmp_path / 'api.mcap'
    assert mcap_counts(rec.path) == {'/control': 30}
