"""The two cranes (doc/models.md, overhead_crane and rotary_crane): their structure, the closed form, first-order
convergence, a forward simulation, the consistent start, and the motions they cannot do."""
import csv
import functools
import os
import re
import subprocess

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from conftest import VENV_BIN
from helpers import Sinusoid, fitted_order, rel_max_error
import crane_energies
import flat_cranes
from ul_inverse.core.analysis import analyze_states
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.projection import solve_projection
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import Hold, Piecewise, RestToRest

G = 9.81
CLI = os.path.join(VENV_BIN, 'ul-inverse')
ORACLE = {'overhead_crane': flat_cranes.overhead_crane, 'rotary_crane': flat_cranes.rotary_crane}
HEAVY_OVERHEAD = (('m_g', 300.0), ('m_t', 40.0), ('m', 500.0), ('J_w', 0.5), ('rho', 0.2))
LIGHT_ROTARY = (('J_b', 200.0), ('m_t', 30.0), ('m', 250.0), ('J_w', 0.3), ('rho', 0.15))

# name: (system, payload motion [x, y, z], parameters)
MOTIONS = {
    'overhead_hoisting_rest_to_rest':
        ('overhead_crane', RestToRest([0, 0, -4], [3, 2, -2], 0.0, 5.0), ()),
    'overhead_lowering_heavy_payload':
        ('overhead_crane', RestToRest([1, -1, -2], [-2, 1, -6], 0.0, 4.0), HEAVY_OVERHEAD),
    'overhead_swinging_in_motion':
        ('overhead_crane', Sinusoid(c=[0.5, 0.2, -4], b=[0.3, -0.2, 0.0], a=[1.0, 0.6, 0.8],
                                    w=[0.9, 1.3, 0.7], phi=[0.0, 0.5, 1.0], t_end=6.0), ()),
    'overhead_hoisting_from_motion':
        ('overhead_crane', Sampled([0, 4], [[0, 0, -5], [3, 1, -2]], [[0.5, -0.3, 0.4], [0, 0, 0]],
                                   [[0.1, 0.2, -0.1], [0, 0, 0]]), HEAVY_OVERHEAD),
    'rotary_hoisting_rest_to_rest':
        ('rotary_crane', RestToRest([4, 1, -4], [2, 4, -2], 0.0, 5.0), ()),
    'rotary_lowering_light_jib':
        ('rotary_crane', RestToRest([3, -2, -2], [-1, 5, -6], 0.0, 6.0), LIGHT_ROTARY),
    'rotary_slewing_in_motion':
        ('rotary_crane', Sinusoid(c=[4, 1, -4], b=[0.0, 0.0, 0.1], a=[1.0, 1.0, 0.8],
                                  w=[0.6, 0.8, 0.7], phi=[0.0, 0.5, 1.0], t_end=6.0), ()),
    'rotary_lowering_from_motion':
        ('rotary_crane', Sampled([0, 4], [[4, 1, -3], [1, 3, -5]], [[0.3, 0.4, -0.4], [0, 0, 0]],
                                 [[0.1, 0.2, -0.1], [0, 0, 0]]), ()),
}
DTS = (4e-3, 2e-3, 1e-3)


@functools.lru_cache(maxsize=None)
def problem(system, params=()):
    return Problem(get_model(system), dict(params))


@functools.lru_cache(maxsize=None)
def solved(name, dt=1e-3):
    system, motion, params = MOTIONS[name]
    result = solve(problem(system, params), motion, Options(dt=dt, method='euler'))
    assert result.success, result.message
    return result


def closed_form(name, t):
    system, motion, params = MOTIONS[name]
    return closed_form_of(motion, system, t, params)


def closed_form_of(motion, system, t, params=()):
    return ORACLE[system](motion, t, dict(params))


@pytest.mark.parametrize('name', ['overhead_hoisting_rest_to_rest', 'rotary_hoisting_rest_to_rest'])
def test_each_crane_is_n5_m3_k2_with_rank_5_and_p_1_a_mixed_realization(name):
    result = solved(name, 4e-3)
    system = MOTIONS[name][0]
    s = analyze_states(problem(system), result.q[::25], result.v[::25], result.u[::25])
    assert (s.n, s.m, s.k, s.rank_CB, s.p, s.realization) == (5, 3, 2, 5, 1, 'mixed')
    assert s.p_range == (1, 1) and s.rank_CB_range == (5, 5) and s.samples > 40
    assert s.notes == []


