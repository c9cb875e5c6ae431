"""The loop over DDS closed on the MuJoCo plant (engine:=mujoco): the overhead crane from its
URDF in the demo's scenario (payload +10 %, 0.1 m off at the start), against the same loop on
the model's own RK4 plant; the payload arm's rest-to-rest move."""
import os

import numpy as np
import pytest

from conftest import ROOT
from loop_support import all_finite, loop_run, rms_after
from ul_inverse.loop.tracking import tracking
from ul_inverse.app.scenarios import Scenario, scenario

pytestmark = pytest.mark.ros

MODELS = os.path.join(ROOT, 'config', 'models')


def outputs_at(run, stamps):
    t = np.round(run['outputs'].t, 6)
    _, i, _ = np.intersect1d(t, stamps, return_indices=True)
    return run['outputs'].values['position'][i]


def test_the_urdf_crane_in_mujoco_tracks_within_1_cm_as_on_the_rk4_plant(tmp_path):
    sc = scenario(os.path.join(MODELS, 'overhead_crane_urdf.yaml'))
    assert sc.plant_params['mass_payload'] == 110.0 and sc.initial_offset == (0.1, 0.0, 0.0)
    res, run, model, problem = loop_run(sc, tmp_path, 'mujoco',
                                        plant_params={'engine': 'mujoco'})
    assert 'MuJoCo RK4 (urdf ' in res.logs['plant']
    rms = rms_after(problem, run, 2.0)
    _, ref, _, _ = loop_run(sc, tmp_path, 'rk4', plant_params={'engine': 'model'})
    rms_rk4 = rms_after(problem, ref, 2.0)
    stamps = np.intersect1d(np.round(run['outputs'].t, 6), np.round(ref['outputs'].t, 6))
    apart = np.max(np.abs(outputs_at(run, stamps) - outputs_at(ref, stamps)))
    print(f'overhead_crane_urdf: RMS after 2 s MuJoCo {rms:.4g} m, RK4 {rms_rk4:.4g} m; '
          f'outputs apart by {apart:.3g} m at most; wall {res.wall:.1f} s')
    assert rms <= 0.01
    assert rms_after(problem, run, 0.0) > rms         # the offset was there at the start
    assert len(stamps) > 0.9 * len(run['outputs'].t)
    assert apart <= 1e-3            # the two plants are the same machine (10 % of the budget)
    assert all_finite(run)


def test_the_payload_arm_in_mujoco_moves_the_payload_rest_to_rest(tmp_path):
    start = {'start_outputs': [0.55, 0.0, -0.1, 0.0]}
    sc = Scenario(os.path.join(MODELS, 'payload_arm_urdf.yaml'), to=(0.25, 0.45, 0.05, 0.3),
                  duration=3.0, plant_params={'engine': 'mujoco', **start}, ff_params=start)
    res, run, model, problem = loop_run(sc, tmp_path)
    assert 'MuJoCo RK4 (urdf ' in res.logs['plant']
    tr = tracking(problem, run, 0.0)
    payload_err = np.linalg.norm((tr['y'] - tr['y_d'])[:, :3], axis=1)
    js = run['joint_states']
    i = model.q_names.index
    q = js.values['position']
    # the rope's angles from the vertical (zero: hanging at rest)
    swing = np.abs(np.column_stack([q[:, i('swing_a')] + q[:, i('j2')] + q[:, i('j3')]
                                    + q[:, i('j4')], q[:, i('swing_b')]]))
    end = 0.5 + sc.duration                             # the goal starts at 0.5 s
    after = js.t >= end
    print(f'payload_arm: payload off its path by {payload_err.max() * 1e3:.3g} mm at most; '
          f'rope swing {swing.max():.3g} rad in the move, {swing[after].max():.3g} rad after; '
          f'final outputs {tr["y"][-1]}')
    assert payload_err.max() <= 1e-3                    # within 1 mm of the path throughout
    assert swing.max() > 0.01                           # it swung on the way ...
    assert swing[after].max() <= 0.01 * swing.max()     # ... and hangs still after the move
    assert np.max(np.abs(tr['y'][-1] - sc.to)) <= 1e-3
    assert all_finite(run)
