"""The overhead crane in the loop over DDS: payload mass +10 % in the plant, payload 0.1 m
off at the start, a 3-D rest-to-rest goal (x, y and hoisting) in 6 s."""
import numpy as np
import pytest

from ul_inverse.app.scenarios import scenario
from loop_support import all_finite, loop_run, newton_control, newton_plans, rms_after

pytestmark = pytest.mark.ros

NEWTON_BOUND = 1e-4     # of each input's dynamic peak, /control: measured 3e-5, 3e-5, 2e-5
PLAN_BOUND = 1.5e-3     # the plans' coarser rows: measured 4.3e-4, 4.6e-4, 3.2e-4
# (with the dynamic feedforward scaled to 80 % (tried, not kept) both are 0.2)


def test_the_crane_tracks_a_3d_goal_within_12_mm_after_2_s(tmp_path):
    sc = scenario('overhead_crane')
    assert sc.plant_params == {'m': 110.0} and sc.initial_offset == (0.1, 0.0, 0.0)
    res, run, model, problem = loop_run(sc, tmp_path)
    rms = rms_after(problem, run, 2.0)
    print(f'overhead_crane: RMS after 2 s {rms:.4g} m, wall {res.wall:.1f} s, cpu {res.cpu}, '
          f'solver {run["status"][-1].get("mean_us_per_step")} us/step')
    assert rms <= 0.012          # measured 3.93 mm (the demo's goal and mismatch)
    assert rms_after(problem, run, 0.0) > rms         # the offset was there at the start
    assert all_finite(run)
    assert run['status'][-1]['realization'] == 'mixed'
    # the feedforward itself, not only the tracking the feedback makes of it: the published
    # F1, F2, Mw against Lagrange's equations of the energies along its own planned states
    # (the static Mw holding the payload is in both; the dynamic part is what a scaled or
    # stale feedforward would get wrong)
    _, u, u_newton = newton_control('overhead_crane', run)
    dyn = u_newton - u_newton[0]
    err = np.max(np.abs(u - u_newton), axis=0) / np.max(np.abs(dyn), axis=0)
    print(f'published u against the energies along the plan: max error per input '
          f'{np.round(err, 5).tolist()} of its dynamic peak '
          f'{np.round(np.max(np.abs(dyn), axis=0), 2).tolist()}')
    assert np.all(err <= NEWTON_BOUND)
    # and what the plant applies: every plan's inputs against its own states
    u, u_plan_newton, plans = newton_plans('overhead_crane', res.bag, model)
    err = np.max(np.abs(u - u_plan_newton), axis=0) / np.max(np.abs(dyn), axis=0)
    print(f'{plans} plans: u against the energies, max error per input '
          f'{np.round(err, 5).tolist()} of its dynamic peak')
    assert plans > 10 and np.all(err <= PLAN_BOUND)
