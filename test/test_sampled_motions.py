"""Motions given as samples — 0.5 to 20 ms apart, solved at 0.5 to 10 ms — give the inputs
of the closed form to within the method's own error (the same motion given analytically)
plus a rounding floor, first rows included; rest is recognised at the start; goals of dense
points give the controls of the few points they sample."""
import math

import numpy as np
import pytest
import yaml

from sampled_support import CASES, Climb, LaneChange, errors, problem
from ul_inverse.core.equilibrium import steady_state
from ul_inverse.core.modelfile import load_model_file
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.loop.goals import Goal
from ul_inverse.loop.planner import Planner, PlannerConfig
from ul_inverse.paths import config_dir

SPACINGS = (0.5e-3, 1e-3, 2e-3, 10e-3, 20e-3)
DTS = (0.5e-3, 1e-3, 10e-3)
METHODS = ('euler', 'bdf2', 'bdf4')
# what sampling may add to the method's own error, relative to each input's peak: the largest
# seen over the matrix is 1.9e-6 (rotary crane, 2 ms samples, where the smoothing within
# rounding sets in)
FLOOR = 5e-6
# samples 10 ms or more apart cannot place a C4 join (a hold, then a rest-to-rest move) to
# better than a segment: the curve through them is smoother there than the motion they were
# taken from; measured at most 4.8e-4 (overhead crane, 20 ms samples)
KINK = 1.5e-3


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('dt', DTS, ids=lambda dt: f'dt{dt * 1e3:g}ms')
@pytest.mark.parametrize('spacing', SPACINGS, ids=lambda s: f'samples{s * 1e3:g}ms')
@pytest.mark.parametrize('name', CASES)
def test_samples_cost_no_more_than_a_rounding_floor_over_the_methods_own_error(
        name, spacing, dt, method):
    _check_against_the_exact_motion(name, spacing, dt, method)


def _check_against_the_exact_motion(name, spacing, dt, method):
    exact_motion, first_exact, _ = errors(name, None, dt, method)
    sampled, first_sampled, _ = errors(name, spacing, dt, method)
    kink = KINK if CASES[name].hold and spacing >= 10e-3 else 0.0
    assert sampled <= 1.1 * exact_motion + FLOOR + kink
    assert first_sampled <= 1.1 * first_exact + FLOOR        # no start-up layer


@pytest.mark.parametrize('method', ('euler', 'bdf4'))
@pytest.mark.parametrize('dt', (0.25e-3, 20e-3), ids=('dt0.25ms', 'dt20ms'))
@pytest.mark.parametrize('spacing', (1e-3, 20e-3), ids=('samples1ms', 'samples20ms'))
@pytest.mark.parametrize('name', CASES)
def test_the_finest_and_the_coarsest_steps_cost_no_more_than_the_floor_either(
        name, spacing, dt, method):
    _check_against_the_exact_motion(name, spacing, dt, method)


@pytest.mark.parametrize('spacing', (1e-3, 10e-3), ids=('samples1ms', 'samples10ms'))
@pytest.mark.parametrize('name', [n for n, c in CASES.items() if not c.hold])
def test_the_default_method_at_1_ms_is_within_0_3_percent_first_row_included(name, spacing):
    err, first, _ = errors(name, spacing, 1e-3, 'bdf4')
    assert err <= 3e-3 and first <= 3e-3      # measured: at most 2e-6


@pytest.mark.parametrize('spacing', (1e-3, 10e-3), ids=('samples1ms', 'samples10ms'))
@pytest.mark.parametrize('name', [n for n, c in CASES.items() if c.hold])
def test_after_a_hold_the_method_restarts_at_rest_and_keeps_its_order(name, spacing):
    """A hold followed by a rest-to-rest move is C4 where they meet (u' jumps): the solver
    restarts there from the equilibrium along the move's continuation, so bdf4 stays fourth
    order (it was first order there: 1.1e-3 .. 3.9e-3 at 1 ms); measured 2.2e-9 .. 2.4e-8,
    2.1e-7 with samples 10 ms apart (the interpolation of the crane move)."""
    err, first, _ = errors(name, spacing, 1e-3, 'bdf4')
    assert err <= 1e-6
    assert first <= 1e-9                        # the rest start itself is exact (measured
                                                # 2.6e-10: the equilibrium's own rounding)


