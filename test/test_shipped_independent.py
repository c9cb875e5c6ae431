"""The shipped examples of the two-link arm, the ship and the aircraft
(config/elastic_arm_example.csv, ship_example.csv, ship_turn.csv, aircraft_example.csv,
aircraft_turn.csv), solved as a user would at the samples' spacing, 10 ms
and 1 ms, with the default method and backward Euler, against equations that share no code
with ul_inverse, first rows included:

* the two-link arm: its closed form (test/flat.py ``elastic_arm_2``: the textbook link
  torques carried by the springs, theta'' from second-order jets);
* the ship: the independent inverse of test/ship_inverse.py (the heading integrated as an
  ODE, rudder and thrust from Clarke's linear manoeuvring equations);
* the aircraft: the independent inverse of test/aircraft_inverse.py (pitch and heading
  from the translational equations on test_aircraft.py's numpy transcription, the
  surfaces and thrust from all six rows of it).

At 1 ms the default method is less accurate than at 10 ms for the aircraft's rudder
(4.7e-3 against 2.1e-4 of its peak; the ship's rudder 3.1e-6 against 6.7e-8): the Newton
rule accepts u within atol / h^2 = 1e-4 rad there (doc/method.md), and the surfaces are
of order 1e-2 rad.

Both take the curve the reader builds through the samples (its derivatives 0..4) as the
desired motion. Bounds: 3x the error measured (in the table) for each example, step and
method, per input, relative to the input's peak."""
import functools

import numpy as np
import pytest

import aircraft_inverse
import flat
import ship_inverse
from ul_inverse.core.files import read_trajectory
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.paths import config_dir

SPACING = {'elastic_arm_example': 0.05, 'ship_example': 1.0, 'ship_turn': 1.0,
           'aircraft_example': 0.25, 'aircraft_turn': 0.25}
SYSTEM = {'elastic_arm_example': 'elastic_arm', 'ship_example': 'ship', 'ship_turn': 'ship',
          'aircraft_example': 'aircraft', 'aircraft_turn': 'aircraft'}
# (example, step, method): measured max |u - exact| / max |exact| per input
# arm [tau1, tau2], ship [delta, T], aircraft [delta_a, delta_e, delta_r, T]
MEASURED = {
    ('elastic_arm_example', 'spacing', 'bdf4'): (5.7e-5, 1.4e-4),
    ('elastic_arm_example', 'spacing', 'euler'): (1.6e-3, 6.0e-3),
    ('elastic_arm_example', 0.01, 'bdf4'): (7.6e-8, 2.2e-7),
    ('elastic_arm_example', 0.01, 'euler'): (3.2e-4, 1.2e-3),
    ('elastic_arm_example', 0.001, 'bdf4'): (3.3e-10, 1.8e-9),
    ('elastic_arm_example', 0.001, 'euler'): (3.2e-5, 1.2e-4),
    ('ship_example', 'spacing', 'bdf4'): (6.5e-3, 6.8e-6),
    ('ship_example', 'spacing', 'euler'): (0.175, 8.0e-3),
    ('ship_example', 0.01, 'bdf4'): (6.7e-8, 1.9e-11),
    ('ship_example', 0.01, 'euler'): (1.8e-3, 8.2e-5),
    ('ship_example', 0.001, 'bdf4'): (3.1e-6, 9.1e-11),
    ('ship_example', 0.001, 'euler'): (1.8e-4, 8.2e-6),
    ('ship_turn', 'spacing', 'bdf4'): (5.3e-5, 1.2e-5),
    ('ship_turn', 'spacing', 'euler'): (7.3e-2, 4.8e-2),
    ('ship_turn', 0.01, 'bdf4'): (3.3e-8, 1.4e-11),
    ('ship_turn', 0.01, 'euler'): (7.4e-4, 4.8e-4),
    ('ship_turn', 0.001, 'bdf4'): (2.7e-6, 1.2e-10),
    ('ship_turn', 0.001, 'euler'): (7.4e-5, 4.8e-5),
    ('aircraft_example', 'spacing', 'bdf4'): (8.0e-4, 1.5e-3, 1.0e-2, 7.4e-6),
    ('aircraft_example', 'spacing', 'euler'): (6.1e-2, 4.0e-2, 8.4e-2, 1.3e-2),
    ('aircraft_example', 0.01, 'bdf4'): (8.9e-6, 1.2e-5, 2.1e-4, 7.1e-9),
    ('aircraft_example', 0.01, 'euler'): (2.5e-3, 1.6e-3, 4.9e-3, 5.1e-4),
    ('aircraft_example', 0.001, 'bdf4'): (1.5e-4, 8.7e-5, 4.7e-3, 7.1e-9),
    ('aircraft_example', 0.001, 'euler'): (2.5e-4, 1.6e-4, 4.0e-4, 5.1e-5),
    ('aircraft_turn', 'spacing', 'bdf4'): (3.0e-3, 3.4e-3, 6.2e-3, 1.4e-4),
    ('aircraft_turn', 'spacing', 'euler'): (7.8e-2, 4.4e-2, 1.6e-1, 5.7e-2),
    ('aircraft_turn', 0.01, 'bdf4'): (2.0e-7, 1.5e-5, 6.8e-6, 2.1e-8),
    ('aircraft_turn', 0.01, 'euler'): (3.4e-3, 2.2e-3, 6.1e-3, 2.3e-3),
    ('aircraft_turn', 0.001, 'bdf4'): (1.5e-4, 1.5e-5, 3.9e-3, 2.1e-8),
    ('aircraft_turn', 0.001, 'euler'): (3.4e-4, 2.3e-4, 6.1e-4, 2.3e-4),
}
FIRST_ROW = 1e-8      # measured <= 2.4e-9 (the aircraft's elevator), the arm 0


