"""Retiming (ul_inverse/core/retime.py) within the limits of config/limits (limits.py).

For every built-in system, two motions that break a limit (a force or torque, a rate, a
lowering faster than gravity, a ship's turn too tight for the rudder, an acceleration
beyond the thrust, a climb): the retimed motion is solved and checked here, on the solved
result, against the numbers of the limits file read directly (not through limits.py), with
the margins' safety written out from the physics (rope tension >= 10 % of m g, ...); its
uniform factor is compared with an independent bisection over uniform time-scalings built
here. Motions within their limits come back unchanged; paths no timing can fix are
refused with the reason. Solver steps of 10 ms (ship and aircraft 50 ms) keep the file
well under 90 s on two cores.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import yaml

from ul_inverse.core.files import InputError, read_trajectory, write_trajectory_csv
from ul_inverse.core.limits import (clip_inputs, clip_rates, default_limits,
                                    limits_from_mapping, limits_from_parameters, load_limits)
from ul_inverse.core.models import SYSTEMS, get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.retime import (PathInfeasible, RetimeOptions, Retimed, TimeLaw, retime,
                                    retime_data, retime_goal)
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.paths import config_dir

G = 9.81
DT = {'ship': 0.05, 'aircraft': 0.05}          # solver step, 10 ms otherwise
S9 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
DURATIONS: dict[str, dict[str, float]] = {}   # filled by the tests, printed at the end


def dt_of(system):
    return DT.get(system, 0.01)


@functools.lru_cache(maxsize=None)
def problem(system):
    return Problem(get_model(system))


@functools.lru_cache(maxsize=None)
def limits_doc(system):
    with open(config_dir() / 'limits' / f'{system}.yaml') as f:
        return yaml.safe_load(f)


# --- motions ----------------------------------------------------------------------------

class Samples:
    """A vehicle motion as samples t, y, y', y'' (the test's own scaling works on these)."""

    def __init__(self, t, y, yd, ydd):
        self.t, self.y, self.yd, self.ydd = (np.asarray(a, float) for a in (t, y, yd, ydd))

    def trajectory(self):
        return Sampled(self.t, self.y, self.yd, self.ydd)

    def scaled(self, c, rate):
        """Uniform time-scaling by c: rate outputs keep their velocity (y0 + c (y - y0)),
        the others keep their positions (y' / c, y'' / c^2)."""
        y, yd, ydd = self.y.copy(), self.yd.copy(), self.ydd.copy()
        y[:, rate] = self.y[0, rate] + c * (self.y[:, rate] - self.y[0, rate])
        ydd[:, rate] /= c
        yd[:, ~rate] /= c
        ydd[:, ~rate] /= c ** 2
        return Sampled(self.t[0] + c * (self.t - self.t[0]), y, yd, ydd)


def speed_change(U0, U1, t1, T, t_end, spacing):
    """Along x: speed U0 -> U1 over [t1, t1 + T] (smoothstep), positions, speed, accel."""
    t = np.arange(0.0, t_end + 1e-9, spacing)
    tau = np.clip((t - t1) / T, 0.0, 1.0)
    x = U0 * t + (U1 - U0) * (T * S9.integ()(tau) + np.maximum(t - t1 - T, 0.0))
    return t, x, U0 + (U1 - U0) * S9(tau), (U1 - U0) * S9.deriv()(tau) / T


def ship_acceleration():
    t, x, u, a = speed_change(3.0, 5.0, 5.0, 10.0, 25.0, 0.5)
    z = np.zeros_like(t)
    return Samples(t, np.c_[x, z], np.c_[u, z], np.c_[a, z])


def ship_turn(duration=20.0, U=3.0, t_turn=10.0, t_end=40.0):
    """90 degrees to starboard at U, the course a smoothstep over ``duration``."""
    from scipy.integrate import solve_ivp
    t = np.arange(0.0, t_end + 1e-9, 0.5)
    chi = lambda s: 0.5 * math.pi * S9(min(max((s - t_turn) / duration, 0.0), 1.0))
    chid = lambda s: 0.5 * math.pi * S9.deriv()(min(max((s - t_turn) / duration, 0.0), 1.0)) \
        / duration
    sol = solve_ivp(lambda s, p: [U * math.cos(chi(s)), U * math.sin(chi(s))], (0, t_end),
                    [0.0, 0.0], t_eval=t, rtol=1e-12, atol=1e-12, max_step=0.5)
    c, cd = np.array([chi(s) for s in t]), np.array([chid(s) for s in t])
    return Samples(t, sol.y.T, U * np.c_[np.cos(c), np.sin(c)],
                   U * cd[:, None] * np.c_[-np.sin(c), np.cos(c)])


def aircraft_acceleration():
    t, x, u, a = speed_change(53.64, 65.0, 2.0, 4.0, 10.0, 0.25)
    z = np.zeros_like(t)
    return Samples(t, np.c_[x, z, z - 1000.0, z], np.c_[u, z, z, z], np.c_[a, z, z, z])


def aircraft_climb(H=30.0, t1=2.0, T=4.0, t_end=10.0, V=53.64):
    t = np.arange(0.0, t_end + 1e-9, 0.25)
    tau = np.clip((t - t1) / T, 0.0, 1.0)
    z = np.zeros_like(t)
    return Samples(t, np.c_[V * t, z, -1000.0 - H * S9(tau), z],
                   np.c_[V + z, z, -H * S9.deriv()(tau) / T, z],
                   np.c_[z, z, -H * S9.deriv(2)(tau) / T ** 2, z])


# name: (system, motion, what it breaks: a word of the violations found as given)
MOTIONS = {
    'two_mass_fast_move': ('two_mass', lambda: RestToRest([0.0], [1.0], 0.0, 0.8), 'F'),
    'two_mass_short_jerk': ('two_mass', lambda: RestToRest([0.0], [0.05], 0.0, 0.25),
                            'rate of F'),
    'elastic_arm_swing_link1': ('elastic_arm', lambda: RestToRest([0, 0], [1.2, 0], 0, 0.6),
                                'tau1'),
    'elastic_arm_flick_link2': ('elastic_arm', lambda: RestToRest([0, 0], [0, 1.0], 0, 0.4),
                                'tau2'),
    'overhead_crane_fast_traverse': ('overhead_crane',
                                     lambda: RestToRest([0, 0, -4], [3, 2, -3], 0, 2.0), 'F1'),
    'overhead_crane_lowering_faster_than_gravity': (
        'overhead_crane', lambda: RestToRest([0, 0, -2], [0, 0, -6], 0, 1.0), 'slack rope'),
    'rotary_crane_fast_slew': ('rotary_crane',
                               lambda: RestToRest([4, 1, -4], [-1, 4, -4], 0, 2.0), 'Mb'),
    'rotary_crane_lowering_faster_than_gravity': (
        'rotary_crane', lambda: RestToRest([3, 0, -2], [3, 0, -6], 0, 1.0), 'slack rope'),
    'ship_turn_too_tight_for_the_rudder': ('ship', ship_turn, 'rudder angle'),
    'ship_acceleration_beyond_the_thrust': ('ship', ship_acceleration, 'T'),
    'aircraft_acceleration_beyond_the_thrust': ('aircraft', aircraft_acceleration, 'T'),
    'aircraft_climb_too_steep': ('aircraft', aircraft_climb, 'thrust needed'),
}


@functools.lru_cache(maxsize=None)
def motion(name):
    return MOTIONS[name][1]()


def as_trajectory(m):
    return m.trajectory() if isinstance(m, Samples) else m


def rate_columns(system):
    names = get_model(system).output_names
    outs = (limits_doc(system).get('retime') or {}).get('rate_outputs') or []
    return np.array([n in outs for n in names])


def uniformly_scaled(system, m, c):
    """The test's own uniform time-scaling by c."""
    if isinstance(m, Samples):
        return m.scaled(c, rate_columns(system))
    y0, y1 = m.derivative(np.array([m.t0]), 0)[0], m.derivative(np.array([m.t_end]), 0)[0]
    return RestToRest(y0, y1, m.t0, c * (m.t_end - m.t0))


# --- the check, written out here ----------------------------------------------------------

def margin_floors(system):
    """The required floor of each model margin, from the physics of the safety asked for."""
    p = problem(system).params
    if system in ('overhead_crane', 'rotary_crane'):
        floors = {'rope_tension': 0.1 * p['m'] * G, 'rope_length': 0.3}
        if system == 'rotary_crane':
            floors['trolley_radius'] = 0.5
        return floors
    if system == 'ship':
        return {'delta_max - |delta|': 0.1 * p['delta_max']}
    if system == 'aircraft':
        # 10 % of delta_max - |delta| in trim; the trims here need < 0.02 rad
        floors = {f'{s}_limit': 0.1 * p['delta_max'] - 0.002 for s in ('delta_a', 'delta_e',
                                                                        'delta_r')}
        return dict(floors, thrust=0.0, pitch=0.0)
    return {}


def violations(system, result):
    """Every limit the solved result breaks (inputs, rates by differences, margins)."""
    if not result.success:
        return [result.message]
    doc, model, pr = limits_doc(system), get_model(system), problem(system)
    out = []
    for name, (lo, hi) in (doc.get('limits') or {}).items():
        u = result.u[:, model.u_names.index(name)]
        if u.min() < lo or u.max() > hi:
            out.append(f'{name} in [{u.min():.5g}, {u.max():.5g}] beyond [{lo}, {hi}]')
    for name, rmax in (doc.get('rate_limits') or {}).items():
        rate = np.abs(np.diff(result.u[:, model.u_names.index(name)]) / np.diff(result.t))
        if rate.max() > rmax:
            out.append(f'rate of {name} {rate.max():.5g} > {rmax}')
    if pr.sym.margins:
        g = np.array(pr.sym.f_margins(result.q.T, result.v.T, result.u.T, result.a.T,
                                      pr.p)).T
        for j, mg in enumerate(pr.sym.margins):
            floor = margin_floors(system).get(mg.name, 0.0)
            if g[:, j].min() < floor:
                out.append(f'{mg.name} = {g[:, j].min():.5g} < {floor:.5g}')
    return out


def solved(system, traj):
    return solve(problem(system), traj, Options(dt=dt_of(system)))


def independent_uniform_factor(system, m, rtol=0.01):
    """The smallest uniform slowdown (to rtol) whose solution meets the limits."""
    def ok(c):
        return not violations(system, solved(system, uniformly_scaled(system, m, c)))
    lo, c = 1.0, 2.0
    while not ok(c):
        lo, c = c, 2 * c
        assert c <= 64, 'no uniform slowdown up to 64x'
    hi = c
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


@functools.lru_cache(maxsize=None)
def retimed(name):
    system = MOTIONS[name][0]
    return retime(problem(system), as_trajectory(motion(name)), default_limits(get_model(system)),
                  RetimeOptions(dt=dt_of(system)))


# --- limits as data -----------------------------------------------------------------------

@pytest.mark.parametrize('system', SYSTEMS)
def test_every_builtin_system_ships_limits_with_a_reason_for_each_number(system):
    path = config_dir() / 'limits' / f'{system}.yaml'
    lim = load_limits(str(path), get_model(system))
    assert lim.inputs or lim.rates
    text = path.read_text()
    assert 'reason' in text or 'source' in text
    for line in text.splitlines():    # every entry carries a comment (its source or reason)
        body = line.split('#')[0]
        if ':' in body and any(ch.isdigit() for ch in body) and body.startswith('  '):
            assert '#' in line, f'{path.name}: no reason given for {body.strip()!r}'
    assert default_limits(get_model(system)) == lim


def test_the_shipped_examples_are_within_the_default_limits_and_come_back_unchanged():
    for system in SYSTEMS:
        model = get_model(system)
        data = read_trajectory(str(config_dir() / f'{system}_example.csv'), model.output_names)
        out, r = retime_data(problem(system), data, default_limits(model),
                             RetimeOptions(dt=dt_of(system)))
        assert out is data and not r.changed, (system, r.report())
        assert r.trajectory is not None and r.result.success
        assert r.duration == data.t[-1] - data.t[0]
        assert 'unchanged' in r.report()[0]


@pytest.mark.parametrize('doc, message', [
    ({'limits': {'F9': [0, 1]}}, "unknown input 'F9'"),
    ({'limits': {'F1': [5, 1]}}, 'min 5 is not below max 1'),
    ({'limits': {'F1': 3}}, 'must be [min, max]'),
    ({'rate_limits': {'F1': -2}}, 'must be positive'),
    ({'margins': {'rope_slack': {'min': 0}}}, "unknown margin 'rope_slack'"),
    ({'margins': {'rope_tension': {'fraction': 1.5}}}, 'fraction must be in [0, 1)'),
    ({'retime': {'rate_outputs': ['q']}}, "unknown output 'q'"),
    ({'limit': {}}, "unknown key 'limit'"),
    ({'system': 'ship'}, "limits for 'ship'"),
])
def test_bad_limits_are_refused_with_one_line_naming_the_file(tmp_path, doc, message):
    path = tmp_path / 'lim.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as exc:
        load_limits(str(path), get_model('overhead_crane'))
    text = str(exc.value)
    assert message in text and str(path) in text and '\n' not in text


def test_limits_from_node_parameters_and_ros_files_equal_the_limits_file(tmp_path):
    model = get_model('overhead_crane')
    lim = default_limits(model)
    flat = {f'limits.{k}': list(v) for k, v in lim.inputs.items()}
    flat.update({f'rate_limits.{k}': v for k, v in lim.rates.items()})
    for name, mg in lim.margins.items():
        flat[f'margins.{name}.min'] = mg.minimum
        flat[f'margins.{name}.fraction'] = mg.fraction
    flat.update({'dt': 0.001, 'm': 100.0})            # other node parameters: ignored
    from_params = limits_from_parameters(flat, model)
    assert (from_params.inputs, from_params.rates, from_params.margins) == \
        (lim.inputs, lim.rates, lim.margins)
    path = tmp_path / 'node.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': flat}}))
    ros = load_limits(str(path), model)
    assert (ros.inputs, ros.rates, ros.margins) == (lim.inputs, lim.rates, lim.margins)


