"""A crane goal too fast for its drives, in the loop over DDS with ``retime:=true``: the
feedforward retimes it to the limits of config/limits/overhead_crane.yaml (less its
feedback reserve), the plant (which saturates its inputs at the same limits) cuts no input
once the goal has begun, and the payload follows the retimed plan as closely as in the
demo."""
import numpy as np
import pytest
import yaml

from ul_inverse.app.scenarios import Scenario
from ul_inverse.core.limits import limits_path
from ul_inverse.loop.settings import FEEDFORWARD, setting
from loop_support import all_finite, loop_run, rms_after

pytestmark = pytest.mark.ros

# the demo's crane move (2, 1, -3) from (0, 0, -1), asked in 2 s instead of 6: about four
# times the girder's force limit
TOO_FAST = Scenario('overhead_crane', to=(2.0, 1.0, -3.0), duration=2.0,
                    plant_params={'m': 110.0}, initial_offset=(0.1, 0.0, 0.0),
                    ff_params={'retime': True},
                    note='payload +10 %, 0.1 m off, the move asked 3x faster than the demo')


def test_a_too_fast_crane_goal_is_retimed_and_carried_out_without_saturation(tmp_path):
    res, run, model, problem = loop_run(TOO_FAST, tmp_path, sim_duration=10.0)
    status = run['status'][-1]
    assert status['goals_accepted'] == '1' and status['goals_refused'] == '0', status
    assert 'retimed: reaches the point' in status['goal_note'], status['goal_note']
    asked = 2.0
    took = float(status['goal_t_first']) - float(status['goal_t_splice'])
    print(f'retimed: {took:.3f} s for the move asked in {asked} s; {status["goal_note"]}')
    assert took > asked
    with open(limits_path('overhead_crane')) as f:
        ranges = yaml.safe_load(f)['limits']
    # the feedforward keeps a share of each range for the feedback (feedback_reserve)
    r = setting(FEEDFORWARD, 'feedback_reserve').default
    u = run['control'].values['effort']
    for name, (lo, hi) in ranges.items():
        x = u[:, model.u_names.index(name)]
        assert lo + r * (hi - lo) <= x.min() and x.max() <= hi - r * (hi - lo), \
            (name, x.min(), x.max())
    # the plant: at its limits only while the feedback takes out the 0.1 m start offset
    # (measured: the first 25 ms, F1 only), never once the goal has begun
    ap = run['applied_control']
    t_splice = float(status['goal_t_splice'])
    for name, (lo, hi) in ranges.items():
        x = ap.values['effort'][:, model.u_names.index(name)]
        cut = (x <= lo) | (x >= hi)
        assert np.all(ap.t[cut] < 0.1), (name, ap.t[cut][-5:])
        assert np.all((lo < x[ap.t >= t_splice]) & (x[ap.t >= t_splice] < hi))
    plant = run['plant_status'][-1]
    steps = {k: int(v) for k, v in plant.items() if k.startswith('saturated_steps_')}
    assert set(steps) == {f'saturated_steps_{n}' for n in model.u_names}
    assert sum(steps.values()) <= 100, steps        # at most 0.1 s of 1 kHz steps
    print(f'plant: {steps} (the start offset)')
    rms = rms_after(problem, run, 2.0)
    print(f'tracking RMS after 2 s: {rms * 1e3:.3f} mm')
    assert rms <= 0.01
    assert all_finite(run)