@pytest.mark.parametrize('spacing', SPACINGS, ids=lambda s: f'samples{s * 1e3:g}ms')
@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('name', CASES)
def test_halving_the_step_never_makes_the_inputs_worse(name, method, spacing):
    coarse, _, _ = errors(name, spacing, 1e-3, method)
    fine, _, _ = errors(name, spacing, 0.5e-3, method)
    assert fine <= 1.5 * coarse + FLOOR


@pytest.mark.parametrize('dt', (1e-3, 5e-3, 10e-3, 20e-3))
@pytest.mark.parametrize('spacing', (1e-3, 20e-3), ids=('samples1ms', 'samples20ms'))
@pytest.mark.parametrize('name', [n for n, c in CASES.items()
                                  if isinstance(c.motion, RestToRest)])
def test_a_start_at_rest_is_the_static_equilibrium_at_every_step(name, spacing, dt):
    case = CASES[name]
    traj = case.samples(spacing)
    assert traj.at_rest(traj.t0)
    result = solve(problem(case.system, case.params, case.structural), traj,
                   Options(dt=dt))
    assert result.success, result.message
    exact = case.exact_u(result.t[:1]).ravel()
    assert np.max(np.abs(result.u[0] - exact)) <= 1e-9 * np.max(np.abs(exact) + 1)
    assert np.max(np.abs(result.v[0])) == 0.0


def test_two_mass_at_rest_then_moving_starts_with_zero_force_and_velocity():
    """The report that started this: F = -6.77 N and v.x1 = 0.0073 m/s on the first row."""
    case = CASES['two_mass_rest_to_rest_after_a_hold']
    for dt in (1e-3, 10e-3, 20e-3):
        result = solve(problem('two_mass', (), ()), case.samples(1e-3), Options(dt=dt))
        assert result.u[0, 0] == pytest.approx(0.0, abs=1e-12)
        assert np.all(result.v[0] == 0.0)


def test_a_crane_move_at_rest_to_fourth_order_starts_at_every_step_and_quickly():
    """It used to stop with 'no consistent start ... rope_tension = -7.3e37' at 5-10 ms."""
    case = CASES['rotary_crane_rest_to_rest']
    for dt in (1e-3, 5e-3, 10e-3, 20e-3):
        result = solve(problem(case.system, (), ()), case.samples(1e-3), Options(dt=dt))
        assert result.success, result.message


def positions_only(name, spacing, dt=1e-3):
    case = CASES[name]
    full = case.samples(spacing)
    traj = Sampled(full.t, full.derivative(full.t, 0))
    result = solve(problem(case.system, case.params, case.structural), traj, Options(dt=dt))
    assert result.success, result.message
    exact = case.exact_u(result.t).reshape(len(result.t), -1)
    return np.max(np.abs(result.u - exact) / np.max(np.abs(exact), axis=0), axis=1)


def test_positions_only_10_ms_apart_from_motion_are_accurate_to_1e_4():
    """Positions alone: the 4th derivative comes out of the positions through their
    smoothing; measured 1.7e-5 of the peak of u (crane, in motion from the first sample)."""
    assert np.max(positions_only('overhead_crane_heavy_in_motion', 10e-3)) <= 5e-5


def test_positions_only_1_ms_apart_after_a_hold_start_exactly_and_stay_within_0_4_percent():
    """A hold in the positions is recognised as rest (the start is exact); where the move
    leaves it, positions alone do not say exactly when: the method is not restarted there
    and is first order at that join (measured 1.3e-3)."""
    err = positions_only('two_mass_rest_to_rest_after_a_hold', 1e-3)
    assert err[0] <= 1e-8
    assert np.max(err) <= 4e-3


