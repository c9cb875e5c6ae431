"""The overhead crane in the loop over DDS: payload mass +10 % in the plant, payload 0.1 m
off at the start, a 3-D rest-to-rest goal (x, y and hoisting) in 6 s."""
import pytest

from ul_inverse.app.scenarios import scenario
from loop_support import all_finite, loop_run, rms_after

pytestmark = pytest.mark.ros


def test_the_crane_tracks_a_3d_goal_within_2_cm_after_2_s(tmp_path):
    sc = scenario('overhead_crane')
    assert sc.plant_params == {'m': 110.0} and sc.initial_offset == (0.1, 0.0, 0.0)
    res, run, model, problem = loop_run(sc, tmp_path)
    rms = rms_after(problem, run, 2.0)
    print(f'overhead_crane: RMS after 2 s {rms:.4g} m, wall {res.wall:.1f} s, cpu {res.cpu}, '
          f'solver {run["status"][-1].get("mean_us_per_step")} us/step')
    assert rms <= 0.02
    assert rms_after(problem, run, 0.0) > rms         # the offset was there at the start
    assert all_finite(run)
    assert run['status'][-1]['realization'] == 'mixed'
