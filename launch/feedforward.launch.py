"""The feedforward alone, for a real machine (or a plant started elsewhere).

    ros2 launch ul_inverse feedforward.launch.py [system:=overhead_crane]
        [use_sim_time:=false] [params_file:=FILE] [namespace:=NS]

Publishes ``control`` (u_d now), ``predicted_state``, ``plan``, ``control_plan``; takes
goals on the action ``feedforward/follow_outputs`` and the topic ``desired_outputs``;
reads the measured ``outputs`` for the action's feedback. The launch ends when it ends.
"""
import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = (
    ('system', 'overhead_crane', 'a built-in system or a model file'),
    ('use_sim_time', 'false', 'run on /clock'),
    ('params_file', '', 'a ROS parameter file (empty: none)'),
    ('namespace', '', 'namespace of the node'),
)


def _node(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    sim = yaml.safe_load(arg['use_sim_time'])
    if not isinstance(sim, bool):
        raise ValueError(f"use_sim_time must be true or false, got {arg['use_sim_time']!r}")
    files = [arg['params_file']] if arg['params_file'] else []
    return [Node(package='ul_inverse', executable='feedforward', name='feedforward',
                 namespace=arg['namespace'], output='screen', emulate_tty=True,
                 parameters=[*files, {'system': arg['system'], 'use_sim_time': sim}],
                 on_exit=Shutdown(reason='the feedforward ended'))]


def generate_launch_description():
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=default, description=what)
          for name, default, what in ARGUMENTS],
        OpaqueFunction(function=_node),
    ])
