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
from ul_inverse.core.problem import Problem
from ul_inverse.core.start import consistent_start
from ul_inverse.core.stepper import METHODS, InverseStepper, Options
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


# Variants of the kernel, measured side by side, each adding one change to the one after it:
# 'before'        the kernel before 0.3: full Newton (a Jacobian and an LU per iteration),
#                 the row-wise LU, built without kernel_build.FAST_CFLAGS
# 'full-rowwise'  the same, built with FAST_CFLAGS (-ftree-vectorize)
# 'full'          and the column-wise LU (the same numbers as the two above)
# 'chord-dense'   and one Jacobian per step (chord Newton with the LU of all 3n + 2m rows)
# 'chord'         and v eliminated from that LU where A = I (the default; the same as
#                 chord-dense for the ship and the aircraft)
VARIANTS = ('chord', 'chord-dense', 'full', 'full-rowwise', 'before')
NEWTON_OF = {'chord': 'chord', 'chord-dense': 'chord-dense', 'full': 'full',
             'full-rowwise': 'full-rowwise', 'before': 'full-rowwise'}


def problem_before(problem):
    """The problem with a kernel built as before 0.3 (without FAST_CFLAGS)."""
    from ul_inverse.core import kernel_build
    before = Problem(problem.model, problem.params)
    saved = kernel_build.FAST_CFLAGS
    kernel_build.FAST_CFLAGS = ()
    try:
        before.kernel       # built (or loaded) now, with the flags of before
    finally:
        kernel_build.FAST_CFLAGS = saved
    return before


def bench_method(problem, traj, method: str, repeats: int,
                 variants: tuple[str, ...] = VARIANTS) -> dict:
    """The 2 s window per kernel variant, the variants interleaved in every repeat (a loaded
    machine slows them alike); the top-level figures are those of the first variant."""
    options = Options(dt=DT, method=method)
    start = consistent_start(problem, traj, options)
    steps = int(WINDOW / DT)
    problems = {v: problem_before(problem) if v == 'before' else problem for v in variants}
    outs, times, cpu = {}, {v: [] for v in variants}, {v: [] for v in variants}

    def window(variant):
        stepper = InverseStepper(problems[variant], options, start.state.copy())
        problems[variant].kernel.newton = NEWTON_OF[variant]
        outs[variant] = stepper.advance(traj, steps)[2]
    for v in variants:
        window(v)                     # warm (library loaded, caches filled)
    for _ in range(repeats):
        for v in variants:
            t0, c0 = time.perf_counter(), time.thread_time()
            window(v)
            times[v].append(time.perf_counter() - t0)
            cpu[v].append(time.thread_time() - c0)
    main = variants[0]
    tracemalloc.start()
    window(main)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    problem.kernel.newton = NEWTON_OF[main]
    per_variant = {}
    for v in variants:
        out, t_window = outs[v], min(times[v])
        per_variant[v] = {
            'steps_per_s': steps / t_window,
            'window_2s_ms': t_window * 1e3,
            'window_2s_cpu_ms': min(cpu[v]) * 1e3,   # CPU time of the thread: less noisy
            'newton_iters_per_step': out.newton_iterations / max(out.steps, 1),
            'jacobians_per_step': out.jacobian_evaluations / max(out.steps, 1),
            'steps_redone_by_full_newton': out.redone,
            'status': 'ok' if out.steps == steps else f'stopped after {out.steps} steps',
        }
    ref = outs[variants[-1]]
    for v in variants[:-1]:       # the same solutions? (to rounding: u's floor is eps M q / h^2)
        n = min(outs[v].steps, ref.steps)
        a, b, L = outs[v].z[:n], ref.z[:n], problem.sym.layout
        per_variant[v][f'max_abs_dq_vs_{variants[-1]}'] = float(
            np.max(np.abs(a[:, L.q] - b[:, L.q]), initial=0.0))
        scale = np.maximum(np.max(np.abs(b[:, L.u]), axis=0, initial=0.0), 1e-300)
        per_variant[v][f'max_rel_du_vs_{variants[-1]}'] = float(np.max(
            np.max(np.abs(a[:, L.u] - b[:, L.u]), axis=0, initial=0.0) / scale, initial=0.0))
        per_variant[v][f'speedup_vs_{variants[-1]}'] = \
            per_variant[variants[-1]]['window_2s_ms'] / per_variant[v]['window_2s_ms']
        per_variant[v][f'cpu_speedup_vs_{variants[-1]}'] = \
            per_variant[variants[-1]]['window_2s_cpu_ms'] / per_variant[v]['window_2s_cpu_ms']
    top = ('steps_per_s', 'window_2s_ms', 'window_2s_cpu_ms', 'newton_iters_per_step', 'status')
    return {**{k: per_variant[main][k] for k in top},
            'newton': main, 'peak_python_memory_kb': peak / 1024, 'variants': per_variant}


