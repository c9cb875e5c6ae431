"""The aircraft (doc/models.md, aircraft): its equations against an independent transcription,
the structure of the inverse model and of the plant, the trim against an independent trim
computation, the solution against the model's equations, and an open-loop flight."""
import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import root

from helpers import fitted_order
from ul_inverse.core.analysis import analyze_states
from ul_inverse.core.equilibrium import steady_state
from ul_inverse.core.files import read_params, read_trajectory
from ul_inverse.core.model import ModelError
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.paths import config_dir

G = 9.81
V0 = 53.64
MODEL = get_model('aircraft')
DTS = (0.02, 0.01, 0.005)
NAVION = dict(m=1247.4, Ix=1420.9, Iy=4067.5, Iz=4786.0, S=17.09, b=10.18, c=1.737, rho=1.225,
              CL0=0.41, CLa=4.44, CLq=3.8, CLde=0.355, CD0=0.05, CDa=0.33, Cm0=0.0, Cma=-0.683,
              Cmq=-9.96, Cmde=-0.923, CYb=-0.564, CYdr=0.157, Clb=-0.074, Clp=-0.410, Clr=0.107,
              Clda=-0.134, Cldr=0.0107, Cnb=0.0701, Cnp=-0.0575, Cnr=-0.125, Cnda=-0.0035,
              Cndr=-0.072)
INERTIA = np.diag([NAVION['Ix'], NAVION['Iy'], NAVION['Iz']])


# --- an independent transcription of doc/models.md, aircraft (numpy) --------------------------

def elementary(axis, a):
    c, s = math.cos(a), math.sin(a)
    if axis == 'x':
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 'y':
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


INERTIA_INV = np.linalg.inv(INERTIA)


def airframe(x, u, control_forces):
    """(q', v') of the Navion: body axes forward-right-down, NED earth axes, 3-2-1 angles."""
    P = NAVION
    phi, theta, psi = x[3], x[4], x[5]
    vb, w = x[6:9], x[9:12]
    Rx, Ry = elementary('x', phi), elementary('y', theta)
    R = elementary('z', psi) @ Ry @ Rx
    # body rates from Euler rates: w = e_x phi' + Rx^T e_y theta' + (Ry Rx)^T e_z psi'
    E = np.column_stack([[1.0, 0.0, 0.0], Rx[1], (Ry @ Rx)[2]])
    euler_dot = np.linalg.solve(E, w)
    V = math.sqrt(vb @ vb)
    alpha, beta = math.atan2(vb[2], vb[0]), math.asin(vb[1] / V)
    e_drag = vb / V                                       # wind x axis in body axes
    e_lift = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])   # wind z axis
    e_side = cross(e_lift, e_drag)                        # wind y axis
    qS = 0.5 * P['rho'] * V ** 2 * P['S']
    ph, qh, rh = w[0] * P['b'] / (2 * V), w[1] * P['c'] / (2 * V), w[2] * P['b'] / (2 * V)
    da, de, dr, T = u
    CL = P['CL0'] + P['CLa'] * alpha + P['CLq'] * qh + control_forces * P['CLde'] * de
    CD = P['CD0'] + P['CDa'] * alpha
    CY = P['CYb'] * beta + control_forces * P['CYdr'] * dr
    force = qS * (-CD * e_drag + CY * e_side - CL * e_lift)
    force[0] += T
    Cl = P['Clb'] * beta + P['Clp'] * ph + P['Clr'] * rh + P['Clda'] * da + P['Cldr'] * dr
    Cm = P['Cm0'] + P['Cma'] * alpha + P['Cmq'] * qh + P['Cmde'] * de
    Cn = P['Cnb'] * beta + P['Cnp'] * ph + P['Cnr'] * rh + P['Cnda'] * da + P['Cndr'] * dr
    moment = qS * np.array([P['b'] * Cl, P['c'] * Cm, P['b'] * Cn])
    vdot = force / P['m'] + G * R[2] - cross(w, vb)       # R^T [0, 0, g] = g R[2, :]
    wdot = INERTIA_INV @ (moment - cross(w, INERTIA @ w))
    return np.concatenate([R @ vb, euler_dot, vdot, wdot])


