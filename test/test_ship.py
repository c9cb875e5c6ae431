"""The ship (doc/models.md, ship): its equations against an independent transcription, the
structure for the default output point and for the CG, the solution against the model's
equations, an open-loop forward simulation, the rudder limit and the start in motion."""
import functools
import math
import os
import subprocess

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from conftest import VENV_BIN
import ship_inverse
from helpers import fitted_order
from ul_inverse.core.analysis import analyze_states
from ul_inverse.core.equilibrium import steady_state
from ul_inverse.core.files import read_params, read_trajectory
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.paths import config_dir

CLI = os.path.join(VENV_BIN, 'ul-inverse')
MODEL = get_model('ship')
DTS = (0.02, 0.01, 0.005)


# --- an independent transcription of doc/models.md, ship (numpy, SI units) ---------------

def clarke(L=50.0, B=7.0, T=5.0, Cb=0.7, rho=1025.0, T_surge=50.0):
    """M, the damping per unit speed N1 (N(U) = U N1, surge apart), Xu, Yd/U^2, Nd/U^2."""
    m = rho * Cb * L * B * T
    S = math.pi * (T / L) ** 2
    k3, k4, k5 = 0.5 * rho * L ** 3, 0.5 * rho * L ** 4, 0.5 * rho * L ** 5
    Yvdot = -S * (1 + 0.16 * Cb * B / T - 5.1 * (B / L) ** 2) * k3
    Yrdot = -S * (0.67 * B / L - 0.0033 * (B / T) ** 2) * k4
    Nvdot = -S * (1.1 * B / L - 0.041 * B / T) * k4
    Nrdot = -S * (1 / 12 + 0.017 * Cb * B / T - 0.33 * B / L) * k5
    Yv = -S * (1 + 0.4 * Cb * B / T) * 0.5 * rho * L ** 2
    Yr = -S * (-0.5 + 2.2 * B / L - 0.08 * B / T) * k3
    Nv = -S * (0.5 + 2.4 * T / L) * k3
    Nr = -S * (0.25 + 0.039 * B / T - 0.56 * B / L) * k4
    Xudot = -0.1 * m
    Iz = m * (0.25 * L) ** 2
    M = np.array([[m - Xudot, 0, 0], [0, m - Yvdot, -Yrdot], [0, -Nvdot, Iz - Nrdot]])
    N1 = np.array([[0, 0, 0], [0, -Yv, -Yr], [0, -Nv, -Nr]])
    Xu = -(m - Xudot) / T_surge
    area, CN = (0.7 * T) ** 2 / 0.7, 6.13 * 0.7 / (0.7 + 2.25)
    Yd = 0.5 * (1 + 0.4) * rho * area * CN
    Nd = 0.5 * (-0.45 * L + 0.4 * -L) * rho * area * CN
    return M, N1, Xu, Yd, Nd


M_REF, N1_REF, XU_REF, YD_REF, ND_REF = clarke()
M_REF_INV = np.linalg.inv(M_REF)


def ship_rhs(x, u):
    """(q', v') of doc/models.md: q' = A v, M v' + N(U) v = tau."""
    psi, v = x[2], x[3:]
    U = max(math.hypot(v[0], v[1]), 0.1)
    c, s = math.cos(psi), math.sin(psi)
    qdot = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    tau = np.array([0.9 * u[1], YD_REF * U ** 2 * u[0], ND_REF * U ** 2 * u[0]])
    damping = U * (N1_REF @ v) + np.array([-XU_REF * v[0], 0, 0])
    return np.concatenate([qdot, M_REF_INV @ (tau - damping)])


def neutral_point_ref(U=3.0):
    a = np.linalg.solve(M_REF[1:, 1:], [YD_REF * U ** 2, ND_REF * U ** 2])
    return -a[0] / a[1]


# --- solutions ----------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def problem(params=()):
    return Problem(MODEL, dict(params))


def example(name):
    return read_trajectory(str(config_dir() / f'{name}.csv'), MODEL.output_names).trajectory()


@functools.lru_cache(maxsize=None)
def solved(name, dt, params=(), method='euler'):
    """The paper's backward Euler unless said otherwise (its errors are the largest)."""
    return solve(problem(params), example(name), Options(dt=dt, method=method))