# --instructions: the window's instructions, counted by valgrind (cachegrind): exact and
# repeatable where a loaded machine makes times vary by 2x. A small C program calls ul_window
# on inputs written by Python (the start and the motion of bench_method), once per variant.
HARNESS_C = r"""
#include <stdio.h>
#include <stdlib.h>
int ul_window(int N, int n, int m, int nz, int ng, int k, const double* alpha, double h,
              const double* p, const double* gam, const double* gamdd, double* qh, double* vh,
              double* zp, int np, double rtol, double atol, int max_iter, int check_margins,
              int newton, double* zout, double* gout, int* iters, int* info);
static double* rd(FILE* f, int n) {
  double* a = malloc(sizeof(double) * (n + 1));
  for (int i = 0; i < n; ++i) if (fscanf(f, "%lf", &a[i]) != 1) exit(2);
  return a;
}
int main(int argc, char** argv) {   /* data file, newton, calls (0: the set-up alone) */
  FILE* f = fopen(argv[1], "r");
  int N, n, m, nz, ng, k, np, npl, max_iter, newton = atoi(argv[2]), calls = atoi(argv[3]);
  double h, rtol, atol;
  if (fscanf(f, "%d %d %d %d %d %d %d %d %d %lf %lf %lf", &N, &n, &m, &nz, &ng, &k, &np, &npl,
             &max_iter, &h, &rtol, &atol) != 12) return 2;
  double *alpha = rd(f, k + 1), *p = rd(f, npl), *gam = rd(f, N * m), *gdd = rd(f, N * m);
  double *qh = rd(f, k * n), *vh = rd(f, k * n), *zp = rd(f, 3 * nz);
  double *z = malloc(sizeof(double) * N * nz), *g = malloc(sizeof(double) * N * ng);
  int *it = malloc(sizeof(int) * N), info[8];
  for (int c = 0; c < calls; ++c)
    ul_window(N, n, m, nz, ng, k, alpha, h, p, gam, gdd, qh, vh, zp, np, rtol, atol, max_iter,
              1, newton, z, g, it, info);
  return 0;
}
"""