@pytest.mark.parametrize('name', MOTIONS)
def test_the_coordinates_are_the_closed_form_to_newton_accuracy(name):
    result = solved(name)
    assert np.max(np.abs(result.q - closed_form(name, result.t).q)) <= 1e-8


# max |u - exact| / max |exact| of [F1 or Mb, F2 or F, Mw] at 1 ms (backward Euler), as
# measured; the bound is 3x. Mw is exact to ~1e-6 of its size, so a drum inertia dropped
# (J_w l''/rho, ~0.5 % of Mw) or any payload-mass error shows there.
MEASURED_U_ERROR = {
    'overhead_hoisting_rest_to_rest': (3.8e-3, 5.1e-4, 1.6e-6),
    'overhead_lowering_heavy_payload': (8.2e-3, 1.3e-3, 5.3e-6),
    'overhead_swinging_in_motion': (4.4e-4, 6.2e-5, 5.4e-7),
    'overhead_hoisting_from_motion': (4.8e-3, 6.9e-4, 7.2e-7),
    'rotary_hoisting_rest_to_rest': (1.7e-3, 4.5e-4, 1.6e-6),
    'rotary_lowering_light_jib': (1.5e-3, 5.9e-4, 2.3e-6),
    'rotary_slewing_in_motion': (1.3e-4, 6.8e-5, 1.1e-7),
    'rotary_lowering_from_motion': (6.7e-3, 5.7e-4, 7.0e-6),
}


@pytest.mark.parametrize('name', MOTIONS)
def test_the_inputs_are_within_3x_the_measured_error_of_the_closed_form_at_1_ms(name):
    result = solved(name)
    error = rel_max_error(result.u, closed_form(name, result.t).u)
    assert np.all(error <= 3 * np.array(MEASURED_U_ERROR[name])), error


@pytest.mark.parametrize('name', MOTIONS)
def test_the_inputs_and_velocities_converge_with_order_one(name):
    common = np.round(np.arange(0.0, 4.0 + 1e-9, DTS[0]), 9)     # times on every grid
    eu, ev = [], []
    for dt in DTS:
        result = solved(name, dt)
        rows = np.searchsorted(np.round(result.t, 9), common)
        exact = closed_form(name, result.t[rows])
        eu.append(rel_max_error(result.u[rows], exact.u))
        ev.append(np.max(np.abs(result.v[rows] - exact.v)))
    orders = [fitted_order(DTS, np.array(eu)[:, j]) for j in range(3)]
    assert all(0.9 <= p <= 1.1 for p in orders), orders
    assert 0.9 <= fitted_order(DTS, ev) <= 1.1



@pytest.mark.parametrize('name', MOTIONS)
def test_newton_needs_at_most_three_iterations_a_step(name):
    result = solved(name)
    assert result.iterations.max() <= 3
    assert result.counters.newton_iterations <= 2.5 * result.counters.steps


def forward_simulate(system, params, result, duration):
    """Integrate q' = v, M v' = Q from the solution's first state with u_d interpolated, on
    the cranes' energies transcribed in crane_energies.py (no code shared with the model);
    return the times and the payload positions."""
    crane = crane_energies.Crane(system, dict(params))
    u_of_t = CubicSpline(result.t, result.u)

    def rhs(t, x):
        return np.concatenate([x[5:], crane.accel(x[:5], x[5:], u_of_t(t))])

    t_end = result.t[0] + duration
    sol = solve_ivp(rhs, (result.t[0], t_end), np.concatenate([result.q[0], result.v[0]]),
                    method='DOP853', rtol=1e-8, atol=1e-8, dense_output=True)
    assert sol.success, sol.message
    t = np.linspace(result.t[0], t_end, 301)
    return t, np.array([crane.payload(sol.sol(ti)[:5]) for ti in t])


@pytest.mark.parametrize('name', ['overhead_hoisting_rest_to_rest', 'overhead_swinging_in_motion',
                                  'rotary_lowering_light_jib', 'rotary_lowering_from_motion'])
