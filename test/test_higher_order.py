"""Past the paper: BDF 2..4 on the same index-3 DAE, orders measured against closed forms."""
import numpy as np
import pytest

from helpers import Sinusoid, derivs, fitted_order
from test_cranes import MOTIONS as CRANE_MOTIONS, ORACLE, problem as crane_problem
import flat
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import DEFAULT_METHOD, Options
from ul_inverse.core.trajectory import RestToRest

# step sizes per method: in the asymptotic range and above the rounding floor of u,
# which is ~eps |q| (sum |alpha_j|)^2 / h^2 (about 1e-9 of the peak for BDF4 at 5 ms)
STEPS = {'bdf2': (1e-2, 5e-3, 2.5e-3), 'bdf3': (2e-2, 1e-2, 5e-3), 'bdf4': (4e-2, 2e-2, 1e-2)}
MIN_ORDER = {'bdf2': 1.8, 'bdf3': 2.7, 'bdf4': 3.5}


def closed_form_two_mass(motion, t):
    return flat.two_mass(derivs(motion, t)[..., 0], m1=1.0, m2=1.0, k=100.0, d=0.5)


def closed_form_arm(motion, t):
    return flat.elastic_arm_1(derivs(motion, t)[..., 0], I=1.0, MgL=10.0, J=1.0, K=100.0)


FLAT_CASES = {
    'two_mass_rest_to_rest': ('two_mass', {}, RestToRest([0.0], [1.0], 0.0, 2.0), closed_form_two_mass),
    'two_mass_in_motion': ('two_mass', {}, Sinusoid(c=[0.1], b=[0.3], a=[0.2], w=[2.0], phi=[0.4]), closed_form_two_mass),
    'arm_rest_to_rest': ('elastic_arm', {'links': 1}, RestToRest([0.0], [1.2], 0.0, 2.0), closed_form_arm),
    'arm_from_rest_at_an_angle': ('elastic_arm', {'links': 1}, RestToRest([0.7], [-0.5], 0.0, 1.5), closed_form_arm),
    'arm_in_motion': ('elastic_arm', {'links': 1}, Sinusoid(c=[0.3], b=[0.5], a=[0.4], w=[3.0], phi=[1.0]), closed_form_arm),
}


def errors(result, q, v, u, first=6):
    peak = np.max(np.abs(u), axis=0)
    return (np.max(np.abs(result.u - u) / peak), np.max(np.abs(result.v - v)),
            np.max(np.abs(result.u[:first] - u[:first]) / peak), np.max(np.abs(result.q - q)))


@pytest.mark.parametrize('method', list(STEPS))
@pytest.mark.parametrize('name', FLAT_CASES)
def test_the_order_of_u_and_v_is_the_method_order_from_the_first_step(name, method):
    system, params, motion, oracle = FLAT_CASES[name]
    pr = Problem(get_model(system, params), params)
    eu, ev, efirst = [], [], []
    for dt in STEPS[method]:
        result = solve(pr, motion, Options(dt=dt, method=method))
        assert result.success, result.message
        q, v, u = oracle(motion, result.t)
        a, b, c, dq = errors(result, q, v, u)
        eu.append(a), ev.append(b), efirst.append(c)
        assert dq <= 1e-9
    assert fitted_order(STEPS[method], eu) >= MIN_ORDER[method]
    assert fitted_order(STEPS[method], ev) >= MIN_ORDER[method]
    assert fitted_order(STEPS[method], efirst) >= MIN_ORDER[method]


CRANE_CASES = ['overhead_hoisting_rest_to_rest', 'overhead_swinging_in_motion',
               'rotary_hoisting_rest_to_rest', 'rotary_lowering_from_motion']


@pytest.mark.parametrize('method', list(STEPS))
@pytest.mark.parametrize('name', CRANE_CASES)
def test_the_cranes_converge_with_the_method_order(name, method):
    system, motion, params = CRANE_MOTIONS[name]
    pr = crane_problem(system, params)
    eu, ev, efirst = [], [], []
    for dt in STEPS[method]:
        result = solve(pr, motion, Options(dt=dt, method=method))
        assert result.success, result.message
        exact = ORACLE[system](motion, result.t, dict(params))
        a, b, c, dq = errors(result, exact.q, exact.v, exact.u)
        eu.append(a), ev.append(b), efirst.append(c)
        assert dq <= 1e-8
    assert fitted_order(STEPS[method], eu) >= MIN_ORDER[method]
    assert fitted_order(STEPS[method], ev) >= MIN_ORDER[method]
    assert fitted_order(STEPS[method], efirst) >= MIN_ORDER[method] - 0.3


@pytest.mark.parametrize('name', [n for n in CRANE_MOTIONS])
def test_at_10_ms_the_default_method_is_within_0_2_percent_where_euler_is_not(name):
    system, motion, params = CRANE_MOTIONS[name]
    pr = crane_problem(system, params)
    rel = {}
    for method in (DEFAULT_METHOD, 'euler'):
        result = solve(pr, motion, Options(dt=1e-2, method=method))
        assert result.success, result.message
        exact = ORACLE[system](motion, result.t, dict(params))
        rel[method] = np.max(np.abs(result.u - exact.u) / np.max(np.abs(exact.u), axis=0))
    assert rel[DEFAULT_METHOD] <= 2e-3
    assert rel[DEFAULT_METHOD] < rel['euler'] / 10


def test_the_default_method_is_a_higher_order_one():
    assert DEFAULT_METHOD in STEPS