@functools.lru_cache(maxsize=None)
def example(name):
    model = get_model(SYSTEM[name])
    traj = read_trajectory(str(config_dir() / f'{name}.csv'), model.output_names).trajectory()
    return Problem(model), traj


@functools.lru_cache(maxsize=None)
def vehicle_reference(name):
    """The independent inverse at every second (and so on every grid) of the example."""
    _, traj = example(name)
    t = np.arange(traj.t0, traj.t_end + 1e-9, 1.0)
    if SYSTEM[name] == 'ship':
        return t, ship_inverse.solve_ship(traj, t)[:, 2:]
    inverse = aircraft_inverse.Inverse(traj)
    inverse.integrate()
    rows = inverse.inputs(t)
    # its own check: the translational rows, which the inputs do not enter, hold (measured
    # 6.1e-6 m/s^2), and the thrust of the fit is the one they gave (4.4e-5 N)
    assert max(np.max(np.abs(r[3])) for r in rows) <= 2e-5
    assert max(abs(r[2][3] - r[4]) for r in rows) <= 1.5e-4
    return t, np.array([r[2] for r in rows])


def exact(name, result):
    """(rows of the result, exact inputs there)."""
    _, traj = example(name)
    if SYSTEM[name] == 'elastic_arm':
        rows = np.arange(len(result.t))
        D = np.array([traj.derivative(result.t, k) for k in range(5)])
        return rows, flat.elastic_arm_2(D)[2]
    t, u = vehicle_reference(name)
    rows = np.searchsorted(np.round(result.t, 9), np.round(t, 9))
    assert np.allclose(result.t[rows], t, atol=1e-9)
    return rows, u


@pytest.mark.parametrize('method', ['bdf4', 'euler'])
@pytest.mark.parametrize('step', ['spacing', 0.01, 0.001])
@pytest.mark.parametrize('name', SPACING)
def test_a_shipped_example_gives_the_independent_inputs_first_row_included(name, step, method):
    problem, traj = example(name)
    dt = SPACING[name] if step == 'spacing' else step
    result = solve(problem, traj, Options(dt=dt, method=method))
    assert result.success, result.message
    rows, u = exact(name, result)
    assert rows[0] == 0
    err = np.abs(result.u[rows] - u) / np.max(np.abs(u), axis=0)
    assert np.max(err[0]) <= FIRST_ROW, err[0]
    assert np.all(np.max(err, axis=0) <= 3 * np.array(MEASURED[name, step, method])), \
        np.max(err, axis=0)
