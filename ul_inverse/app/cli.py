"""ul-inverse: the command line (doc/interfaces.md). Every error is one line on stderr."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

PROG = 'ul-inverse'
RETIME_CHECK_DT = 0.01   # s: retime checks the limits on solves at this step at least


class CliError(Exception):
    """A user-facing failure: printed as one line, exit status ``code``."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def load_problem(system: str, params_file: str | None, *, compiled: bool | None = None):
    """Model and Problem for SYSTEM with the overrides of a parameter file."""
    from ..core.files import read_params
    from ..core.models import get_model
    from ..core.problem import Problem
    from ..loop.settings import node_setting_names
    overrides: dict[str, Any] = read_params(params_file) if params_file else {}
    node_settings = node_setting_names()
    structural = {k: overrides[k] for k in ('links',) if k in overrides}
    model = get_model(system, structural)
    names = {p.name for p in model.parameters}
    model_overrides = {}
    for key, value in overrides.items():
        if key in names or key in model.structural:
            model_overrides[key] = value
        elif key not in node_settings and not key.startswith('gains.'):   # a node's
            raise CliError(f'{params_file}: unknown parameter {key!r} for {model.name} '
                           f'(known: {", ".join(sorted(names))})')
    return model, Problem(model, model_overrides, compiled=compiled)


def _trajectory(model, path: str):
    from ..core.files import read_trajectory
    data = read_plain_csv_trajectory(path, model.output_names)
    if data is None:
        data = read_trajectory(path, model.output_names)
    return data.trajectory()


# translate() with this deletes every character a plain CSV body may hold
_NOT_PLAIN_CSV = str.maketrans('', '', '0123456789.eE+-,\n')


def read_plain_csv_trajectory(path: str, output_names: Sequence[str]):
    """``core.files.read_trajectory`` for the common file, several times faster: a CSV whose
    header follows its comment lines (if any) and whose every other line holds one plain
    number per column (digits, sign, point, exponent; no blank or further comment lines,
    quotes, spaces, lone CR), lines ended by LF or CRLF.
    The same numbers (``float`` of each cell), the same row numbers and the same checks and
    messages (``_table_to_trajectory``); None for any other file, which read_trajectory
    then reads (with its messages for whatever is wrong with it)."""
    from ..core import files
    if path.lower().endswith(('.yaml', '.yml')):
        return None
    try:
        text = files.read_text(path)
    except files.InputError:
        return None
    if '\r' in text:     # CRLF line ends (csv.writer's), not a lone CR
        text = text.replace('\r\n', '\n')
    first = 1             # the header's row number: after comment lines at the top
    head, newline, body = text.partition('\n')
    while head.lstrip().startswith('#') and '"' not in head:
        first += 1
        head, newline, body = body.partition('\n')
    header = [h.strip() for h in head.split(',')]
    if (not newline or not body or '"' in head or '#' in head or '\r' in head
            or not all(header) or len(set(header)) != len(header)):
        return None
    body = body[:-1] if body.endswith('\n') else body
    if body.translate(_NOT_PLAIN_CSV):
        return None
    lines = body.split('\n')
    commas = len(header) - 1
    if any(line.count(',') != commas for line in lines):   # also: no blank line
        return None
    import numpy as np
    cells = body.replace('\n', ',').split(',')
    try:
        values = np.fromiter(map(float, cells), dtype=float, count=len(cells))
    except ValueError:
        return None
    if not np.all(np.isfinite(values)):
        return None
    columns = np.ascontiguousarray(values.reshape(len(lines), len(header)).T)
    table = {name: columns[i] for i, name in enumerate(header)}
    rows = list(range(first + 1, first + 1 + len(lines)))
    return files._table_to_trajectory(path, table, rows, tuple(output_names))