def test_the_computed_inputs_drive_the_payload_along_the_path_within_2_mm(name):
    system, motion, params = MOTIONS[name]
    t, y = forward_simulate(system, params, solved(name), 3.0)
    # measured 0.67-0.74 mm for the four motions (backward Euler's O(dt) inputs, dt = 1 ms)
    assert np.max(np.abs(y - motion.derivative(t, 0))) <= 2e-3


@pytest.mark.parametrize('system', ['overhead_crane', 'rotary_crane'])
def test_the_multiplier_form_gives_the_projection_form_solution(system):
    start = [0.5, 0.2, -4] if system == 'overhead_crane' else [4, 1, -4]
    motion = RestToRest(start, [start[0] - 1, start[1] + 1, -3], 0.0, 3.0)
    options = Options(dt=4e-3)
    a = solve(problem(system), motion, options)
    b, _ = solve_projection(problem(system), motion, options)
    assert a.success and b.success
    assert np.max(np.abs(a.q - b.q)) <= 1e-10
    assert np.all(rel_max_error(a.u, b.u) <= 1e-6)


@pytest.mark.parametrize('system', ['overhead_crane', 'rotary_crane'])
def test_the_model_is_the_energies_of_the_document(system):
    """M and M^-1 Q against crane_energies.py (T, V from doc/models.md, Lagrange's
    equations formed numerically) at random states and non-default parameters; measured
    1e-9 relative (the central differences there)."""
    params = dict(HEAVY_OVERHEAD if system == 'overhead_crane' else LIGHT_ROTARY)
    pr, crane = problem(system, tuple(params.items())), crane_energies.Crane(system, params)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.r_[rng.normal(), 2 + 3 * rng.random(), 1 + 4 * rng.random(),
                  0.4 * rng.normal(size=2)]
        v, u = rng.normal(size=5), 300 * rng.normal(size=3)
        M = pr.M(q)
        np.testing.assert_allclose(M, crane.mass_matrix(q), rtol=0, atol=1e-10 * np.abs(M).max())
        a = pr.accel(q, v, u)
        np.testing.assert_allclose(a, crane.accel(q, v, u), rtol=0, atol=1e-7 * np.abs(a).max())


# --- the consistent start ----------------------------------------------------------------

@pytest.mark.parametrize('system, y0, q0', [
    ('overhead_crane', [0.5, 0.2, -4.0], [0.5, 0.2, 4.0, 0.0, 0.0]),
    ('rotary_crane', [4.0, 1.0, -4.0], [np.arctan2(1, 4), np.hypot(4, 1), 4.0, 0.0, 0.0]),
])
def test_a_start_at_rest_is_the_static_equilibrium_with_the_rope_vertical(system, y0, q0):
    motion = Piecewise([Hold(y0, 0.0, 0.5), RestToRest(y0, [1.0, 2.0, -3.0], 0.5, 2.0)], [0.0, 0.5])
    result = solve(problem(system), motion, Options(dt=1e-3))
    assert result.success, result.message
    hanging = 0.1 * 100.0 * G      # Mw = rho m g holds the payload
    assert np.max(np.abs(result.q[0] - q0)) <= 1e-10
    assert np.max(np.abs(result.v[0])) == 0.0
    assert np.max(np.abs(result.u[0] - [0.0, 0.0, hanging])) <= 1e-9 * hanging
    # and it stays there until the move starts (to the Newton tolerance of u, atol / h^2)
    assert np.max(np.abs(result.u[:500] - [0.0, 0.0, hanging])) <= 1e-6 * hanging


@pytest.mark.parametrize('name', ['overhead_swinging_in_motion', 'overhead_hoisting_from_motion',
                                  'rotary_slewing_in_motion', 'rotary_lowering_from_motion'])
def test_a_start_in_motion_begins_on_the_closed_form_without_a_jump(name):
    result = solved(name)
    exact = closed_form(name, result.t)
    peak = np.max(np.abs(exact.u), axis=0)
    assert np.max(np.abs(result.q[0] - exact.q[0])) <= 1e-8
    assert np.all(np.abs(result.u[0] - exact.u[0]) / peak <= 0.01)
    # the first step changes u as the motion does: no start-up jump
    first_step = (result.u[1] - result.u[0]) - (exact.u[1] - exact.u[0])
    assert np.all(np.abs(first_step) / peak <= 1e-3)


# --- motions the cranes cannot do --------------------------------------------------------

def first_grid_time(t, bad):
    return float(t[np.argmax(bad)])


