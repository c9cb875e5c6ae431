"""ul-inverse demo [SYSTEM]: the whole loop on this machine, over DDS, ending by itself.

Starts the feedforward, the plant (its own parameters, with a model mismatch, and an
initial offset) and the recorder as separate processes in a private ROS domain on
localhost, under simulated time (the plant's lockstep clock), sends one goal, waits for
the plant to finish, stops everything, and leaves bags/<SYSTEM>-<time>.mcap with a PNG
beside it (outputs desired vs actual, inputs feedforward vs applied, the states). Prints a
summary: tracking error, solve time per window, CPU per process. ``--engine mujoco``: the
plant runs the machine's URDF in MuJoCo (default system then the overhead crane from its
URDF, ``config/models/overhead_crane_urdf.yaml``, in the built-in crane's scenario).

Also the toolbox of the loop tests: ``run_loop`` (a run as data) and ``read_run`` (a bag
as arrays).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

DEFAULT_SYSTEM = 'overhead_crane'
FALLBACK_SYSTEM = 'two_mass'
URDF_CRANE = 'overhead_crane_urdf.yaml'     # in config/models/: the demo's --engine mujoco
SETTLE_AFTER = 2.0          # s simulated after the goal's end
GOAL_AT = 0.5               # s, the demo goal's start (header.stamp, simulated time)
TRACK_FROM = 2.0            # s, tracking error counted from here (the offset decays first)
START_TIMEOUT = 60.0        # s wall for the processes to come up
# the recorder must have subscribed to these before the clock starts
RECORDED_FIRST = ('/control', '/predicted_state', '/plan', '/control_plan',
                  '/feedforward/status', '/joint_states', '/outputs', '/applied_control',
                  '/clock')


@dataclass(frozen=True)
class Scenario:
    """What a demo run does: the goal, the plant's mismatch and initial offset."""
    system: str
    to: tuple[float, ...] | None = None          # rest-to-rest target
    duration: float = 5.0
    file: str | None = None                     # or a trajectory file
    plant_params: dict = field(default_factory=dict)
    initial_offset: tuple[float, ...] = ()
    links: int | None = None
    note: str = ''
    ff_params: dict = field(default_factory=dict)   # feedforward settings (dt, horizon, ...)
    track_from: float = TRACK_FROM                  # s, tracking error counted from here
    tracked: tuple[int, ...] | None = None          # outputs in the tracking error (None: all)


def scenario(system: str, links: int | None = None) -> Scenario:
    """The demo scenario of a system (a +10 % mismatch in one parameter, a 0.1 offset)."""
    if Path(system).name == URDF_CRANE:
        # the built-in crane's scenario, from the same rest (the built-in's, rope 1 m)
        rest = {'start_outputs': [0.0, 0.0, -1.0]}
        return Scenario(system, to=(2.0, 1.0, -3.0), duration=6.0,
                        plant_params={'mass_payload': 110.0, **rest},
                        initial_offset=(0.1, 0.0, 0.0), ff_params=rest,
                        note='the crane from its URDF, payload mass +10 %, payload 0.1 m off '
                             'in x at start')
    if system == 'overhead_crane':
        return Scenario(system, to=(2.0, 1.0, -3.0), duration=6.0,
                        plant_params={'m': 110.0}, initial_offset=(0.1, 0.0, 0.0),
                        note='payload mass +10 %, payload 0.1 m off in x at start')
    if system == 'two_mass':
        return Scenario(system, to=(1.0,), duration=3.0, plant_params={'m2': 1.1},
                        initial_offset=(0.1,), note='m2 +10 %, output 0.1 m off at start')
    if system == 'elastic_arm' and links == 1:
        return Scenario(system, to=(1.0,), duration=3.0, plant_params={'MgL': 11.0},
                        initial_offset=(0.1,), links=1,
                        note='MgL +10 %, link 0.1 rad off at start')
    if system == 'elastic_arm':
        return Scenario(system, to=(0.8, -0.5), duration=3.0,
                        plant_params={'m': [1.1, 1.1]}, initial_offset=(0.1, 0.0), links=2,
                        note='link masses +10 %, link 1 0.1 rad off at start')
    from ..paths import example_trajectory
    if system == 'ship':
        # under way at 3 m/s: the lane change at 3 -> 4 m/s; slow dynamics, so 10 ms steps
        return Scenario(system, file=str(example_trajectory(system)),
                        plant_params={'T_surge': 55.0, 'rate': 100.0, 'step_period': 0.1},
                        initial_offset=(0.0, 1.0), track_from=30.0,
                        ff_params={'dt': 0.01, 'horizon': 10.0, 'replan_period': 0.5,
                                   'plan_step': 0.1, 'check_horizon': 200.0},
                        note='the lane change under way, T_surge +10 %, 1 m to starboard '
                             'at start')
    if system == 'aircraft':
        # the plant flies the full model (control_forces, its default) with 10 % more drag
        return Scenario(system, file=str(example_trajectory(system)),
                        plant_params={'control_forces': True, 'CD0': 0.055,
                                      'step_period': 0.02},
                        tracked=(0, 1, 2), ff_params={'plan_step': 0.02},
                        note='the climbing sidestep from trim; plant: the full model '
                             '(control surface forces), drag CD0 +10 %')
    example = example_trajectory(system)
    if example is None:
        raise ValueError(f'no demo scenario for {system!r} (and no config/{system}_example.csv)')
    return Scenario(system, file=str(example), note='the shipped example, no mismatch')