def cmd_analyze(args) -> int:
    from ..core.analysis import analyze_states, rank_condition_message
    from ..core.stepper import Options
    from ..core.solver import solve
    from ..paths import example_name, example_trajectory
    model, problem = load_problem(args.system, args.params)
    example = example_trajectory(example_name(model))
    traj_path = args.trajectory or (str(example) if example else None)
    extra_notes = []
    if traj_path:
        traj = _trajectory(model, traj_path)
        result = solve(problem, traj, Options(dt=args.dt, method='euler'))
        if len(result.t) < 2:
            raise CliError(f'analyze: could not solve along {traj_path}: {result.message}', 1)
        q, v, u = result.q, result.v, result.u
        structure = analyze_states(problem, q, v, u, name=args.system, t=result.t,
                                   where=f'along {traj_path}')
    else:
        q, v, u, where, extra_notes = _rest_to_analyze(model, problem)
        structure = analyze_states(problem, q, v, u, name=args.system, where=where)
    doc = structure.as_json()
    doc['notes'] = extra_notes + doc['notes']
    doc['trajectory'] = traj_path or 'static equilibrium'
    if traj_path and not result.success:   # e.g. internal dynamics running into a limit
        doc['notes'].append(f'the solve along the trajectory stopped ({result.message}); '
                            'analyzed up to there')
    msg = rank_condition_message(structure)
    if msg:
        doc['error'] = msg
    print(json.dumps(doc, indent=2))
    if msg:
        print(f'{PROG}: {msg}', file=sys.stderr)
        return 1
    return 0


def _rest_to_analyze(model, problem):
    """The state analyze looks at without a trajectory: the static equilibrium at the
    model's ``start`` (rest_outputs), else at the outputs of its nominal configuration (where
    the nodes start by default). (q, v, u) as rows, what the state is, and notes. The
    structure itself comes from generic states as well (analysis.generic_structure), so a
    degenerate rest (a rope of length 0) is reported as such, not as a structure outside the
    method's class."""
    import numpy as np
    from ..core.analysis import fmt
    from ..core.equilibrium import steady_state
    m = model.m
    if model.rest_outputs is not None:
        y0 = np.asarray(model.rest_outputs, dtype=float)
        what = 'the rest at start'
        notes = []
    else:
        y0 = problem.Phi(problem.nominal(np.zeros(m)))
        what = 'the nominal rest'
        notes = ['no trajectory and no start in the model: analyzed at the static equilibrium '
                 'at the outputs of its nominal configuration and at generic states (give the '
                 'model a start, a rest position, or analyze --trajectory FILE)']
    outs = ', '.join(f'{o} = {fmt(x)}' for o, x in zip(model.output_names, y0))
    where = f'{what} ({outs})'
    try:
        qe, ve, ue = steady_state(problem, y0, np.zeros(m))
        if not (np.all(np.isfinite(qe)) and np.all(np.isfinite(ue))):
            raise ValueError('not finite')
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        qe, ve, ue = problem.nominal(y0), np.zeros(model.n), np.zeros(m)
        where = f'the nominal configuration for {outs}'
        notes.append(f'no static equilibrium found at {outs}: analyzed at the nominal '
                     'configuration (v = 0, u = 0) and at generic states')
    return qe[None], ve[None], ue[None], where, notes


def cmd_solve(args) -> int:
    from ..core.stepper import Options
    from ..core.solver import solve
    model, problem = load_problem(args.system, args.params)
    if args.retime:             # the fastest timing of the path within the limits
        from ..core.retime import PathInfeasible
        from .retiming import report, retimed
        try:
            data, retiming = retimed(problem, args.trajectory, args.limits,
                                     dt=max(args.dt, RETIME_CHECK_DT))
        except PathInfeasible as exc:
            raise CliError(str(exc), 1) from None
        report(retiming)
        traj = data.trajectory()
    else:
        traj = _trajectory(model, args.trajectory)
    options = Options(dt=args.dt, method=args.method)
    from ..core.analysis import check_rank_condition
    problem_msg = check_rank_condition(problem, traj.derivative(traj.t0, 0)[0],
                                       traj.derivative(traj.t0, 1)[0])
    if problem_msg:
        raise CliError(f'{args.system}: {problem_msg}', 2)
    t_start = time.perf_counter()
    result = solve(problem, traj, options)
    elapsed = time.perf_counter() - t_start
    out = args.out
    written = None
    if len(result.t):
        target = out if result.success or out is None else _partial_name(out)
        written = write_result(target, model, result)
    steps = max(len(result.t) - 1, 1)
    summary = (f'{PROG}: {model.name} {result.method} dt={result.dt:g}: {result.status}, '
               f'{len(result.t) - 1} steps, {result.counters.newton_iterations / steps:.2f} '
               f'Newton iterations/step, {elapsed * 1e6 / steps:.1f} us/step')
    if not result.success:     # one line: the reason (doc/interfaces.md), not the summary too
        where = f'; the part solved up to then is in {written}' if written and out else ''
        raise CliError(f'{result.message}{where}', 1)
    print(summary, file=sys.stderr)
    return 0


