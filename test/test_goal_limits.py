"""Goals against the limits in the planner (ul_inverse.loop.goal_limits): refused by default
with the limit named, retimed with ``retime``, and the retimed plan checked here against the
numbers of the limits file read with PyYAML (not through ul_inverse.core.limits), its
duration against the shortest uniform slowdown the planner itself accepts (bisection)."""
import numpy as np
import pytest
import yaml

from ul_inverse.core.limits import limits_path
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.loop.goal_limits import newly_saturated, node_limits, saturation_phrase
from ul_inverse.loop.goals import Goal, GoalError
from ul_inverse.loop.planner import Planner, PlannerConfig

GOAL_AT = 0.5       # s, the goal's first point (time_from_start)
POINTS = 41         # samples of the goal (positions, velocities, accelerations)


def crane():
    model = get_model('overhead_crane')
    return model, Problem(model)


def planner(problem, retime, **kw):
    limits = node_limits(problem.model, '')
    return Planner(problem, PlannerConfig(limits=limits, retime=retime, **kw), t_now=0.0)


def rest_to_rest_goal(model, y0, y1, T, at=GOAL_AT):
    path = RestToRest(np.asarray(y0, float), np.asarray(y1, float), 0.0, T)
    s = np.linspace(0.0, T, POINTS)
    return Goal(names=tuple(model.output_names), time_from_start=s + at,
                positions=path.derivative(s, 0), velocities=path.derivative(s, 1),
                accelerations=path.derivative(s, 2))


def file_limits(system):
    with open(limits_path(system)) as f:
        doc = yaml.safe_load(f)
    return doc.get('limits', {}), doc.get('rate_limits', {})


def followed(pl, t_end, step=0.5):
    """(t, rows) of the plan from 0 to t_end, the window re-rooted every ``step`` s as the
    node does (the held rows cover one horizon only)."""
    ks, rows = [], []
    t = 0.0
    while t <= t_end:
        report = pl.replan(t)
        assert report.ok, report.message
        k, r = pl.window(t)
        sel = k < pl.grid_floor(t + step)
        ks.append(k[sel])
        rows.append(r[sel])
        t += step
    return np.concatenate(ks) * pl.dt, np.vstack(rows)


def plan_inputs(pl, t_end):
    t, rows = followed(pl, t_end)
    return t, rows[:, pl.problem.sym.layout.u]


def within_file_limits(model, t, u):
    """The largest breach of the file's input ranges and rate limits (<= 0: none), in
    units of each limit."""
    ranges, rates = file_limits(model.name)
    worst = -np.inf
    for name, (lo, hi) in ranges.items():
        x = u[:, model.u_names.index(name)]
        worst = max(worst, float(np.max((x - hi) / (hi - lo))),
                    float(np.max((lo - x) / (hi - lo))))
    for name, rmax in rates.items():
        r = np.abs(np.diff(u[:, model.u_names.index(name)]) / np.diff(t))
        worst = max(worst, float(np.max(r / rmax - 1.0)))
    return worst


def test_a_crane_goal_too_fast_is_refused_by_default_with_the_limit_named():
    model, problem = crane()
    pl = planner(problem, retime=False)
    before = pl.window(0.0)[1].copy()
    y0 = pl.start_outputs
    goal = rest_to_rest_goal(model, y0, y0 + [2.0, 1.0, 0.0], 2.0)
    with pytest.raises(GoalError, match=r'needs more than the machine has: (rate of |input )'
                                        r'F1 .*limit.*retime:=true'):
        pl.submit(goal, 0.0)
    assert np.array_equal(pl.window(0.0)[1], before)      # the plan stays as it was
    assert pl.counters.goals_refused == 1


def test_a_goal_within_the_limits_is_taken_as_it_is():
    model, problem = crane()
    pl = planner(problem, retime=True)
    y0 = pl.start_outputs
    goal = rest_to_rest_goal(model, y0, y0 + [0.5, 0.2, 0.0], 8.0)
    fitted = pl.fit(goal)
    assert fitted.goal is goal and not fitted.changed and fitted.note == ''
    report = pl.submit(fitted.goal, 0.0, note=fitted.note)
    assert report.t_end == pytest.approx(GOAL_AT + 8.0)


def accepted_duration(model, problem, y0, y1, T):
    pl = planner(problem, retime=False)
    try:
        pl.submit(rest_to_rest_goal(model, y0, y1, T), 0.0)
        return True
    except GoalError:
        return False


