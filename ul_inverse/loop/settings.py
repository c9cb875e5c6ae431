"""The nodes' settings, each defined once: name, type, default, range, what it does.

The ROS layer declares its parameters from these tables (typed, ranged, read-only where a
change would not be applied), ``--help`` of a node prints them, and ``solve --params``
accepts a node parameter file because it knows these names. The model's own parameters
are not here: they come from the model (``Model.parameters``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from ..core.stepper import DEFAULT_METHOD, METHODS
from .goalqueue import MIN_INTERVAL

ENGINES = ('model', 'mujoco')   # the plant's simulators: loop/simulation.py, loop/mujoco_plant.py


@dataclass(frozen=True)
class Setting:
    """One node parameter. ``default`` fixes the type (a list: a list of floats);
    ``low``/``high`` the range; ``read_only``: applied at start only; ``choices``: the
    allowed strings."""
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    choices: tuple[str, ...] = ()

    @property
    def is_list(self) -> bool:
        return isinstance(self.default, (list, tuple))


COMMON = (
    Setting('system', 'two_mass', 'the machine: a built-in system or a model file'),
    Setting('links', 2, 'elastic_arm: number of links', 1, 2),
    Setting('start_outputs', (), 'outputs at start (default: the model\'s steady motion, '
            'else its nominal rest)'),
    Setting('start_velocity', (), 'rates of the outputs at start: that steady straight '
            'motion (default: the model\'s steady motion, the ship and the aircraft; else '
            'rest)'),
    Setting('limits_file', '', 'limits of the inputs, their rates and the margins (a limits '
            'file; empty: the shipped config/limits/<system>.yaml if there is one; none: no '
            'limits)'),
)

FEEDFORWARD = COMMON + (
    Setting('dt', 0.001, 'solver step [s]', 1e-5, 0.1),
    Setting('horizon', 2.0, 'window length [s]', 0.01, 600.0),
    Setting('replan_period', 0.1, 'time between windows [s]', 0.001, 60.0),
    Setting('publish_rate', 200.0, 'rate of control and predicted_state [Hz] (wall clock; '
            'under use_sim_time every /clock tick)', 0.1, 10000.0),
    Setting('method', DEFAULT_METHOD, 'time discretization', choices=tuple(METHODS)),
    Setting('plan_step', 0.02, 'spacing of the points of plan and control_plan [s]', 1e-6,
            10.0),
    Setting('splice_lead', 0.01, 'a goal for now is spliced this much later [s]', 0.0, 10.0),
    Setting('transition_time', 1.0, 'shortest transition to a goal that starts elsewhere '
            '[s]', 1e-3, 600.0),
    Setting('check_horizon', 60.0, 'longest stretch solved to check a goal [s]', 0.01,
            3600.0),
    Setting('full_resolve', False, 're-solve the whole window at every replan (the result '
            'is the same)'),
    Setting('status_rate', 2.0, 'rate of ~/status and /diagnostics [Hz, wall clock]', 0.01,
            100.0),
    Setting('time_origin', -1.0, 'ROS time of planner time 0 [s]; < 0: 0 under '
            'use_sim_time, else the start second', -1.0, 1e10),
    Setting('retime', False, 'a goal beyond the limits is slowed down to fit them (the '
            'shortest timing; its status says the new duration), not refused'),
    Setting('feedback_reserve', 0.05, 'share of each input range and rate limit the '
            'feedforward leaves to the plant\'s feedback', 0.0, 0.9),
    Setting('min_goal_interval', MIN_INTERVAL, 'shortest time between two goal solves [s, wall]; a '
            'waiting goal that a newer one replaces is dropped', 0.0, 10.0),
)

PLANT = COMMON + (
    Setting('rate', 1000.0, 'integration rate [Hz]', 1.0, 1e6),
    Setting('step_period', 0.005, 'publish period and lockstep tick [s] (a whole number of '
            'steps)', 1e-6, 10.0),
    Setting('sim_time', False, 'own the clock: publish /clock and lockstep with the '
            'feedforward'),
    Setting('lockstep', True, 'with sim_time: wait for the feedforward to answer each tick'),
    Setting('lockstep_timeout', 1.0, 'advance anyway after this long without an answer '
            '[s wall]', 0.001, 3600.0),
    Setting('real_time_factor', 0.0, 'simulated seconds per wall second (0: as fast as '
            'possible)', 0.0, 1e6),
    Setting('duration', 0.0, 'stop after this much simulated time [s] (0: run until '
            'stopped)', 0.0, 1e9),
    Setting('initial_offset', (), 'added to the start outputs (one per output; the plant '
            'starts at rest in equilibrium there)'),
    Setting('initial_q_offset', (), 'added to the start coordinates (one per coordinate)'),
    Setting('feedback', True, 'apply the feedback gains'),
    Setting('visualization', True, 'publish the machine as a MarkerArray on visualization '
            '(frame world)'),
    Setting('wait_for_goals', 0, 'with sim_time: start the clock once feedforward/status '
            'reports this many accepted goals (0: at once)', 0, 1000000),
    Setting('status_rate', 2.0, 'rate of ~/status and /diagnostics [Hz, wall clock]', 0.01,
            100.0),
    Setting('engine', 'model', 'the simulator: model (the model\'s own forward dynamics, RK4) or '
            'mujoco (MuJoCo, RK4 at rate, from the URDF or mjcf)', choices=ENGINES),
    Setting('urdf', '', 'engine mujoco: the URDF to simulate (default: the model file\'s '
            'urdf:; its joints and links as that one\'s)'),
    Setting('mjcf', '', 'engine mujoco: an MJCF file instead (joints named as the '
            'coordinates, actuators as the inputs; its own masses)'),
)

ROS_OWN = ('use_sim_time',)     # declared by rclpy itself


def defaults(table: Sequence[Setting]) -> dict[str, Any]:
    return {s.name: s.default for s in table}


def setting(table: Sequence[Setting], name: str) -> Setting:
    return next(s for s in table if s.name == name)


def node_setting_names() -> set[str]:
    """Every node setting's name (what a ROS parameter file may hold beside the model's
    parameters; ``gains.*`` are the plant's per-input gains)."""
    return {s.name for s in FEEDFORWARD + PLANT} | set(ROS_OWN)


def usage(table: Sequence[Setting], extra: Sequence[tuple[str, str]] = ()) -> str:
    """The parameters part of a node's --help."""
    lines = ['parameters (--ros-args -p name:=value):',
             '  <model params>      the model\'s parameters by name (e.g. m:=100.0)']
    for s in table:
        default = '[]' if s.is_list and not s.default else repr(s.default)
        what = s.description + (f' (one of: {", ".join(s.choices)})' if s.choices else '')
        lines.append(f'  {s.name:<19} {what} [default {default}]')
    lines += [f'  {name:<19} {what}' for name, what in extra]
    return '\n'.join(lines)
