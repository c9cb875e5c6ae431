"""An independent physics engine: MuJoCo models of the overhead crane and the elastic arm,
written from the energies alone (test/mujoco_models.py), against the project's M, M^-1 Q
and its inverse solutions replayed open loop.

The replays run MuJoCo's RK4 with the input as a function of time: a control callback sets
ctrl at every Runge-Kutta stage (MuJoCo sets d.time to t, t + h/2, t + h/2, t + h for them)
from a cubic spline through the solver's rows, so the engine integrates the smooth u(t) to
fourth order. A step-wise constant input (u at each step's midpoint) caps RK4 at second
order: 2e-8 m for the crane and 3e-5 rad for the two-link arm at h = 0.25 ms when tried;
with the stage inputs the engine alone is at 1e-13 m and 1e-10 rad (the tests below)."""
import functools

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import mujoco_models
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.sampled import Sampled
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

mujoco = pytest.importorskip('mujoco')

H = 5e-4           # MuJoCo step of the replays
SOLVER_DT = 1e-3
CRANE_MOVE = dict(y0=[0.0, 0.0, -4.0], y1=[3.0, 2.0, -2.0], duration=6.0)
ARM_MOVE = dict(y0=[-1.2, 0.4], y1=[-0.3, 1.1], duration=3.0, hold=1.0)
ONE_LINK_MOVE = dict(y0=[0.0], y1=[1.2], duration=2.0, hold=1.0)

# system: (get_model arguments, MJCF builder)
SYSTEMS = {
    'overhead_crane': (('overhead_crane', None), mujoco_models.overhead_crane_xml),
    'elastic_arm_2': (('elastic_arm', {'links': 2}), mujoco_models.elastic_arm_2_xml),
    'elastic_arm_1': (('elastic_arm', {'links': 1}), mujoco_models.elastic_arm_1_xml),
}


@functools.lru_cache(maxsize=None)
def problem(system):
    args, _ = SYSTEMS[system]
    return Problem(get_model(*args))


@functools.lru_cache(maxsize=None)
def mjcf_model(system, timestep):
    return mujoco.MjModel.from_xml_string(SYSTEMS[system][1](timestep=timestep))


def engine(system, timestep=H):
    model = mjcf_model(system, timestep)
    return model, mujoco.MjData(model)


def addresses(system, model):
    """MuJoCo's qpos/qvel addresses of the project's q and its ctrl indices of u."""
    names = problem(system).model
    jo = mujoco_models.joint_order(model, names.q_names)
    ao = mujoco_models.actuator_order(model, names.u_names)
    assert min(jo + ao) >= 0 and sorted(jo) == list(range(model.nv))
    return jo, ao


def random_state(system, rng):
    n, k = problem(system).model.n, len(problem(system).model.u_names)
    if system == 'overhead_crane':
        q = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(0.5, 6, 1), rng.uniform(-1, 1, 2)])
        u = np.concatenate([rng.uniform(-500, 500, 2), rng.uniform(-200, 200, 1)])
    else:
        q, u = rng.uniform(-np.pi, np.pi, n), rng.uniform(-10, 10, k)
    return q, rng.uniform(-2, 2, n), u


def random_states(system, seed, count=20):
    """``count`` random (q, v, u) of ``system``, reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    return [random_state(system, rng) for _ in range(count)]


def mujoco_dynamics(system, q, v, u):
    """MuJoCo's dense M and qacc at (q, v, u), in the project's coordinate order."""
    model, data = engine(system)
    jo, ao = addresses(system, model)
    data.qpos[jo], data.qvel[jo], data.ctrl[ao] = q, v, u
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M[np.ix_(jo, jo)], data.qacc[jo].copy()


def rest_to_rest(move, t0=0.0):
    return RestToRest(move['y0'], move['y1'], t0=t0, duration=move['duration'])


def sampled(motion, t_end, dt=1e-3):
    """The motion as samples of y, y', y'' every dt from 0 to t_end."""
    t = np.arange(0.0, t_end + 1e-12, dt)
    return Sampled(t, motion.derivative(t, 0), motion.derivative(t, 1), motion.derivative(t, 2))


@functools.lru_cache(maxsize=None)
def crane_motion(form):
    """(trajectory given to the solver, the analytic path it stands for)."""
    if form == 'analytic':
        motion = rest_to_rest(CRANE_MOVE)
        return motion, motion
    if form == 'sampled':
        motion = rest_to_rest(CRANE_MOVE)
        return sampled(motion, CRANE_MOVE['duration']), motion
    if form == 'sampled_after_rest':
        motion = rest_to_rest(CRANE_MOVE, t0=1.0)
        return sampled(motion, 1.0 + CRANE_MOVE['duration']), motion
    raise ValueError(form)


@functools.lru_cache(maxsize=None)
def solved(system, form):
    if system == 'overhead_crane':
        traj, t_end = crane_motion(form)[0], None
    else:
        move = ARM_MOVE if system == 'elastic_arm_2' else ONE_LINK_MOVE
        traj, t_end = rest_to_rest(move), move['duration'] + move['hold']
    result = solve(problem(system), traj, Options(dt=SOLVER_DT), t_end=t_end)
    assert result.success, result.message
    return result


