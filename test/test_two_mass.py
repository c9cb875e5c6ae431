"""two_mass against the closed form of the paper (eq. 4.4)."""
import numpy as np
import pytest

from helpers import Sinusoid, derivs, fitted_order, rel_max_error
import flat
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

DEFAULTS = dict(m1=1.0, m2=1.0, k=100.0, d=0.5)
OTHER = dict(m1=2.0, m2=0.5, k=400.0, d=0.3)
MOTIONS = {
    'rest_to_rest': RestToRest([0.0], [1.0], 0.0, 2.0),
    'in_motion': Sinusoid(c=[0.1], b=[0.3], a=[0.2], w=[2.0], phi=[0.4], t_end=3.0),
}


def solve_and_compare(motion, params, dt, method='euler'):
    problem = Problem(get_model('two_mass'), params)
    result = solve(problem, motion, Options(dt=dt, method=method))
    assert result.success, result.message
    q, v, u = flat.two_mass(derivs(motion, result.t)[..., 0], **params)
    return result, q, v, u


# max |F - exact| / max |exact| at 1 ms (backward Euler), as measured; the bound is 3x
MEASURED_F_ERROR = {('rest_to_rest', 'defaults'): 1.9e-3, ('in_motion', 'defaults'): 9.8e-4,
                    ('rest_to_rest', 'other'): 3.3e-3, ('in_motion', 'other'): 1.6e-3}


@pytest.mark.parametrize('params', ['defaults', 'other'])
@pytest.mark.parametrize('name', MOTIONS)
def test_positions_are_exact_and_force_within_3x_the_measured_error(name, params):
    result, q, v, u = solve_and_compare(MOTIONS[name], dict(defaults=DEFAULTS, other=OTHER)[params],
                                        1e-3)
    assert np.max(np.abs(result.q - q)) <= 1e-9          # measured 1.1e-16
    assert rel_max_error(result.u, u)[0] <= 3 * MEASURED_F_ERROR[name, params]


@pytest.mark.parametrize('name', MOTIONS)
def test_backward_euler_is_first_order_from_the_first_step(name):
    dts = [4e-3, 2e-3, 1e-3, 5e-4]
    eu, ev, eu_first = [], [], []
    for dt in dts:
        result, q, v, u = solve_and_compare(MOTIONS[name], DEFAULTS, dt)
        eu.append(np.max(np.abs(result.u - u)))
        ev.append(np.max(np.abs(result.v - v)))
        eu_first.append(np.max(np.abs(result.u[:4] - u[:4])))   # the first steps alone
    assert 0.9 <= fitted_order(dts, eu) <= 1.1
    assert 0.9 <= fitted_order(dts, ev) <= 1.1
    # the start shows no O(1) error: the first steps converge like the rest
    assert eu_first[-1] <= 1.01 * eu[-1]
    assert fitted_order(dts, eu_first) >= 0.9


def test_the_python_kernel_gives_the_compiled_kernel_result():
    motion = MOTIONS['in_motion']
    a = solve(Problem(get_model('two_mass'), compiled=True), motion, Options(dt=2e-3))
    b = solve(Problem(get_model('two_mass'), compiled=False), motion, Options(dt=2e-3))
    assert a.success and b.success
    assert np.max(np.abs(a.q - b.q)) <= 1e-12
    assert rel_max_error(a.u, b.u)[0] <= 1e-9


def test_counters_are_bounded():
    result, *_ = solve_and_compare(MOTIONS['rest_to_rest'], DEFAULTS, 1e-3)
    c = result.counters
    assert c.steps == len(result.t) - 1 == 2000
    # a linear problem: one Newton step solves, the second confirms
    assert c.newton_iterations <= 2 * c.steps
    assert c.residual_evaluations == c.newton_iterations
    assert c.steps <= c.jacobian_evaluations <= c.newton_iterations     # chord: one a step
