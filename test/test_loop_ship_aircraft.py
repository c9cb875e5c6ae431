"""The vehicles in the loop: the ship under way and the aircraft in trim.

Neither holds a rest: the aircraft has none (its only static equilibrium hovers on the
thrust, beyond its Euler-angle margin) and the ship's example starts and ends under way. So
the feedforward holds steady straight motion at the current velocity, a goal that ends in
motion is continued at its final velocity, the plant starts in the steady motion of its own
parameters, and the feedback takes the coordinate errors along the desired body axes (the
same gains on every heading). The first tests need no ROS; the last two run the loop as
processes over DDS under simulated time (``-m ros``)."""
from __future__ import annotations

import numpy as np
import pytest

from ul_inverse.core.analysis import can_rest
from ul_inverse.core.files import read_trajectory
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.loop.tracking import tracking
from ul_inverse.app.scenarios import scenario
from ul_inverse.loop.gains import closed_loop_matrix, configured_gains, gains_from_mapping
from ul_inverse.loop.goals import Goal, GoalError
from ul_inverse.loop.planner import Planner, PlannerConfig
from ul_inverse.loop.simulation import PlantSim, initial_state
from ul_inverse.paths import config_dir

SHIP, AIRCRAFT = get_model('ship'), get_model('aircraft')
V0 = 53.64
# the Navion's trim at 53.64 m/s, level (doc/ship_aircraft.md: an independent trim)
TRIM = {0: (-8.2364e-4, 6.0947e-4, 1497.713), 1: (-8.7483e-4, 6.4735e-4, 1497.204)}


def plant_problem(model, **params) -> Problem:
    return Problem(model, {**model.plant_params, **params})


def gains(model):
    return gains_from_mapping(model, configured_gains(model, config_dir()))


# --- without ROS -------------------------------------------------------------------------

def test_whether_a_model_can_rest_is_decided_from_its_equations():
    assert not can_rest(Problem(AIRCRAFT), [0.0, 0.0, -1000.0, 0.0])
    assert can_rest(Problem(SHIP), [0.0, 0.0])
    assert can_rest(Problem(get_model('overhead_crane')), [0.0, 0.0, -4.0])
    assert can_rest(Problem(get_model('two_mass')), [0.5])


def test_the_aircraft_feedforward_holds_trim_without_a_goal():
    p = Problem(AIRCRAFT)
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    assert pl.under_way and not pl.can_rest
    L = p.sym.layout
    theta, de, thrust = TRIM[0]
    for t in (0.0, 1.0, 3.0):
        pl.replan(t)
        z = pl.sample(t)
        np.testing.assert_allclose(p.Phi(z[L.q]), [V0 * t, 0, -1000.0, 0], atol=1e-6)
        # (the doc's figures to their digits; at dt = 1 ms rounding moves delta_e by 2e-8)
        assert z[L.q][4] == pytest.approx(theta, abs=1e-8)
        assert z[L.u][1] == pytest.approx(de, abs=1e-7)
        assert z[L.u][3] == pytest.approx(thrust, abs=1e-2)
        assert np.max(np.abs(z[L.v][3:])) < 1e-9            # no body rates


def test_the_aircraft_cannot_start_or_end_at_rest():
    p = Problem(AIRCRAFT)
    with pytest.raises(ValueError, match='cannot rest'):
        Planner(p, PlannerConfig(), t_now=0.0, start_velocity=[0.0, 0.0, 0.0, 0.0])
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    stop = Goal(names=AIRCRAFT.output_names, time_from_start=np.array([5.0]),
                positions=np.array([[300.0, 0.0, -1000.0, 0.0]]), start=0.5)
    with pytest.raises(GoalError, match='ends at rest, but aircraft cannot rest'):
        pl.submit(stop, 0.0)


