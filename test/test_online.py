"""The online planner (ul_inverse.loop.planner) and the plant side (nodes.simulation),
without ROS: goals, splices, receding windows, determinism, feedback gains, closed loop."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from ul_inverse.core.equilibrium import steady_state
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import JOIN_ORDER, OnGrid, derivatives_at
from ul_inverse.loop.gains import Gains, GainsError, configured_gains, gains_from_mapping
from ul_inverse.loop.goals import Goal, GoalError, check_goal
from ul_inverse.loop.planner import PAST_KEPT, Planner, PlannerConfig
from ul_inverse.loop.processes import ros_args, ros_value
from ul_inverse.loop.simulation import PlanTable, PlantSim, initial_state
from ul_inverse.paths import config_dir

DT = 1e-3


def problem(name: str, links: int | None = None, **params) -> Problem:
    return Problem(get_model(name, {'links': links} if links else {}), params)


def to(model, target, T, *, start=None, vel=True) -> Goal:
    """One point: the target at rest T seconds after the start."""
    y = np.atleast_2d(np.asarray(target, float))
    z = np.zeros_like(y) if vel else None
    return Goal(names=model.output_names, time_from_start=np.array([T]), positions=y,
                velocities=z, accelerations=z, start=start)


def layout(p: Problem):
    return p.sym.layout


# --- goals ---------------------------------------------------------------------------------

CRANE = get_model('overhead_crane')
NAMES = CRANE.output_names


def goal(**kw) -> Goal:
    base = dict(names=NAMES, time_from_start=np.array([1.0, 2.0]),
                positions=np.array([[0, 0, -1.0], [1, 0, -1.0]]))
    base.update(kw)
    return Goal(**base)


@pytest.mark.parametrize('kw, match', [
    (dict(names=()), 'joint_names is empty'),
    (dict(names=('x', 'y', 'w')), r'are not the outputs of the model \[x, y, z\]'),
    (dict(names=('x', 'x', 'z')), "lists 'x' twice"),
    (dict(time_from_start=np.array([])), 'has no points'),
    (dict(positions=np.zeros((2, 2))), r'positions has shape \(2, 2\), expected \(2, 3\)'),
    (dict(positions=np.array([[0, 0, -1.0], [np.nan, 0, -1]])), "point 1: positions of 'x' is nan"),
    (dict(time_from_start=np.array([2.0, 1.0])), r'strictly increasing \(point 1: 1 s after 2 s\)'),
    (dict(time_from_start=np.array([-1.0, 1.0])), 'must not be negative'),
    (dict(velocities=np.array([[0, 0, 0], [1.0, 0, 0]])), 'last point must be at rest'),
    (dict(accelerations=np.zeros((2, 3))), 'accelerations given without velocities'),
])
def test_a_bad_goal_is_refused_with_the_reason(kw, match):
    with pytest.raises(GoalError, match=match):
        check_goal(goal(**kw), NAMES)


def test_goal_columns_are_put_in_the_model_order():
    g = check_goal(goal(names=('z', 'x', 'y'), positions=np.array([[-1, 0, 0], [-2, 1, 0.5]])),
                   NAMES)
    np.testing.assert_array_equal(g.positions, [[0, 0, -1], [1, 0.5, -2]])


# --- the planner -----------------------------------------------------------------------

def test_without_a_goal_the_planner_holds_the_static_equilibrium():
    p = problem('overhead_crane')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    L = layout(p)
    q, _, u = steady_state(p, np.array([0, 0, -1.0]), np.zeros(3))
    for t in (0.0, 0.5, 3.0):
        pl.replan(t)
        z = pl.sample(t)
        np.testing.assert_allclose(z[L.q], q, atol=1e-12)
        np.testing.assert_allclose(z[L.u], u, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(z[L.v], 0, atol=1e-12)
    assert pl.t_last >= 3.0 + 2.0 - 1e-9


@pytest.mark.parametrize('full', [False, True])
def test_rerooted_windows_repeat_the_solution_bit_for_bit(full):
    p = problem('overhead_crane')
    a = Planner(p, PlannerConfig(full_resolve=full), t_now=0.0)
    b = Planner(p, PlannerConfig(), t_now=0.0)
    g = to(p.model, [1.0, 0.5, -2.0], 3.0, start=0.2)
    a.submit(g, 0.0)
    b.submit(g, 0.0)
    for t in np.arange(0.0, 4.0, 0.1):          # a replans every 0.1 s, b every 0.37 s
        a.replan(t)
        if abs(t / 0.37 - round(t / 0.37)) < 0.15:
            b.replan(t)
        k = a.grid_floor(t)
        for j in range(k, min(a.k_last, b.k_last, k + 300)):
            assert np.array_equal(a.row(j), b.row(j)), (t, j)


def test_the_plan_keeps_its_past_as_it_was_planned():
    """Measured outputs that arrive late are compared with the plan for their time: the
    rows from PAST_KEPT before the root on are kept, unchanged since they were the present."""
    p = problem('overhead_crane')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    pl.submit(to(p.model, [1.0, 0.5, -2.0], 3.0, start=0.2), 0.0)
    seen = {}
    for t in np.arange(0.0, 5.0, 0.1):
        pl.replan(t)
        k = pl.grid_floor(t)
        seen[k] = pl.row(k).copy()
        assert pl.k_first == max(k - pl.n_past, -pl.need + 1), (t, pl.k_first)
    for k, z in seen.items():
        if k >= pl.k_first:
            assert np.array_equal(pl.row(k), z), k
    assert pl.n_past == round(PAST_KEPT / pl.dt)
    assert sum(k >= pl.k_first for k in seen) == round(PAST_KEPT / 0.1) + 1


@pytest.mark.parametrize('name, measured', [
    ('two_mass_rest_to_rest_after_a_hold', 3.7e-9),
    ('overhead_crane_rest_to_rest_after_a_hold', 2.9e-8)])
def test_a_sampled_goal_leaving_a_hold_is_followed_to_the_closed_form(name, measured):
    """Samples (y, y', y'' every 1 ms) at rest, then a C4 rest-to-rest move: u' jumps where
    it leaves and where it arrives, and the planner restarts the method there as the
    offline solve does (without: 1.1e-3 and 3.9e-3 of the peak of u, BDF4's ringing)."""
    from sampled_support import CASES, problem as case_problem
    case = CASES[name]
    full = case.samples(1e-3)
    p = case_problem(case.system, case.params, case.structural)
    t = full.t
    at = 0.5
    g = Goal(names=p.model.output_names, time_from_start=t - t[0] + at,
             positions=full.derivative(t, 0), velocities=full.derivative(t, 1),
             accelerations=full.derivative(t, 2), start=0.0)
    pl = Planner(p, PlannerConfig(horizon=t[-1] - t[0] + 1.5), t_now=0.0,
                 start_outputs=full.derivative(t[:1], 0)[0])
    pl.submit(g, 0.0)
    ks, rows = pl.window(0.0)
    tt = ks * pl.dt
    sel = (tt >= at) & (tt <= t[-1] - t[0] + at)
    exact = case.exact_u(tt[sel] - at + t[0]).reshape(sel.sum(), -1)
    u = rows[sel][:, p.sym.layout.u]
    assert np.max(np.abs(u - exact) / np.max(np.abs(exact), axis=0)) <= 3 * measured


def test_the_online_solution_matches_the_offline_solve_of_the_same_motion():
    p = problem('two_mass')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    rep = pl.submit(to(p.model, [0.5], 2.0, start=0.5), 0.0)
    plan = pl.plan          # gamma as spliced (replans trim what lies before their root)
    for t in np.arange(0.0, 2.0, 0.1):
        pl.replan(t)
    L = layout(p)
    # offline: the same gamma from t = 0.3, at rest there, to the end of the motion; the
    # rows held online cover it (the plan's past and the window)
    traj = OnGrid(plan, DT)
    traj.t0, traj.t_end = 0.3, 2.9
    res = solve(p, traj, Options(dt=DT, method=pl.options.method))
    assert res.success
    assert pl.k_first <= pl.grid_floor(0.3) and pl.grid_floor(2.9) <= pl.k_last
    rows = np.array([pl.row(pl.grid_floor(t)) for t in res.t])
    peak = np.max(np.abs(res.u))
    assert peak > 1.0, peak                     # the move itself, not rest against rest
    err = np.max(np.abs(rows[:, L.u] - res.u))
    assert err <= 4e-10 * peak, err             # measured: 4.7e-10 N of 3.59 N
    assert rep.t_splice == pytest.approx(0.5)


def crane_planner_in_motion(until: float) -> tuple[Problem, Planner]:
    """The crane's planner on a 6 s move to (2, 1, -3) from t = 0.5, replanned every
    0.1 s from 0 to before ``until``."""
    p = problem('overhead_crane')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    pl.submit(to(p.model, [2.0, 1.0, -3.0], 6.0, start=0.5), 0.0)
    for t in np.arange(0.0, until, 0.1):
        pl.replan(t)
    return p, pl


def test_a_goal_is_joined_smoothly_to_the_derivatives_of_the_plan():
    p, pl = crane_planner_in_motion(2.0)
    before = pl.plan
    rep = pl.submit(to(p.model, [0.0, 2.0, -2.0], 4.0), 2.0)
    t_s = rep.t_splice
    assert 2.0 < t_s <= 2.0 + 0.011
    d_old = derivatives_at(before, t_s, JOIN_ORDER)
    d_new = derivatives_at(pl.plan, t_s, JOIN_ORDER)
    scale = np.maximum(np.abs(d_old), 1.0)
    assert np.max(np.abs(d_new - d_old) / scale) < 1e-9
    assert rep.t_first == pytest.approx(2.0 + 4.0)


def _u_steps(pl: Planner, p: Problem, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    L = layout(p)
    ks = np.arange(pl.grid_floor(t0), pl.grid_floor(t1))
    u = np.array([pl.row(k)[L.u] for k in ks])
    return ks * pl.dt, np.max(np.abs(np.diff(u, axis=0)), axis=1)


def test_a_goal_replaced_mid_motion_makes_no_jump_in_u_beyond_the_new_motions_own_steps():
    p, pl = crane_planner_in_motion(3.0)
    rep = pl.submit(to(p.model, [-1.0, 0.0, -1.5], 4.0), 3.0)
    for t in np.arange(3.0, 3.5, 0.1):
        pl.replan(t)
    t, du = _u_steps(pl, p, rep.t_splice - 0.05, rep.t_splice + 0.2)
    i = int(np.argmin(np.abs(t - rep.t_splice)))
    jump = du[i]                                  # u(t_s + dt) - u(t_s)
    own = np.max(du[i + 1:i + 101])               # the new motion's own steps after it
    assert jump <= own, (jump, own)
    assert jump <= 1.2 * max(du[i - 1], du[i + 1])


def test_a_first_point_elsewhere_at_time_zero_gets_a_transition_and_says_so():
    p = problem('two_mass')
    pl = Planner(p, PlannerConfig(transition_time=1.5, transition_accel=10.0), t_now=0.0)
    g = Goal(names=('s',), time_from_start=np.array([0.0, 2.0]),
             positions=np.array([[0.3], [0.5]]))
    rep = pl.submit(g, 1.0)
    assert rep.transition == pytest.approx(1.5)
    assert 'transition of 1.5 s inserted' in rep.note
    assert rep.t_first == pytest.approx(rep.t_splice + 1.5)
    np.testing.assert_allclose(pl.plan.derivative([rep.t_first], 0), [[0.3]], atol=1e-12)


def test_a_first_point_where_the_plan_is_continues_it_without_transition():
    p = problem('two_mass')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    g = Goal(names=('s',), time_from_start=np.array([0.0, 2.0]),
             positions=np.array([[0.0], [0.5]]))
    rep = pl.submit(g, 1.0)
    assert rep.transition is None and rep.note == 'continues the plan'
    assert rep.t_first == pytest.approx(rep.t_splice)


def test_a_stamped_goal_starts_at_its_stamp_and_a_late_one_now():
    p = problem('two_mass')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    rep = pl.submit(to(p.model, [0.5], 2.0, start=3.0), 0.0)
    assert rep.t_splice == pytest.approx(3.0) and rep.t_first == pytest.approx(5.0)
    rep = pl.submit(to(p.model, [0.2], 2.0, start=0.5), 1.0)
    assert rep.t_splice == pytest.approx(1.01) and 'spliced at now' in rep.note


@pytest.mark.parametrize('t_now, reason', [
    # at rest (the first goal is over): a vertical drop faster than g, refused by the
    # margin; the goal starts at t_now + splice_lead
    (5.0, r'infeasible at t=5\.\d+ s: slack rope: the rope tension is not positive'),
    # while the payload still moves sideways: the rope turns horizontal and Newton fails
    # just before the slack (doc/cranes.md); the motion's own margin names the cause
    (1.0, r"infeasible at t=1\.\d+ s: slack rope: the rope tension is not positive \(the "
          r"payload would need z'' <= -g\) \(the motion's z'' \+ g = -[0-9.e-]+\); the solve "
          r"stopped before it: failed at t=1\.\d+ s: Newton did not converge$"),
], ids=['from_rest', 'in_motion'])
def test_an_infeasible_goal_is_refused_and_the_plan_is_kept(t_now, reason):
    p = problem('overhead_crane')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    pl.submit(to(p.model, [1.0, 0.0, -2.0], 4.0, start=0.2), 0.0)
    rows = pl._rows.copy()
    plan = pl.plan
    with pytest.raises(GoalError, match=r'cannot follow it: ' + reason):
        pl.submit(to(p.model, [1.0, 0.0, -6.0], 1.5), t_now)
    assert pl.plan is plan and np.array_equal(pl._rows, rows)
    assert pl.counters.goals_refused == 1 and 'goal refused' in pl.last_error


def test_a_window_that_cannot_be_solved_brings_the_plan_to_rest_and_says_why():
    p = problem('overhead_crane')
    pl = Planner(p, PlannerConfig(check_horizon=1.0), t_now=0.0)
    # accepted on its first second; the drop at 3 s is faster than g
    zeros = np.zeros((3, 3))
    g = Goal(names=NAMES, time_from_start=np.array([0.0, 3.0, 3.6]),
             positions=np.array([[0, 0, -1.0], [0.5, 0, -1.0], [0.5, 0, -6.0]]),
             velocities=zeros, accelerations=zeros)
    rep = pl.submit(g, 0.0)
    assert 'checked up to' in rep.note
    reports = [pl.replan(t) for t in np.arange(0.1, 4.0, 0.1)]
    failed = [r for r in reports if not r.ok]
    assert failed and failed[0].status == 'infeasible', failed[:1]
    assert 'slack rope' in failed[0].message, failed[0].message
    assert 'stopping at' in pl.last_error, pl.last_error
    assert all(r.ok for r in reports[reports.index(failed[0]) + 1:])
    assert np.all(np.isfinite(pl._rows))
    L = layout(p)
    z_end = pl.row(pl.k_last)
    assert np.max(np.abs(z_end[L.v])) < 1e-6          # at rest again
    assert z_end[L.q][2] < 6.0                         # the rope never paid out to -6


@pytest.mark.filterwarnings('ignore::RuntimeWarning')
def test_the_plan_never_holds_non_finite_rows():
    p = problem('two_mass')
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    # refused by the range check (core.files.MAX_OUTPUT_VALUE) before the solver's own guard
    with pytest.raises(GoalError, match='non-finite value|far out of any working range'):
        pl.submit(to(p.model, [1e308], 0.5), 0.0)
    pl.replan(1.0)
    assert np.all(np.isfinite(pl._rows))


@pytest.mark.parametrize('kw, match', [
    (dict(dt=0.0), 'dt must be a positive'),
    (dict(horizon=0.005), 'must hold at least 10 steps'),
    (dict(method='rk4'), "unknown method 'rk4'"),
])
def test_bad_planner_settings_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        PlannerConfig(**kw)


# --- plant side --------------------------------------------------------------------------

def test_plan_tables_interpolate_cubics_exactly():
    tt = np.linspace(0, 1, 11)
    f = lambda t: 1 + 2 * t - 3 * t ** 2 + 0.5 * t ** 3
    df = lambda t: 2 - 6 * t + 1.5 * t ** 2
    table = PlanTable()
    table.update(tt, f(tt)[:, None], df(tt)[:, None])
    t = np.array([0.0, 0.033, 0.5, 0.97, 1.0])
    val, rate = table.at_many(t)
    np.testing.assert_allclose(val[:, 0], f(t), atol=1e-13)
    assert table.at_many(np.array([1.2])) is None and table.at_many(np.array([0.5, 1.2])) is None


def test_a_plant_lagging_behind_the_plans_still_gets_the_plan_made_for_its_time():
    """Plans every 20 ms, each from its stamp for 1 s; the plant, 130 ms behind on a busy
    core, asks for times before the latest plan begins: it gets the newest plan that covers
    them (the plan made for that time), not a fallback, and superseded plans are let go."""
    table = PlanTable()
    for k in range(200):
        s = 0.02 * k
        tt = s + np.linspace(0.0, 1.0, 51)
        table.update(tt, np.full((51, 1), float(k)))
        t = s - 0.13 + 0.001 * np.arange(5)            # a batch of substeps, 130 ms behind
        if t[0] < 0:
            continue
        got = table.at_many(t)
        assert got is not None, k
        newest_covering = max(j for j in range(k + 1) if 0.02 * j <= t[0])
        np.testing.assert_array_equal(got[0][:, 0], newest_covering)
    assert len(table._tables) <= 8
    assert table.at_many(np.array([0.5])) is None      # let go: the plant is past it


def test_gains_from_the_config_file_fit_their_models():
    for name, links in (('two_mass', None), ('elastic_arm', 2), ('elastic_arm', 1),
                        ('overhead_crane', None)):
        model = get_model(name, {'links': links} if links else {})
        entry = configured_gains(model, config_dir())
        assert entry is not None, name
        g = gains_from_mapping(model, entry)
        assert np.any(g.Kp) and np.all(np.isfinite(g.Kd))


@pytest.mark.parametrize('table, match', [
    ({'F9': {'s1': [1, 1]}}, "unknown input 'F9'"),
    ({'F1': {'w': [1, 1]}}, "unknown coordinate or output 'w'"),
    ({'F1': {'s1': [1]}}, r'F1.s1 must be \[kp, kd\]'),
])
def test_bad_gains_are_refused(table, match):
    with pytest.raises(GainsError, match=match):
        gains_from_mapping(CRANE, table)


def _closed_loop_eigenvalues(p: Problem, gains: Gains, y) -> np.ndarray:
    import casadi as ca
    q, _, u = initial_state(p, np.asarray(y, float))
    n = p.model.n
    x = ca.SX.sym('x', 2 * n)
    uu = ca.SX.sym('u', p.model.m)
    qd, vd = p.sym.f_forward(x[:n], x[n:], uu, p.p)
    f = ca.vertcat(qd, vd)
    A, B = (np.array(a.full()) for a in ca.Function(
        'lin', [x, uu], [ca.jacobian(f, x), ca.jacobian(f, uu)])(np.r_[q, np.zeros(n)], u))
    Kp, Kd = gains.state_matrices(p.C(q))
    return np.linalg.eigvals(A - B @ np.hstack([Kp, Kd]))


@pytest.mark.parametrize('name, links, rests', [
    ('two_mass', None, [[0.0], [3.0]]),
    ('elastic_arm', 2, [[0, 0], [0.8, -0.5], [1.5, 0.5], [-1, 1]]),
    ('elastic_arm', 1, [[0.0], [1.0], [2.5]]),
    ('overhead_crane', None, [[0, 0, -0.3], [0, 0, -1], [2, 1, -3], [0, 0, -8]]),
])
def test_the_configured_gains_damp_every_mode_at_rest(name, links, rests):
    p = problem(name, links)
    g = gains_from_mapping(p.model, configured_gains(p.model, config_dir()))
    for y in rests:
        ev = _closed_loop_eigenvalues(p, g, y)
        zeta = -ev.real / np.abs(ev)
        assert np.min(zeta) > 0.02, (y, np.min(zeta))


def closed_loop(name: str, links, plant_params: dict, offset, target, T: float, sim: float):
    """Planner + plant in one process (no DDS): tracking error |y - Phi(q_d)| over time."""
    p = problem(name, links)
    pp = Problem(p.model, plant_params)
    pl = Planner(p, PlannerConfig(), t_now=0.0)
    q0, v0, _ = initial_state(pp, pl.start_outputs, output_offset=offset)
    g = gains_from_mapping(p.model, configured_gains(p.model, config_dir()))
    plant = PlantSim(pp, q0, v0, h=DT, gains=g)
    pl.submit(to(p.model, target, T, start=0.5), 0.0)
    L = layout(p)
    err, ts = [], []
    for k in range(0, int(round(sim / DT)), 5):
        if k % 100 == 0:
            pl.replan(k * DT)
        Z = np.array([pl.row(k + j) for j in range(5)])
        X, _ = plant.advance(Z[:, L.u], Z[:, L.q], Z[:, L.v])
        ts.append((k + 5) * DT)
        err.append(np.linalg.norm(pp.Phi(X[-1, :p.model.n]) - p.Phi(pl.row(k + 5)[L.q])))
    return np.array(ts), np.array(err)


@pytest.mark.parametrize('name, links, params, offset, target, T, bound', [
    # measured RMS after 2 s: 1.61e-3 m, 1.04e-2 rad, 1.59e-2 rad, 3.92e-3 m
    ('two_mass', None, {'m2': 1.1}, [0.1], [1.0], 3.0, 0.005),
    ('elastic_arm', 2, {'m': [1.1, 1.1]}, [0.1, 0.0], [0.8, -0.5], 3.0, 0.02),
    ('elastic_arm', 1, {'MgL': 11.0}, [0.1], [1.0], 3.0, 0.03),
    ('overhead_crane', None, {'m': 110.0}, [0.1, 0.0, 0.0], [2.0, 1.0, -3.0], 6.0, 0.01),
])
def test_feedforward_plus_feedback_tracks_despite_mismatch_and_offset(
        name, links, params, offset, target, T, bound):
    t, err = closed_loop(name, links, params, offset, target, T, sim=T + 2.5)
    rms = math.sqrt(np.mean(err[t >= 2.0] ** 2))
    assert rms <= bound, rms


@pytest.mark.parametrize('name, links, offset, target, T, bound', [
    # measured RMS after 2 s with the exact plant: 2.9e-5 m, 1.1e-5 rad, 2.05e-4 rad; with
    # the feedforward's change from its first row scaled to 80 % (tried, not kept):
    # 3.0e-3 m, 5.0e-3 rad, 1.6e-2 rad, so feedback cannot hide a feedforward 20 % off.
    # (The crane is left out: its 0.1 m offset swings out slowly, 3.5e-3 m at 100 %, 8.3e-3
    # at 80 %, too close to tell apart.)
    ('two_mass', None, [0.1], [1.0], 3.0, 1e-4),
    ('elastic_arm', 2, [0.1, 0.0], [0.8, -0.5], 3.0, 3.5e-5),
    ('elastic_arm', 1, [0.1], [1.0], 3.0, 6e-4),
])
def test_with_the_exact_plant_the_feedforward_does_the_tracking(name, links, offset, target, T,
                                                                bound):
    t, err = closed_loop(name, links, {}, offset, target, T, sim=T + 2.5)
    rms = math.sqrt(np.mean(err[t >= 2.0] ** 2))
    assert rms <= bound, rms


# --- odds and ends -----------------------------------------------------------------------

def test_the_planner_and_the_plant_side_import_no_ros():
    code = ('import sys, ul_inverse.core, ul_inverse.loop.planner, ul_inverse.loop.simulation, '
            'ul_inverse.loop; bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rcl_interfaces", "sensor_msgs")]; print(bad); sys.exit(bool(bad))')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ros_arguments_are_written_as_yaml_values():
    assert ros_value(True) == 'true' and ros_value(2.0) == '2.0' and ros_value(3) == '3'
    assert ros_value([1, 2.5]) == '[1.0, 2.5]'
    assert ros_args({'m': 110.0}, ['f.yaml']) == ['--ros-args', '--params-file', 'f.yaml',
                                                  '-p', 'm:=110.0']