@functools.lru_cache(maxsize=None)
def replay(system, form, timestep=H):
    """MuJoCo open loop from the solver's first state under its inputs u(t): the times, q
    (project order) and the MuJoCo site positions at every step."""
    result = solved(system, form)
    model, data = engine(system, timestep)
    jo, ao = addresses(system, model)
    site = 'payload' if system == 'overhead_crane' else model.site(0).name
    t0, steps = result.t[0], int(round((result.t[-1] - result.t[0]) / timestep))
    half = timestep / 2
    u_stage = CubicSpline(result.t, result.u)(t0 + half * np.arange(2 * steps + 1))

    def control(m, d):
        d.ctrl[ao] = u_stage[int(round((d.time - t0) / half))]

    data.qpos[jo], data.qvel[jo], data.time = result.q[0], result.v[0], t0
    t, q, x = np.empty(steps + 1), np.empty((steps + 1, len(jo))), np.empty((steps + 1, 3))
    sid = model.site(site).id
    mujoco.set_mjcb_control(control)
    try:
        for i in range(steps + 1):
            if i:
                mujoco.mj_step(model, data)
            mujoco.mj_kinematics(model, data)    # the site at the state after the step
            t[i], q[i], x[i] = data.time, data.qpos[jo], data.site_xpos[sid]
    finally:
        mujoco.set_mjcb_control(None)
    return t, q, x


def payload_error(form):
    """max |payload - desired path| over the whole replay, m."""
    t, _, x = replay('overhead_crane', form)
    return float(np.max(np.linalg.norm(x - crane_motion(form)[1].derivative(t, 0), axis=1)))


def link_error(system):
    """max |q_links - desired| over the move and the hold, rad."""
    t, q, _ = replay(system, 'move')
    move = ARM_MOVE if system == 'elastic_arm_2' else ONE_LINK_MOVE
    links = len(move['y0'])
    return float(np.max(np.abs(q[:, :links] - rest_to_rest(move).derivative(t, 0))))


# --- the model: M and M^-1 Q against MuJoCo ----------------------------------------------

@pytest.mark.parametrize('system', SYSTEMS)
def test_the_mass_matrix_is_mujocos_at_random_states(system):
    # measured: 5e-15 (crane), 7e-16 (two links), 4e-16 (one link) relative
    for q, v, u in random_states(system, seed=7):
        M_mj, _ = mujoco_dynamics(system, q, v, u)
        M = problem(system).M(q)
        assert np.max(np.abs(M_mj - M)) <= 1e-10 * np.max(np.abs(M))


@pytest.mark.parametrize('system', SYSTEMS)
def test_the_accelerations_are_mujocos_at_random_states_and_inputs(system):
    # measured: 2.5e-14 (crane), 1.7e-15 (two links), 4e-16 (one link) relative
    for q, v, u in random_states(system, seed=11):
        _, a_mj = mujoco_dynamics(system, q, v, u)
        a = problem(system).accel(q, v, u)
        assert np.max(np.abs(a_mj - a)) <= 1e-10 * np.max(np.abs(a))


# --- the engine alone ----------------------------------------------------------------------

def test_mujoco_alone_moves_the_payload_as_with_half_its_step_within_1e_10_m():
    # measured: 4.4e-14 m between H = 0.5 ms and 0.25 ms (1.7e-13 m for 1 ms against 0.25 ms)
    _, _, x = replay('overhead_crane', 'analytic')
    _, _, x_fine = replay('overhead_crane', 'analytic', H / 2)
    assert np.max(np.abs(x - x_fine[::2])) <= 1e-10


def test_mujoco_alone_moves_the_two_links_as_with_half_its_step_within_1e_9_rad():
    # measured: 5e-11 rad between H = 0.5 ms and 0.25 ms (1e-9 rad for 1 ms against 0.125 ms)
    _, q, _ = replay('elastic_arm_2', 'move')
    _, q_fine, _ = replay('elastic_arm_2', 'move', H / 2)
    assert np.max(np.abs(q - q_fine[::2])) <= 1e-9


# --- open-loop replays of the inverse solutions -----------------------------------------------

def test_the_crane_inputs_carry_mujocos_payload_along_the_analytic_move_within_20_um():
    # measured: 2.5e-11 m over the 6 s
    assert payload_error('analytic') <= 20e-6


def test_the_crane_inputs_carry_mujocos_payload_along_the_move_sampled_every_ms_within_20_um():
    # measured: 2.5e-11 m over the 6 s (1.5e-4 m with the interpolation before its rewrite:
    # a start in motion off the consistent one, and F1 noisy by +-30 N from gamma'''')
    assert payload_error('sampled') <= 20e-6


def test_the_crane_inputs_carry_mujocos_payload_along_a_sampled_move_after_1_s_at_rest_within_20_um():
    # measured: 3.5e-12 m over the 7 s
    assert payload_error('sampled_after_rest') <= 20e-6


def test_the_two_link_arm_inputs_carry_mujocos_links_through_the_move_and_hold_within_5e_8_rad():
    # measured: 1.1e-8 rad (q2, at the end of the hold; q1 1.3e-10): the solver's own error,
    # O(dt^4) with bdf4 (1.8e-7 at dt = 2 ms, 2e-10 at 0.5 ms), not the engine's
    assert link_error('elastic_arm_2') <= 5e-8


def test_the_one_link_arm_inputs_carry_mujocos_link_through_the_move_and_hold_within_4e_10_rad():
    # measured: 1.2e-10 rad over the 2 s move and 1 s hold, O(dt^4) like the two links
    assert link_error('elastic_arm_1') <= 4e-10
