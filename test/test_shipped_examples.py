"""The shipped example motions (config/*_example.csv) solved as a user would, at the samples'
spacing, 10 ms and 1 ms, with the default method and backward Euler, against the closed form
of the curve through their samples (the oracle takes its derivatives 0..4), first rows
included. Every example rests for 0.5 s and then moves: its start is the static
equilibrium exactly, and the join of the hold and the move (C4: u' jumps) is where every
method is first order."""
import functools

import numpy as np
import pytest

import flat
import flat_cranes
from ul_inverse.core.files import read_trajectory
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.paths import config_dir

TWO_MASS = dict(m1=1.0, m2=1.0, k=100.0, d=0.5)
ONE_LINK = dict(I=1.0, MgL=10.0, J=1.0, K=100.0)
# example: (system, structural, spacing of its samples [s])
EXAMPLES = {'two_mass': ('two_mass', (), 0.05),
            'elastic_arm_1link': ('elastic_arm', (('links', 1),), 0.05),
            'overhead_crane': ('overhead_crane', (), 0.02),
            'rotary_crane': ('rotary_crane', (), 0.02)}
# largest error of u over the whole solve, relative to each input's peak: about 3x what was
# measured (in the comment) for the coarsest step; the error is first order in dt (the
# join), so dt/spacing scales it
BOUND_PER_SECOND = {  # measured max error / dt [1/s], bdf4 and euler alike
    'two_mass': 3 * 1.9,            # 1.11e-3 at 1 ms (bdf4), 9.3e-2 at 50 ms (euler)
    'elastic_arm_1link': 3 * 1.1,   # 5.7e-4 at 1 ms, 5.4e-2 at 50 ms (euler)
    'overhead_crane': 3 * 2.0,      # 2.0e-3 at 1 ms, 3.95e-2 at 20 ms (bdf4)
    'rotary_crane': 3 * 0.83,       # 8.2e-4 at 1 ms, 1.6e-2 at 20 ms (bdf4)
}


@functools.lru_cache(maxsize=None)
def example(name):
    system, structural, spacing = EXAMPLES[name]
    model = get_model(system, dict(structural))
    path = config_dir() / f'{name}_example.csv'
    return Problem(model), read_trajectory(str(path), model.output_names).trajectory()


def exact_inputs(name, traj, t):
    system = EXAMPLES[name][0]
    if system in ('two_mass', 'elastic_arm'):
        D = np.array([traj.derivative(t, k) for k in range(5)])[..., 0]
        oracle = flat.two_mass(D, **TWO_MASS) if system == 'two_mass' else \
            flat.elastic_arm_1(D, **ONE_LINK)
        return oracle[2]
    return getattr(flat_cranes, system)(traj, t).u


@pytest.mark.parametrize('method', ['bdf4', 'euler'])
@pytest.mark.parametrize('step', ['spacing', 0.01, 0.001])
@pytest.mark.parametrize('name', EXAMPLES)
def test_a_shipped_example_gives_the_closed_form_inputs_first_row_included(name, step, method):
    problem, traj = example(name)
    dt = EXAMPLES[name][2] if step == 'spacing' else step
    result = solve(problem, traj, Options(dt=dt, method=method))
    assert result.success, result.message
    exact = exact_inputs(name, traj, result.t).reshape(len(result.t), -1)
    err = np.abs(result.u - exact) / np.max(np.abs(exact), axis=0)
    assert np.max(err[0]) <= 1e-12               # at rest: the static equilibrium
    assert np.max(err) <= BOUND_PER_SECOND[name] * dt
