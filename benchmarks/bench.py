"""The benchmark driver behind benchmarks/run."""
from __future__ import annotations

import argparse
import json
import os
import sys
import platform
import resource
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                'test'))   # the closed forms are the tests' oracles
import flat  # noqa: E402
import flat_cranes  # noqa: E402
from ul_inverse.core.models import get_model
from ul_inverse.core.solver import METHODS, InverseStepper, Options, Problem, consistent_start
from ul_inverse.core.trajectory import RestToRest

from baseline_fd import FiniteDifferenceEuler

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# a smooth 4 s motion per system, at rest before and after (outputs: from, to)
MOTIONS = {
    'two_mass': ([0.0], [1.0]),
    'elastic_arm': ([-1.5, 0.0], [-0.7, -0.6]),
    'overhead_crane': ([0.0, 0.0, -5.0], [3.0, 2.0, -3.0]),
    'rotary_crane': ([5.0, 0.0, -4.0], [3.0, 3.0, -5.0]),
    'ship': None,      # from the shipped example (a motion from steady speed)
    'aircraft': None,
    # the overhead crane written as a model file: same motion, to compare the speed
    os.path.join(ROOT, 'config', 'models', 'overhead_crane.yaml'): ([0.0, 0.0, -5.0], [3.0, 2.0, -3.0]),
}
WINDOW = 2.0          # s, the receding window of the feedforward node
DT = 1e-3


def machine() -> dict:
    info = {'python': platform.python_version(), 'platform': platform.platform(),
            'cpus': os.cpu_count(), 'processor': platform.processor() or platform.machine()}
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    info['cpu'] = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import threadpoolctl
        info['blas'] = [p.get('internal_api') for p in threadpoolctl.threadpool_info()]
    except Exception:
        pass
    return info


def motion_for(system: str):
    spec = MOTIONS[system]
    if spec is not None:
        return RestToRest(spec[0], spec[1], 0.0, 4.0)
    from ul_inverse.core.files import read_trajectory
    from ul_inverse.paths import example_trajectory
    model = get_model(system)
    return read_trajectory(str(example_trajectory(system)), model.output_names).trajectory()


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_method(problem, traj, method: str, repeats: int) -> dict:
    options = Options(dt=DT, method=method)
    start = consistent_start(problem, traj, options)
    steps = int(WINDOW / DT)
    out_holder = {}

    def window():
        stepper = InverseStepper(problem, options, start.state.copy())
        out_holder['out'] = stepper.advance(traj, steps)[2]
    window()                          # warm (library loaded, caches filled)
    t_window = best_of(window, repeats)
    out = out_holder['out']
    tracemalloc.start()
    window()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        'steps_per_s': steps / t_window,
        'window_2s_ms': t_window * 1e3,
        'newton_iters_per_step': out.newton_iterations / max(out.steps, 1),
        'status': 'ok' if out.steps == steps else f'stopped after {out.steps} steps',
        'peak_python_memory_kb': peak / 1024,
    }


def bench_fd_baseline(problem, traj, steps: int) -> dict:
    options = Options(dt=DT, method='euler')
    start = consistent_start(problem, traj, options)
    L = problem.sym.layout
    base = FiniteDifferenceEuler(problem, DT)
    z = start.z0
    y = np.concatenate([z[L.q], z[L.v], z[L.u]])
    q_prev, v_prev = z[L.q].copy(), z[L.v].copy()
    t = traj.t0
    iters = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        t += DT
        gam, gamdd = traj.derivative(np.array([t]), 0)[0], traj.derivative(np.array([t]), 2)[0]
        y, it = base.step(y, q_prev, v_prev, gam, gamdd)
        iters += it
        q_prev, v_prev = y[:problem.model.n].copy(), y[problem.model.n:2 * problem.model.n].copy()
    elapsed = time.perf_counter() - t0
    return {'name': 'numpy_finite_difference_euler', 'steps_per_s': steps / elapsed,
            'newton_iters_per_step': iters / steps}


def bench_closed_form(system: str, problem, traj, repeats: int) -> dict | None:
    t = traj.t0 + DT * np.arange(int(WINDOW / DT) + 1)
    if system == 'two_mass':
        fn = lambda: flat.two_mass(np.array([traj.derivative(t, k)[:, 0] for k in range(5)]), **problem.params)
    elif system in ('overhead_crane', 'rotary_crane'):
        oracle = getattr(flat_cranes, system)
        fn = lambda: oracle(traj, t, problem.params)
    else:
        return None
    fn()
    elapsed = best_of(fn, repeats)
    return {'name': 'closed_form_numpy', 'steps_per_s': len(t) / elapsed}


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog='benchmarks/run')
    parser.add_argument('--quick', action='store_true', help='fewer systems, methods, repeats')
    parser.add_argument('--systems', nargs='*')
    args = parser.parse_args(argv)
    systems = args.systems or (['overhead_crane', 'two_mass', 'elastic_arm', 'rotary_crane',
                                'ship', 'aircraft',
                                os.path.join(ROOT, 'config', 'models', 'overhead_crane.yaml')])
    methods = ['euler', 'bdf2', 'bdf4'] if args.quick else list(METHODS)
    repeats = 3 if args.quick else 7
    fd_steps = 30 if args.quick else 100
    results = []
    for system in systems:
        system_name = os.path.relpath(system, ROOT) if os.path.isabs(system) else system
        try:
            model = get_model(system)
        except Exception as exc:
            results.append({'system': system, 'error': str(exc)})
            continue
        problem = Problem(model)
        traj = motion_for(system)
        t0 = time.perf_counter()
        problem.kernel   # build (or load the cached) compiled kernel
        build_s = time.perf_counter() - t0
        fd = bench_fd_baseline(problem, traj, fd_steps)
        closed = bench_closed_form(system, problem, traj, repeats)
        for method in methods:
            entry = {'system': system_name, 'method': method, 'dt': DT,
                     'compiled': problem.kernel.compiled, 'kernel_load_s': build_s}
            entry.update(bench_method(problem, traj, method, repeats))
            entry['baseline'] = fd
            entry['speedup_vs_baseline'] = entry['steps_per_s'] / fd['steps_per_s']
            entry['real_time_factor'] = entry['steps_per_s'] * DT
            if closed:
                entry['closed_form'] = closed
            results.append(entry)
    doc = {'machine': machine(), 'results': results,
           'max_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           'notes': 'one core; best of repeated runs; baselines measured in this run'}
    print(json.dumps(doc, indent=2))
    return 0