def test_saturation_helpers_clip_inputs_and_rates():
    model = get_model('overhead_crane')
    lim = default_limits(model)
    assert clip_inputs(lim, model, [400.0, -200.0, 10.0]).tolist() == [250.0, -130.0, 10.0]
    u = clip_rates(lim, model, np.array([0.0, 0.0, 98.1]), np.array([100.0, -1.0, 0.0]), 0.01)
    assert u.tolist() == [25.0, -1.0, 98.1 - 15.0]


# --- the time law ---------------------------------------------------------------------------

def test_the_time_law_is_smooth_inverts_and_keeps_a_rest_to_rest_paths_rests():
    law = TimeLaw.on_nodes(0.0, 3.0, [1.0, 2.5, 1.3, 3.0, 1.0])
    s = np.linspace(0.0, 3.0, 301)
    assert np.max(np.abs(law.s_of_t(law.t_of_s(s)) - s)) < 1e-14
    path = RestToRest([0.0, 1.0], [2.0, -1.0], 0.0, 3.0)
    r = Retimed(path, law)
    assert np.isclose(r.t_end, law.duration)
    t = np.linspace(0.1, r.t_end - 0.1, 50)
    for k in range(5):          # derivatives 1..5 are those of the lower order (C4 and more)
        h = 1e-4
        fd = (r.derivative(t + h, k) - r.derivative(t - h, k)) / (2 * h)
        scale = np.max(np.abs(r.derivative(t, k + 1)))
        assert np.max(np.abs(fd - r.derivative(t, k + 1))) < 1e-5 * scale, k
    ends = np.array([r.t0, r.t_end])
    for k in range(1, 5):
        assert np.max(np.abs(r.derivative(ends, k))) < 1e-12
    jet = r.jet(1.7, 8)
    assert np.allclose(jet[:5], [r.derivative(np.array([1.7]), k)[0] for k in range(5)])


