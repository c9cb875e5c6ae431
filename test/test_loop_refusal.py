"""Bad goals over DDS: refused with the reason (status, log, the sender's exit status), the
feedforward keeps its plan and keeps running, and a good goal afterwards is taken."""
import numpy as np
import pytest

from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.core.models import get_model
from ul_inverse.loop.processes import Loop, ros_args

pytestmark = pytest.mark.ros

BAD = [
    (['goal', 'two_mass', '--no-check', '--to', '1.0'],
     r'joint_names \[s\] are not the outputs of the model \[x, y, z\]'),
    (['goal', 'overhead_crane', '--no-check', '--to', 'nan', '0', '-1'],
     "point 0: positions of 'x' is nan"),
    (['goal', 'overhead_crane', '--no-check', '--to', '1', '2'],
     'point 0: 2 positions for 3 joint names'),
    # straight down from where the crane holds (0, 0, -1), faster than g: the margin
    (['goal', 'overhead_crane', '--to', '0', '0', '-6', '--duration', '1.5'],
     r'the solver cannot follow it: infeasible at t=\S+ s: slack rope: the rope tension is '
     r'not positive'),
    # solvable, but beyond config/limits/overhead_crane.yaml (the node's default limits)
    (['goal', 'overhead_crane', '--to', '2', '1', '-1', '--duration', '2'],
     r'it needs more than the machine has: (input|rate of) F1 .*\(retime:=true would slow '
     r'it down to fit\)'),
]


def test_bad_goals_are_refused_and_the_node_keeps_running(tmp_path):
    import re
    with Loop(tmp_path / 'logs') as loop:
        loop.start('feedforward', ['feedforward', *ros_args({'system': 'overhead_crane',
                                                             'use_sim_time': True})])
        loop.start('plant', ['plant', *ros_args({'system': 'overhead_crane', 'sim_time': True,
                                                 'wait_for_goals': 1, 'duration': 2.0})])
        loop.start('recorder', ['record', '-o', str(tmp_path / 'run.mcap'), 'control',
                                'feedforward/status', 'plan'])
        assert loop.wait_for_log('feedforward', 'holding', 60), loop.tail('feedforward')
        for i, (args, reason) in enumerate(BAD):
            loop.start(f'bad{i}', [*args, '--wait', '--linger', '0'])
            assert loop.wait(f'bad{i}', 60) == 1, loop.tail(f'bad{i}')
            log = loop.tail(f'bad{i}')
            assert re.search('refused: ' + reason, log), log
            assert loop.procs['feedforward'].running()
        ff_log = loop.tail('feedforward')
        assert ff_log.count('refused') == len(BAD), ff_log
        # within the limits (in 1.5 s the girder would need 6 kN: measured)
        loop.start('good', ['goal', 'overhead_crane', '--to', '0.5', '0.5', '-1.5',
                            '--duration', '4', '--wait', '--linger', '0'])
        assert loop.wait('good', 60) == 0, loop.tail('good')
        assert loop.wait('plant', 90) == 0, loop.tail('plant')
        assert loop.procs['feedforward'].running()
        loop.stop('feedforward')
        loop.stop('recorder', grace=10.0)
    run = read_loop_bag(tmp_path / 'run.mcap').arrays(get_model('overhead_crane'))
    last = run['status'][-1]
    assert last['goals_refused'] == str(len(BAD)) and last['goals_accepted'] == '1'
    u = run['control'].values['effort']
    assert len(u) > 300 and np.all(np.isfinite(u))
