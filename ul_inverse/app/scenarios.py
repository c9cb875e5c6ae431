"""The demo's scenarios: per system, the goal (a rest-to-rest move or the shipped example
file), the plant's mismatch (+10 % in one parameter) and its initial offset, the
feedforward's settings, and from when and of which outputs the tracking error counts.
``ul-inverse demo`` runs them; the loop tests run them and variants of them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

URDF_CRANE = 'overhead_crane_urdf.yaml'     # in config/models/: the demo's --engine mujoco
TRACK_FROM = 2.0            # s, tracking error counted from here (the offset decays first)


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