def test_the_ships_rudder_along_a_track_does_not_depend_on_the_speed():
    """Why vehicles are retimed through their velocity: the same turn at half the speed
    (a uniform time-scaling of the track) needs the same rudder."""
    m = ship_turn()
    pr = problem('ship')
    fast = solve(pr, m.trajectory(), Options(dt=0.05, check_margins=False))
    slow = solve(pr, Samples(m.t, m.y, m.yd, m.ydd).scaled(2.0, np.array([False, False])),
                 Options(dt=0.05, check_margins=False))
    peak = np.abs(fast.u[:, 0]).max()
    assert peak > 3.0 and abs(np.abs(slow.u[:, 0]).max() / peak - 1) < 1e-4


# --- retiming the motions that break a limit ------------------------------------------------

@pytest.mark.parametrize('name', list(MOTIONS))
def test_a_motion_beyond_the_limits_is_retimed_within_them(name):
    system, _, _ = MOTIONS[name]
    m = motion(name)
    path = as_trajectory(m)
    original = violations(system, solved(system, path))
    assert MOTIONS[name][2] in ' '.join(original), original
    r = retimed(name)
    assert r.changed and r.result.success
    # checked on the solution of the retimed samples, and again on a fresh solve of them
    assert violations(system, r.result) == []
    again = solved(system, Sampled(r.samples.t, r.samples.y, r.samples.yd, r.samples.ydd))
    assert violations(system, again) == []
    c = independent_uniform_factor(system, m)
    T0 = path.t_end - path.t0
    assert abs(r.uniform_factor / c - 1) <= 0.10, (r.uniform_factor, c)
    assert r.duration <= 1.10 * c * T0
    assert r.duration <= r.uniform_duration * (1 + 1e-9) or r.note
    lines = r.report()
    assert any(line.startswith('active: ') for line in lines)
    if isinstance(m, Samples):         # vehicles: the start velocity is kept
        assert np.allclose(r.samples.yd[0], m.yd[0], atol=1e-9)
        assert r.samples.yd.shape[1] == m.yd.shape[1] and r.samples.ydd is not None
    else:                               # rest-to-rest: the rests are kept
        for d in (r.samples.yd, r.samples.ydd):
            assert np.max(np.abs(d[[0, -1]])) < 1e-12
    DURATIONS[name] = {'given': T0, 'independent_uniform': c * T0,
                       'uniform': r.uniform_duration, 'retimed': r.duration,
                       'shorter_than_uniform_%': 100 * (1 - r.duration / r.uniform_duration),
                       'active': '; '.join(x.describe() for x in r.active)}


