#!/usr/bin/env python3
"""CPU time of a consistent start (and of building the curve through the samples) for the
sampled motions of the test suite, as JSON.

    .venv/bin/python benchmarks/starts.py

Each figure is the best of 5 runs of ``consistent_start`` on the motion sampled every 1 ms
(the kernel compiled and loaded before), and of ``Sampled(...)`` for its samples; the
target is <= 50 ms of CPU for a start.
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'test'))

from sampled_support import CASES, problem  # noqa: E402
from ul_inverse.core.start import consistent_start  # noqa: E402
from ul_inverse.core.stepper import Options  # noqa: E402

RUNS = 5


def best(f) -> float:
    times = []
    for _ in range(RUNS):
        tic = time.process_time()
        f()
        times.append(time.process_time() - tic)
    return min(times)


def main() -> int:
    results = []
    for name, case in CASES.items():
        p = problem(case.system, case.params, case.structural)
        traj = case.samples(1e-3)
        consistent_start(p, traj, Options(dt=1e-3))          # compile / load the kernel
        for dt in (1e-3, 10e-3):
            results.append({
                'motion': name, 'samples_s': 1e-3, 'dt': dt,
                'start_cpu_ms': 1e3 * best(lambda: consistent_start(p, traj, Options(dt=dt))),
                'curve_cpu_ms': 1e3 * best(lambda: case.samples(1e-3)),
                'samples': len(traj.t),
            })
    print(json.dumps({'machine': {'python': platform.python_version(),
                                  'cpus': os.cpu_count()}, 'results': results}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