def drop(y0, depth, hold=0.5, duration=1.0):
    """At rest, then lowered by ``depth`` so fast that z'' passes -g."""
    y1 = [y0[0], y0[1], y0[2] - depth]
    return Piecewise([Hold(y0, 0.0, hold), RestToRest(y0, y1, hold, duration)], [0.0, hold])


@pytest.mark.parametrize('system, y0', [('overhead_crane', [0.5, 0.2, -2.0]),
                                        ('rotary_crane', [4.0, 1.0, -2.0])])
def test_a_payload_dropped_faster_than_gravity_is_refused_as_a_slack_rope(system, y0):
    motion, dt = drop(y0, 8.0), 1e-3
    result = solve(problem(system), motion, Options(dt=dt))
    grid = dt * np.arange(1, 1500)
    expected = first_grid_time(grid, motion.derivative(grid, 2)[:, 2] < -G)
    assert result.status == 'infeasible'
    assert result.t_fail == pytest.approx(expected, abs=1e-9)
    assert result.t[-1] < result.t_fail
    found = re.fullmatch(r"infeasible at t=0\.5\d* s: slack rope: the rope tension is not "
                         r"positive \(the payload would need z'' <= -g\) \(the motion's "
                         r"z'' \+ g = (-[0-9.e-]+)\)", result.message)
    assert found, result.message
    # the margin on the motion itself, before the solve: z'' + g at that time
    w_z = motion.derivative(np.array([result.t_fail]), 2)[0, 2] + G
    assert float(found.group(1)) == pytest.approx(w_z, rel=1e-3)


@pytest.mark.parametrize('system, y0', [('overhead_crane', [1.0, 0.0, -2.0]),
                                        ('rotary_crane', [4.0, 1.0, -2.0])])
def test_a_payload_lifted_above_the_trolley_is_refused_for_its_rope_length(system, y0):
    motion, dt = RestToRest(y0, [y0[0], y0[1], 1.0], 0.0, 3.0), 1e-3
    result = solve(problem(system), motion, Options(dt=dt))
    grid = dt * np.arange(1, 3000)
    expected = first_grid_time(grid, motion.derivative(grid, 0)[:, 2] > 0)
    assert result.status == 'infeasible'
    assert result.t_fail == pytest.approx(expected, abs=1e-9)
    found = re.fullmatch(r"infeasible at t=1\.7\d* s: rope length not positive: .* "
                         r"\(the motion's -z = (-[0-9.e-]+)\)", result.message)
    assert found, result.message
    z = motion.derivative(np.array([result.t_fail]), 0)[0, 2]
    assert float(found.group(1)) == pytest.approx(-z, rel=1e-3)


def test_a_rotary_trolley_driven_through_the_mast_is_refused():
    motion, dt = RestToRest([4.0, 0.0, -4.0], [-3.0, 0.0, -4.0], 0.0, 5.0), 1e-3
    result = solve(problem('rotary_crane'), motion, Options(dt=dt))
    # the suspension point P = r - z w / w_z, w = r'' + g e_z; on the x axis s = P_x
    grid = dt * np.arange(1, 5000)
    r, w = motion.derivative(grid, 0), motion.derivative(grid, 2) + [0.0, 0.0, G]
    expected = first_grid_time(grid, r[:, 0] - r[:, 2] * w[:, 0] / w[:, 2] < 0)
    assert result.status == 'infeasible'
    assert result.t_fail == pytest.approx(expected, abs=1e-9)
    assert re.match(r'infeasible at t=2\.8\d* s: trolley at the mast: the trolley radius is not '
                    r'positive .* \(trolley_radius = -', result.message)


def test_a_vertical_drop_from_t0_is_refused_as_a_slack_rope():
    motion, dt = RestToRest([4.0, 1.0, -2.0], [4.0, 1.0, -10.0], 0.0, 1.0), 1e-3
    result = solve(problem('rotary_crane'), motion, Options(dt=dt))
    grid = dt * np.arange(1, 1000)
    expected = first_grid_time(grid, motion.derivative(grid, 2)[:, 2] < -G)
    assert result.status == 'infeasible' and 'slack rope' in result.message
    assert result.t_fail == pytest.approx(expected, abs=1e-9)


