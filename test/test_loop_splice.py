"""A goal replaced mid-motion, over DDS: the crane is moving to one target when a second
goal ("start now") arrives; the plan is spliced where it is."""
import re

import numpy as np
import pytest

from ul_inverse.loop.tracking import tracking
from ul_inverse.app.scenarios import scenario
from ul_inverse.loop.processes import Loop
from loop_support import all_finite, loop_run
from reliability_support import start_helper

pytestmark = pytest.mark.ros

SECOND_AT = 1.5        # s simulated: the second goal is sent then (the first runs 0.5-6.5 s)


def test_a_goal_replaced_mid_motion_keeps_u_smooth_and_the_plant_on_track(tmp_path):
    sc = scenario('overhead_crane')
    # the second goal ("start now") is sent the moment the simulated clock reaches
    # SECOND_AT, by a sender matched with the feedforward beforehand: when it comes in is
    # a simulated time, not the time a goal process takes to start on a busy machine (the
    # plant paced at real time, so that the clock does not run away while it travels)
    # about the splice, not the limits: the second goal needs 460 N of F1 (measured), beyond
    # config/limits/overhead_crane.yaml, so neither node applies limits here
    with Loop(tmp_path / 'helper') as helper:       # (the loop's run joins its domain)
        second = start_helper(helper, 'second', 'goal_at_clock',
                              {'names': ['x', 'y', 'z'], 'to': [-1.0, 0.5, -2.0],
                               'duration': 4.0, 'at': SECOND_AT, 'timeout': 180.0})
        res, run, model, problem = loop_run(sc, tmp_path, sim_duration=9.0,
                                            env={'ROS_DOMAIN_ID': str(helper.domain_id)},
                                            ff_params={'limits_file': 'none'},
                                            plant_params={'real_time_factor': 1.0,
                                                          'limits_file': 'none'})
        assert helper.wait_for_log('second', 'acked', 30.0), second.tail()
    t_sent = float(re.search(r'sent at clock (\S+)', second.log.read_text()).group(1))
    status = run['status'][-1]
    assert status['goals_accepted'] == '2', status
    t_acc, t_s = float(status['goal_t_accepted']), float(status['goal_t_splice'])
    transport = float(status['goal_transport_ms']) / 1e3
    print(f'second goal sent at the clock {t_sent:.3f} s, taken at {t_acc:.3f} s, spliced '
          f'at {t_s:.3f} s; {1e3 * transport:.1f} ms wall from sender to middleware')
    # taken after it was sent (the clock the sender read can be a tick ahead of the
    # feedforward's) and no later than its delivery allows: the plant is paced at real
    # time, so the clock ran at most as fast as the wall while the goal travelled (its
    # transport, measured by the middleware in the same run), plus 0.1 s for the
    # feedforward to take it (a callback; measured 0 ms of clock idle); spliced where the
    # plan was when it was taken: splice_lead (10 ms) later, on the 1 ms grid
    assert SECOND_AT <= t_sent <= t_acc + 0.005, (t_sent, t_acc)
    assert t_acc - t_sent <= transport + 0.1, (t_sent, t_acc, transport)
    assert t_acc + 0.01 - 1e-9 <= t_s <= t_acc + 0.01 + 0.001 + 1e-9, (t_acc, t_s)
    assert t_s < 6.0            # mid-motion (the first goal runs from 0.5 s to 6.5 s)
    # u at the feedforward's ticks (5 ms): the step across the splice against the new
    # motion's own steps after it
    t, idx = np.unique(np.round(run['control'].t, 6), return_index=True)
    u = run['control'].values['effort'][idx]
    du = np.max(np.abs(np.diff(u, axis=0)), axis=1)          # du[i] = |u[i+1] - u[i]|
    i = int(np.searchsorted(t, t_s - 1e-9))                  # first tick at/after t_s
    jump = du[i - 1]
    own = du[i:i + 100].max()                                # the next 0.5 s
    print(f'splice at {t_s:.3f} s: step across it {jump:.4g}, new motion\'s largest step '
          f'{own:.4g} (N or N m per 5 ms)')
    assert jump <= own
    tr = tracking(problem, run, t_s)
    print(f'tracking after the splice: RMS {tr["rms"]:.4g} m, max {tr["max"]:.4g} m')
    assert tr['rms'] <= 0.02 and tr['max'] <= 0.05
    assert all_finite(run)
