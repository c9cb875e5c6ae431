"""Parameters as the ROS tools see them (real nodes over DDS, the real ``ros2 param``):
every parameter has a value (``param dump``, ``param get`` of an empty array), the types
are honest (a float where a float is meant, also when given as an integer), a change at
run time is refused with the reason (never reported as done and ignored), and the shipped
files are ROS parameter files in ``/**`` form: ``-p`` overrides them, a renamed node in a
namespace still gets them, and a gains file passes as ``--params-file``."""
import yaml

import pytest

from ul_inverse.loop.processes import Loop
from ul_inverse.paths import config_dir

from ros2_tools import echo_once, require_ros2, ros2

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    require_ros2()
    cfg = config_dir()
    with Loop(tmp_path_factory.mktemp('params')) as loop:
        loop.start('ff', ['feedforward', '--ros-args', '-r', '__node:=ff1', '-r',
                          '__ns:=/crane', '--params-file', str(cfg / 'overhead_crane.yaml'),
                          '-p', 'horizon:=1.5', '-p', 'm:=110'])
        loop.start('plant', ['plant', 'overhead_crane', '--ros-args', '--params-file',
                             str(cfg / 'gains' / 'overhead_crane.yaml'), '-p',
                             'gains.F1.s1:=[1, 2]', '-p', 'visualization:=false'])
        for name, text in (('ff', 'holding'), ('plant', 'start at outputs')):
            assert loop.wait_for_log(name, text, 120), loop.tail(name)
        yield loop


def dump(loop, node):
    out = ros2(loop, 'param', 'dump', node, check=True).stdout
    return yaml.safe_load(out)[node]['ros__parameters']


def test_dump_holds_every_parameter_typed_and_the_overrides(nodes):
    p = dump(nodes, '/crane/ff1')
    assert p['system'] == 'overhead_crane'      # the file's /** section, renamed node
    assert p['horizon'] == 1.5                  # -p beats the file
    assert p['m'] == 110.0 and isinstance(p['m'], float)   # -p m:=110 taken as a float
    assert p['m_g'] == 100.0 and p['dt'] == 0.001
    assert p['start_outputs'] == [] and p['start_velocity'] == []
    assert p['limits_file'] == '' and p['retime'] is False


def test_get_of_an_empty_array_and_describe(nodes):
    got = ros2(nodes, 'param', 'get', '/crane/ff1', 'start_outputs', check=True).stdout
    assert 'Double values are: []' in got, got
    desc = ros2(nodes, 'param', 'describe', '/crane/ff1', 'm', check=True).stdout
    assert 'Type: double' in desc and 'Read only: true' in desc, desc


@pytest.mark.parametrize('value', ['-5.0', 'abc'])
def test_a_model_parameter_set_at_run_time_is_refused_with_the_reason(nodes, value):
    out = ros2(nodes, 'param', 'set', '/crane/ff1', 'm', value)
    assert 'Setting parameter failed' in out.stdout + out.stderr, out
    assert 'read-only' in out.stdout + out.stderr
    assert dump(nodes, '/crane/ff1')['m'] == 110.0


def test_settings_are_refused_too(nodes):
    out = ros2(nodes, 'param', 'set', '/crane/ff1', 'use_sim_time', 'true')
    said = out.stdout + out.stderr
    assert 'Setting parameter failed' in said and 'read at start' in said, out
    for name, value in (('splice_lead', '0.5'), ('transition_time', '3.0')):
        out = ros2(nodes, 'param', 'set', '/crane/ff1', name, value)
        assert 'Setting parameter failed' in out.stdout + out.stderr, (name, out)


def test_a_gains_file_is_a_parameter_file_and_gains_are_typed(nodes):
    p = dump(nodes, '/plant')
    assert p['gains']['F1']['s1'] == [1.0, 2.0]                 # -p, integers given
    assert p['gains']['F1']['x'] == [-1890.0, 535.0]            # from the file
    out = ros2(nodes, 'param', 'set', '/plant', 'gains.F1.x', '[1.0, 2.0]')
    assert 'Setting parameter failed' in out.stdout + out.stderr, out


def echo(loop, topic, seconds):
    """What ``ros2 topic echo TOPIC`` prints in ``seconds``."""
    from ros2_tools import ROS2
    name = f'echo{len(loop.procs)}'
    proc = loop.start_command(name, [ROS2, 'topic', 'echo', topic,
                                     'diagnostic_msgs/msg/DiagnosticArray'])
    if proc.wait_for_line(lambda line: False, seconds) is None:    # (its output meanwhile)
        loop.stop(name, grace=20.0)
    return '\n'.join(proc.lines())


def test_status_on_diagnostics_with_hardware_id_and_the_node_name(nodes):
    out = echo(nodes, '/diagnostics', 8)
    assert "name: 'crane/ff1: overhead_crane'" in out, out[-2000:]
    assert "name: 'plant: overhead_crane'" in out
    assert "hardware_id: overhead_crane" in out
    # the detailed status follows the node's name (~/status)
    out = echo_once(nodes, '/crane/ff1/status', 'diagnostic_msgs/msg/DiagnosticArray')
    assert 'key: horizon' in out and "hardware_id: overhead_crane" in out, out[-2000:]


def test_the_plant_on_the_wall_clock_publishes_no_clock(nodes):
    proc = ros2(nodes, 'topic', 'info', '/clock')
    out = proc.stdout + proc.stderr     # (no node uses /clock: "Unknown topic")
    assert 'Publisher count: 0' in out or "Unknown topic '/clock'" in out, out


def test_a_plant_told_use_sim_time_says_what_to_do_instead(tmp_path):
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', 'plant', 'two_mass',
                           '--ros-args', '-p', 'use_sim_time:=true'], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'sim_time:=true' in lines[0], proc.stderr


@pytest.mark.parametrize('args, match', [
    (['feedforward', 'overhead_crane', '--ros-args', '-p', 'system:=two_mass'],
     'feedforward: the system is given twice: overhead_crane (the argument) and two_mass '
     '(-p system:=); give one'),
    (['plant', 'overhead_crane', '--ros-args', '-p', 'start_outputs:=[1.0]'],
     'start_outputs must be 3 finite numbers (x, y, z), got [1.0]'),
])
def test_a_node_given_conflicting_or_short_settings_says_so_in_one_line(args, match):
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', *args],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and match in lines[0], proc.stderr
