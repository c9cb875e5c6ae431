"""two_mass and elastic_arm in the loop over DDS: feedforward + plant processes, simulated
time (lockstep), the plant with a +10 % parameter error and an initial output offset."""

import dataclasses

import numpy as np
import pytest

from ul_inverse.app.scenarios import scenario
from loop_support import all_finite, loop_run, newton_control, newton_plans, rms_after

pytestmark = pytest.mark.ros

NEWTON_BOUND = 2e-4     # of the peak of F, /control at 5 ms ticks: measured 6.0e-5
PLAN_BOUND = 3e-3       # the plans' rows (coarser, so the differences less exact): 9.7e-4
# (with the dynamic feedforward scaled to 80 % (tried, not kept) both are 0.2)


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
    # while the plant waits for the goal), every tick but those the recorder did not get:
    # beside another copy of the suite it once missed 6 ticks in a row on every topic, the
    # feedforward's and the plant's alike (the feedforward's count, published, against the
    # messages in the bag, accounts for each)
    t = np.unique(run['control'].t)
    ticks = np.diff(t) / 0.005
    assert np.allclose(ticks, np.round(ticks), atol=1e-6) and ticks.min() > 0.5
    t_count = float(status['t'])        # the last tick the last status counted
    counted = t[1:] <= t_count + 1e-9
    missing = int(np.round(ticks[counted]).sum()) - int(counted.sum())
    recorded = int(np.sum(run['control'].t <= t_count + 1e-9))
    assert missing <= int(status['published']) - recorded, \
        (missing, status['published'], recorded)
    assert np.allclose(ticks[~counted], 1.0, atol=1e-6)     # after it: every tick
    if system == 'two_mass':
        # the feedforward itself, not only the tracking the feedback makes of it: the
        # published F against F = m1 x1'' + m2 x2'' along its own planned states
        _, u, u_newton = newton_control(system, run)
        err = float(np.max(np.abs(u - u_newton)) / np.max(np.abs(u_newton)))
        print(f'published F against Newton along the plan: max {err:.3g} of the peak '
              f'{np.max(np.abs(u_newton)):.3g} N')
        assert err <= NEWTON_BOUND
        # and what the plant applies: every plan's inputs against its own states
        u, u_newton, plans = newton_plans(system, res.bag, model)
        err = float(np.max(np.abs(u - u_newton)) / np.max(np.abs(u_newton)))
        print(f'{plans} plans: F against Newton, max {err:.3g} of the peak')
        assert plans > 10 and err <= PLAN_BOUND


def test_the_plant_goes_on_at_real_time_when_the_feedforward_stops_answering(tmp_path):
    """The positive signal first: the plant has had control from the feedforward (in
    lockstep), then the feedforward stops answering at once (SIGSTOP: a hung process, no
    shutdown to wait for, its readers still in the graph); the plant goes on at real time
    and ends its 2.5 s by itself. No wall-clock sleep decides what happened first."""
    import os
    import re
    import signal
    from ul_inverse.loop.processes import Loop, ros_args
    with Loop(tmp_path / 'logs') as loop:
        ff = loop.start('feedforward', ['feedforward', 'two_mass',
                                        *ros_args({'use_sim_time': True})])
        assert loop.wait_for_log('feedforward', 'holding', 60), loop.tail('feedforward')
        loop.start('plant', ['plant', 'two_mass', *ros_args({
            'sim_time': True, 'duration': 2.5, 'real_time_factor': 1.0,
            'lockstep_timeout': 0.5})])
        assert loop.wait_for_log('plant', 'first control from the feedforward', 60), \
            loop.tail('plant')
        os.kill(ff.pid, signal.SIGSTOP)
        try:
            assert loop.wait('plant', 60) == 0, loop.tail('plant')
        finally:
            os.kill(ff.pid, signal.SIGCONT)
        log = loop.tail('plant', 200)
    first = log.index('first control from the feedforward')
    m = re.search(r'no control for t=(\S+) s within \S+ s: going on at real time without',
                  log)
    assert m and m.start() > first, log        # after the feedforward had answered
    assert 0.0 < float(m.group(1)) < 2.5, log   # mid-run, the lockstep part before it
    assert 'ran 2.5 s: done' in log