def _partial_name(path: str) -> str:
    p = Path(path)
    return str(p.with_name(p.stem + '.partial' + p.suffix))


def write_result(path: str | None, model, result) -> str | None:
    from ..core.files import write_result_csv
    if path is not None and path.endswith('.mcap'):
        from ..bag.results import write_result_mcap
        write_result_mcap(path, model, result)
        return path
    if path is None:
        import csv
        import numpy as np
        from ..core.files import result_csv_header, result_csv_rows
        csv.writer(sys.stdout).writerow(result_csv_header(model.q_names, model.v_names,
                                                          model.u_names))
        for block in result_csv_rows(np.column_stack([result.t, result.q, result.v, result.u])):
            sys.stdout.write(block)
        return '<stdout>'
    write_result_csv(path, result.t, result.q, result.v, result.u, model.q_names,
                     model.v_names, model.u_names)
    return path


def _delegate(module: str) -> Callable[[Sequence[str]], int]:
    def run(argv: Sequence[str]) -> int:
        import importlib
        return int(importlib.import_module(f'ul_inverse.{module}').main(list(argv)) or 0)
    return run


# subcommands implemented in their own modules, each with main(argv) -> int
DELEGATED = {
    'demo': 'app.demo',
    'plot': 'app.plot',
    'animate': 'app.animate',
    'replay': 'ros.replay',
    'record': 'ros.recorder',
    'recorder': 'ros.recorder',
    'recover': 'bag.recover',
    'feedforward': 'ros.feedforward',
    'plant': 'ros.plant',
    'goal': 'ros.goal',
}


def build_parser() -> argparse.ArgumentParser:
    from ..core.stepper import DEFAULT_METHOD, METHODS
    parser = argparse.ArgumentParser(prog=PROG, description='Inverse dynamics of underactuated '
                                     'systems in partly specified motion (servo-constraints).')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    a = sub.add_parser('analyze', help='structure: n, m, k, p, rank [C; B], realization')
    a.add_argument('system')
    a.add_argument('--params')
    a.add_argument('--trajectory', help='analyze along this motion (default: the shipped example)')
    a.add_argument('--dt', type=float, default=0.01)
    a.set_defaults(func=cmd_analyze)
    s = sub.add_parser('solve', help='offline inverse simulation of a trajectory')
    s.add_argument('system')
    s.add_argument('--trajectory', required=True)
    s.add_argument('--params')
    s.add_argument('--dt', type=float, default=1e-3)
    s.add_argument('--method', default=DEFAULT_METHOD, choices=sorted(METHODS))
    s.add_argument('--out', help='result file (.csv, or .mcap); default: CSV on stdout')
    s.add_argument('--retime', action='store_true', help='solve the fastest timing of the '
                   'path within the limits (see retime)')
    s.add_argument('--limits', help='with --retime: limits file (default: '
                   'config/limits/<system>.yaml)')
    s.set_defaults(func=cmd_solve)
    from .retiming import add_arguments, cmd_retime
    r = sub.add_parser('retime', help='the fastest timing of a path within the limits')
    add_arguments(r)
    r.set_defaults(func=lambda a: cmd_retime(a, load_problem, CliError))
    for name in DELEGATED:
        sub.add_parser(name, add_help=False, help=f'see {PROG} {name} --help')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in DELEGATED:
            return _delegate(DELEGATED[argv[0]])(argv[1:])
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, 'func', None):
            parser.print_help()
            return 2
        return args.func(args)
    except CliError as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:    # every user-facing failure is one line
        from ..core.files import InputError
        from ..core.model import ModelError
        from ..core.stepper import SolveError
        from ..bag.errors import BagError
        if isinstance(exc, (InputError, ModelError, SolveError, BagError)):
            print(f'{PROG}: {exc}', file=sys.stderr)
            return 2
        if os.environ.get('UL_INVERSE_DEBUG'):
            raise
        print(f'{PROG}: internal error: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ""}'
              ' (set UL_INVERSE_DEBUG=1 for the traceback)', file=sys.stderr)
        return 3


def _entry(name: str) -> Callable[[], int]:
    def run() -> int:
        return main([name, *sys.argv[1:]])
    return run


feedforward_main = _entry('feedforward')
plant_main = _entry('plant')
recorder_main = _entry('recorder')
replay_main = _entry('replay')
goal_main = _entry('goal')


if __name__ == '__main__':
    sys.exit(main())
