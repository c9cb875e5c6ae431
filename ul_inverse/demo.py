"""ul-inverse demo [SYSTEM]: the main job.

Offline for now: the inverse simulation of the shipped example of SYSTEM (default
two_mass), written as CSV and PNG under bags/, with a summary on stdout.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from .core.models import SYSTEMS


def main(argv: Sequence[str] | None = None) -> int:
    from .cli import CliError, load_problem, write_result
    from .core.files import read_trajectory
    from .core.solver import Options, solve
    from .paths import bags_dir, example_name, example_trajectory
    from .plot import plot_result
    parser = argparse.ArgumentParser(prog='ul-inverse demo')
    parser.add_argument('system', nargs='?', default='two_mass')
    parser.add_argument('--params')
    parser.add_argument('--dt', type=float, default=1e-3)
    args = parser.parse_args(argv)
    model, problem = load_problem(args.system, args.params)
    example = example_trajectory(example_name(model))
    if example is None:
        raise CliError(f'no shipped example for {args.system}')
    traj = read_trajectory(str(example), model.output_names).trajectory()
    t0 = time.perf_counter()
    result = solve(problem, traj, Options(dt=args.dt))
    elapsed = time.perf_counter() - t0
    out = bags_dir()
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    csv_path = out / f'{model.name}-{stamp}.csv'
    write_result(str(csv_path), model, result)
    png = plot_result(str(out / f'{model.name}-{stamp}.png'), problem, result, traj)
    y = np.array([problem.Phi(q) for q in result.q])
    err = np.max(np.abs(y - traj.derivative(result.t, 0)))
    steps = len(result.t) - 1
    print(f'{model.name}: {result.status} ({result.message}); {steps} steps of {args.dt:g} s '
          f'in {elapsed:.3f} s ({elapsed / steps * 1e6:.1f} us/step, '
          f'{result.counters.newton_iterations / steps:.2f} Newton iterations/step)')
    print(f'max |Phi(q) - gamma| = {err:.2e}; peak |u| = '
          + ', '.join(f'{n} {np.max(np.abs(result.u[:, j])):.4g}' for j, n in enumerate(model.u_names)))
    print(f'wrote {csv_path} and {png}')
    return 0 if result.success else 1