def test_a_goal_that_ends_in_motion_is_continued_at_its_final_velocity():
    data = read_trajectory(str(config_dir() / 'ship_example.csv'), SHIP.output_names)
    p = Problem(SHIP)
    # under way at 3 m/s, at the file's first point when the goal starts (t = 0.5 s)
    pl = Planner(p, PlannerConfig(dt=0.01, check_horizon=200.0), t_now=0.0,
                 start_outputs=[-1.5, 0.0], start_velocity=[3.0, 0.0])
    rep = pl.submit(Goal(names=SHIP.output_names, time_from_start=data.t,
                         positions=data.y, start=0.5), 0.0)
    assert rep.note.startswith('continues the plan') and 'continues at [4.0, ' in rep.note
    assert rep.t_end == pytest.approx(150.5) and rep.check.ok
    t = np.array([150.5, 170.0, 400.0])
    np.testing.assert_allclose(pl.plan.derivative(t, 1), [[4.0, 0.0]] * 3, atol=1e-9)
    y = pl.plan.derivative(t, 0)
    np.testing.assert_allclose(y[:, 0] - y[0, 0], 4.0 * (t - t[0]), rtol=1e-12)
    np.testing.assert_allclose(y[:, 1], data.y[-1, 1], atol=1e-9)


def test_a_vehicle_blends_into_a_goal_that_starts_about_where_it_is():
    p = Problem(SHIP)
    # 3 m/s north from 0, 0; a ship turns slowly: 10 s to blend in
    pl = Planner(p, PlannerConfig(dt=0.01, transition_time=10.0), t_now=0.0)
    t = np.arange(0.0, 41.0)
    y = np.column_stack([3.0 + 3.0 * t, np.full_like(t, 0.01)])  # 1 cm to starboard
    rep = pl.submit(Goal(names=SHIP.output_names, time_from_start=t, positions=y,
                         start=1.0), 0.0)
    assert rep.note.startswith('blended into it over 10 s') and rep.delay == 0.0
    ts = np.array([5.0, 11.0, 30.0])
    np.testing.assert_allclose(pl.plan.derivative(ts[1:], 0)[:, 1], 0.01, atol=1e-9)
    assert 0.0 < pl.plan.derivative(ts[:1], 0)[0, 1] < 0.01


@pytest.mark.parametrize('model, speeds, heading', [
    (SHIP, [1.5, 3.0, 4.0, 6.0], 2), (AIRCRAFT, [45.0, 53.64, 65.0], 5)])
def test_the_configured_gains_damp_every_mode_of_the_steady_motion(model, speeds, heading):
    p = plant_problem(model)
    y0 = np.asarray(model.steady_motion[0], float)
    direction = np.asarray(model.steady_motion[1], float) / np.linalg.norm(
        model.steady_motion[1])
    g = gains(model)
    for speed in speeds:
        q, v, u = initial_state(p, y0, velocity=speed * direction)
        for psi in (0.0, 1.0, 2.5):               # the same on every course
            q[heading] = psi
            ev = np.linalg.eigvals(closed_loop_matrix(p, g, q, v, u))
            zeta = -ev.real / np.abs(ev)
            assert ev.real.max() < -0.02 and zeta.min() > 0.3, (speed, psi, ev)


def test_the_feedback_takes_coordinate_errors_along_the_desired_body_axes():
    p = plant_problem(SHIP)
    g = gains(SHIP)
    applied = []
    for psi in (0.0, 0.7, 2.0):
        q, v, u = initial_state(p, np.zeros(2), velocity=3.0 * np.array([np.cos(psi),
                                                                           np.sin(psi)]))
        sim = PlantSim(p, q, v, h=0.01, gains=g)
        # desired: 1 m to starboard of the plant (cross-track), same heading and speed
        q_d = q + np.array([-np.sin(psi), np.cos(psi), 0.0])
        _, U = sim.advance(u[None], q_d[None], v[None])
        applied.append(U[0] - u)
    np.testing.assert_allclose(applied, [[g.Kp[0, 1], 0.0]] * 3, atol=1e-9)
    # a positive rudder turns to port here (Nd < 0): the way to starboard is delta < 0
    assert applied[0][0] < 0


