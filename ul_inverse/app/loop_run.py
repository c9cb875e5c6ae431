"""One run of the whole loop: the feedforward, the plant (with a scenario's mismatch and
offset) and the recorder as processes (``ul_inverse.loop.processes.Loop``), the scenario's
goal and any further goals, until the plant has simulated the run's duration; the result
(the bag, wall and CPU times, the processes' logs).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .scenarios import Scenario

SETTLE_AFTER = 2.0          # s simulated after the goal's end
GOAL_AT = 0.5               # s, the demo goal's start (header.stamp, simulated time)
START_TIMEOUT = 60.0        # s wall for the processes to come up
# the recorder must have subscribed to these, and matched their publishers, before the
# clock starts (beside another copy of the suite a recorder that had only subscribed missed
# the first 0.6 s of control)
RECORDED_FIRST = ('/control', '/predicted_state', '/plan', '/control_plan',
                  '/feedforward/status', '/joint_states', '/outputs', '/applied_control',
                  '/clock')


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
    from ..core.files import read_trajectory
    from ..core.models import get_model
    from ..loop.processes import Loop, LoopError
    model = get_model(sc.system, {'links': sc.links} if sc.links else {})
    data = read_trajectory(sc.file, model.output_names) if sc.file else None
    goal_args, goal_end = _goal(sc, goal_at, data)
    if sim_duration is None:
        sim_duration = goal_end + SETTLE_AFTER
    ff, pl = _settings(sc, data, goal_at, float(sim_duration), len(early_goals), ff_params,
                       plant_params)
    bag = Path(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)
    with Loop(log_dir, env=env, wrap=wrap) as loop:
        try:
            return _run(loop, sc, bag, goal_args, early_goals, extra_goals, ff, pl, timeout,
                        sim_duration)
        except LoopError as exc:
            first, _, rest = str(exc).partition('\n')
            raise LoopError(f'{first} (logs in {loop.log_dir})\n{rest}') from None


def _goal(sc: Scenario, goal_at: float, data) -> tuple[list[str], float]:
    """The goal command's arguments for the scenario's goal at ``goal_at``, and its end [s]
    (``data``: the scenario's trajectory file as read, else None)."""
    goal_args = ['goal', sc.system, '--at', repr(goal_at), '--wait', '--timeout', '30']
    if sc.links:
        goal_args += ['--links', str(sc.links)]
    if sc.to is not None:
        goal_args += ['--to', *[repr(float(x)) for x in sc.to], '--duration', repr(sc.duration)]
        return goal_args, goal_at + sc.duration
    goal_args += ['--file', sc.file]
    return goal_args, goal_at + float(data.t[-1] - data.t[0])


def _settings(sc: Scenario, data, goal_at: float, sim_duration: float, early: int,
              ff_params: dict | None, plant_params: dict | None) -> tuple[dict, dict]:
    """The feedforward's and the plant's ROS parameters: the system, simulated time, the
    scenario's mismatch, offset and settings, the given overrides (which win), and for a
    trajectory file the start (moved back by ``goal_at`` where the file starts in motion)."""
    common = {'system': sc.system}
    if sc.links:
        common['links'] = sc.links
    ff = {**common, 'use_sim_time': True, **(ff_params or {})}
    pl = {**common, 'sim_time': True, 'wait_for_goals': 1 + early,
          'duration': sim_duration,
          **sc.plant_params, **(plant_params or {})}
    if sc.initial_offset:
        pl['initial_offset'] = [float(x) for x in sc.initial_offset]
    ff = {**ff, **{k: v for k, v in sc.ff_params.items() if k not in ff}}
    if sc.file and 'start_outputs' not in ff:
        y0, yd0 = data.y[0], file_start_velocity(data)
        if yd0 is not None:
            # a file that starts in motion: the plan moves so that it is at the first row
            # when the goal starts (it then continues the plan), and so does the plant
            y0 = y0 - yd0 * goal_at
            ff['start_velocity'] = pl['start_velocity'] = [float(x) for x in yd0]
        ff['start_outputs'] = pl['start_outputs'] = [float(x) for x in y0]
    return ff, pl


def _run(loop, sc: Scenario, bag: Path, goal_args: list[str], early_goals, extra_goals,
         ff: dict, pl: dict, timeout: float, sim_duration: float) -> 'RunResult':
    """The processes of ``run_loop`` in ``loop``, in order; the run's result."""
    from ..loop.processes import LoopError, ros_args
    from ..loop.recording import MATCHED_PREFIX
    t_start = time.monotonic()
    # the recorder on the wall clock: its graph polling runs on its node clock, which
    # under use_sim_time stands still until the plant's clock runs
    loop.start('recorder', ['record', '-o', str(bag)])
    loop.start('feedforward', ['feedforward', *ros_args(ff)])
    loop.start('plant', ['plant', *ros_args(pl)])
    for name, text in (('feedforward', 'holding'), ('plant', 'start at outputs')):
        if not loop.wait_for_log(name, text, START_TIMEOUT):
            raise LoopError(f'{name} did not start; log:\n{loop.tail(name)}')
    for topic in RECORDED_FIRST:       # (said after "recording TOPIC")
        said = f'{MATCHED_PREFIX}{topic}'
        loop.procs['recorder'].wait_for_line(lambda line: line.strip() == said, 10.0)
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