def turn(duration, U=3.0, t_turn=10.0, t_end=None):
    """A 90 degree turn to starboard at speed U, the course a smoothstep over ``duration``."""
    t_end = t_turn + duration + 10.0 if t_end is None else t_end
    t = np.arange(0.0, t_end + 1e-9, 0.5)
    s9 = np.poly1d([70.0, -315.0, 540.0, -420.0, 126.0, 0, 0, 0, 0, 0])
    tau = lambda s: min(max((s - t_turn) / duration, 0.0), 1.0)
    chi = lambda s: 0.5 * math.pi * s9(tau(s))
    chid = lambda s: 0.5 * math.pi * s9.deriv()(tau(s)) / duration
    sol = solve_ivp(lambda s, p: [U * math.cos(chi(s)), U * math.sin(chi(s))], (0, t_end),
                    [0.0, 0.0], t_eval=t, rtol=1e-12, atol=1e-12, max_step=0.5)
    c, cd = np.array([chi(s) for s in t]), np.array([chid(s) for s in t])
    y = sol.y.T
    yd = U * np.column_stack([np.cos(c), np.sin(c)])
    ydd = U * cd[:, None] * np.column_stack([-np.sin(c), np.cos(c)])
    return Sampled(t, y, yd, ydd)


def internal_slopes(times, q, v, x_P):
    """The largest real part of the independent internal dynamics linearized at each
    solved state: d r / d psi of psi' = r(psi, t) at the default point, the eigenvalues of
    the (psi, r) ODE for an x_P where the rudder moves P sideways."""
    traj, h, out = example('ship_example'), 1e-6, []
    for t, qi, vi in zip(times, q, v):
        if x_P is None:
            xp = ship_inverse.neutral_point()
            rate = lambda psi: ship_inverse.yaw_rate(ship_inverse.C, xp, traj, t, psi)
            out.append((rate(qi[2] + h) - rate(qi[2] - h)) / (2 * h))
        else:
            x0 = np.array([qi[2], vi[2]])
            f = lambda x: np.array([x[1], ship_inverse.rdot_delta(ship_inverse.C, x_P, traj,
                                                                   t, x[0], x[1])[0]])
            J = np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(2)])
            out.append(float(np.max(np.linalg.eigvals(J).real)))
    return out


def sampled_rows(result, count=400):
    return np.unique(np.linspace(1, len(result.t) - 2, count).astype(int))


# --- the model ----------------------------------------------------------------------------

