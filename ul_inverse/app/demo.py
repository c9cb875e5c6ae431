"""ul-inverse demo [SYSTEM]: the whole loop on this machine, over DDS, ending by itself.

Starts the feedforward, the plant (its own parameters, with a model mismatch, and an
initial offset) and the recorder as separate processes in a private ROS domain on
localhost, under simulated time (the plant's lockstep clock), sends one goal, waits for
the plant to finish, stops everything, and leaves bags/<SYSTEM>-<time>.mcap with a PNG
beside it (outputs desired vs actual, inputs feedforward vs applied, the states). Prints a
summary: tracking error, solve time per window, CPU per process. ``--engine mujoco``: the
plant runs the machine's URDF in MuJoCo (default system then the overhead crane from its
URDF, ``config/models/overhead_crane_urdf.yaml``, in the built-in crane's scenario).

The scenarios are in ``ul_inverse.app.scenarios``, the run in ``ul_inverse.app.loop_run``,
reading its bag back in ``ul_inverse.bag.loopbag``, the tracking error in
``ul_inverse.loop.tracking``, the plot in ``ul_inverse.app.runplot``.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..bag.loopbag import Series, read_loop_bag
from ..loop.tracking import tracking
from .loop_run import RunResult, run_loop
from .runplot import plot_run
from .scenarios import URDF_CRANE, Scenario, scenario

DEFAULT_SYSTEM = 'overhead_crane'
FALLBACK_SYSTEM = 'two_mass'


def main(argv: Sequence[str] | None = None) -> int:
    from .cli import CliError
    from ..core.models import get_model
    from ..core.problem import Problem
    from ..loop.processes import LoopError
    from ..paths import bags_dir
    args = _parse(argv)
    system = _system(args)
    try:
        sc = scenario(system, args.links)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    model = get_model(system, {'links': sc.links} if sc.links else {})
    problem = Problem(model)
    if args.engine == 'mujoco':     # a machine MuJoCo cannot load: one line, no processes
        from ..loop.mujoco_plant import EngineError, engine_model
        try:
            engine_model(problem)
        except EngineError as exc:
            raise CliError(f'demo: {exc}') from None
    out = Path(args.out) if args.out else bags_dir()
    name = f'{system}_1link' if sc.links == 1 else Path(system).stem
    if args.engine != 'model':
        name += f'-{args.engine}'
    stamp = time.strftime('%Y%m%d-%H%M%S')
    bag = out / f'{name}-{stamp}.mcap'
    print(f'demo: {system}: {sc.note}; plant engine {args.engine}; recording {bag}',
          flush=True)
    try:
        res = run_loop(sc, bag, plant_params={'engine': args.engine})
    except LoopError as exc:
        first, _, rest = str(exc).partition('\n')
        print(rest, file=sys.stderr)
        raise CliError(f'demo: {first}', 1) from exc
    _report(sc, name, model, problem, bag, res)
    return 0


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    from ..loop.settings import ENGINES
    parser = argparse.ArgumentParser(prog='ul-inverse demo', description=__doc__.split('\n')[0])
    parser.add_argument('system', nargs='?', default=None,
                        help=f'the machine (default {DEFAULT_SYSTEM}, or {FALLBACK_SYSTEM} '
                             'when that is not built)')
    parser.add_argument('--links', type=int, choices=(1, 2), default=None)
    parser.add_argument('--out', help='folder for the bag and the plot (default bags/)')
    parser.add_argument('--engine', choices=ENGINES, default='model',
                        help='the plant\'s simulator: model (the model\'s own RK4) or mujoco (the '
                             f'machine\'s URDF in MuJoCo; default system then {URDF_CRANE})')
    return parser.parse_args(argv)


def _system(args: argparse.Namespace) -> str:
    """The system asked for; else the URDF crane for MuJoCo, the overhead crane, or (when
    that model is not built) two_mass."""
    from ..core.model import ModelError
    from ..core.models import get_model
    from ..paths import config_dir
    if args.system is not None:
        return args.system
    if args.engine == 'mujoco':
        return str(config_dir() / 'models' / URDF_CRANE)
    try:
        get_model(DEFAULT_SYSTEM)
        return DEFAULT_SYSTEM
    except ModelError:
        return FALLBACK_SYSTEM


def _report(sc: Scenario, name: str, model, problem, bag: Path, res: RunResult) -> None:
    """The run's plot beside its bag, and the summary on stdout."""
    run = read_loop_bag(res.bag).arrays(model)
    tr = tracking(problem, run, sc.track_from, sc.tracked)
    tracked = ', '.join(model.output_names[j] for j in
                        (sc.tracked if sc.tracked is not None else range(model.m)))
    png = plot_run(bag.with_suffix('.png'), model, problem, run,
                   f'{name}: {sc.note}\ntracking error ({tracked}) after {sc.track_from:g} s: RMS '
                   f'{tr["rms"]:.3g}, max {tr["max"]:.3g} (output units)', sc.tracked)
    st = run['status'][-1] if run['status'] else {}     # the feedforward's last status
    ff, ap = run['control'], run['applied_control']
    sim_s = float(run['outputs'].t[-1] - run['outputs'].t[0]) if len(run['outputs'].t) else 0.0
    print(f'demo: {sim_s:.2f} s simulated; {res.wall:.1f} s wall from the first process to '
          f'the end (lockstep over DDS)')
    print(f'demo: tracking |y - y_d| after {sc.track_from:g} s: RMS {tr["rms"]:.3g}, max '
          f'{tr["max"]:.3g}, at the end {tr["final"]:.3g} ({tracked})')
    print(f'demo: feedforward peak |u| ' + ', '.join(
        f'{n} {np.max(np.abs(ff.values["effort"][:, j])):.4g}' for j, n in enumerate(model.u_names))
        + '; feedback peak |u - u_ff| ' + ', '.join(
        f'{n} {_feedback_peak(ff, ap, j):.4g}' for j, n in enumerate(model.u_names)))
    print(f'demo: solver: {st.get("windows", "?")} windows, {st.get("mean_us_per_step", "?")} '
          f'us/step, {st.get("newton_iterations_per_step", "?")} Newton iterations/step, '
          f'last window {st.get("last_window_ms", "?")} ms, longest {st.get("max_window_ms", "?")} '
          f'ms (a whole {st.get("horizon", "?")} s window: {st.get("full_window_ms", "?")} ms), '
          f'goal checked and spliced in {st.get("goal_latency_ms", "?")} ms; realization '
          f'{st.get("realization", "?")}')
    print('demo: CPU s (start-up included) ' + ', '.join(
        f'{k} {v:.1f}' for k, v in res.cpu.items() if v is not None)
        + '; while the clock ran, CPU s per simulated s: ' + ', '.join(
        f'{k} {v:.2f}' for k, v in res.cpu_per_sim_s.items()))
    print(f'demo: wrote {bag} and {png}')


def _feedback_peak(ff: Series, ap: Series, j: int) -> float:
    common, i_f, i_a = np.intersect1d(np.round(ff.t, 6), np.round(ap.t, 6),
                                      return_indices=True)
    if not len(common):
        return math.nan
    return float(np.max(np.abs(ap.values['effort'][i_a, j] - ff.values['effort'][i_f, j])))
