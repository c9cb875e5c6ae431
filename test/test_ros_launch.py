"""The launch files, run with the real ``ros2 launch`` from a colcon-built workspace: the
crane loop launched from loop.launch.py (the plant's mismatch inline, the feedforward
managed and brought up by the launch) and from
loop.launch.xml (from a parameter file) tracks the demo's goal as the demo does (RMS <=
1 cm after 2 s); feedforward.launch.py brings the feedforward up in a namespace."""
import pytest

from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.loop.tracking import tracking
from ul_inverse.app.scenarios import TRACK_FROM, scenario
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.loop.processes import Loop

from ros2_tools import (ROS2, colcon_workspace, echo_once, installed_env, require_ros2, ros2,
                        wait_until)

pytestmark = [pytest.mark.ros, pytest.mark.slow]

GOAL_AT = 0.5       # s (simulated), as the demo
RMS_MAX = 0.01      # m


@pytest.fixture(scope='module')
def prefix(tmp_path_factory):
    require_ros2()
    return colcon_workspace(tmp_path_factory.mktemp('launch_ws'))


def test_the_launch_files_are_installed(prefix):
    share = prefix / 'share' / 'ul_inverse' / 'launch'
    for name in ('loop.launch.py', 'loop.launch.xml', 'feedforward.launch.py'):
        assert (share / name).is_file(), name


def crane_run(prefix, folder, launch_args):
    sc = scenario('overhead_crane')
    duration = GOAL_AT + sc.duration + 2.0
    plant = {**sc.plant_params, 'initial_offset': list(sc.initial_offset),
             'wait_for_goals': 1, 'duration': duration}
    with Loop(folder) as loop:
        loop.env.update(installed_env(prefix))
        bag = folder / 'run.mcap'
        loop.start('recorder', ['record', '-o', str(bag)])
        launch = loop.start_command('launch', [ROS2, 'launch', 'ul_inverse',
                                               *launch_args(plant, folder)])
        for text in ('holding', 'start at outputs'):
            assert loop.wait_for_log('launch', text, 120), loop.tail('launch')
        for topic in ('/control', '/predicted_state', '/outputs', '/plan'):
            loop.wait_for_log('recorder', f'recording {topic} ', 20.0)
        loop.start('goal', ['goal', 'overhead_crane', '--at', repr(GOAL_AT), '--wait',
                            '--timeout', '60', '--to', *map(repr, sc.to), '--duration',
                            repr(sc.duration)])
        assert loop.wait_for_log('goal', 'accepted:', 90), loop.tail('goal')
        assert launch.popen.wait(timeout=600) == 0, loop.tail('launch')
        assert 'ran ' in loop.log_dir.joinpath('launch.log').read_text(), loop.tail('launch')
        loop.stop('recorder', grace=10.0)
    model = get_model('overhead_crane')
    return tracking(Problem(model), read_loop_bag(bag).arrays(model), TRACK_FROM)


def _py_args(plant, folder):
    inline = '{' + ', '.join(f'{k}: {v!r}' for k, v in plant.items()) + '}'
    return ['loop.launch.py', 'system:=overhead_crane', 'sim_time:=true',
            f'mismatch:={inline}', 'managed:=true']     # (brought up by the launch)


def _xml_args(plant, folder):
    import yaml
    path = folder / 'mismatch.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': plant}}))
    return ['loop.launch.xml', 'system:=overhead_crane', 'sim_time:=true',
            f'plant_params:={path}']


@pytest.mark.parametrize('launch_args', [_py_args, _xml_args], ids=['py', 'xml'])
def test_the_launched_crane_loop_tracks_the_demo_goal(prefix, tmp_path, launch_args):
    tr = crane_run(prefix, tmp_path, launch_args)
    assert tr['samples'] > 100
    assert tr['rms'] <= RMS_MAX, tr['rms']


def launch_feedforward(loop, prefix, *args: str, ready: str | None = 'holding'):
    """``ros2 launch ul_inverse feedforward.launch.py system:=two_mass ARGS`` in ``loop``,
    until its log shows ``ready``."""
    loop.env.update(installed_env(prefix))
    loop.start_command('launch', [ROS2, 'launch', 'ul_inverse', 'feedforward.launch.py',
                                  'system:=two_mass', *args])
    if ready is not None:
        assert loop.wait_for_log('launch', ready, 120), loop.tail('launch')


def test_feedforward_launch_in_a_namespace(prefix, tmp_path):
    with Loop(tmp_path) as loop:
        launch_feedforward(loop, prefix, 'namespace:=crane')
        nodes = wait_until(lambda: '/crane/feedforward' in ros2(loop, 'node', 'list').stdout,
                           60)
        assert nodes
        got = ros2(loop, 'param', 'get', '/crane/feedforward', 'system', check=True).stdout
        assert 'two_mass' in got


def test_the_managed_feedforward_goes_through_its_lifecycle(prefix, tmp_path):
    """Started unconfigured by the launch file, driven with ``ros2 lifecycle set``."""
    with Loop(tmp_path) as loop:
        launch_feedforward(loop, prefix, 'managed:=true', 'autostart:=false', ready=None)
        assert wait_until(lambda: 'unconfigured' in ros2(loop, 'lifecycle', 'get',
                                                         '/feedforward').stdout, 90)
        assert '/feedforward/follow_outputs' not in ros2(loop, 'action', 'list').stdout
        for transition, state in (('configure', 'inactive'), ('activate', 'active'),
                                  ('deactivate', 'inactive'), ('cleanup', 'unconfigured'),
                                  ('configure', 'inactive'), ('activate', 'active')):
            out = ros2(loop, 'lifecycle', 'set', '/feedforward', transition)
            assert 'Transitioning successful' in out.stdout, (transition, out.stdout,
                                                              loop.tail('launch'))
            got = ros2(loop, 'lifecycle', 'get', '/feedforward').stdout
            assert got.startswith(state + ' '), (transition, got)
            actions = ros2(loop, 'action', 'list').stdout
            assert ('/feedforward/follow_outputs' in actions) == (state == 'active'), \
                (transition, actions)
        status = echo_once(loop, '/feedforward/status', 'diagnostic_msgs/msg/DiagnosticArray')
        assert 'two_mass' in status


def test_the_managed_feedforward_autostarts_from_the_launch_file(prefix, tmp_path):
    with Loop(tmp_path) as loop:
        launch_feedforward(loop, prefix, 'managed:=true')
        assert wait_until(lambda: ros2(loop, 'lifecycle', 'get', '/feedforward').stdout
                          .startswith('active'), 60), loop.tail('launch')
