"""The ship and the aircraft given their motion as samples: the solution satisfies an
independent transcription of their equations (test_ship.ship_rhs, test_aircraft.airframe)
as well as the solution of the same motion given as a function does, at every spacing,
step and method, first rows included. No closed form exists for the vehicles: the residual
of the independent equations along the solution (its v' by differences against theirs)
is the check; sampling may add no more than a floor to it."""
import functools

import numpy as np
import pytest

from sampled_support import Climb, LaneChange, sampled
from test_aircraft import airframe
from test_ship import ship_rhs
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options

SPACINGS = (1e-3, 20e-3)
DTS = (5e-3, 10e-3, 20e-3)
METHODS = ('euler', 'bdf4')
FLOOR = 5e-6        # of the peak of v': what sampling may add (measured at most 2.0e-6: the
                    # ship, 20 ms samples, bdf4 at 5 ms)

VEHICLES = {
    'ship': (LaneChange, lambda x, u: ship_rhs(x, u)),
    'aircraft': (Climb, lambda x, u: airframe(x, u, 0)),
}


@functools.lru_cache(maxsize=None)
def residual(system, spacing, dt, method):
    """(max over the solve, max over its first 5 rows) of |v' of the solution - v' of the
    independent equations at its (q, v, u)| / peak |v'|; spacing None: the analytic motion."""
    motion_cls, rhs = VEHICLES[system]
    motion = motion_cls()
    traj = motion if spacing is None else sampled(motion, spacing)
    r = solve(Problem(get_model(system)), traj, Options(dt=dt, method=method))
    assert r.success, r.message
    n = r.q.shape[1]
    indep = np.array([rhs(np.concatenate([q, v]), u)[n:] for q, v, u in zip(r.q, r.v, r.u)])
    vd = np.gradient(r.v, r.t, axis=0, edge_order=2)     # the solution's own v'
    scale = np.maximum(np.max(np.abs(indep), axis=0), 1e-3 * np.max(np.abs(indep)))
    err = np.max(np.abs(vd - indep) / scale, axis=1)
    return float(np.max(err)), float(np.max(err[:5]))


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('dt', DTS, ids=lambda dt: f'dt{dt * 1e3:g}ms')
@pytest.mark.parametrize('spacing', SPACINGS, ids=lambda s: f'samples{s * 1e3:g}ms')
@pytest.mark.parametrize('system', VEHICLES)
def test_a_sampled_vehicle_motion_satisfies_the_independent_equations_as_the_exact_one_does(
        system, spacing, dt, method):
    exact, exact_first = residual(system, None, dt, method)
    err, first = residual(system, spacing, dt, method)
    assert err <= 1.1 * exact + FLOOR
    assert first <= 1.1 * exact_first + FLOOR


@pytest.mark.parametrize('system', VEHICLES)
def test_the_independent_residual_is_the_methods_own_error(system):
    """It shrinks with the step (first order for euler, faster for bdf4): it measures the
    solution, not a mismatch of the models."""
    coarse, _ = residual(system, None, 20e-3, 'euler')
    fine, _ = residual(system, None, 5e-3, 'euler')
    assert fine <= 0.4 * coarse
    assert residual(system, None, 5e-3, 'bdf4')[0] <= fine