# --- the loop over DDS -------------------------------------------------------------------

@pytest.mark.ros
def test_the_ship_changes_lane_under_way_and_goes_on_at_its_final_speed(tmp_path):
    from loop_support import all_finite, loop_run
    sc = scenario('ship')
    assert sc.plant_params['T_surge'] == 55.0 and sc.initial_offset == (0.0, 1.0)
    res, run, model, problem = loop_run(sc, tmp_path)
    tr = tracking(problem, run, sc.track_from)
    print(f'ship: RMS |P - P_d| after {sc.track_from:g} s {tr["rms"]:.4g} m, max '
          f'{tr["max"]:.4g} m, at the end {tr["final"]:.4g} m; wall {res.wall:.1f} s, '
          f'cpu {res.cpu}')
    assert tr['rms'] <= 0.2 and tr['max'] <= 0.25 and tr['final'] <= 0.2
    assert tracking(problem, run, 0.0)['max'] > 0.9      # the 1 m offset at the start
    assert all_finite(run)
    status = run['status'][-1]
    assert status['realization'] == 'mixed' and status['failed_windows'] == '0'
    assert int(status['goals_accepted']) == 1
    assert status['goal_note'].startswith('continues the plan')
    assert 'continues at [4.0, ' in status['goal_note']
    js = run['joint_states']
    after = js.t > 151.0                                 # past the goal's end (150.5 s)
    assert after.any()
    np.testing.assert_allclose(js.values['velocity'][after, 0], 4.0, atol=0.02)   # surge
    assert np.max(np.abs(js.values['position'][after, 2])) < 0.01                 # heading


@pytest.mark.ros
def test_the_aircraft_flies_the_sidestep_on_the_full_model(tmp_path):
    from loop_support import all_finite, loop_run
    sc = scenario('aircraft')
    assert sc.plant_params['control_forces'] and sc.plant_params['CD0'] == 0.055
    res, run, model, problem = loop_run(sc, tmp_path)
    tr = tracking(problem, run, 2.0, sc.tracked)
    print(f'aircraft: RMS |CG - CG_d| after 2 s {tr["rms"]:.4g} m, max {tr["max"]:.4g} m, at '
          f'the end {tr["final"]:.4g} m; wall {res.wall:.1f} s, cpu {res.cpu}')
    assert tr['rms'] <= 0.05 and tr['max'] <= 0.08
    assert all_finite(run)
    status = run['status'][-1]
    assert status['realization'] == 'mixed' and status['failed_windows'] == '0'
    assert 'continues at [53.64, ' in status['goal_note']
    # the plant started in the trim of its own (full) model, not in the feedforward's
    js, pred = run['joint_states'], run['predicted_state']
    q, v, u = initial_state(plant_problem(AIRCRAFT, CD0=0.055),
                            np.array([-0.5 * V0, 0.0, -1000.0, 0.0]),
                            velocity=np.array([V0, 0.0, 0.0, 0.0]))
    assert js.t[0] < 0.1
    theta0, theta_ff = js.values['position'][0, 4], pred.values['position'][0, 4]
    assert abs(theta0 - q[4]) < 5e-6 and abs(theta0 - theta_ff) > 3e-5, (theta0, q[4],
                                                                          theta_ff)
    # the feedback absorbs the control surfaces' forces and the drag with small inputs
    ff, ap = run['control'], run['applied_control']
    common, i_f, i_a = np.intersect1d(np.round(ff.t, 6), np.round(ap.t, 6),
                                      return_indices=True)
    dev = np.abs(ap.values['effort'][i_a] - ff.values['effort'][i_f]).max(axis=0)
    assert np.all(dev[:3] < 2e-3) and dev[3] < 400.0, dev
