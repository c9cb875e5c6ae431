"""Shared by the test_reliability_* files: helper processes and what they measured.

Run as a script inside a loop's domain (``start_helper``, by the loop's own launcher):

    python test/reliability_support.py flood SPEC_JSON    goals at a fixed rate
    python test/reliability_support.py probe SPEC_JSON    what one domain's graph shows
    python test/reliability_support.py publish SPEC_JSON  numbered messages, logged
    python test/reliability_support.py goal_at_clock SPEC_JSON  a goal sent at a sim time

Each writes a JSON document to ``spec['out']`` and prints ``matched`` / ``ready`` once it
is connected.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# the kinds of goal a flood sends, in turn; 'valid' is a rest-to-rest move (stamp 0)
MALFORMED = ('wrong_names', 'nan', 'ragged', 'empty', 'unsorted', 'inf')


def goal_message(kind: str, i: int, names: list[str], target: list[float],
                 duration: float):
    """The i-th goal of a flood: ``valid`` (to ``target`` moved a little with i, at rest
    after ``duration`` s) or one of MALFORMED."""
    import numpy as np
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from ul_inverse.ros.messages import duration_msg, goal_msg
    y = np.array([target], dtype=float)
    y[0, 0] += 0.05 * math.sin(0.01 * i)
    if kind == 'valid':
        return goal_msg(names, [duration], y, np.zeros_like(y), np.zeros_like(y))
    if kind == 'wrong_names':
        return goal_msg([n + '_' for n in names], [duration], y)
    if kind == 'nan':
        y[0, -1] = math.nan
        return goal_msg(names, [duration], y)
    if kind == 'inf':
        y[0, 0] = math.inf
        return goal_msg(names, [duration], y)
    if kind == 'ragged':
        return goal_msg(names, [duration], y[:, :-1] if y.shape[1] > 1 else
                        np.zeros((1, 2)))
    if kind == 'empty':
        msg = JointTrajectory()
        msg.joint_names = list(names)
        return msg
    if kind == 'unsorted':
        msg = goal_msg(names, [duration, duration / 2], np.vstack([y, y]))
        return msg
    raise ValueError(f'unknown goal kind {kind!r}')


def _init(name: str):
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    return rclpy, rclpy.create_node(name)


def flood(spec: dict[str, Any]) -> None:
    """Publish goals at spec['rate'] Hz for spec['duration'] s, kinds in turn from
    spec['kinds']; then write {'sent': {kind: n}, 'rate': achieved Hz, 'wall': [start,
    end]} (time.time())."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory
    rclpy, node = _init('flood')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointTrajectory, 'desired_outputs', qos)
    t0 = time.monotonic()
    while pub.get_subscription_count() == 0:
        if time.monotonic() - t0 > spec.get('wait', 30):
            print('no subscriber', flush=True)
            sys.exit(3)
        rclpy.spin_once(node, timeout_sec=0.01)
    time.sleep(0.5)
    print('matched', flush=True)
    kinds = spec['kinds']
    messages = {k: [goal_message(k, i, spec['names'], spec['target'], spec['goal_duration'])
                    for i in range(spec.get('variants', 50))] for k in set(kinds)}
    sent: dict[str, int] = {k: 0 for k in kinds}
    period = 1.0 / spec['rate']
    start_wall, start = time.time(), time.monotonic()
    end = start + spec['duration']
    i = 0
    while True:
        now = time.monotonic()
        if now >= end:
            break
        due = int((now - start) / period) + 1
        while i < due:
            kind = kinds[i % len(kinds)]
            variants = messages[kind]
            pub.publish(variants[(i // len(kinds)) % len(variants)])
            sent[kind] += 1
            i += 1
        time.sleep(max(0.0, start + i * period - time.monotonic()))
    elapsed = time.monotonic() - start
    out = {'sent': sent, 'total': i, 'rate': i / elapsed, 'wall': [start_wall, time.time()]}
    Path(spec['out']).write_text(json.dumps(out))
    print('done', json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def probe(spec: dict[str, Any]) -> None:
    """Publish a marker topic spec['marker'] and, for spec['duration'] s or until the file
    spec['stop_file'] appears (then 0.5 s more, for what is still on its way), note the
    graph (topics, nodes) and the outputs of the plant; then write them."""
    from std_msgs.msg import Empty
    from sensor_msgs.msg import JointState
    rclpy, node = _init('probe')
    marker = node.create_publisher(Empty, spec['marker'], 10)
    outputs: list[list[float]] = []
    node.create_subscription(JointState, 'outputs',
                             lambda m: outputs.append(list(m.position)), 10)
    print('ready', flush=True)
    topics: set[str] = set()
    nodes: dict[str, int] = {}
    end = time.monotonic() + spec['duration']
    stop = Path(spec['stop_file']) if spec.get('stop_file') else None
    while time.monotonic() < end:
        if stop is not None and stop.exists():
            end, stop = min(end, time.monotonic() + 0.5), None
        marker.publish(Empty())
        rclpy.spin_once(node, timeout_sec=0.05)
        topics |= {name for name, _ in node.get_topic_names_and_types()}
        seen: dict[str, int] = {}
        for name, ns in node.get_node_names_and_namespaces():
            key = ns.rstrip('/') + '/' + name
            seen[key] = seen.get(key, 0) + 1
        for key, n in seen.items():
            nodes[key] = max(nodes.get(key, 0), n)
    Path(spec['out']).write_text(json.dumps({'topics': sorted(topics), 'nodes': nodes,
                                             'outputs': outputs[-5:],
                                             'n_outputs': len(outputs)}))
    node.destroy_node()
    rclpy.shutdown()


def publish(spec: dict[str, Any]) -> None:
    """Numbered sensor_msgs/JointState (name [spec['tag']], position [i]) on spec['topic'],
    spec['count'] of them every spec['period'] s, with spec['durability'] (volatile or
    transient_local); first waits for a subscriber if spec['wait'] (s), else starts at
    once. Logs ``i time_ns`` per message to spec['log']; stays spec['hold'] s after.
    Starts like a ul_inverse node (``prepare_environment``)."""
    from ul_inverse.ros.common import prepare_environment
    prepare_environment()
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy, node = _init('publisher_' + spec['tag'])
    durability = {'volatile': DurabilityPolicy.VOLATILE,
                  'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}[spec['durability']]
    # depth 1000 (1 s at 1 kHz, as the recorder's own subscriptions): a reliable writer
    # with keep_last 10 overwrites what a reader 10 ms behind has not acknowledged yet, so a
    # recorder slowed by a busy machine (load 10) was seen to miss two messages it was never
    # given
    pub = node.create_publisher(JointState, spec['topic'], QoSProfile(
        depth=spec.get('depth', 1000), reliability=ReliabilityPolicy.RELIABLE,
        durability=durability))
    if spec.get('wait'):
        end = time.monotonic() + spec['wait']
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.01)
        time.sleep(0.5)
    print('publishing', flush=True)
    seen = None      # when this side first saw a subscriber (its half of discovery)
    with open(spec['log'], 'w') as log:
        for i in range(spec['count']):
            pub.publish(JointState(name=[spec['tag']], position=[float(i)]))
            log.write(f'{i} {time.time_ns()}\n')
            log.flush()
            if seen is None and pub.get_subscription_count() > 0:
                seen = time.time_ns()
                print(f'subscriber seen at {seen}', flush=True)
            time.sleep(spec['period'])
    from rclpy.duration import Duration
    pub.wait_for_all_acked(Duration(seconds=10.0))   # (the last ones reach the readers)
    print('published', flush=True)
    end = time.monotonic() + spec.get('hold', 0.0)
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()


def goal_at_clock(spec: dict[str, Any]) -> None:
    """A "start now" goal (stamp 0) to spec['to'] in spec['duration'] s, published the
    moment /clock reaches spec['at'] s: matched with the feedforward beforehand (printing
    ``matched``), so that what decides when it arrives is the simulated time, not how long
    a process takes to start on a busy machine. Prints ``sent at clock T`` (the clock it
    saw then), then waits for the acknowledgement (``acked``)."""
    from ul_inverse.ros.common import prepare_environment
    prepare_environment()
    import numpy as np
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_sensor_data)
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import JointTrajectory
    from ul_inverse.ros.messages import goal_msg
    rclpy, node = _init('goal_at_clock')
    # reliable and transient-local as ``ul-inverse goal`` (compatible with any reader)
    pub = node.create_publisher(JointTrajectory, spec.get('topic', 'desired_outputs'),
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
    clock = {'t': -1.0}

    def on_clock(msg):
        clock['t'] = msg.clock.sec + msg.clock.nanosec * 1e-9
    node.create_subscription(Clock, '/clock', on_clock, qos_profile_sensor_data)
    end = time.monotonic() + spec.get('timeout', 60.0)

    def matched() -> bool:
        infos = node.get_subscriptions_info_by_topic(pub.topic_name)
        return (any(i.node_name == 'feedforward' for i in infos)
                and pub.get_subscription_count() >= len(infos))
    while not matched():
        if time.monotonic() > end:
            print('no feedforward', flush=True)
            sys.exit(3)
        rclpy.spin_once(node, timeout_sec=0.02)
    settle = time.monotonic() + 0.5      # the reader's side of the match too
    while time.monotonic() < settle:
        rclpy.spin_once(node, timeout_sec=0.02)
    print('matched', flush=True)
    while clock['t'] < spec['at']:
        if time.monotonic() > end:
            print(f'the clock did not reach {spec["at"]} s (at {clock["t"]})', flush=True)
            sys.exit(4)
        rclpy.spin_once(node, timeout_sec=0.01)
    y = np.array([spec['to']], dtype=float)
    pub.publish(goal_msg(list(spec['names']), [spec['duration']], y, np.zeros_like(y),
                         np.zeros_like(y)))
    print(f'sent at clock {clock["t"]:.6f}', flush=True)
    pub.wait_for_all_acked(Duration(seconds=10.0))
    print('acked', flush=True)
    hold = time.monotonic() + spec.get('hold', 1.0)     # (the recorder's latched copy)
    while time.monotonic() < hold:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()


# the feedforward status's goal counts, goals_waiting last
GOAL_COUNTS = ('goals_received', 'goals_accepted', 'goals_refused', 'goals_superseded',
               'goals_waiting')


def settled(spec: dict[str, Any]) -> None:
    """Wait until the feedforward's status (``feedforward/status``, latched) says no goal
    is waiting and its goal counts have not changed for spec['quiet'] s of its statuses
    (their stamps); then print 'settled' with the counts and exit 0; spec['timeout'] s
    without that: exit 3."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ul_inverse.ros.messages import status_values
    rclpy, node = _init('settled')
    keys = GOAL_COUNTS
    since: list = [None, None]              # [counts, stamp (s) they were first seen]
    done: list = []

    def on_status(msg) -> None:
        values = status_values(msg)
        counts = tuple(values.get(k) for k in keys)
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if counts != since[0]:
            since[:] = [counts, stamp]
        elif counts[-1] == '0' and stamp - since[1] >= spec['quiet']:
            done.append(dict(zip(keys, counts)))
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(DiagnosticArray, 'feedforward/status', on_status, latched)
    end = time.monotonic() + spec['timeout']
    while not done and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('settled ' + json.dumps(done[0]) if done else 'not settled', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if done else 3)


def sent(log: Path) -> list[tuple[int, int]]:
    """(number, time_ns) of what a ``publish`` helper sent."""
    return [(int(i), int(t)) for i, t in (line.split() for line in log.read_text().splitlines()
                                          if line.strip())]


def recorded(bag: Path, topic: str) -> dict[str, list[int]]:
    """Per publisher tag, the numbers of its JointStates on ``topic`` (a loop topic's short
    name) in the bag."""
    from ul_inverse.bag.loopbag import read_loop_bag
    out: dict[str, list[int]] = {}
    for r in read_loop_bag(bag, [topic]).records.get(topic, ()):
        out.setdefault(str(r.msg.name[0]), []).append(int(r.msg.position[0]))
    return out


def start_helper(loop, name: str, kind: str, spec: dict[str, Any]):
    """``reliability_support.py KIND SPEC`` as ``name`` in ``loop`` (its domain, its log:
    :meth:`ul_inverse.loop.processes.Loop.start_command`); the process."""
    path = str(ROOT) + os.pathsep + loop.env.get('PYTHONPATH', '')
    return loop.start_command(name, [sys.executable, Path(__file__), kind, json.dumps(spec)],
                              env={'PYTHONPATH': path})


if __name__ == '__main__':
    {'flood': flood, 'probe': probe, 'publish': publish, 'settled': settled,
     'goal_at_clock': goal_at_clock}[sys.argv[1]](json.loads(sys.argv[2]))
