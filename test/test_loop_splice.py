"""A goal replaced mid-motion, over DDS: the crane is moving to one target when a second
goal ("start now") arrives; the plan is spliced where it is."""
import numpy as np
import pytest

from ul_inverse.app.loop_bag import tracking
from ul_inverse.app.scenarios import scenario
from loop_support import all_finite, loop_run

pytestmark = pytest.mark.ros


def test_a_goal_replaced_mid_motion_keeps_u_smooth_and_the_plant_on_track(tmp_path):
    sc = scenario('overhead_crane')
    second = ['goal', 'overhead_crane', '--to', '-1.0', '0.5', '-2.0', '--duration', '4',
              '--wait']
    # paced at real time, so that the second goal (sent 1 s after the first) comes in
    # mid-motion
    # about the splice, not the limits: the second goal needs 460 N of F1 (measured), beyond
    # config/limits/overhead_crane.yaml, so neither node applies limits here
    res, run, model, problem = loop_run(sc, tmp_path, extra_goals=[(1.0, second)],
                                        sim_duration=9.0, ff_params={'limits_file': 'none'},
                                        plant_params={'real_time_factor': 1.0,
                                                      'limits_file': 'none'})
    status = run['status'][-1]
    assert status['goals_accepted'] == '2', status
    t_s = float(status['goal_t_splice'])
    assert 0.6 < t_s < 6.0, f'the second goal came after the first had ended (t_s={t_s})'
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