def test_the_retimed_samples_go_through_a_file_unchanged(tmp_path):
    r = retimed('overhead_crane_fast_traverse')
    path = str(tmp_path / 'retimed.csv')
    write_trajectory_csv(path, r.samples)
    back = read_trajectory(path, get_model('overhead_crane').output_names)
    for a, b in ((back.t, r.samples.t), (back.y, r.samples.y), (back.yd, r.samples.yd),
                 (back.ydd, r.samples.ydd)):
        assert np.array_equal(a, b)
    assert np.allclose(np.diff(back.t)[:-1], 0.01)


def test_a_goal_is_reached_as_fast_as_the_limits_allow():
    pr = problem('overhead_crane')
    lim = default_limits(pr.model)
    r = retime_goal(pr, [0.0, 0.0, -4.0], [2.0, 1.0, -3.0], lim, RetimeOptions(dt=0.01))
    assert r.changed and violations('overhead_crane', r.result) == []
    assert np.allclose(r.samples.y[-1], [2.0, 1.0, -3.0], atol=1e-9)


# --- paths no timing can fix --------------------------------------------------------------

@pytest.mark.parametrize('system, path, limits, reason', [
    ('overhead_crane', RestToRest([0, 0, -2], [1, 0, 0.5], 0, 3), None, 'rope_length'),
    ('rotary_crane', RestToRest([4, 0, -4], [-3, 0, -4], 0, 6), None, 'trolley_radius'),
    ('elastic_arm', RestToRest([0.5, 0], [0, 0], 0, 1), {'limits': {'tau1': [-5.0, 5.0]}},
     'input tau1 must be'),
    ('ship', 'fast', None, 'input T must be'),
])
def test_a_path_no_timing_can_fix_is_refused_with_the_reason(system, path, limits, reason):
    model = get_model(system)
    if path == 'fast':      # 3 -> 10 m/s: beyond the steady speed at full thrust (8.1 m/s)
        t, x, u, a = speed_change(3.0, 10.0, 5.0, 60.0, 100.0, 0.5)
        z = np.zeros_like(t)
        path = Sampled(t, np.c_[x, z], np.c_[u, z], np.c_[a, z])
    lim = default_limits(model) if limits is None else limits_from_mapping(limits, model, 'test')
    with pytest.raises(PathInfeasible) as exc:
        retime(problem(system), path, lim, RetimeOptions(dt=dt_of(system)))
    text = str(exc.value)
    assert 'no timing makes this path feasible' in text and reason in text and '\n' not in text


def test_zz_summary_of_the_durations(capsys):
    """Prints the durations (pytest -n 0 -s); the numbers of doc/retime.md."""
    with capsys.disabled():
        for name, d in DURATIONS.items():
            print(f"\n{name}: given {d['given']:.4g} s, independent uniform "
                  f"{d['independent_uniform']:.4g} s, uniform {d['uniform']:.4g} s, retimed "
                  f"{d['retimed']:.4g} s ({d['shorter_than_uniform_%']:.1f} % shorter); "
                  f"active: {d['active']}")