def test_rounded_samples_are_not_followed_into_their_noise():
    """The samples' rounding is not interpolated: the 4th derivative of 1 ms samples of a
    crane move is within 1e-6 of its peak (it was off by 14 m/s^4 where the peak is 0.46)."""
    motion = RestToRest([0, 0, -4], [3, 2, -2], 0.0, 5.0)
    t = 1e-3 * np.arange(5001)
    traj = Sampled(t, motion.derivative(t, 0), motion.derivative(t, 1), motion.derivative(t, 2))
    tt = np.linspace(0.0, 5.0, 9973)
    d4 = motion.derivative(tt, 4)
    assert np.max(np.abs(traj.derivative(tt, 4) - d4)) <= 1e-6 * np.max(np.abs(d4))


# --- vehicles: the sampled motion against the same motion given analytically ----------------

def analytic_and_sampled(system, motion, spacing, dt=10e-3):
    """The solutions of the motion as a function and as samples ``spacing`` apart."""
    t = spacing * np.arange(int(round(motion.t_end / spacing)) + 1)
    traj = Sampled(t, motion.derivative(t, 0), motion.derivative(t, 1), motion.derivative(t, 2))
    p = Problem(get_model(system))
    a, b = solve(p, motion, Options(dt=dt)), solve(p, traj, Options(dt=dt))
    assert a.success and b.success, (a.message, b.message)
    return a, b


@pytest.mark.parametrize('spacing', (1e-3, 20e-3), ids=('samples1ms', 'samples20ms'))
def test_a_ship_lane_change_from_samples_gives_the_analytic_inputs(spacing):
    a, b = analytic_and_sampled('ship', LaneChange(), spacing)
    peak = np.max(np.abs(a.u), axis=0)
    assert np.max(np.abs(a.u - b.u) / peak) <= FLOOR


@pytest.mark.parametrize('spacing', (1e-3, 20e-3), ids=('samples1ms', 'samples20ms'))
def test_an_aircraft_climb_from_samples_gives_the_analytic_inputs(spacing):
    a, b = analytic_and_sampled('aircraft', Climb(), spacing)
    # aileron and rudder stay 0 in a straight climb: compared with the elevator's scale
    peak = np.maximum(np.max(np.abs(a.u), axis=0), [0.03, 0.03, 0.03, 1.0])
    assert np.max(np.abs(a.u - b.u) / peak) <= FLOOR


# --- angles and goals ---------------------------------------------------------------------------

def test_a_model_file_without_a_nominal_rests_with_its_swing_nearest_zero(tmp_path):
    doc = yaml.safe_load((config_dir() / 'models' / 'planar_crane.yaml').read_text())
    del doc['nominal'], doc['start']
    path = tmp_path / 'crane.yaml'
    path.write_text(yaml.safe_dump(doc))
    model = load_model_file(str(path))
    p = Problem(model)
    q, v, u = steady_state(p, np.array([1.0, -3.0]), np.zeros(2))
    swing = model.q_names.index('swing')
    assert abs(q[swing]) <= 1e-9
    assert np.allclose(p.Phi(q), [1.0, -3.0], atol=1e-12)


def test_an_angle_found_by_a_rest_search_is_wrapped_nearest_its_guess():
    p = Problem(get_model('rotary_crane'))
    q, _, _ = steady_state(p, np.array([-3.0, 0.1, -2.0]), np.zeros(3),
                           guess_q=np.array([3.1 + 6 * math.pi, 3.0, 2.0, 0.0, 0.0]))
    nominal_phi = math.atan2(0.1, -3.0)
    assert -math.pi < q[0] - nominal_phi <= math.pi
    assert np.allclose(p.Phi(q), [-3.0, 0.1, -2.0], atol=1e-12)