def count_instructions(problem, traj, method: str, variants: tuple[str, ...]) -> dict | None:
    """Instructions of one 2 s window per variant (valgrind), or None without valgrind."""
    import shutil
    import subprocess
    import tempfile
    from ul_inverse.core import kernel_build
    from ul_inverse.core.kernel import BDF_ALPHA, NEWTON
    from ul_inverse.core.kernel_build import kernel_source
    cc, valgrind = kernel_build._compiler(), shutil.which('valgrind')
    if cc is None or valgrind is None:
        return None
    options = Options(dt=DT, method=method)
    start = consistent_start(problem, traj, options)
    steps, k, L = int(WINDOW / DT), METHODS[method], problem.sym.layout
    t = start.state.t + DT * np.arange(1, steps + 1)
    arrays = [BDF_ALPHA[k], problem.p, traj.derivative(t, 0), traj.derivative(t, 2),
              start.state.qh, start.state.vh, start.state.zp]
    counts = {}
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, 'window.txt')
        with open(data, 'w') as f:
            f.write(f'{steps} {L.n} {L.m} {L.nz} {problem.kernel.ng} {k} {start.state.npred} '
                    f'{len(problem.p)} {options.max_iter} {DT!r} {options.rtol!r} '
                    f'{options.atol!r}\n')
            for a in arrays:
                f.write(' '.join(map(repr, np.ravel(a).tolist())) + '\n')
        with open(os.path.join(tmp, 'harness.c'), 'w') as f:
            f.write(HARNESS_C)
        with open(os.path.join(tmp, 'kernel.c'), 'w') as f:
            f.write(kernel_source(problem.sym))
        base = [f for f in kernel_build.CFLAGS if f not in ('-fPIC', '-shared')]
        for v in variants:
            exe = os.path.join(tmp, 'before' if v == 'before' else 'now')
            if not os.path.exists(exe):
                flags = base + ([] if v == 'before' else list(kernel_build.FAST_CFLAGS))
                subprocess.run([cc, *flags, '-o', exe, os.path.join(tmp, 'harness.c'),
                                os.path.join(tmp, 'kernel.c'), '-lm'], check=True)
            ir = []
            for calls in (0, 1):
                proc = subprocess.run([valgrind, '--tool=cachegrind', '--cache-sim=no',
                                       '--cachegrind-out-file=/dev/null', exe, data,
                                       str(NEWTON[NEWTON_OF[v]]), str(calls)],
                                      capture_output=True, text=True, check=True)
                line = [ln for ln in proc.stderr.splitlines() if 'I   refs' in ln
                        or 'I refs' in ln][-1]
                ir.append(int(line.split(':')[-1].replace(',', '').strip()))
            counts[v] = {'instructions_per_window': ir[1] - ir[0],
                         'instructions_per_step': (ir[1] - ir[0]) / steps}
    ref = variants[-1]
    for v in variants[:-1]:
        counts[v][f'fewer_instructions_vs_{ref}'] = \
            counts[ref]['instructions_per_window'] / counts[v]['instructions_per_window']
    return counts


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
    parser.add_argument('--variants', nargs='+', choices=VARIANTS, default=list(VARIANTS),
                        help='kernel variants to measure side by side (the first one gives the '
                        'top-level figures; the last one is the reference of the comparisons)')
    parser.add_argument('--repeats', type=int, help='repeats per window (best of)')
    parser.add_argument('--instructions', action='store_true',
                        help='also count the instructions of each variant\'s window (valgrind)')
    args = parser.parse_args(argv)
    systems = args.systems or (['overhead_crane', 'two_mass', 'elastic_arm', 'rotary_crane',
                                'ship', 'aircraft',
                                os.path.join(ROOT, 'config', 'models', 'overhead_crane.yaml')])
    methods = ['euler', 'bdf2', 'bdf4'] if args.quick else list(METHODS)
    repeats = args.repeats or (3 if args.quick else 7)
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
            entry.update(bench_method(problem, traj, method, repeats, tuple(args.variants)))
            if args.instructions and problem.kernel.compiled:
                counts = count_instructions(problem, traj, method, tuple(args.variants))
                for v, c in (counts or {}).items():
                    entry['variants'][v].update(c)
            entry['baseline'] = fd
            entry['speedup_vs_baseline'] = entry['steps_per_s'] / fd['steps_per_s']
            entry['real_time_factor'] = entry['steps_per_s'] * DT
            if closed:
                entry['closed_form'] = closed
            results.append(entry)
    doc = {'machine': machine(), 'results': results,
           'max_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           'notes': 'one core; best of repeated runs; baselines measured in this run; '
                    'variants: the kernel, each adding one change to the next, interleaved in '
                    'every repeat: before (0.2: full Newton, row-wise LU, built without '
                    '-ftree-vectorize), full-rowwise (built with it), full (and the '
                    'column-wise LU), chord-dense (and one Jacobian per step), chord (and v '
                    'eliminated from the LU where A = I: the default); '
                    '*_cpu_ms: CPU time of the thread, less disturbed by other load'}
    print(json.dumps(doc, indent=2))
    return 0
