"""The feedforward alone, for a real machine (or a plant started elsewhere).

    ros2 launch ul_inverse feedforward.launch.py [system:=overhead_crane]
        [use_sim_time:=false] [params_file:=FILE] [namespace:=NS]
        [managed:=false] [autostart:=true]

``managed:=true``: the lifecycle node (``feedforward --managed``); with ``autostart:=true``
the launch configures and then activates it, with false it stays unconfigured for
``ros2 lifecycle set <ns>/feedforward configure|activate|deactivate|cleanup``.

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
    ('managed', 'false', 'a managed (lifecycle) node'),
    ('autostart', 'true', 'managed: configure and activate it'),
    ('end_launch', 'true', 'the launch ends when the feedforward ends'),
)


def _truth(arg: dict, name: str) -> bool:
    value = yaml.safe_load(arg[name])
    if not isinstance(value, bool):
        raise ValueError(f'{name} must be true or false, got {arg[name]!r}')
    return value


def _node(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    sim = _truth(arg, 'use_sim_time')
    files = [arg['params_file']] if arg['params_file'] else []
    common = dict(package='ul_inverse', executable='feedforward', name='feedforward',
                  namespace=arg['namespace'], output='screen', emulate_tty=True,
                  parameters=[*files, {'system': arg['system'], 'use_sim_time': sim}])
    if _truth(arg, 'end_launch'):
        common['on_exit'] = Shutdown(reason='the feedforward ended')
    if not _truth(arg, 'managed'):
        return [Node(**common)]
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.events import matches_action
    from launch_ros.actions import LifecycleNode
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition
    node = LifecycleNode(arguments=['--managed'], **common)
    if not _truth(arg, 'autostart'):
        return [node]

    def change(transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                           transition_id=transition))
    return [node,
            RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, start_state='configuring',
                goal_state='inactive', entities=[change(Transition.TRANSITION_ACTIVATE)])),
            change(Transition.TRANSITION_CONFIGURE)]


def generate_launch_description():
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=default, description=what)
          for name, default, what in ARGUMENTS],
        OpaqueFunction(function=_node),
    ])
