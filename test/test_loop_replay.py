"""Determinism: the desired_outputs recorded in one run, replayed into a fresh feedforward
(simulated time, the plant's lockstep), give the same control to 1e-9."""
import numpy as np
import pytest

from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.app.scenarios import scenario
from ul_inverse.loop.processes import Loop, ros_args
from loop_support import loop_run

pytestmark = pytest.mark.ros


def test_replayed_goals_reproduce_the_recorded_control(tmp_path):
    sc = scenario('overhead_crane')
    # two stamped goals, the second replacing the first in mid-motion at t = 3 s
    second = ['goal', 'overhead_crane', '--to', '0.5', '-1.0', '-2.0', '--duration', '3',
              '--at', '3.0', '--wait']
    # about determinism, not limits: the second goal needs 830 N of F1 (measured), beyond
    # config/limits/overhead_crane.yaml, so the feedforwards apply none
    res, live, model, problem = loop_run(sc, tmp_path, name='live', early_goals=[second],
                                         sim_duration=7.0, ff_params={'limits_file': 'none'},
                                         plant_params={'limits_file': 'none'})
    assert len(live['goals']) == 2
    with Loop(tmp_path / 'replay-logs') as loop:
        loop.start('feedforward', ['feedforward', *ros_args({'system': sc.system,
                                                             'use_sim_time': True,
                                                             'limits_file': 'none'})])
        loop.start('plant', ['plant', *ros_args({'system': sc.system, 'sim_time': True,
                                                 'wait_for_goals': 2, 'duration': 7.0,
                                                 'limits_file': 'none',
                                                 **sc.plant_params})])
        # (not desired_outputs: the replay plays once each of its topics has a reader, and
        # the recorder as that reader let it play before the feedforward had matched, which
        # then lost the first goal: beside two copies of the suite)
        loop.start('recorder', ['record', '-o', str(tmp_path / 'replayed.mcap'), 'control',
                                'feedforward/status'])
        assert loop.wait_for_log('feedforward', 'holding', 60), loop.tail('feedforward')
        assert loop.wait_for_log('recorder', 'recording /control ', 30), loop.tail('recorder')
        loop.start('replay', ['replay', str(res.bag), '--topics', 'desired_outputs',
                              '--wait-for-subscribers', '20'])
        assert loop.wait('replay', 60) == 0, loop.tail('replay')
        assert loop.wait('plant', 90) == 0, loop.tail('plant')
        loop.stop('feedforward')
        loop.stop('recorder', grace=10.0)
    again = read_loop_bag(tmp_path / 'replayed.mcap').arrays(model)
    assert again['status'][-1]['goals_accepted'] == '2'
    a = dict(zip(np.round(live['control'].t, 9), live['control'].values['effort']))
    b = dict(zip(np.round(again['control'].t, 9), again['control'].values['effort']))
    common = sorted(set(a) & set(b))
    assert len(common) >= 0.95 * 7.0 / 0.005, len(common)
    diff = max(float(np.max(np.abs(a[t] - b[t]))) for t in common)
    print(f'{len(common)} controls compared, largest difference {diff:.3g}')
    assert diff <= 1e-9
