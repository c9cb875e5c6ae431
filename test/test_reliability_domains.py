"""Two loops on one machine, each in its own ROS_DOMAIN_ID, do not see each other: each
plant follows its own feedforward's goal, and a node in one domain sees none of the other
domain's topics or nodes. And what the nodes default to: discovery on this machine only,
with the quick discovery profile, unless the user chose otherwise."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from reliability_support import start_helper
from ul_inverse.loop.processes import Loop, ros_args

pytestmark = pytest.mark.ros

TARGETS = {'a': 1.0, 'b': -0.5}        # two_mass output s, one goal per domain
SIM_S = 4.0
START = 60.0


@pytest.fixture(scope='module')
def domains(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('domains')
    out: dict[str, dict] = {}
    with Loop(tmp / 'a') as a, Loop(tmp / 'b') as b:
        loops = {'a': a, 'b': b}
        assert a.domain_id != b.domain_id
        for loop in loops.values():
            loop.start('feedforward', ['feedforward', 'two_mass',
                                       *ros_args({'use_sim_time': True})])
            loop.start('plant', ['plant', 'two_mass', *ros_args(
                {'sim_time': True, 'wait_for_goals': 1, 'duration': SIM_S})])
        probes = {}
        for key, loop in loops.items():
            assert loop.wait_for_log('feedforward', 'holding', START), loop.tail('feedforward')
            assert loop.wait_for_log('plant', 'start at outputs', START), loop.tail('plant')
            # until the plants are done (a positive signal, not a wall-clock span: in
            # lockstep on a loaded machine the 4 s of simulated time took longer than the
            # 8 s the probe had, and it saw the plant mid-move)
            spec = {'marker': f'/marker_{key}', 'duration': 4 * START,
                    'stop_file': str(tmp / 'plants_done'),
                    'out': str(tmp / f'probe_{key}.json')}
            probes[key] = start_helper(loop, 'probe', 'probe', spec)
        for key, loop in loops.items():
            assert loop.wait_for_log('probe', 'ready', START), loop.tail('probe')
            loop.start('goal', ['goal', 'two_mass', '--to', repr(TARGETS[key]),
                                '--duration', '2', '--at', '0.5', '--wait', '--linger', '0'])
        for key, loop in loops.items():
            assert loop.wait('goal', START) == 0, loop.tail('goal')
            assert loop.wait('plant', START) == 0, loop.tail('plant')
        (tmp / 'plants_done').touch()
        for key, probe in probes.items():
            assert probe.wait(30) == 0, probe.tail()
            out[key] = json.loads((tmp / f'probe_{key}.json').read_text())
            out[key]['domain_id'] = loops[key].domain_id
    return out


@pytest.mark.parametrize('key', ['a', 'b'])
def test_each_plant_follows_only_its_own_feedforward(domains, key):
    seen = domains[key]
    final = np.array(seen['outputs'][-1])
    print(f'domain {seen["domain_id"]}: goal s = {TARGETS[key]}, the plant ends at {final}')
    assert seen['n_outputs'] > 100
    assert np.allclose(final, [TARGETS[key]], atol=0.01)


@pytest.mark.parametrize('key, other', [('a', 'b'), ('b', 'a')])
def test_a_domain_sees_none_of_the_other_domains_topics_or_nodes(domains, key, other):
    seen = domains[key]
    assert f'/marker_{key}' in seen['topics']
    assert f'/marker_{other}' not in seen['topics']
    assert seen['nodes'].get('/feedforward') == 1 and seen['nodes'].get('/plant') == 1, \
        seen['nodes']


ENV_PROBE = ('import os, json\n'
             'from ul_inverse.ros.common import ros_session\n'
             'with ros_session([]):\n'
             '    print(json.dumps({k: os.environ.get(k) for k in ('
             '"ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE")}))\n')


def node_environment(**set_: str) -> dict:
    """The discovery variables as a node process sees them once its ROS session runs."""
    env = {k: v for k, v in os.environ.items() if k not in (
        'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY',
        'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')}
    env.update(set_, ROS_DOMAIN_ID='0')
    done = subprocess.run([sys.executable, '-c', ENV_PROBE], env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_node_defaults_to_localhost_discovery_with_the_quick_profile():
    seen = node_environment()
    assert seen['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert seen['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('fastdds_discovery.xml')
    assert os.path.isfile(seen['FASTRTPS_DEFAULT_PROFILES_FILE'])


def test_a_node_keeps_the_discovery_the_user_chose(tmp_path):
    profile = tmp_path / 'mine.xml'
    profile.write_text('<?xml version="1.0"?>\n<profiles xmlns="http://www.eprosima.com/'
                       'XMLSchemas/fastRTPS_Profiles"/>\n')
    seen = node_environment(ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                            FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
    assert seen == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                    'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)}
