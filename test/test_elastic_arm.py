"""elastic_arm: one link against its closed form, two links through a forward simulation."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from helpers import Sinusoid, derivs, fitted_order, rel_max_error
import flat
from ul_inverse.core.analysis import analyze_states
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

ONE = dict(I=1.0, MgL=10.0, J=1.0, K=100.0)
ONE_STIFF = dict(I=0.5, MgL=4.0, J=0.2, K=400.0)
MOTIONS = {
    'rest_to_rest': RestToRest([0.0], [1.2], 0.0, 2.0),
    'in_motion': Sinusoid(c=[0.3], b=[0.5], a=[0.4], w=[3.0], phi=[1.0], t_end=3.0),
    'from_hanging_offset': RestToRest([0.5], [-0.7], 0.0, 1.5),
}


def one_link(params):
    return Problem(get_model('elastic_arm', {'links': 1}), params)


# max |tau1 - exact| / max |exact| at 1 ms (backward Euler), as measured; the bound is 3x
MEASURED_TAU_ERROR = {
    ('rest_to_rest', 'benchmark'): 1.2e-3, ('in_motion', 'benchmark'): 7.8e-4,
    ('from_hanging_offset', 'benchmark'): 3.7e-3, ('rest_to_rest', 'stiff'): 6.3e-4,
    ('in_motion', 'stiff'): 4.0e-4, ('from_hanging_offset', 'stiff'): 2.1e-3}


@pytest.mark.parametrize('params', ['benchmark', 'stiff'])
@pytest.mark.parametrize('name', MOTIONS)
def test_one_link_matches_the_closed_form(name, params):
    motion, values = MOTIONS[name], dict(benchmark=ONE, stiff=ONE_STIFF)[params]
    result = solve(one_link(values), motion, Options(dt=1e-3, method='euler'))
    assert result.success, result.message
    q, v, u = flat.elastic_arm_1(derivs(motion, result.t)[..., 0], **values)
    assert np.max(np.abs(result.q - q)) <= 1e-9          # measured 2.2e-16
    assert rel_max_error(result.u, u)[0] <= 3 * MEASURED_TAU_ERROR[name, params]


@pytest.mark.parametrize('name', ['rest_to_rest', 'in_motion'])
def test_one_link_backward_euler_is_first_order(name):
    motion, dts = MOTIONS[name], [4e-3, 2e-3, 1e-3]
    eu, ev = [], []
    for dt in dts:
        result = solve(one_link(ONE), motion, Options(dt=dt, method='euler'))
        q, v, u = flat.elastic_arm_1(derivs(motion, result.t)[..., 0], **ONE)
        eu.append(np.max(np.abs(result.u - u)))
        ev.append(np.max(np.abs(result.v - v)))
    assert 0.9 <= fitted_order(dts, eu) <= 1.1
    assert 0.9 <= fitted_order(dts, ev) <= 1.1


def forward_simulate(problem, result, duration):
    """Integrate M v' = Q from the solution's initial state with u_d interpolated."""
    n = problem.model.n
    u_of_t = CubicSpline(result.t, result.u)

    def rhs(t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([problem.A(q) @ v, problem.accel(q, v, u_of_t(t))])

    x0 = np.concatenate([result.q[0], result.v[0]])
    t_eval = result.t[result.t <= duration]
    return solve_ivp(rhs, (0.0, duration), x0, method='DOP853', t_eval=t_eval,
                     rtol=1e-10, atol=1e-12)


HANGING = -np.pi / 2      # q1 from the horizontal: the arm hanging down


@pytest.mark.parametrize('motion', [
    RestToRest([HANGING, 0.0], [HANGING + 0.8, -0.6], 0.0, 2.0),
    Sinusoid(c=[HANGING, -0.3], b=[0.2, 0.1], a=[0.3, 0.4], w=[2.0, 2.5], phi=[0.0, 1.0]),
], ids=['rest_to_rest', 'in_motion'])
def test_two_links_follow_when_the_inputs_drive_a_forward_simulation(motion):
    problem = Problem(get_model('elastic_arm'))
    result = solve(problem, motion, Options(dt=1e-3, method='euler'))
    assert result.success, result.message
    sim = forward_simulate(problem, result, 3.0)
    assert sim.success
    assert np.max(np.abs(sim.y[:2].T - motion.derivative(sim.t, 0))) <= 1e-3


# max |tau - exact| / max |exact| per input at 1 ms against the closed form, as measured
MEASURED_TWO_LINK = {('rest_to_rest', 'euler'): (6.8e-5, 6.4e-4),
                     ('rest_to_rest', 'bdf4'): (1.2e-9, 1.9e-8),
                     ('in_motion', 'euler'): (1.6e-5, 1.1e-4),
                     ('in_motion', 'bdf4'): (5.0e-10, 1.1e-9)}


@pytest.mark.parametrize('method', ['euler', 'bdf4'])
@pytest.mark.parametrize('name', ['rest_to_rest', 'in_motion'])
def test_two_links_match_the_closed_form_of_the_link_torques_and_springs(name, method):
    """flat.elastic_arm_2: the textbook two-link torques, theta = q + tau_link / K."""
    motion = {'rest_to_rest': RestToRest([HANGING, 0.0], [HANGING + 0.8, -0.6], 0.0, 2.0),
              'in_motion': Sinusoid(c=[0.2, -0.3], b=[0.2, 0.1], a=[0.3, 0.4], w=[2.0, 2.5],
                                    phi=[0.0, 1.0])}[name]
    result = solve(Problem(get_model('elastic_arm')), motion, Options(dt=1e-3, method=method))
    assert result.success, result.message
    q, v, u = flat.elastic_arm_2(derivs(motion, result.t))
    # theta: measured 8.0e-7 rad (euler, O(dt)), 2.4e-14 (bdf4)
    assert np.max(np.abs(result.q - q)) <= {'euler': 2.5e-6, 'bdf4': 1e-12}[method]
    assert np.all(rel_max_error(result.u, u) <= 3 * np.array(MEASURED_TWO_LINK[name, method]))


def test_near_the_unstable_horizontal_the_higher_order_inputs_still_hold_the_links():
    """Open loop the horizontal arm falls away from any small input error (exponentially):
    backward Euler's O(dt) inputs leave it ~1e-2 rad off after 3 s, BDF4's within 1e-6."""
    motion = Sinusoid(c=[0.2, -0.3], b=[0.2, 0.1], a=[0.3, 0.4], w=[2.0, 2.5], phi=[0.0, 1.0])
    problem = Problem(get_model('elastic_arm'))
    result = solve(problem, motion, Options(dt=1e-3, method='bdf4'))
    assert result.success, result.message
    sim = forward_simulate(problem, result, 3.0)
    assert np.max(np.abs(sim.y[:2].T - motion.derivative(sim.t, 0))) <= 1e-6


def test_two_link_structure_is_tangent():
    problem = Problem(get_model('elastic_arm'))
    result = solve(problem, RestToRest([0.0, 0.0], [0.8, -0.6], 0.0, 2.0), Options(dt=0.01))
    s = analyze_states(problem, result.q, result.v, result.u)
    assert (s.n, s.m, s.k, s.p, s.rank_CB, s.realization) == (4, 2, 2, 0, 4, 'tangent')
    assert s.p_range == (0, 0) and s.samples == len(result.t)
