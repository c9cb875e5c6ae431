#!/usr/bin/env python3
"""`ul-inverse solve` end to end, timed from outside (start-up included), as JSON.

    .venv/bin/python benchmarks/solve_end_to_end.py [--runs 5] [--keep DIR] [--baseline TREE]

Writes X.csv: a 10 s overhead-crane move (rest to rest, x 0 -> 3 m, y 0 -> 2 m,
z -5 -> -3 m, the degree-9 polynomial of ``RestToRest``) sampled every 1 ms (10001 rows)
with the _dot and _ddot columns, every value at repr precision; then runs

    .venv/bin/ul-inverse solve overhead_crane --trajectory X.csv --out out.csv

``--runs`` times (after one untimed warm-up run that fills the kernel cache and the OS file
cache) and reports the wall time of each run, the best and the median, and the ratio of the
motion's 10 s to the wall time (x real time; target >= 60). The kernel cache is the user's
(~/.cache/ul_inverse, or UL_INVERSE_CACHE), as for any user of the command.

Measured beside it in the same runs (interleaved): the same command writing the MCAP bag
(``--out out.mcap``), and the floor of any such command here, a fresh interpreter that
only imports numpy and casadi (``floor``: the x real time no solve from outside can beat
on this machine, whatever the solver does).

``--baseline TREE``: also time the same command with PYTHONPATH=TREE (another copy of the
package, e.g. the tree before a change), its runs interleaved with these (a loaded machine
slows both alike), and compare the two outputs (the same numbers, read back as float64).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.path.join(ROOT, '.venv', 'bin', 'ul-inverse')
DURATION = 10.0
DT = 1e-3


def write_motion(path: str) -> int:
    sys.path.insert(0, ROOT)
    from ul_inverse.core.trajectory import RestToRest
    traj = RestToRest([0.0, 0.0, -5.0], [3.0, 2.0, -3.0], 0.0, DURATION)
    t = np.round(np.arange(int(round(DURATION / DT)) + 1) * DT, 12)
    cols = [t] + [traj.derivative(t, k)[:, i] for k in range(3) for i in range(3)]
    names = ['x', 'y', 'z']
    header = ['t'] + names + [n + '_dot' for n in names] + [n + '_ddot' for n in names]
    with open(path, 'w') as f:
        f.write(','.join(header) + '\n')
        for row in np.column_stack(cols).tolist():
            f.write(','.join(map(repr, row)) + '\n')
    return len(t)


FLOOR = [os.path.join(ROOT, '.venv', 'bin', 'python'), '-c', 'import numpy, casadi']


def run_once(traj: str, out: str, tree: str | None = None, command: list | None = None
             ) -> tuple[float, float, str]:
    """(wall s, CPU s of the command: user + system, its stderr)."""
    env = dict(os.environ)
    if tree:
        env['PYTHONPATH'] = os.path.abspath(tree)
    if out and out.endswith('.mcap') and os.path.exists(out):
        os.remove(out)                          # a bag is never overwritten
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(command or [CLI, 'solve', 'overhead_crane', '--trajectory', traj,
                                      '--out', out], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f'solve failed ({proc.returncode}): {proc.stderr.strip()}')
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, proc.stderr.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='benchmarks/solve_end_to_end.py')
    ap.add_argument('--runs', type=int, default=5)
    ap.add_argument('--keep', help='write X.csv and out.csv into this folder (kept)')
    ap.add_argument('--baseline', help='a package tree to time alongside (PYTHONPATH)')
    args = ap.parse_args(argv)
    folder = args.keep or tempfile.mkdtemp(prefix='ul_e2e_')
    os.makedirs(folder, exist_ok=True)
    traj, out = os.path.join(folder, 'X.csv'), os.path.join(folder, 'out.csv')
    out_base = os.path.join(folder, 'out_baseline.csv')
    rows = write_motion(traj)
    out_mcap = os.path.join(folder, 'out.mcap')
    trees = {'this': (None, out)}
    if args.baseline:
        trees['baseline'] = (args.baseline, out_base)
    extra = {'this_mcap': (None, out_mcap, None), 'floor': (None, None, FLOOR)}
    runs = {**{k: (tree, target, None) for k, (tree, target) in trees.items()}, **extra}
    walls, cpus, summary = timings(runs, args.runs, traj)
    doc = {'command': f'{CLI} solve overhead_crane --trajectory X.csv --out out.csv',
           'trajectory_rows': rows, 'motion_s': DURATION}
    for name, (tree, target) in trees.items():
        with open(target) as f:
            out_rows = sum(1 for _ in f) - 1
        doc[name] = {'tree': os.path.abspath(tree) if tree else ROOT, 'result_rows': out_rows,
                     **figures(walls[name], cpus[name]), 'solver_summary': summary[name]}
    for name, (_, target, command) in extra.items():
        doc[name] = {'command': ' '.join(command) if command else
                     f'{CLI} solve overhead_crane --trajectory X.csv --out out.mcap',
                     **figures(walls[name], cpus[name])}
    doc['this']['share_of_floor_cpu'] = doc['floor']['cpu_best_s'] / doc['this']['cpu_best_s']
    if args.baseline:
        doc.update(compared(doc, out, out_base))
    doc['folder'] = folder if args.keep else None
    doc['load_average'] = os.getloadavg()
    print(json.dumps(doc, indent=2))
    if not args.keep:
        for p in (traj, out, out_base, out_mcap):
            if os.path.exists(p):
                os.remove(p)
        os.rmdir(folder)
    return 0


def timings(runs: dict, repeats: int, traj: str) -> tuple[dict, dict, dict]:
    """Each run's wall and CPU times over ``repeats`` rounds (after a warm-up of each: the
    kernel cache, the page cache), interleaved so that load hits them alike; and the
    solver's summary line of each."""
    for tree, target, command in runs.values():
        run_once(traj, target, tree, command)
    walls, cpus = {name: [] for name in runs}, {name: [] for name in runs}
    summary = {}
    for _ in range(repeats):
        for name, (tree, target, command) in runs.items():
            wall, cpu, summary[name] = run_once(traj, target, tree, command)
            walls[name].append(wall)
            cpus[name].append(cpu)
    return walls, cpus, summary


def figures(w: list[float], c: list[float]) -> dict:
    """Wall and CPU times, best and median, and as multiples of real time (on a loaded
    machine the wall time waits for a core; CPU time does not)."""
    return {'wall_s': w, 'wall_best_s': min(w), 'wall_median_s': statistics.median(w),
            'x_real_time_best': DURATION / min(w),
            'x_real_time_median': DURATION / statistics.median(w),
            'cpu_s': c, 'cpu_best_s': min(c), 'x_real_time_cpu_best': DURATION / min(c)}


def compared(doc: dict, out: str, out_base: str) -> dict:
    """This tree against the baseline tree: speed-ups, and whether the outputs are equal."""
    a, b = (np.loadtxt(p, delimiter=',', skiprows=1) for p in (out, out_base))
    return {'speedup_best': doc['baseline']['wall_best_s'] / doc['this']['wall_best_s'],
            'speedup_median': doc['baseline']['wall_median_s'] / doc['this']['wall_median_s'],
            'speedup_cpu_best': doc['baseline']['cpu_best_s'] / doc['this']['cpu_best_s'],
            'outputs': {'same_shape': a.shape == b.shape,
                        'identical': bool(a.shape == b.shape and np.array_equal(a, b)),
                        'max_abs_diff': float(np.max(np.abs(a - b))) if a.shape == b.shape
                        else None}}


if __name__ == '__main__':
    sys.exit(main())
