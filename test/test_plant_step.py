"""The plant's compiled step (ul_inverse.loop.plant_step) against CasADi's own evaluation of
the same closed-loop RK4 step, for every built-in system, under feedback, with inputs that
saturate; and a diverging run stops with FloatingPointError on both paths."""
import numpy as np
import pytest

from ul_inverse.core.limits import Limits
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.loop.gains import default_gains
from ul_inverse.loop.simulation import PlantSim, initial_state
from ul_inverse.loop.start_point import default_rest, start_motion
from ul_inverse.paths import config_dir

SYSTEMS = [('two_mass', {}), ('elastic_arm', {'links': 1}), ('elastic_arm', {'links': 2}),
           ('overhead_crane', {}), ('rotary_crane', {}), ('ship', {}), ('aircraft', {})]


def plants(system, kw, limits=None):
    model = get_model(system, kw)
    problem = Problem(model)
    start = {'rotary_crane': [4.0, 1.0, -4.0]}.get(system)
    y0, yd0 = start_motion(model, start, None, lambda: default_rest(problem))
    q0, v0, u0 = initial_state(problem, y0, velocity=yd0)
    gains = default_gains(problem, config_dir(), q0, u0)
    make = lambda compiled: PlantSim(problem, q0, v0, h=1e-3, gains=gains, limits=limits,
                                     compiled=compiled)
    return model, q0, v0, u0, make(True), make(False)


@pytest.mark.parametrize('system, kw', SYSTEMS, ids=[s + str(k.get('links', '')) for s, k in SYSTEMS])
def test_the_compiled_step_is_casadis_step(system, kw):
    model, q0, v0, u0, c, py = plants(system, kw)
    assert c.compiled and not py.compiled
    rng = np.random.default_rng(1)
    N = 50
    scale = 0.05 * (1.0 + np.abs(u0))
    U_ff = u0 + rng.normal(0.0, 1.0, (N, model.m)) * scale
    Qd = q0 + rng.normal(0.0, 1e-3, (N, model.n))
    Vd = v0 + rng.normal(0.0, 1e-3, (N, model.n))
    for _ in range(3):
        Xc, Uc = c.advance(U_ff, Qd, Vd)
        Xp, Up = py.advance(U_ff, Qd, Vd)
        np.testing.assert_allclose(Xc, Xp, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(Uc, Up, rtol=1e-12, atol=1e-12)
    assert np.any(Xc != np.concatenate([q0, v0]))      # it moved
    for sim in (c, py):         # the outputs published: Phi of the state reached
        np.testing.assert_allclose(sim.outputs(), sim.problem.Phi(sim.q), rtol=1e-13,
                                   atol=1e-13)


def test_saturation_is_the_same_on_both_paths():
    model = get_model('overhead_crane')
    limits = Limits(system=model.name, inputs={'F1': (-50.0, 50.0), 'Mw': (90.0, 100.0)})
    model, q0, v0, u0, c, py = plants('overhead_crane', {}, limits)
    U_ff = np.tile(u0 + [200.0, 0.0, 20.0], (30, 1))
    Xc, Uc = c.advance(U_ff, np.tile(q0, (30, 1)), np.tile(v0, (30, 1)))
    Xp, Up = py.advance(U_ff, np.tile(q0, (30, 1)), np.tile(v0, (30, 1)))
    np.testing.assert_allclose(Xc, Xp, rtol=1e-12, atol=1e-12)
    assert np.all(Uc[:, 0] == 50.0) and np.all(Uc[:, 2] <= 100.0)
    assert c.saturated.tolist() == py.saturated.tolist()
    assert c.saturated[0] == 30 and c.saturated[1] == 0


@pytest.mark.parametrize('compiled', [True, False])
def test_a_diverging_plant_stops_with_floating_point_error(compiled):
    model, q0, v0, u0, c, py = plants('two_mass', {})
    sim = c if compiled else py
    with pytest.raises(FloatingPointError, match='diverged'):
        sim.advance(np.full((5, 1), 1e308), np.tile(q0, (5, 1)), np.tile(v0, (5, 1)))