SIDEWAYS_DROP = RestToRest([0.0, 0.0, -2.0], [3.0, 1.0, -10.0], 0.0, 1.2)


def test_a_fast_drop_with_a_sideways_move_is_refused_as_a_slack_rope_where_newton_stops():
    """doc/cranes.md, limits of the margins: as z'' -> -g the rope turns horizontal and
    l = -z |w| / w_z grows without bound; Newton fails just before the tension could
    change sign. The motion's own margin (z'' + g > 0, checked before the solve) names the
    cause at its exact time; the message says where the solve stopped on the way."""
    motion, dt = SIDEWAYS_DROP, 1e-3
    result = solve(problem('overhead_crane'), motion, Options(dt=dt))
    grid = dt * np.arange(1, 1200)
    w_z = motion.derivative(grid, 2)[:, 2] + G
    slack = first_grid_time(grid, w_z <= 0.0)           # 0.130 s
    assert result.status == 'infeasible'
    found = re.fullmatch(r"infeasible at t=(0\.1\d+) s: slack rope: the rope tension is not "
                         r"positive \(the payload would need z'' <= -g\) \(the motion's z'' "
                         r"\+ g = -[0-9.e-]+\); the solve stopped before it: failed at "
                         r"t=(0\.1\d+) s: Newton did not converge", result.message)
    assert found, result.message
    assert float(found.group(1)) == pytest.approx(slack, abs=1e-9)
    # measured t_fail = 0.124 s, 6 steps before; l there 5.5 m and growing (2.2 m at 0.1 s)
    assert float(found.group(2)) == pytest.approx(result.t_fail, abs=1e-9)
    assert slack - 0.02 <= result.t_fail < slack
    exact = closed_form_of(SIDEWAYS_DROP, 'overhead_crane', result.t)
    assert np.max(np.abs(result.q - exact.q)) <= 1e-8      # measured 6.9e-11
    assert result.q[-1, 2] > 5.0


def write_samples(path, motion, t):
    """A trajectory file with the columns t, x, y, z, x_dot, ..., z_ddot."""
    names = ['x', 'y', 'z']
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['t'] + names + [n + '_dot' for n in names] + [n + '_ddot' for n in names])
        for row in np.column_stack([t] + [motion.derivative(t, k) for k in range(3)]):
            w.writerow([repr(float(x)) for x in row])
    return str(path)


@pytest.mark.parametrize('system, motion, reason, t_expected', [
    ('overhead_crane', drop([0.5, 0.2, -2.0], 8.0), 'slack rope', 0.5 + 0.093),
    ('rotary_crane', RestToRest([4.0, 1.0, -2.0], [4.0, 1.0, 1.0], 0.0, 3.0),
     'rope length not positive', 1.709),
    ('rotary_crane', RestToRest([4.0, 0.0, -4.0], [-3.0, 0.0, -4.0], 0.0, 5.0),
     'trolley at the mast', 2.802),
], ids=['slack_rope', 'rope_length', 'trolley_at_mast'])
def test_the_command_line_refuses_an_infeasible_motion_in_one_line(tmp_path, system, motion,
                                                                   reason, t_expected):
    path = write_samples(tmp_path / 'bad.csv', motion, np.linspace(0.0, motion.t_end, 101))
    out = tmp_path / 'out.csv'
    proc = subprocess.run([CLI, 'solve', system, '--trajectory', path, '--out', str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    found = re.match(rf'ul-inverse: infeasible at t=([0-9.]+) s: {reason}', lines[0])
    assert found, lines[0]
    assert float(found.group(1)) == pytest.approx(t_expected, abs=0.02)
    assert not out.exists() and (tmp_path / 'out.partial.csv').exists()


@pytest.mark.parametrize('z, reason', [(0.0, 'rope length not positive'),
                                       (1.0, 'rope length not positive')])
def test_a_payload_held_at_or_above_the_rails_is_refused_at_the_start(tmp_path, z, reason):
    path = tmp_path / 'held.csv'
    path.write_text(f't,x,y,z\n0,0,0,{z}\n1,0,0,{z}\n')
    proc = subprocess.run([CLI, 'solve', 'overhead_crane', '--trajectory', str(path),
                           '--out', str(tmp_path / 'out.csv')], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'infeasible at t=0 s' in lines[0] and reason in lines[0]
    assert not list(tmp_path.glob('out*'))