def independent_trim(control_forces, V=V0):
    """theta (= alpha), delta_e, T of straight level flight: the steady equations solved
    with scipy.optimize.root (zero surge, heave and pitch accelerations)."""
    def steady(z):
        alpha, de, T = z
        x = np.r_[0, 0, -1000, 0, alpha, 0, V * math.cos(alpha), 0, V * math.sin(alpha), 0, 0, 0]
        d = airframe(x, [0.0, de, 0.0, T], control_forces)
        return [d[6], d[8], d[10]]
    sol = root(steady, [0.0, 0.0, 1000.0], method='hybr', tol=1e-14)
    assert sol.success
    return sol.x


# --- solutions ----------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def problem(control_forces=0):
    return Problem(MODEL, {'control_forces': control_forces})


def example(name):
    return read_trajectory(str(config_dir() / f'{name}.csv'), MODEL.output_names).trajectory()


@functools.lru_cache(maxsize=None)
def solved(name, dt, control_forces=0, method='euler'):
    """The paper's backward Euler unless said otherwise (its errors are the largest)."""
    return solve(problem(control_forces), example(name), Options(dt=dt, method=method))


def level_flight(duration=2.0, heading=0.0):
    t = np.linspace(0.0, duration, 5)
    c, s = math.cos(heading), math.sin(heading)
    y = np.column_stack([V0 * c * t, V0 * s * t, -1000.0 + 0 * t, 0 * t])
    yd = np.tile([V0 * c, V0 * s, 0.0, 0.0], (len(t), 1))
    return Sampled(t, y, yd, np.zeros_like(y))


# --- the model ----------------------------------------------------------------------------

