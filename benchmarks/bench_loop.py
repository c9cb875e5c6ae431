"""The driver behind benchmarks/loop (see its docstring).

Two phases in one run, the same processes around them: (1) the baseline: the plant (wall
clock) and the recorder run while a bare rclpy timer (``timer_probe.py``) publishes a
stamped JointState on ``probe`` at the control rate in place of the feedforward; (2) the
loop: the feedforward at that rate with a new goal every 8 s. The jitter of both comes from
the recorded bag (receive times and header stamps) and is reported side by side, with their
ratio and the share of skipped ticks (a period longer than 1.5 control periods).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ul_inverse.loop.processes import Loop, ros_args

GOALS = {'overhead_crane': [(2.0, 1.0, -3.0), (-1.0, 0.5, -4.5), (1.0, -1.0, -2.5), (0.0, 0.0, -4.0)],
         'two_mass': [(1.0,), (-0.5,), (0.5,), (0.0,)]}
SKIP = 1.5          # a period longer than this many control periods: a skipped tick


def read_bag(path: Path, topic: str):
    """(receive times, header stamps) of ``topic`` (a short name) in the bag, s."""
    from ul_inverse.bag.loopbag import read_loop_bag, seconds
    records = read_loop_bag(path, [topic]).records.get(topic, [])
    return (np.array([r.received * 1e-9 for r in records]),
            np.array([seconds(r.stamp) for r in records]))


def jitter(times: np.ndarray, period: float) -> dict:
    """|period - nominal| (p50, p99, max, ms) and the share of skipped ticks."""
    if len(times) < 3:
        return {'messages': int(len(times))}
    steps = np.diff(np.sort(times))
    dev = np.abs(steps - period) * 1e3
    return {'p50_ms': float(np.percentile(dev, 50)), 'p99_ms': float(np.percentile(dev, 99)),
            'max_ms': float(dev.max()), 'messages': int(len(times)),
            'skipped_share': float(np.mean(steps > SKIP * period))}


def baseline_phase(loop: Loop, seconds: float, rate: float) -> dict:
    """The bare timer on ``probe`` for ``seconds`` beside the running plant and recorder."""
    probe = subprocess.run([sys.executable, os.path.join(os.path.dirname(__file__),
                                                         'timer_probe.py'),
                            repr(seconds), repr(rate), 'probe'], capture_output=True,
                           text=True, env={**os.environ, 'ROS_DOMAIN_ID': str(loop.domain_id)},
                           timeout=seconds + 120)
    return json.loads(probe.stdout.strip().splitlines()[-1]) if probe.returncode == 0 else \
        {'error': probe.stderr.strip()[-300:]}


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog='benchmarks/loop')
    parser.add_argument('--seconds', type=float, default=60.0, help='the loop phase [s]')
    parser.add_argument('--baseline-seconds', type=float, default=None,
                        help='the baseline phase [s] (default: as --seconds, at most 30)')
    parser.add_argument('--rate', type=float, default=200.0, help='control rate [Hz]')
    parser.add_argument('--system', default='overhead_crane', choices=sorted(GOALS))
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix='ul_inverse-bench-loop-'))
    bag = folder / 'loop.mcap'
    base_s = args.baseline_seconds or min(args.seconds, 30.0)
    phases = run_phases(args, folder, bag, base_s)
    print(json.dumps(report(args, bag, base_s, phases), indent=2))
    return 0


def run_phases(args, folder: Path, bag: Path, base_s: float) -> dict:
    """Both phases with the plant and the recorder running throughout: the baseline
    probe's figures, then the loop's goals sent, its length, CPU shares and RSS samples."""
    import psutil
    ff = {'system': args.system, 'publish_rate': args.rate, 'replan_period': 0.1,
          'horizon': 2.0}
    pl = {'system': args.system, 'sim_time': False, 'step_period': 1.0 / args.rate}
    memory, cpu = [], {}
    with Loop(folder / 'logs') as loop:
        loop.start('recorder', ['record', '-o', str(bag), 'control', 'probe', 'joint_states'])
        loop.start('plant', ['plant', *ros_args(pl)])
        if not loop.wait_for_log('plant', 'start at', 60):
            raise SystemExit('plant did not start:\n' + loop.tail('plant'))
        time.sleep(2.0)
        base = baseline_phase(loop, base_s, args.rate)
        loop.start('feedforward', ['feedforward', *ros_args(ff)])
        if not loop.wait_for_log('feedforward', 'holding', 60):
            raise SystemExit('feedforward did not start:\n' + loop.tail('feedforward'))
        procs = {n: psutil.Process(loop.procs[n].pid) for n in ('feedforward', 'plant',
                                                                'recorder')}
        time.sleep(2.0)
        t0 = time.monotonic()
        c0 = {n: p.cpu_times() for n, p in procs.items()}
        next_goal, k = t0, 0
        while time.monotonic() - t0 < args.seconds:
            now = time.monotonic()
            if now >= next_goal:
                target = GOALS[args.system][k % len(GOALS[args.system])]
                loop.start(f'goal{k}', ['goal', args.system, '--to', *map(repr, target),
                                        '--duration', '6.0'])
                k += 1
                next_goal = now + 8.0
            memory.append((now - t0, procs['feedforward'].memory_info().rss / 2 ** 20))
            time.sleep(0.5)
        elapsed = time.monotonic() - t0
        for n, p in procs.items():
            c = p.cpu_times()
            cpu[n] = (c.user + c.system - c0[n].user - c0[n].system) / elapsed
        loop.stop_all()
    return {'baseline': base, 'goals': k, 'elapsed': elapsed, 'cpu': cpu, 'memory': memory}


def report(args, bag: Path, base_s: float, phases: dict) -> dict:
    """The benchmark's JSON: both jitters from the bag, side by side, and their ratio."""
    period = 1.0 / args.rate
    recv, stamps = read_bag(bag, 'control')
    sel = recv >= recv[0] + 2.0 if len(recv) else recv.astype(bool)   # past its start-up
    p_recv, p_stamps = read_bag(bag, 'probe')
    ff_stamps, base_stamps = jitter(stamps[sel], period), jitter(p_stamps, period)
    mem = np.array(phases['memory'])
    quarter = max(len(mem) // 4, 1)
    first, last = float(np.mean(mem[:quarter, 1])), float(np.mean(mem[-quarter:, 1]))
    ratio = ff_stamps.get('p99_ms', np.nan) / base_stamps['p99_ms'] \
        if base_stamps.get('p99_ms') else None
    return {
        'system': args.system, 'rate_hz': args.rate, 'seconds': phases['elapsed'],
        'baseline_seconds': base_s, 'goals_sent': phases['goals'],
        'cpu_share_of_one_core': phases['cpu'],
        'control_jitter_stamps': ff_stamps,
        'control_jitter_receive': jitter(recv[sel], period),
        'baseline_same_load_stamps': base_stamps,
        'baseline_same_load_receive': jitter(p_recv, period),
        'baseline_probe_callbacks': phases['baseline'],
        'p99_ratio_feedforward_to_baseline': ratio,
        'target_p99_ms': max(2.0, 2.0 * base_stamps.get('p99_ms', 0.0)),
        'feedforward_rss_mb': {'first_quarter': first, 'last_quarter': last,
                               'growth_percent': 100 * (last - first) / first},
        'bag': str(bag),
    }
