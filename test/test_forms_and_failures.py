"""The multiplier form against the paper's D-projection form; failures part-way."""
import numpy as np
import pytest

import flat
from helpers import Sinusoid, cubic_output_model
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.projection import choose_partition, solve_projection
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

CASES = {
    'two_mass': (get_model('two_mass'), {}, Sinusoid(c=[0.1], b=[0.3], a=[0.2], w=[2.0], phi=[0.4], t_end=1.0)),
    'elastic_arm_2': (get_model('elastic_arm'), {},
                      RestToRest([-1.5, 0.0], [-0.7, -0.6], 0.0, 1.0)),
}


@pytest.mark.parametrize('method', ['euler', 'bdf2'])
@pytest.mark.parametrize('name', CASES)
def test_the_multiplier_form_gives_the_projection_form_solution(name, method):
    model, params, motion = CASES[name]
    problem = Problem(model, params)
    options = Options(dt=2e-3, method=method)
    a = solve(problem, motion, options)
    b, partitions = solve_projection(problem, motion, options)
    assert a.success and b.success
    assert np.max(np.abs(a.q - b.q)) <= 1e-10
    assert np.max(np.abs(a.v - b.v)) <= 1e-8
    assert np.max(np.abs(a.u - b.u)) <= 1e-6 * np.max(np.abs(a.u))
    assert partitions


def test_partitioning_picks_the_well_conditioned_columns():
    C = np.array([[1e-9, 0.0, 2.0, 0.0], [0.0, 1e-9, 0.0, 3.0]])
    assert choose_partition(C) == (0, 1)


def test_a_singular_constraint_part_way_stops_with_the_time_and_keeps_the_solved_part():
    problem = Problem(cubic_output_model())
    motion = RestToRest([1.0], [-1.0], 0.0, 2.0)      # x2^3 from 1 to -1: x2 passes 0
    result = solve(problem, motion, Options(dt=1e-3))
    assert result.status == 'failed'
    # the smoothstep is odd about its midpoint: x2 = gamma^(1/3) is 0 at exactly t = 1.0,
    # a grid time, where C = 3 x2^2 = 0; the solved part ends one step before it
    assert result.t_fail == pytest.approx(1.0, abs=1e-9)
    assert 'failed at t=1 s: Newton did not converge' in result.message
    assert len(result.t) == 1000 and result.t[-1] == pytest.approx(0.999, abs=1e-9)
    assert np.all(np.isfinite(result.u))


def test_newton_failure_is_reported_with_its_time():
    problem = Problem(get_model('elastic_arm'))
    motion = RestToRest([-1.5, 0.0], [-0.7, -0.6], 0.0, 1.0)
    result = solve(problem, motion, Options(dt=1e-2, max_iter=1))
    assert result.status == 'failed'
    assert 'Newton did not converge' in result.message
    assert result.t_fail is not None and f'{result.t_fail:.6g}' in result.message


@pytest.mark.parametrize('kwargs, match', [
    ({'dt': 0.0}, 'dt must be a positive'),
    ({'dt': float('nan')}, 'dt must be a positive'),
    ({'method': 'rk4'}, "unknown method 'rk4'"),
])
def test_bad_options_raise_with_the_argument_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Options(**kwargs)


def test_a_trajectory_shorter_than_one_step_is_refused():
    problem = Problem(get_model('two_mass'))
    with pytest.raises(ValueError, match='shorter than one step'):
        solve(problem, RestToRest([0.0], [1.0], 0.0, 0.0005), Options(dt=1e-3))


@pytest.mark.parametrize('method', ['euler', 'bdf4'])
def test_newton_converges_whatever_the_size_of_the_forces(method):
    """Heavy masses and a stiff spring (forces ~1e6 N): the u, mu, w steps stall at their
    rounding floor, eps |M q| / h^2, far above any fixed absolute tolerance."""
    params = dict(m1=1e6, m2=2e6, k=1e8, d=0.5)
    motion = RestToRest([0.0], [1.0], 0.0, 2.0)
    result = solve(Problem(get_model('two_mass'), params), motion, Options(dt=1e-3, method=method))
    assert result.success, result.message
    # measured 2.16 (euler) and 2.62 (bdf4) iterations a step
    assert result.counters.newton_iterations <= 3 * result.counters.steps
    # and the answer is the closed form (paper eq. 4.4): max |F - exact| / max |exact|
    # measured 1.5e-3 (euler, first order) and 2.7e-9 (bdf4); positions 1.1e-16
    q, v, u = flat.two_mass(np.array([motion.derivative(result.t, k) for k in range(5)])[..., 0],
                            **params)
    assert np.max(np.abs(result.q - q)) <= 1e-12
    bound = {'euler': 4.5e-3, 'bdf4': 1e-8}[method]
    assert np.max(np.abs(result.u - u)) <= bound * np.max(np.abs(u))
