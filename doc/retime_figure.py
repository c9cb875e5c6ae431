"""The figure of doc/retime.md: the overhead crane's inputs and rope tension against their
limits, for two moves refused as given and their retimed versions.

    .venv/bin/python doc/retime_figure.py [OUT.png]     (default doc/retime_overhead_crane.png)

Left: a traverse (0, 0, -4) -> (3, 2, -3) in 2 s, too fast for the girder's drive (F1).
Right: a lowering (0, 0, -2) -> (0, 0, -6) in 1 s, faster than gravity (slack rope). The
given moves are drawn solved with the solver's margin check off (the slack rope's tension
goes negative); the retimed ones as ``retime`` returns them (the solution of the samples it
writes). Dashed: the limits of config/limits/overhead_crane.yaml.
"""
from __future__ import annotations

import os
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np

from ul_inverse.core.limits import default_limits, margin_values
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.retime import RetimeOptions, retime
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

HERE = os.path.dirname(os.path.abspath(__file__))
MOVES = (('traverse, too fast for F1', [0.0, 0.0, -4.0], [3.0, 2.0, -3.0], 2.0),
         ('lowering faster than gravity', [0.0, 0.0, -2.0], [0.0, 0.0, -6.0], 1.0))
DT = 0.005
UNITS = {'F1': 'N', 'F2': 'N', 'Mw': 'N m'}


def main(out: str) -> None:
    model = get_model('overhead_crane')
    problem = Problem(model)
    limits = default_limits(model)
    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex='col')
    lines = []
    for col, (title, y0, y1, T) in enumerate(MOVES):
        path = RestToRest(y0, y1, 0.0, T)
        given = solve(problem, path, Options(dt=DT, check_margins=False))
        r = retime(problem, path, limits, RetimeOptions(dt=DT))
        rows = [(given, 'given (refused)', 'tab:red'), (r.result, 'retimed', 'tab:blue')]
        for j, name in enumerate(model.u_names):
            ax = axes[j, col]
            for res, label, color in rows:
                ax.plot(res.t, res.u[:, j], color=color, label=label)
            lo, hi = limits.inputs[name]
            for b in (lo, hi):
                ax.axhline(b, color='k', ls='--', lw=0.8)
            span = hi - lo
            top = max(hi + 0.3 * span, min(np.max(given.u[:, j]), hi + 2 * span))
            bottom = min(lo - 0.3 * span, max(np.min(given.u[:, j]), lo - 2 * span))
            ax.set_ylim(bottom, top)
            ax.set_ylabel(f'{name} ({UNITS[name]})')
        ax = axes[3, col]
        floor = limits.margins['rope_tension'].fraction * problem.params['m'] * 9.81
        for res, label, color in rows:
            g = margin_values(problem, res.q, res.v, res.u, res.a)[:, 0]
            ax.plot(res.t, g, color=color, label=label)
        ax.axhline(floor, color='k', ls='--', lw=0.8, label='limit (10 % of m g)')
        ax.set_ylabel('rope tension (N)')
        ax.set_xlabel('t (s)')
        ax.legend(loc='upper right', fontsize=8)
        axes[0, col].set_title(f'{title}: given {T:g} s, retimed {r.duration:.3g} s '
                               f'(uniform {r.uniform_duration:.3g} s)', fontsize=9)
        lines += [f'{title}:'] + ['  ' + x for x in r.report()]
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print('\n'.join([out] + lines))


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, 'retime_overhead_crane.png'))