def test_accelerations_match_an_independent_transcription_of_the_model():
    pr = problem()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.normal(size=3)
        v = np.array([rng.uniform(0.5, 6), rng.normal(0, 0.5), rng.normal(0, 0.05)])
        u = np.array([rng.uniform(-0.6, 0.6), rng.uniform(0, 3e5)])
        np.testing.assert_allclose(pr.accel(q, v, u), ship_rhs(np.r_[q, v], u)[3:],
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(pr.A(q) @ v, ship_rhs(np.r_[q, v], u)[:3], rtol=1e-12)


def test_mass_matrix_is_not_symmetric():
    M = problem().M(np.zeros(3))
    assert abs(M[1, 2] - M[2, 1]) > 0.05 * abs(M[1, 2])


@pytest.mark.parametrize('speed', [0.5, 3.0, 8.0])
def test_rudder_alone_makes_no_lateral_acceleration_of_the_default_point(speed):
    pr = problem()
    q, v, u = np.array([0.0, 0.0, 0.3]), np.array([speed, 0.0, 0.0]), np.zeros(2)
    P = pr.C(q) @ np.linalg.solve(pr.M(q), pr.Bt(q, v, u))      # output accel per input
    lateral = np.array([-math.sin(0.3), math.cos(0.3)])
    rudder_scale = np.linalg.norm(np.linalg.solve(pr.M(q), pr.Bt(q, v, u))[:, 0])
    assert abs(lateral @ P[:, 0]) <= 1e-12 * rudder_scale
    assert pr.params['x_P'] == pytest.approx(neutral_point_ref(speed), rel=1e-12)


def test_default_point_follows_the_hull_and_an_explicit_x_P_wins():
    assert MODEL.parameter_values()['x_P'] == pytest.approx(6.526582875611175, rel=1e-12)
    assert MODEL.parameter_values({'x_P': None})['x_P'] == pytest.approx(6.5265828756, rel=1e-9)
    assert MODEL.parameter_values({'x_P': 0})['x_P'] == 0.0
    longer = MODEL.parameter_values({'L': 60.0})['x_P']
    assert longer != pytest.approx(6.5265828756, rel=1e-3)


def test_shipped_parameter_file_gives_the_defaults():
    params = read_params(str(config_dir() / 'ship.yaml'))
    params.pop('system')
    assert problem(tuple(sorted(params.items()))).params == MODEL.parameter_values()


# --- structure ----------------------------------------------------------------------------

def test_default_point_is_the_papers_mixed_realization():
    r = solved('ship_example', 0.01)
    s = analyze_states(problem(), r.q[::50], r.v[::50], r.u[::50])
    assert (s.n, s.m, s.k, s.p, s.rank_CB, s.realization) == (3, 2, 1, 1, 3, 'mixed')
    assert s.p_range == (1, 1)
    # velocity-dependent hull forces leave one slow, decaying mode (heading about P)
    assert s.internal['dimension'] == 1 and s.internal['bounded']
    # the independent inverse (ship_inverse.py) has the internal dynamics psi' = r(psi, t);
    # d r / d psi at the same states: [-0.10543, -0.074169], the analysis [-0.10505,
    # -0.074169] (the low end is where the solved states are O(dt) off)
    slopes = internal_slopes(r.t[::50], r.q[::50], r.v[::50], x_P=None)
    assert s.internal['real_part_range'][1] == pytest.approx(max(slopes), rel=1e-6)
    assert s.internal['real_part_range'][0] == pytest.approx(min(slopes), rel=1e-2)


def test_output_at_the_cg_leaves_unbounded_internal_yaw_dynamics():
    params = (('x_P', 0.0),)
    r = solved('ship_example', 0.01, params)
    s = analyze_states(problem(params), r.q[::50], r.v[::50], r.u[::50])
    assert (s.p, s.realization) == (2, 'orthogonal')
    assert s.internal['free_coordinates'] == ['psi']
    assert s.internal['dimension'] == 2 and not s.internal['bounded']
    # the independent (psi, r) ODE linearized at the same states: largest real part
    # 0.65169, the analysis 0.65071 (measured 1.5e-3 apart: the last states, O(dt) off)
    slopes = internal_slopes(r.t[::50], r.q[::50], r.v[::50], x_P=0.0)
    assert s.internal['real_part_range'][1] == pytest.approx(max(slopes), rel=5e-3)
    assert any('unbounded' in note and 'psi' in note for note in s.notes)
    # the yaw runs away until the rudder cannot follow: infeasible, with the time; the
    # independent inverse first needs more than delta_max at t = 56.30 s on the 10 ms
    # grid, backward Euler (O(dt) off in the unstable yaw) at 56.28 s as measured
    grid = np.arange(50.0, 57.0, 0.01)
    delta = ship_inverse.solve_ship(example('ship_example'), grid, x_P=0.0, t_stop=57.0,
                                    rtol=1e-9)[:, 2]
    expected = grid[np.argmax(np.abs(delta) > problem().params['delta_max'])]
    assert expected == pytest.approx(56.30, abs=1e-6)
    assert r.status == 'infeasible' and r.t_fail == pytest.approx(expected, abs=0.05)


# --- the solution satisfies the model -----------------------------------------------------

@pytest.mark.parametrize('name', ['ship_example', 'ship_turn'])
def test_outputs_follow_the_path_to_newton_tolerance(name):
    r = solved(name, 0.01)
    assert r.success, r.message
    pr = problem()
    y = np.array([pr.Phi(q) for q in r.q[::10]])
    np.testing.assert_allclose(y, example(name).derivative(r.t[::10], 0), rtol=0, atol=1e-8)


def model_residuals(pr, r):
    """max |A v - q'| / max |q'| and max |M v' - Q| / max |M v'| with central differences."""
    i = sampled_rows(r)
    qd = (r.q[i + 1] - r.q[i - 1]) / (2 * r.dt)
    vd = (r.v[i + 1] - r.v[i - 1]) / (2 * r.dt)
    kin = np.array([pr.A(r.q[j]) @ r.v[j] for j in i]) - qd
    inertia = np.array([pr.M(r.q[j]) @ a for j, a in zip(i, vd)])
    dyn = inertia - np.array([pr.Q(r.q[j], r.v[j], r.u[j]) for j in i])
    return np.max(np.abs(kin)) / np.max(np.abs(qd)), np.max(np.abs(dyn)) / np.max(np.abs(inertia))


def test_residuals_of_the_equations_shrink_in_proportion_to_dt():
    res = np.array([model_residuals(problem(), solved('ship_example', dt)) for dt in DTS])
    for j, what in enumerate(("q' = A v", "M v' = Q")):
        order = fitted_order(DTS, res[:, j])
        assert 0.9 < order < 1.1, (what, res[:, j])
    assert res[-1, 0] < 1e-4 and res[-1, 1] < 2e-3     # measured 5.0e-5, 1.05e-3 at 5 ms


# --- forward simulation -------------------------------------------------------------------

@pytest.mark.parametrize('method', ['euler', 'bdf4'])
@pytest.mark.parametrize('name', ['ship_example', 'ship_turn'])
def test_open_loop_forward_simulation_stays_within_3x_the_measured_deviation(name, method):
    r = solved(name, 0.01, method=method)
    u_of_t = CubicSpline(r.t, r.u)       # u_d between the steps (C2: no kinks to resolve)
    sol = solve_ivp(lambda t, x: ship_rhs(x, u_of_t(t)), (r.t[0], r.t[-1]),
                    np.r_[r.q[0], r.v[0]], method='DOP853', rtol=1e-10, atol=1e-10,
                    t_eval=r.t[::100])
    assert sol.success
    x_P = problem().params['x_P']
    P = sol.y[:2].T + x_P * np.column_stack([np.cos(sol.y[2]), np.sin(sol.y[2])])
    deviation = np.linalg.norm(P - example(name).derivative(sol.t, 0), axis=1)
    # measured: euler 0.024 m (example) and 0.14 m (turn), bdf4 3.6e-6 and 9.8e-6 m
    bound = {('ship_example', 'euler'): 0.07, ('ship_turn', 'euler'): 0.4,
             ('ship_example', 'bdf4'): 1e-5, ('ship_turn', 'bdf4'): 3e-5}[name, method]
    assert deviation.max() < bound


# --- feasibility --------------------------------------------------------------------------

def test_a_turn_that_needs_more_rudder_than_the_limit_is_refused_with_the_time():
    traj = turn(20.0)
    r = solve(problem(), traj, Options(dt=0.01))
    assert r.status == 'infeasible'
    # the independent inverse first needs more than delta_max at t = 12.31 s on the grid;
    # the solver refuses there (measured: the same grid time), within a step allowed
    grid = np.arange(10.0, 15.0, 0.01)
    delta = ship_inverse.solve_ship(traj, grid, t_stop=16.0)[:, 2]
    expected = grid[np.argmax(np.abs(delta) > problem().params['delta_max'])]
    assert r.t_fail == pytest.approx(expected, abs=0.01 + 1e-9)
    assert 'rudder' in r.message and f't={r.t_fail:.6g} s' in r.message
    assert np.all(np.abs(r.u[:, 0]) <= problem().params['delta_max'])
    assert r.t[-1] < r.t_fail


def test_the_same_turn_taken_slowly_is_feasible():
    r = solve(problem(), turn(120.0), Options(dt=0.02))
    assert r.success, r.message
    assert np.max(np.abs(r.u[:, 0])) < problem().params['delta_max']


def test_command_line_refuses_the_sharp_turn_in_one_line(tmp_path):
    traj = turn(20.0)
    t = np.arange(0.0, traj.t_end + 1e-9, 0.5)
    path = tmp_path / 'sharp_turn.csv'
    cols = [traj.derivative(t, k) for k in range(3)]
    header = 't,x_P,y_P,x_P_dot,y_P_dot,x_P_ddot,y_P_ddot'
    np.savetxt(path, np.column_stack([t] + cols), delimiter=',', header=header, comments='')
    p = subprocess.run([CLI, 'solve', 'ship', '--trajectory', str(path), '--dt', '0.01',
                        '--out', str(tmp_path / 'out.csv')], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and 'infeasible at t=' in lines[0] and 'rudder' in lines[0]


# --- the start in motion ------------------------------------------------------------------

@pytest.mark.parametrize('course', [0.0, math.pi / 2, 2.5, -2.0])
def test_start_in_motion_is_the_straight_run_along_the_path(course):
    pr = problem()
    U = 3.0
    yd = U * np.array([math.cos(course), math.sin(course)])
    q, v, u = steady_state(pr, np.array([10.0, -5.0]), yd)
    assert math.remainder(q[2] - course, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(v, [U, 0.0, 0.0], atol=1e-9)
    thrust = -XU_REF * U / 0.9
    np.testing.assert_allclose(u, [0.0, thrust], atol=1e-6 * thrust)
