"""The driver behind benchmarks/loop (see its docstring)."""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from ul_inverse.loop.processes import Loop, ros_args

CONTROL_PERIOD = 0.005
GOALS = {'overhead_crane': [(2.0, 1.0, -3.0), (-1.0, 0.5, -4.5), (1.0, -1.0, -2.5), (0.0, 0.0, -4.0)],
         'two_mass': [(1.0,), (-0.5,), (0.5,), (0.0,)]}


def read_bag(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    recv, stamps = [], []
    with AnyReader([path], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == '/control']
        for conn, t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            recv.append(t * 1e-9)
            stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    return np.array(recv), np.array(stamps)


def jitter(times: np.ndarray) -> dict:
    dev = np.abs(np.diff(times) - CONTROL_PERIOD) * 1e3
    return {'p50_ms': float(np.percentile(dev, 50)), 'p99_ms': float(np.percentile(dev, 99)),
            'max_ms': float(dev.max()), 'messages': int(len(times))}


def main(argv) -> int:
    import psutil
    parser = argparse.ArgumentParser(prog='benchmarks/loop')
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--system', default='overhead_crane', choices=sorted(GOALS))
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix='ul_inverse-bench-loop-'))
    bag = folder / 'loop.mcap'
    ff = {'system': args.system, 'publish_rate': 200.0, 'replan_period': 0.1, 'horizon': 2.0}
    pl = {'system': args.system, 'sim_time': False, 'step_period': CONTROL_PERIOD}
    memory, cpu = [], {}
    with Loop(folder / 'logs') as loop:
        loop.start('recorder', ['record', '-o', str(bag), 'control', 'joint_states'])
        loop.start('feedforward', ['feedforward', *ros_args(ff)])
        loop.start('plant', ['plant', *ros_args(pl)])
        if not loop.wait_for_log('feedforward', 'holding', 60):
            raise SystemExit('feedforward did not start:\n' + loop.tail('feedforward'))
        ffp = psutil.Process(loop.procs['feedforward'].pid)
        plp = psutil.Process(loop.procs['plant'].pid)
        time.sleep(2.0)
        t0 = time.monotonic()
        c0 = {n: p.cpu_times() for n, p in (('feedforward', ffp), ('plant', plp))}
        next_goal, k = t0, 0
        while time.monotonic() - t0 < args.seconds:
            now = time.monotonic()
            if now >= next_goal:
                target = GOALS[args.system][k % len(GOALS[args.system])]
                loop.start(f'goal{k}', ['goal', args.system, '--to', *map(repr, target),
                                        '--duration', '6.0'])
                k += 1
                next_goal = now + 8.0
            memory.append((now - t0, ffp.memory_info().rss / 2 ** 20))
            time.sleep(0.5)
        elapsed = time.monotonic() - t0
        for n, p in (('feedforward', ffp), ('plant', plp)):
            c = p.cpu_times()
            cpu[n] = (c.user + c.system - c0[n].user - c0[n].system) / elapsed
        loop.stop_all()
    recv, stamps = read_bag(bag)
    import os
    import subprocess
    import sys
    probe = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__), 'timer_probe.py'),
                            repr(min(args.seconds, 20.0))], capture_output=True, text=True,
                           env={**os.environ, 'ROS_DOMAIN_ID': str(loop.domain_id)}, timeout=120)
    baseline = json.loads(probe.stdout.strip().splitlines()[-1]) if probe.returncode == 0 else \
        {'error': probe.stderr.strip()[-300:]}
    mem = np.array(memory)
    quarter = max(len(mem) // 4, 1)
    first, last = float(np.mean(mem[:quarter, 1])), float(np.mean(mem[-quarter:, 1]))
    doc = {
        'system': args.system, 'seconds': elapsed, 'goals_sent': k,
        'cpu_share_of_one_core': cpu,
        'control_jitter_receive': jitter(recv),
        'control_jitter_stamps': jitter(stamps),
        'baseline_bare_rclpy_timer_200hz': baseline,
        'feedforward_rss_mb': {'first_quarter': first, 'last_quarter': last,
                               'growth_percent': 100 * (last - first) / first},
        'bag': str(bag),
    }
    print(json.dumps(doc, indent=2))
    return 0
