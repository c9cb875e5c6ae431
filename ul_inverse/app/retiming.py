"""``ul-inverse retime`` and ``solve --retime``: the fastest timing of a path within limits.

    ul-inverse retime SYSTEM --trajectory IN.csv [--params FILE] [--limits FILE]
                     [--out OUT.csv] [--spacing S] [--dt S] [--uniform]

writes the retimed trajectory (the input's columns, samples at the input's spacing or
``--spacing``; the input's own samples when it is within the limits already) and prints the
duration found, the uniform one and the active limits on stderr. Limits: ``--limits FILE``
(a limits file, or a parameter file holding ``limits``/``rate_limits``/``margins``), else
the shipped ``config/limits/<system>.yaml``. A path that no timing makes feasible is refused
with the reason (exit 1).
"""
from __future__ import annotations

import sys
from typing import Any

from ..core.files import read_trajectory, write_trajectory_csv
from ..core.limits import Limits, default_limits, load_limits
from ..core.retime import PathInfeasible, RetimeOptions, Retiming, retime_data

PROG = 'ul-inverse'


def limits_for(model, path: str | None) -> Limits:
    return load_limits(path, model) if path else default_limits(model)


def retimed(problem, trajectory_path: str, limits_path: str | None, *, dt: float,
            spacing: float | None = None, uniform: bool = False) -> tuple[Any, Retiming]:
    """(samples to write, Retiming) for a trajectory file; PathInfeasible if no timing
    holds the limits."""
    model = problem.model
    data = read_trajectory(trajectory_path, model.output_names)
    options = RetimeOptions(dt=dt, spacing=spacing, nonuniform=not uniform)
    return retime_data(problem, data, limits_for(model, limits_path), options)


def report(out: Retiming) -> None:
    for line in out.report():
        print(f'{PROG}: retime: {line}', file=sys.stderr)


def cmd_retime(args, load_problem, error) -> int:
    """The subcommand (``load_problem`` and ``error`` from the command line module)."""
    model, problem = load_problem(args.system, args.params)
    try:
        data, out = retimed(problem, args.trajectory, args.limits, dt=args.dt,
                            spacing=args.spacing, uniform=args.uniform)
    except PathInfeasible as exc:
        raise error(str(exc), 1) from None
    report(out)
    write_trajectory_csv(args.out, data)
    return 0


def add_arguments(p) -> None:
    p.add_argument('system')
    p.add_argument('--trajectory', required=True)
    p.add_argument('--params')
    p.add_argument('--limits', help='limits file (default: config/limits/<system>.yaml)')
    p.add_argument('--out', help='retimed trajectory CSV (default: stdout)')
    p.add_argument('--spacing', type=float, help='sample spacing of the output [s] '
                   '(default: the input\'s)')
    p.add_argument('--dt', type=float, default=0.01, help='step of the solves that check '
                   'the limits [s] (0.01)')
    p.add_argument('--uniform', action='store_true', help='a uniform time-scaling only')
