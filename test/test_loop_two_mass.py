"""two_mass and elastic_arm in the loop over DDS: feedforward + plant processes, simulated
time (lockstep), the plant with a +10 % parameter error and an initial output offset."""

import dataclasses

import numpy as np
import pytest

from ul_inverse.app.scenarios import scenario
from loop_support import all_finite, loop_run, rms_after

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('system, links, exact_plant, bound', [
    ('two_mass', None, False, 0.005),          # m, measured 1.61e-3
    ('elastic_arm', 2, False, 0.02),           # rad, measured 1.04e-2
    # the plant without the mismatch: the feedforward does the tracking, measured 1.43e-5 m;
    # with the feedforward scaled to 80 % in the plant (tried, not kept) 3.05e-3 m, where
    # the mismatch case above still passes (4.65e-3 m)
    ('two_mass', None, True, 4.5e-5),
])
def test_the_plant_tracks_the_goal_despite_mismatch_and_offset(tmp_path, system, links,
                                                              exact_plant, bound):
    sc = scenario(system, links)
    if exact_plant:
        sc = dataclasses.replace(sc, plant_params={})
    res, run, model, problem = loop_run(sc, tmp_path)
    rms = rms_after(problem, run, 2.0)
    print(f'{system}: RMS after 2 s {rms:.4g}, wall {res.wall:.1f} s, cpu {res.cpu}')
    assert rms <= bound
    assert all_finite(run)
    status = run['status'][-1]
    assert status['realization'] == 'tangent'
    assert int(status['goals_accepted']) == 1 and status['failed_windows'] == '0'
    # the control is stamped on the planned grid: one per 5 ms tick (the first repeated
    # while the plant waits for the goal)
    t = np.unique(run['control'].t)
    assert np.allclose(np.diff(t), 0.005, atol=1e-9)


def test_the_plant_goes_on_at_real_time_when_the_feedforward_stops_answering(tmp_path):
    import time
    from ul_inverse.loop.processes import Loop, ros_args
    with Loop(tmp_path / 'logs') as loop:
        loop.start('feedforward', ['feedforward', 'two_mass', *ros_args({'use_sim_time': True})])
        loop.start('plant', ['plant', 'two_mass', *ros_args({
            'sim_time': True, 'duration': 2.5, 'real_time_factor': 1.0,
            'lockstep_timeout': 0.5})])
        assert loop.wait_for_log('plant', 'start at outputs', 60), loop.tail('plant')
        time.sleep(1.0)
        loop.stop('feedforward')
        assert loop.wait('plant', 20) == 0, loop.tail('plant')
        log = loop.tail('plant')
    assert 'going on at real time without' in log and 'ran 2.5 s: done' in log