def dense_and_sparse_goals():
    """A move through three points with velocities and accelerations, and the same motion
    sampled every 1 ms (the curve the three points define)."""
    t = np.array([0.5, 2.0, 3.5])
    y = np.array([[0.0, 0.0, -1.0], [1.0, 0.5, -1.5], [2.0, 0.5, -1.0]])
    yd = np.array([[0.0, 0.0, 0.0], [0.8, 0.2, 0.0], [0.0, 0.0, 0.0]])
    ydd = np.zeros_like(y)
    shape = Sampled(t, y, yd, ydd)
    td = 0.5 + 1e-3 * np.arange(3001)
    names = get_model('overhead_crane').output_names
    sparse = Goal(names=names, time_from_start=t, positions=y, velocities=yd,
                  accelerations=ydd, start=0.0)
    dense = Goal(names=names, time_from_start=td, positions=shape.derivative(td, 0),
                 velocities=shape.derivative(td, 1), accelerations=shape.derivative(td, 2),
                 start=0.0)
    return sparse, dense


def planned_inputs(goal):
    p = Problem(get_model('overhead_crane'))
    planner = Planner(p, PlannerConfig(horizon=5.0), t_now=0.0, start_outputs=[0, 0, -1.0])
    planner.submit(goal, 0.0)
    ks, rows = planner.window(0.0)
    return rows[:, p.sym.layout.u]


def test_a_goal_of_dense_points_gives_the_controls_of_the_few_points_it_samples():
    sparse, dense = dense_and_sparse_goals()
    a, b = planned_inputs(sparse), planned_inputs(dense)
    peak = np.max(np.abs(a), axis=0)
    assert np.max(np.abs(a - b) / peak) <= FLOOR


@pytest.mark.parametrize('f, d4, bound', [
    # measured 7.8e-6 (was 1.7e2 near the ends with np.gradient's guesses)
    (lambda t: 0.5 * np.sin(t), lambda t: 0.5 * np.sin(t), 2.5e-5),
    # far from 0, fast, with a drift: measured 5.4e-4 of a 4.8 peak (was 5.5e3)
    (lambda t: 4.0 + 0.3 * np.cos(2 * t) + 0.1 * t, lambda t: 4.8 * np.cos(2 * t), 1.6e-3),
], ids=['sin', 'offset_cos'])
def test_positions_only_1_ms_apart_from_motion_give_the_4th_derivative(f, d4, bound):
    t = 1e-3 * np.arange(1001)
    traj = Sampled(t, f(t))
    tt = np.linspace(0.0, 1.0, 2001)
    assert np.max(np.abs(traj.derivative(tt, 4)[:, 0] - d4(tt))) <= bound


@pytest.mark.parametrize('name, measured', [
    ('two_mass_in_motion', 2.5e-6), ('elastic_link_stiff_in_motion', 4.0e-7),
    ('overhead_crane_heavy_in_motion', 1.5e-6), ('rotary_crane_slewing_in_motion', 5.2e-7)])
@pytest.mark.parametrize('spacing', [1e-3, 2e-3], ids=['1ms', '2ms'])
def test_positions_only_densely_sampled_from_motion_give_the_inputs_from_the_first_row(
        name, measured, spacing):
    """Every system's motion under way at the first sample, positions alone every 1 ms and
    2 ms (measured at 1 ms; with np.gradient's first guesses: 1.12 (crane), 14 (two_mass),
    no start (both cranes at 1 ms))."""
    err = positions_only(name, spacing)
    assert np.max(err[:10]) <= 3 * measured
    assert np.max(err) <= 3 * measured


@pytest.mark.parametrize('name, coarse_step, coarse_samples', [
    # measured: 1 ms samples at dt = 10 ms; 20 ms samples at dt = 1 ms (interpolation of
    # positions alone 20 ms apart: their 4th derivative is what limits)
    ('two_mass_in_motion', 2.4e-6, 7.7e-5), ('elastic_link_stiff_in_motion', 6.3e-7, 2.1e-5),
    ('overhead_crane_heavy_in_motion', 2.2e-6, 9.5e-5),
    ('rotary_crane_slewing_in_motion', 9.0e-7, 2.6e-5)])
def test_positions_only_from_motion_at_steps_coarser_and_finer_than_the_samples(
        name, coarse_step, coarse_samples):
    assert np.max(positions_only(name, 1e-3, dt=10e-3)) <= 3 * coarse_step
    assert np.max(positions_only(name, 20e-3, dt=1e-3)) <= 3 * coarse_samples
