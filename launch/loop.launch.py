"""The loop of any system: the feedforward and the plant simulator.

    ros2 launch ul_inverse loop.launch.py [system:=overhead_crane] [sim_time:=true]
        [mismatch:='{m: 110.0}'] [plant_params:=FILE] [params_file:=FILE] [namespace:=NS]
        [managed:=false] [autostart:=true]

- ``system``: a built-in system or a model file (both nodes).
- ``sim_time``: true (default): the plant owns the clock (``/clock``, lockstep) and the
  feedforward runs on it (``use_sim_time``); false: both on the wall clock.
- ``mismatch``: the plant's own parameters, a YAML mapping (``'{m: 110.0,
  initial_offset: [0.1, 0.0, 0.0]}'``): the model mismatch of a simulation, and any other
  plant setting (``duration``, ``wait_for_goals``, ``gains.<input>.<name>``).
- ``plant_params``: a ROS parameter file for the plant only (the same, from a file);
  ``params_file``: one for both nodes (e.g. ``config/<system>.yaml``).
- ``namespace``: both nodes and their topics in it.
- ``managed``, ``autostart``: the feedforward as a lifecycle node, configured and
  activated by the launch (feedforward.launch.py, which this file includes).

Goals: ``ros2 action send_goal <ns>/feedforward/follow_outputs ...``, or ``ros2 run
ul_inverse goal SYSTEM --to ...`` (with ``--ros-args -r __ns:=<ns>``). The launch ends when
the plant ends (``duration``). The XML version: loop.launch.xml.
"""
from pathlib import Path

import yaml
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, IncludeLaunchDescription, OpaqueFunction,
                            Shutdown)
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = (
    ('system', 'overhead_crane', 'a built-in system or a model file'),
    ('sim_time', 'true', 'the plant owns the clock (lockstep) and the feedforward follows it'),
    ('mismatch', '{}', "the plant's own parameters, a YAML mapping ('{m: 110.0}')"),
    ('plant_params', '', 'a ROS parameter file for the plant (empty: none)'),
    ('params_file', '', 'a ROS parameter file for both nodes (empty: none)'),
    ('namespace', '', 'namespace of both nodes'),
    ('managed', 'false', 'the feedforward as a managed (lifecycle) node'),
    ('autostart', 'true', 'managed: configure and activate it'),
)


def _truth(text: str) -> bool:
    value = yaml.safe_load(text)
    if not isinstance(value, bool):
        raise ValueError(f'sim_time must be true or false, got {text!r}')
    return value


def _nodes(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    sim = _truth(arg['sim_time'])
    mismatch = yaml.safe_load(arg['mismatch']) or {}
    if not isinstance(mismatch, dict):
        raise ValueError(f"mismatch must be a YAML mapping such as '{{m: 110.0}}', got "
                         f"{arg['mismatch']!r}")
    both = [arg['params_file']] if arg['params_file'] else []   # (and the feedforward's)
    plant_files = [arg['plant_params']] if arg['plant_params'] else []
    feedforward = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(str(Path(__file__).with_name('feedforward.launch.py'))),
        launch_arguments={'system': arg['system'], 'use_sim_time': str(sim).lower(),
                          'params_file': arg['params_file'], 'namespace': arg['namespace'],
                          'managed': arg['managed'], 'autostart': arg['autostart'],
                          'end_launch': 'false'}.items())     # (the plant ends it)
    plant = Node(package='ul_inverse', executable='plant', name='plant',
                 namespace=arg['namespace'], output='screen', emulate_tty=True,
                 parameters=[*both, *plant_files, {'system': arg['system'], 'sim_time': sim},
                             mismatch],
                 on_exit=Shutdown(reason='the plant ended'))
    return [feedforward, plant]


def generate_launch_description():
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=default, description=what)
          for name, default, what in ARGUMENTS],
        OpaqueFunction(function=_nodes),
    ])