def shortest_uniform(model, problem, y0, y1, T):
    """The shortest duration (to 1 %) the planner accepts without retiming: bisection."""
    lo, hi = T, 2 * T
    while not accepted_duration(model, problem, y0, y1, hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 0.01 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if accepted_duration(model, problem, y0, y1, mid) else (mid, hi)
    return hi


def test_a_crane_goal_too_fast_is_retimed_within_the_limits_and_near_the_shortest():
    model, problem = crane()
    pl = planner(problem, retime=True)
    y0 = pl.start_outputs
    y1 = y0 + [2.0, 1.0, 0.0]
    fitted = pl.fit(rest_to_rest_goal(model, y0, y1, 2.0))
    assert fitted.changed and 'retimed to' in fitted.note
    report = pl.submit(fitted.goal, 0.0, note=fitted.note)
    assert report.note.startswith('retimed to')
    duration = report.t_end - report.t_first
    t, rows = followed(pl, report.t_end + 1.0)
    assert within_file_limits(model, t, rows[:, problem.sym.layout.u]) <= 0.0
    # it arrives where the goal said, at rest
    y_end = problem.Phi(rows[-1, problem.sym.layout.q])
    assert np.max(np.abs(y_end - y1)) < 1e-6
    T_u = shortest_uniform(model, problem, y0, y1, 2.0)
    # measured: retimed 3.28 s, shortest uniform accepted ~3.3 s
    assert duration <= 1.1 * T_u, (duration, T_u)
    assert duration > 2.0


def test_a_payload_above_the_rails_is_refused_with_the_reason_whatever_the_timing():
    model, problem = crane()
    pl = planner(problem, retime=True)
    y0 = pl.start_outputs
    goal = rest_to_rest_goal(model, y0, y0 + [0.0, 0.0, 1.5], 3.0)   # z from -1 to +0.5
    with pytest.raises(GoalError, match=r'no timing makes this path feasible'):
        pl.fit(goal)
    assert pl.counters.goals_refused == 1


def smooth_turn(y0, v0, turn, T, at, points=400):
    """A turn by ``turn`` rad in T s at constant speed from y0 + v0 at along v0: the heading
    rises by the degree-9 rest-to-rest polynomial (curvature 0 at both ends, C4), the track
    its integral (Simpson on a fine grid). Positions, velocities, accelerations."""
    from scipy.integrate import cumulative_simpson
    speed = float(np.hypot(*v0))
    psi0 = float(np.arctan2(v0[1], v0[0]))
    fine = np.linspace(0.0, T, 20 * points + 1)
    head = RestToRest([0.0], [turn], 0.0, T)
    psi, psid = psi0 + head.derivative(fine, 0)[:, 0], head.derivative(fine, 1)[:, 0]
    vel = speed * np.column_stack([np.cos(psi), np.sin(psi)])
    acc = speed * psid[:, None] * np.column_stack([-np.sin(psi), np.cos(psi)])
    pos = y0 + v0 * at + np.column_stack([cumulative_simpson(vel[:, j], x=fine, initial=0.0)
                                          for j in range(2)])
    pick = slice(None, None, 20)
    return fine[pick] + at, pos[pick], vel[pick], acc[pick]


def test_a_ship_turn_too_tight_for_the_rudder_is_retimed_in_the_loop_planner():
    model = get_model('ship')
    problem = Problem(model)
    cfg = dict(dt=0.01, horizon=10.0, check_horizon=300.0)
    refuse, retime = planner(problem, False, **cfg), planner(problem, True, **cfg)
    y0, v0 = refuse.start_outputs, refuse.start_velocity
    T = 20.0                        # a quarter turn in 20 s: far beyond the rudder
    t, pos, vel, acc = smooth_turn(y0, v0, 0.5 * np.pi, T, at=1.0)
    goal = Goal(names=tuple(model.output_names), time_from_start=t, positions=pos,
                velocities=vel, accelerations=acc)
    # the rudder's range is the model's own margin too: the solver stops there, or the
    # limits file's reserve or the rudder's rate is broken
    with pytest.raises(GoalError, match=r'rudder angle needed exceeds its limit|'
                                        r'needs more than the machine has: .*delta'):
        refuse.submit(goal, 0.0)
    fitted = retime.fit(goal)
    assert fitted.changed
    report = retime.submit(fitted.goal, 0.0, note=fitted.note)
    assert report.t_end - report.t_first > T
    t, u = plan_inputs(retime, report.t_end + 1.0)
    assert within_file_limits(model, t, u) <= 0.0
    # the same speeds, more slowly: it leaves the turn at the turned course and the speed
    end = retime.plan.derivative(np.array([report.t_end]), 1)[0]
    assert np.hypot(*end) == pytest.approx(np.hypot(*v0), rel=1e-6)
    assert np.arctan2(end[1], end[0]) == pytest.approx(
        np.arctan2(v0[1], v0[0]) + 0.5 * np.pi, abs=1e-6)


def test_a_point_reached_too_fast_is_reached_by_the_shortest_join_within_the_limits():
    model, problem = crane()
    y0 = np.array([0.0, 0.0, -1.0])
    target = y0 + [2.0, 1.0, -2.0]
    point = Goal(names=tuple(model.output_names), time_from_start=np.array([2.0]),
                 positions=target[None, :])
    refuse = planner(problem, retime=False)
    with pytest.raises(GoalError, match=r'needs more than the machine has'):
        refuse.submit(point, 0.0)
    pl = planner(problem, retime=True)
    report = pl.submit(pl.fit(point).goal, 0.0)
    assert 'retimed: reaches the point' in report.note
    D = report.t_first - report.t_splice
    t, rows = followed(pl, report.t_first + 1.0)
    assert within_file_limits(model, t, rows[:, problem.sym.layout.u]) <= 0.0
    assert np.max(np.abs(problem.Phi(rows[-1, problem.sym.layout.q]) - target)) < 1e-6
    # 4 % shorter is refused (the bisection stops at 2 %): the join is near the shortest
    shorter = Goal(names=point.names, time_from_start=np.array([0.96 * D + 0.01]),
                   positions=point.positions)
    with pytest.raises(GoalError, match=r'needs more than the machine has'):
        planner(problem, retime=False).submit(shorter, 0.0)


def test_the_plant_saturates_at_the_input_ranges_and_counts_the_steps_cut():
    from ul_inverse.loop.simulation import PlantSim
    model = get_model('two_mass')
    problem = Problem(model)
    limits = node_limits(model, '')
    lo, hi = file_limits('two_mass')[0]['F']
    q0, v0 = np.zeros(model.n), np.zeros(model.n)
    N = 200
    cut = PlantSim(problem, q0, v0, h=1e-3, limits=limits)
    X, U = cut.advance(np.full((N, 1), 5 * hi), np.zeros((N, model.n)), np.zeros((N, model.n)))
    exact = PlantSim(problem, q0, v0, h=1e-3)       # no limits, the bound applied directly
    Y, V = exact.advance(np.full((N, 1), hi), np.zeros((N, model.n)), np.zeros((N, model.n)))
    assert np.all(U == hi) and np.array_equal(X, Y)
    assert cut.saturated.tolist() == [N] and exact.saturated.tolist() == [0]
    inside = PlantSim(problem, q0, v0, h=1e-3, limits=limits)
    inside.advance(np.full((N, 1), 0.5 * (lo + hi) + 0.1), np.zeros((N, model.n)),
                   np.zeros((N, model.n)))
    assert inside.saturated.tolist() == [0]


def test_the_aircraft_plant_limits_its_control_surfaces_at_delta_max():
    model = get_model('aircraft')
    limits = node_limits(model, '')
    delta_max = Problem(model).params['delta_max']
    for name in ('delta_a', 'delta_e', 'delta_r'):
        assert limits.inputs[name] == (-delta_max, delta_max)


@pytest.mark.parametrize('spacing', [1e-3, 20e-3], ids=['1ms', '20ms'])
def test_positions_alone_at_rest_then_too_fast_are_retimed_within_the_limits(spacing):
    """A goal as a user's planner writes it: positions only, sampled every 1 ms or 20 ms,
    at rest for 1 s, then the crane's 2 m, 1 m, -2 m move in 2 s (a C4 rest-to-rest curve;
    the drive's rate limit needs over 3 s). Retimed, it is accepted and the whole plan is
    within the file's numbers (before the planner restarted at rests, BDF4's ringing where
    the retimed motion comes to rest broke the rate limit: 3906/s of F1 against 2375/s,
    and the goal was refused)."""
    model, problem = crane()
    pl = planner(problem, retime=True)
    y0 = pl.start_outputs
    move = RestToRest(y0, y0 + np.array([2.0, 1.0, -2.0]), 1.0, 2.0)
    t = np.arange(0.0, 3.0 + spacing / 2, spacing)
    goal = Goal(names=tuple(model.output_names), time_from_start=t + GOAL_AT,
                positions=move.derivative(t, 0))
    fitted = pl.fit(goal)
    assert fitted.changed and 'retimed to' in fitted.note
    report = pl.submit(fitted.goal, 0.0, note=fitted.note)
    assert 3.0 + GOAL_AT < report.t_end < 6.0 + GOAL_AT     # measured 4.816 s (both)
    tt, u = plan_inputs(pl, report.t_end + 1.0)
    assert within_file_limits(model, tt, u) <= 0.0


def test_the_plants_saturation_lines_name_the_limits_of_the_file():
    model = get_model('overhead_crane')
    shipped = yaml.safe_load(open(limits_path('overhead_crane')))
    limits = node_limits(model, '')
    phrase = saturation_phrase(limits)
    for name in model.u_names:
        lo, hi = shipped['limits'][name]
        assert f'{name} [{lo:g}, {hi:g}]' in phrase, phrase
    assert saturation_phrase(None) == 'inputs not limited'
    assert newly_saturated(model.u_names, [3, 0, 0], [3, 0, 0], limits) is None
    assert newly_saturated(model.u_names, [4, 0, 2], [3, 0, 0], limits) == (
        f'inputs saturated since the last status: F1, Mw (at the limits of {limits.where})')
