"""The error-versus-work plot of the README: the overhead crane, a 5 s rest-to-rest move of
the payload (0, 0, -4) -> (3, 2, -2), every method at several step sizes; error = max over
time and inputs of |u - u_exact| / peak |u_exact| against the closed form; work = Newton
iterations in all (one residual, Jacobian and LU each; the benchmark shows the methods cost
the same per iteration), the run-in of the consistent start included. Run: .venv/bin/python benchmarks/error_vs_work.py [PNG]"""
import os
import sys
import time

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                'test'))   # the closed forms are the tests' oracles
import flat_cranes  # noqa: E402
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import METHODS, Options
from ul_inverse.core.trajectory import RestToRest

MOTION = RestToRest([0.0, 0.0, -4.0], [3.0, 2.0, -2.0], 0.0, 5.0)
DTS = [4e-2, 2e-2, 1e-2, 5e-3, 2.5e-3, 1.25e-3]


def main(out: str) -> None:
    problem = Problem(get_model('overhead_crane'))
    solve(problem, MOTION, Options(dt=1e-2))        # load the kernel
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for method in METHODS:
        work, err = [], []
        for dt in DTS:
            options = Options(dt=dt, method=method)
            result = solve(problem, MOTION, options)
            if not result.success:
                continue
            iterations = result.counters.newton_iterations
            exact = flat_cranes.overhead_crane(MOTION, result.t)
            e = np.max(np.abs(result.u - exact.u) / np.max(np.abs(exact.u), axis=0))
            work.append(iterations)
            err.append(e)
            print(f'{method} dt={dt:g}: {iterations} Newton iterations, error {e:.2e}')
        ax.loglog(work, err, 'o-', label=method)
    ax.set_xlabel('Newton iterations for the 5 s motion (~6 us each, compiled)')
    ax.set_ylabel('max |u - u_exact| / peak |u_exact|')
    ax.set_title('overhead crane: error versus work (dt 40 ms .. 1.25 ms)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else 'doc/error_vs_work.png')