@pytest.mark.parametrize('control_forces', [0, 1])
def test_accelerations_match_an_independent_transcription_of_the_model(control_forces):
    pr = problem(control_forces)
    rng = np.random.default_rng(5 + control_forces)
    for _ in range(5):
        q = np.r_[rng.normal(0, 100, 3), rng.normal(0, 0.4, 3)]
        v = np.r_[rng.uniform(40, 70), rng.normal(0, 3, 2), rng.normal(0, 0.3, 3)]
        u = np.r_[rng.normal(0, 0.1, 3), rng.uniform(0, 4000)]
        ref = airframe(np.r_[q, v], u, control_forces)
        np.testing.assert_allclose(pr.A(q) @ v, ref[:6], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(pr.accel(q, v, u), ref[6:], rtol=1e-10, atol=1e-10)


def test_control_forces_is_a_switch():
    assert MODEL.parameter_values({'control_forces': True})['control_forces'] == 1.0
    assert MODEL.parameter_values({'control_forces': 0})['control_forces'] == 0.0
    for bad in (2, 'yes', 0.5):
        with pytest.raises(ModelError, match="'control_forces' must be true or false"):
            MODEL.parameter_values({'control_forces': bad})


def test_shipped_parameter_file_gives_the_defaults():
    params = read_params(str(config_dir() / 'aircraft.yaml'))
    params.pop('system')
    assert Problem(MODEL, params).params == MODEL.parameter_values()


# --- structure ----------------------------------------------------------------------------

def test_inverse_model_is_mixed_with_p_2_as_the_papers_formula():
    r = solved('aircraft_example', 0.01)
    s = analyze_states(problem(), r.q[::20], r.v[::20], r.u[::20])
    assert (s.n, s.m, s.k, s.p, s.rank_CB, s.realization) == (6, 4, 2, 2, 6, 'mixed')
    assert s.p_range == (2, 2)
    # the pitch-rate lift CLq leaves one fast decaying mode: lambda ~ -(CLa/CLq)(2V/c)
    assert s.internal['dimension'] == 1 and s.internal['bounded']
    expected = -(NAVION['CLa'] / NAVION['CLq']) * 2 * V0 / NAVION['c']
    assert s.internal['real_part_range'][1] == pytest.approx(expected, rel=0.05)


def test_plant_with_control_surface_forces_is_orthogonal_with_unstable_internal_dynamics():
    r = solve(problem(1), level_flight(1.0), Options(dt=0.01))
    assert r.success, r.message
    s = analyze_states(problem(1), r.q, r.v, r.u)
    assert (s.p, s.realization) == (4, 'orthogonal')
    assert s.internal['free_coordinates'] == ['theta', 'psi']
    assert s.internal['dimension'] == 4 and not s.internal['bounded']
    # the independent zero dynamics (below) linearized at the trim: eigenvalues 11.880470,
    # -11.897130, 3.30, -4.08; the analysis along the solved second: [-11.897130, 11.880470]
    alpha, _, _ = independent_trim(1)
    ev = np.linalg.eigvals(jacobian(zero_dynamics, np.array([alpha, 0.0, 0.0, 0.0])))
    assert s.internal['real_part_range'][1] == pytest.approx(max(ev.real), rel=1e-6)
    assert s.internal['real_part_range'][0] == pytest.approx(min(ev.real), rel=1e-6)


def zero_dynamics(z, V=V0):
    """The plant variant (control_forces 1) held on level flight north at V, bank 0:
    (theta', psi', theta'', psi'') from z = (theta, psi, theta', psi'). The body velocity
    R^T [V, 0, 0] and the rates w = E^-1 [0, theta', psi'] are fixed by the path, so
    v_b' = -w x v_b and w' = E^-1 [0, theta'', psi''] + (E^-1)' [0, theta', psi']; the six
    rows of ``airframe`` are affine in (u, theta'', psi''): solved."""
    th, ps, thd, psd = z
    R = elementary('z', ps) @ elementary('y', th)
    vb = R.T @ np.array([V, 0.0, 0.0])
    w = np.array([-math.sin(th) * psd, thd, math.cos(th) * psd])
    x = np.r_[0.0, 0.0, -1000.0, 0.0, th, ps, vb, w]
    f0 = airframe(x, np.zeros(4), 1)[6:]
    A = np.column_stack([airframe(x, e, 1)[6:] - f0 for e in np.eye(4)])
    w_th = np.r_[0.0, 0.0, 0.0, 0.0, 1.0, 0.0]                    # d w' / d theta''
    w_ps = np.r_[0.0, 0.0, 0.0, -math.sin(th), 0.0, math.cos(th)]  # d w' / d psi''
    rest = np.r_[-cross(w, vb), -math.cos(th) * thd * psd, 0.0, -math.sin(th) * thd * psd]
    sol = np.linalg.solve(np.column_stack([A, -w_th, -w_ps]), rest - f0)
    return np.array([thd, psd, sol[4], sol[5]])


def jacobian(f, z, h=1e-7):
    return np.column_stack([(f(z + h * e) - f(z - h * e)) / (2 * h) for e in np.eye(len(z))])


# --- trim ---------------------------------------------------------------------------------

@pytest.mark.parametrize('control_forces', [0, 1])
def test_steady_level_flight_is_the_independent_trim(control_forces):
    alpha, de, T = independent_trim(control_forces)
    # the plant's trim is unstable: its internal dynamics run away within ~2 s (then the
    # elevator limit refuses the motion), so only its first row is the trim
    r = solve(problem(control_forces), level_flight(), Options(dt=0.01),
              t_end=None if control_forces == 0 else 1.0)
    assert r.success, r.message
    rows = [0, len(r.t) - 1] if control_forces == 0 else [0]
    for i in rows:
        assert abs(r.q[i, 4] - alpha) < 1e-6
        assert abs(r.u[i, 1] - de) < 1e-6
        assert abs(r.u[i, 3] - T) < 1e-6
        np.testing.assert_allclose(r.v[i, 3:], 0.0, atol=1e-9)


@pytest.mark.parametrize('heading', [math.pi / 2, -2.5])
def test_start_in_motion_heads_along_the_path(heading):
    y = np.array([0.0, 0.0, -1000.0, 0.0])
    yd = np.array([V0 * math.cos(heading), V0 * math.sin(heading), 0.0, 0.0])
    q, v, u = steady_state(problem(), y, yd)
    assert math.remainder(q[5] - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    alpha, de, T = independent_trim(0)
    assert q[4] == pytest.approx(alpha, abs=1e-8) and u[3] == pytest.approx(T, abs=1e-5)


# --- the solution satisfies the model -----------------------------------------------------

@pytest.mark.parametrize('name', ['aircraft_example', 'aircraft_turn'])
def test_outputs_follow_the_trajectory_to_newton_tolerance(name):
    r = solved(name, 0.01)
    assert r.success, r.message
    y = np.column_stack([r.q[:, :4]])
    np.testing.assert_allclose(y, example(name).derivative(r.t, 0), rtol=0, atol=1e-8)


def model_residuals(pr, r, count=300):
    """max |A v - q'| / max |q'| and max |M v' - Q| / max |M v'| with central differences."""
    i = np.unique(np.linspace(1, len(r.t) - 2, count).astype(int))
    qd = (r.q[i + 1] - r.q[i - 1]) / (2 * r.dt)
    vd = (r.v[i + 1] - r.v[i - 1]) / (2 * r.dt)
    kin = np.array([pr.A(r.q[j]) @ r.v[j] for j in i]) - qd
    inertia = np.array([pr.M(r.q[j]) @ a for j, a in zip(i, vd)])
    dyn = inertia - np.array([pr.Q(r.q[j], r.v[j], r.u[j]) for j in i])
    # rows: angles/positions and forces/moments separately (different units)
    return (np.max(np.abs(kin[:, 3:])) / np.max(np.abs(qd[:, 3:])),
            np.max(np.abs(dyn[:, :3])) / np.max(np.abs(inertia[:, :3])),
            np.max(np.abs(dyn[:, 3:])) / np.max(np.abs(inertia[:, 3:])))


def test_residuals_of_the_equations_shrink_in_proportion_to_dt():
    res = np.array([model_residuals(problem(), solved('aircraft_example', dt)) for dt in DTS])
    for j, what in enumerate(("Euler angles' = E w", 'm (v\' + w x v) = F', 'I w\' + ... = M')):
        order = fitted_order(DTS, res[:, j])
        assert 0.9 < order < 1.15, (what, res[:, j])


# --- forward simulation -------------------------------------------------------------------

def test_open_loop_flight_of_the_inverse_model_stays_within_15_cm_for_30_s():
    r = solved('aircraft_example', 0.01)
    assert r.t[-1] == pytest.approx(30.0)
    u_of_t = CubicSpline(r.t, r.u)       # u_d between the steps (C2: no kinks to resolve)
    sol = solve_ivp(lambda t, x: airframe(x, u_of_t(t), 0), (r.t[0], r.t[-1]),
                    np.r_[r.q[0], r.v[0]], method='DOP853', rtol=1e-10, atol=1e-10,
                    t_eval=r.t[::10])
    assert sol.success
    path = example('aircraft_example').derivative(sol.t, 0)[:, :3]
    deviation = np.linalg.norm(sol.y[:3].T - path, axis=1)
    assert deviation.max() < 0.15       # measured 0.046 m (backward Euler, dt = 10 ms)


def test_the_plant_variant_running_away_is_refused_by_a_control_limit():
    r = solve(problem(1), level_flight(), Options(dt=0.01))
    assert r.status == 'infeasible' and 'deflection needed exceeds its limit' in r.message
    assert np.all(np.abs(r.u[:, :3]) <= 0.5)