# --- reading a run back --------------------------------------------------------------------

@dataclass
class Series:
    t: np.ndarray                       # s (stamps)
    values: dict[str, np.ndarray]       # field -> (N, k)


def _decoder():
    """CDR bytes -> message (rosbags' typestore: no ROS needed)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    return lambda data, msgtype: store.deserialize_cdr(data, msgtype)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def read_run(bag: str | Path, model) -> dict[str, Any]:
    """The loop's topics of a bag as arrays in the model's name order, by stamp."""
    from ..bag.reader import BagReader
    decode = _decoder()
    wanted = {'/control': ('u', 'effort'), '/applied_control': ('u', 'effort'),
              '/predicted_state': ('q', 'position', 'velocity'),
              '/joint_states': ('q', 'position', 'velocity'), '/outputs': ('y', 'position')}
    names = {'u': list(model.u_names), 'q': list(model.q_names), 'y': list(model.output_names)}
    rows: dict[str, list] = {k: [] for k in wanted}
    status: list[dict[str, str]] = []
    plant_status: list[dict[str, str]] = []
    goals: list[Any] = []
    with BagReader(bag) as reader:
        for m in reader.messages():
            if m.topic in wanted:
                msg = decode(m.data, m.type)
                kind, *fields_ = wanted[m.topic]
                if not set(names[kind]) <= set(msg.name):
                    continue        # not this loop's (another run heard on the same domain)
                idx = [list(msg.name).index(n) for n in names[kind]]
                rows[m.topic].append([_stamp(msg)] + [np.asarray(getattr(msg, f))[idx]
                                                      for f in fields_])
            elif m.topic == '/feedforward/status':
                msg = decode(m.data, m.type)
                if msg.status:
                    status.append({kv.key: kv.value for kv in msg.status[0].values})
            elif m.topic == '/plant/status':
                msg = decode(m.data, m.type)
                if msg.status:      # '_stamp': the plant's time of the report [s]
                    plant_status.append({'_stamp': repr(_stamp(msg)),
                                         **{kv.key: kv.value for kv in msg.status[0].values}})
            elif m.topic == '/desired_outputs':
                goals.append(decode(m.data, m.type))
    out: dict[str, Any] = {'status': status, 'plant_status': plant_status, 'goals': goals}
    for topic, (kind, *fields_) in wanted.items():
        data = sorted(rows[topic], key=lambda r: r[0])
        t = np.array([r[0] for r in data])
        width = len(names[kind])
        vals = {f: np.array([r[1 + i] for r in data], dtype=float).reshape(len(data), width)
                for i, f in enumerate(fields_)}
        out[topic.strip('/')] = Series(t, vals)
    return out


def tracking(problem, run: dict[str, Any], t_from: float,
             outputs: Sequence[int] | None = None) -> dict[str, float]:
    """Measured outputs vs Phi(q_d) at the same stamps, from t_from on (``outputs``: the
    indices of the outputs in the error norm, None: all; e.g. the aircraft's CG only)."""
    pred, outs = run['predicted_state'], run['outputs']
    common, i_p, i_o = np.intersect1d(np.round(pred.t, 6), np.round(outs.t, 6),
                                      return_indices=True)
    if not len(common):
        raise ValueError('no common stamps between predicted_state and outputs')
    y_d = np.array([problem.Phi(q) for q in pred.values['position'][i_p]])
    y = outs.values['position'][i_o]
    cols = slice(None) if outputs is None else list(outputs)
    err = np.linalg.norm((y - y_d)[:, cols], axis=1)
    sel = common >= t_from
    return {'rms': float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else math.nan,
            'max': float(err[sel].max()) if sel.any() else math.nan,
            'final': float(err[-1]), 'samples': int(sel.sum()), 't': common, 'err': err,
            'y': y, 'y_d': y_d}


def plot_run(path: str | Path, model, problem, run: dict[str, Any], title: str,
             tracked: Sequence[int] | None = None) -> str:
    """Four panels: outputs desired vs actual, the tracking error (of the ``tracked``
    outputs, None: all), inputs feedforward vs applied, states."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    tr = tracking(problem, run, 0.0, tracked)
    fig, axes = plt.subplots(4, 1, figsize=(9, 12), sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for j, name in enumerate(model.output_names):
        c = colors[j % len(colors)]
        axes[0].plot(tr['t'], tr['y_d'][:, j], '--', color=c, label=f'{name} desired')
        axes[0].plot(tr['t'], tr['y'][:, j], '-', color=c, label=f'{name} actual')
    axes[0].set_ylabel('outputs')
    axes[1].semilogy(tr['t'], np.maximum(tr['err'], 1e-9), 'k-')
    axes[1].set_ylabel('|y - y_d|')
    ff, ap = run['control'], run['applied_control']
    # inputs of very different sizes (a rudder in rad, a thrust in N): each over its peak
    peaks = np.max(np.abs(ff.values['effort']), axis=0) if len(ff.t) else np.ones(model.m)
    peaks = np.where(peaks > 0, peaks, 1.0)
    scaled = peaks.max() > 100 * peaks.min()
    for j, name in enumerate(model.u_names):
        c = colors[j % len(colors)]
        k, unit = (1.0 / peaks[j], f' / {peaks[j]:.3g}') if scaled else (1.0, '')
        axes[2].plot(ff.t, k * ff.values['effort'][:, j], '--', color=c,
                     label=f'{name}{unit} feedforward')
        axes[2].plot(ap.t, k * ap.values['effort'][:, j], '-', color=c, alpha=0.7,
                     label=f'{name}{unit} applied')
    axes[2].set_ylabel('inputs' + (' (each over its peak)' if scaled else ''))
    pr, js = run['predicted_state'], run['joint_states']
    for j, name in enumerate(model.q_names):
        c = colors[j % len(colors)]
        axes[3].plot(pr.t, pr.values['position'][:, j], '--', color=c, label=f'{name} planned')
        axes[3].plot(js.t, js.values['position'][:, j], '-', color=c, alpha=0.7,
                     label=f'{name} plant')
    axes[3].set_ylabel('coordinates')
    axes[3].set_xlabel('t [s] (simulated)')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax is not axes[1]:
            ax.legend(fontsize=7, loc='best', ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return str(path)


# --- running the loop ------------------------------------------------------------------

@dataclass
class RunResult:
    bag: Path
    wall: float                         # s, from the first process to the plant's end
    cpu: dict[str, float | None]        # s per process, start-up included
    cpu_per_sim_s: dict[str, float]     # CPU s per simulated s while the clock ran
    logs: dict[str, str]
    loop_dir: Path
    sim_duration: float


def run_loop(sc: Scenario, bag: Path, *, sim_duration: float | None = None,
             ff_params: dict | None = None, plant_params: dict | None = None,
             goal_at: float = GOAL_AT, early_goals: Sequence[list[str]] = (),
             extra_goals: Sequence[tuple[float, list[str]]] = (),
             log_dir: Path | None = None, timeout: float = 90.0,
             env: dict | None = None, wrap: dict | None = None) -> RunResult:
    """One run: feedforward + plant (+ mismatch, offset) + recorder, the scenario's goal at
    ``goal_at`` (simulated s), ``early_goals`` (goal command arguments, sent before the
    clock starts) and ``extra_goals`` ((wall delay, goal arguments) once it runs); returns
    when the plant has simulated ``sim_duration`` s and everything has stopped. ``env``
    and ``wrap`` go to :class:`ul_inverse.loop.Loop` (e.g. the processes on two hosts)."""
    from ..loop.processes import Loop, LoopError, ros_args
    from ..core.models import get_model
    model = get_model(sc.system, {'links': sc.links} if sc.links else {})
    goal_args = ['goal', sc.system, '--at', repr(goal_at), '--wait', '--timeout', '30']
    if sc.links:
        goal_args += ['--links', str(sc.links)]
    if sc.to is not None:
        goal_args += ['--to', *[repr(float(x)) for x in sc.to], '--duration', repr(sc.duration)]
        goal_end = goal_at + sc.duration
    else:
        from ..core.files import read_trajectory
        data = read_trajectory(sc.file, model.output_names)
        goal_args += ['--file', sc.file]
        goal_end = goal_at + float(data.t[-1] - data.t[0])
    if sim_duration is None:
        sim_duration = goal_end + SETTLE_AFTER
    common = {'system': sc.system}
    if sc.links:
        common['links'] = sc.links
    ff = {**common, 'use_sim_time': True, **(ff_params or {})}
    pl = {**common, 'sim_time': True, 'wait_for_goals': 1 + len(early_goals),
          'duration': float(sim_duration),
          **sc.plant_params, **(plant_params or {})}
    if sc.initial_offset:
        pl['initial_offset'] = [float(x) for x in sc.initial_offset]
    ff = {**ff, **{k: v for k, v in sc.ff_params.items() if k not in ff}}
    if sc.file and 'start_outputs' not in ff:
        from ..core.files import read_trajectory
        data = read_trajectory(sc.file, model.output_names)
        y0, yd0 = data.y[0], file_start_velocity(data)
        if yd0 is not None:
            # a file that starts in motion: the plan moves so that it is at the first row
            # when the goal starts (it then continues the plan), and so does the plant
            y0 = y0 - yd0 * goal_at
            ff['start_velocity'] = pl['start_velocity'] = [float(x) for x in yd0]
        ff['start_outputs'] = pl['start_outputs'] = [float(x) for x in y0]
    bag = Path(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)
    with Loop(log_dir, env=env, wrap=wrap) as loop:
        try:
            return _run(loop, sc, bag, goal_args, early_goals, extra_goals, ff, pl, timeout,
                        sim_duration)
        except LoopError as exc:
            first, _, rest = str(exc).partition('\n')
            raise LoopError(f'{first} (logs in {loop.log_dir})\n{rest}') from None


def _run(loop, sc: Scenario, bag: Path, goal_args: list[str], early_goals, extra_goals,
         ff: dict, pl: dict, timeout: float, sim_duration: float) -> 'RunResult':
    """The processes of ``run_loop`` in ``loop``, in order; the run's result."""
    from ..loop.processes import LoopError, ros_args
    t_start = time.monotonic()
    # the recorder on the wall clock: its graph polling runs on its node clock, which
    # under use_sim_time stands still until the plant's clock runs
    loop.start('recorder', ['record', '-o', str(bag)])
    loop.start('feedforward', ['feedforward', *ros_args(ff)])
    loop.start('plant', ['plant', *ros_args(pl)])
    for name, text in (('feedforward', 'holding'), ('plant', 'start at outputs')):
        if not loop.wait_for_log(name, text, START_TIMEOUT):
            raise LoopError(f'{name} did not start; log:\n{loop.tail(name)}')
    for topic in RECORDED_FIRST:
        loop.wait_for_log('recorder', f'recording {topic} ', 10.0)
    loop.start('goal', goal_args)
    _accepted(loop, 'goal')
    cpu_start = dict(loop.cpu)
    for i, args in enumerate(early_goals):
        name = f'goal{i + 2}'
        loop.start(name, args)
        _accepted(loop, name)
    for i, (delay, args) in enumerate(extra_goals):
        name = f'goal{i + 2 + len(early_goals)}'
        time.sleep(delay)
        loop.start(name, args)
        _accepted(loop, name)
    rc = loop.wait('plant', timeout)
    wall = time.monotonic() - t_start
    for name in [n for n in loop.procs if n.startswith('goal')]:
        loop.wait(name, 30.0)
    loop.stop('feedforward')
    loop.stop('recorder', grace=10.0)
    cpu = {name: loop.cpu.get(name) for name in ('feedforward', 'plant', 'recorder')}
    cpu_run = {name: (loop.cpu[name] - cpu_start.get(name, 0.0)) / sim_duration
               for name in cpu if name in loop.cpu}
    logs = {name: loop.tail(name, 40) for name in loop.procs}
    if rc != 0:
        raise LoopError(f'the plant ended with {rc}:\n{logs["plant"]}')
    return RunResult(bag=bag, wall=wall, cpu=cpu, cpu_per_sim_s=cpu_run, logs=logs,
                     loop_dir=loop.log_dir, sim_duration=sim_duration)


def _accepted(loop, name: str, timeout: float = 45.0) -> None:
    """Until the goal process ``name`` reports its goal accepted (it stays on a little
    longer for the recorder); LoopError if it is refused or ends without."""
    from ..loop.processes import LoopError
    if not loop.wait_for_log(name, 'accepted:', timeout):
        raise LoopError(f'{name} was not accepted:\n{loop.tail(name)}')


def file_start_velocity(data) -> np.ndarray | None:
    """The rates at the first row of a trajectory file (as the goal reads it), or None where
    it starts at rest; rates below 1e-9 of the largest are taken as 0."""
    from ..core.trajectory import derivatives_at
    traj = data.trajectory()
    yd = derivatives_at(traj, traj.t0, 1)[1]
    top = float(np.max(np.abs(yd)))
    if top <= 1e-9 * (1.0 + float(np.max(np.abs(data.y[0])))):
        return None
    return np.where(np.abs(yd) > 1e-9 * top, yd, 0.0)


def status_summary(run: dict[str, Any]) -> dict[str, str]:
    return run['status'][-1] if run['status'] else {}


def main(argv: Sequence[str] | None = None) -> int:
    from .cli import CliError
    from ..core.model import ModelError
    from ..core.models import get_model
    from ..loop.settings import ENGINES
    from ..paths import bags_dir, config_dir
    parser = argparse.ArgumentParser(prog='ul-inverse demo', description=__doc__.split('\n')[0])
    parser.add_argument('system', nargs='?', default=None,
                        help=f'the machine (default {DEFAULT_SYSTEM}, or {FALLBACK_SYSTEM} '
                             'when that is not built)')
    parser.add_argument('--links', type=int, choices=(1, 2), default=None)
    parser.add_argument('--out', help='folder for the bag and the plot (default bags/)')
    parser.add_argument('--engine', choices=ENGINES, default='model',
                        help='the plant\'s simulator: model (the model\'s own RK4) or mujoco (the '
                             f'machine\'s URDF in MuJoCo; default system then {URDF_CRANE})')
    args = parser.parse_args(argv)
    system = args.system
    if system is None and args.engine == 'mujoco':
        system = str(config_dir() / 'models' / URDF_CRANE)
    if system is None:
        try:
            get_model(DEFAULT_SYSTEM)
            system = DEFAULT_SYSTEM
        except ModelError:
            system = FALLBACK_SYSTEM
    try:
        sc = scenario(system, args.links)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    from ..core.solver import Problem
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
    from ..loop.processes import LoopError
    try:
        res = run_loop(sc, bag, plant_params={'engine': args.engine})
    except LoopError as exc:
        first, _, rest = str(exc).partition('\n')
        print(rest, file=sys.stderr)
        raise CliError(f'demo: {first}', 1) from exc
    run = read_run(res.bag, model)
    tr = tracking(problem, run, sc.track_from, sc.tracked)
    tracked = ', '.join(model.output_names[j] for j in
                        (sc.tracked if sc.tracked is not None else range(model.m)))
    png = plot_run(bag.with_suffix('.png'), model, problem, run,
                   f'{name}: {sc.note}\ntracking error ({tracked}) after {sc.track_from:g} s: RMS '
                   f'{tr["rms"]:.3g}, max {tr["max"]:.3g} (output units)', sc.tracked)
    st = status_summary(run)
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
    return 0


def _feedback_peak(ff: Series, ap: Series, j: int) -> float:
    common, i_f, i_a = np.intersect1d(np.round(ff.t, 6), np.round(ap.t, 6),
                                      return_indices=True)
    if not len(common):
        return math.nan
    return float(np.max(np.abs(ap.values['effort'][i_a, j] - ff.values['effort'][i_f, j])))
