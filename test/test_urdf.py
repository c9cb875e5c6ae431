"""Models from URDFs (ul_inverse.core.urdf): the shipped examples against the built-in models
and against MuJoCo loading the same URDF, the payload arm's rest-to-rest feedforward, the
cache, and the one-line refusals of bad files."""
import json
import os
import subprocess
import time

import numpy as np
import pytest

from conftest import ROOT, VENV_BIN
from ul_inverse.core import urdf
from ul_inverse.core.analysis import generic_structure, pointwise
from ul_inverse.core.files import InputError
from ul_inverse.core.model import ModelError
from ul_inverse.core.modelfile import load_model_file
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.loop.mujoco_plant import mujoco_of

MODELS = os.path.join(ROOT, 'config', 'models')
CRANE = os.path.join(MODELS, 'overhead_crane_urdf.yaml')
ELASTIC = os.path.join(MODELS, 'elastic_arm_urdf.yaml')
ARM = os.path.join(MODELS, 'payload_arm_urdf.yaml')


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


def states(model, rng, count, positive=()):
    """Random (q, v, u); coordinates in ``positive`` (a rope length) kept in [0.5, 8]."""
    for _ in range(count):
        q = rng.uniform(-1.5, 1.5, model.n)
        for i in positive:
            q[i] = rng.uniform(0.5, 8.0)
        yield q, rng.uniform(-2, 2, model.n), rng.uniform(-50, 50, model.m), rng.uniform(-3, 3, model.n)


# --- (1) the overhead crane --------------------------------------------------------------------

def test_the_crane_urdf_is_the_built_in_crane_at_random_states():
    a, b = Problem(load_model_file(CRANE)), Problem(get_model('overhead_crane'))
    assert a.model.q_names == b.model.q_names and a.model.u_names == b.model.u_names
    assert a.model.output_names == b.model.output_names
    worst = 0.0
    for q, v, u, acc in states(a.model, np.random.default_rng(1), 50, positive=(2,)):
        worst = max(worst, rel(a.M(q), b.M(q)), rel(a.Q(q, v, u), b.Q(q, v, u)),
                    rel(a.Phi(q), b.Phi(q)), rel(a.C(q), b.C(q)),
                    rel(a.margins(q, v, u, acc), b.margins(q, v, u, acc)))
    assert worst <= 1e-9, worst


@pytest.mark.parametrize('method, tol_u', [('euler', 1e-8), ('bdf4', 1e-7)])
def test_the_crane_urdf_solves_as_the_built_in_crane(method, tol_u):
    # euler at 1 ms: q, v, u within 1e-8 of the built-in; bdf4 carries more rounding in u
    # (eps |q| / h^2 through its larger history coefficients), still within 1e-7
    motion = RestToRest([0.0, 0.0, -4.0], [3.0, 2.0, -2.0], 0.0, 5.0)
    options = Options(dt=1e-3, method=method)
    a = solve(Problem(load_model_file(CRANE)), motion, options)
    b = solve(Problem(get_model('overhead_crane')), motion, options)
    assert a.success and b.success, (a.message, b.message)
    assert len(a.t) == len(b.t) == 5001
    assert rel(a.q, b.q) <= 1e-9 and rel(a.v, b.v) <= 1e-8
    for j in range(3):
        assert rel(a.u[:, j], b.u[:, j]) <= tol_u, (j, rel(a.u[:, j], b.u[:, j]))


# --- (3) the elastic-joint arm -------------------------------------------------------------------

def test_the_elastic_arm_urdf_is_the_built_in_two_link_arm_at_random_states():
    a, b = Problem(load_model_file(ELASTIC)), Problem(get_model('elastic_arm', {'links': 2}))
    assert a.model.q_names == b.model.q_names == ('q1', 'q2', 'theta1', 'theta2')
    worst = 0.0
    for q, v, u, _ in states(a.model, np.random.default_rng(2), 50):
        q = q * 2.0       # whole turns too
        worst = max(worst, rel(a.M(q), b.M(q)), rel(a.Q(q, v, u), b.Q(q, v, u)),
                    rel(a.Phi(q), b.Phi(q)))
    assert worst <= 1e-9, worst


# --- (2) the arm with a payload on a rope --------------------------------------------------------

def test_the_payload_arm_is_in_the_methods_class():
    model = load_model_file(ARM)
    problem = Problem(model)
    assert (model.n, model.m) == (6, 4)
    assert model.output_names == ('x', 'y', 'z', 'wrist')
    total = sum(p.default for p in model.parameters if p.name.startswith('mass_'))
    assert 10.0 <= total <= 20.0
    generic = generic_structure(problem)
    assert generic['rank_CB'] == model.n and generic['p'] == 2 * model.m - model.n
    q0 = problem.nominal(np.array(model.rest_outputs))
    assert rel(problem.Phi(q0), np.array(model.rest_outputs)) <= 1e-12     # the nominal IK is exact
    assert pointwise(problem, q0, np.zeros(6), np.zeros(4))[0] == model.n


def _rope_vertical(model, q):
    """Angle of the rope from the vertical, by its two components (zero: at rest, hanging)."""
    i = model.q_names.index
    return q[..., i('swing_a')] + q[..., i('j2')] + q[..., i('j3')] + q[..., i('j4')], \
        q[..., i('swing_b')]


def test_the_payload_arm_moves_the_payload_rest_to_rest_without_residual_swing():
    model = load_model_file(ARM)
    problem = Problem(model, compiled=False)   # the Python twin: no compile of its 28k-op kernel
    y0, y1 = [0.55, 0.0, -0.1, 0.0], [0.25, 0.45, 0.05, 0.3]
    motion = RestToRest(y0, y1, 0.0, 3.0)
    result = solve(problem, motion, Options(dt=5e-3))
    assert result.success, result.message
    gamma = motion.derivative(result.t, 0)
    assert np.max(np.abs([problem.Phi(q) for q in result.q] - gamma)) <= 1e-9
    swing_a, swing_b = _rope_vertical(model, result.q)
    assert np.max(np.abs(swing_a)) > 0.01 and np.max(np.abs(swing_b)) > 0.01   # it did swing
    assert abs(swing_a[-1]) <= 1e-9 and abs(swing_b[-1]) <= 1e-9               # ... and hangs
    assert np.max(np.abs(result.v[-1])) <= 1e-6                                # at rest
    assert abs(swing_a[0]) <= 1e-12 and np.max(np.abs(result.v[0])) <= 1e-12
    tension = np.array([problem.margins(q, v, u, a)[0] for q, v, u, a in
                        zip(result.q, result.v, result.u, result.a)])
    g_m = 9.81 * problem.params['mass_payload']
    assert np.all(tension > 0.5 * g_m) and abs(tension[-1] - g_m) <= 1e-6 * g_m
    # MuJoCo, from the same URDF, finds the solved (q, v, v', u) on its equations of motion
    mujoco = pytest.importorskip('mujoco')
    m, dof, qadr = mujoco_of(model)
    d = mujoco.MjData(m)
    worst = 0.0
    for q, v, a, u in list(zip(result.q, result.v, result.a, result.u))[::10]:
        d.qpos[qadr], d.qvel[dof], d.qacc[dof], d.ctrl[:] = q, v, a, u
        mujoco.mj_inverse(m, d)
        mujoco.mj_forward(m, d)
        worst = max(worst, rel(d.qfrc_inverse[dof], d.qfrc_actuator[dof]))
    assert worst <= 1e-6, worst


def test_the_rope_tension_margin_is_the_force_along_the_rope():
    model = load_model_file(ARM)
    problem = Problem(model)
    rng = np.random.default_rng(4)
    for q, v, u, _ in states(model, rng, 5):
        a = problem.accel(q, v, u)
        # the payload's acceleration by finite differences of the outputs along the motion
        h = 1e-4
        r = [problem.Phi(q + s * h * v + 0.5 * (s * h) ** 2 * a)[:3] for s in (-1, 0, 1)]
        r_ddot = (r[0] - 2 * r[1] + r[2]) / h ** 2
        i = model.q_names.index         # the rope's direction from the joint angles, by hand
        ang = q[i('j2')] + q[i('j3')] + q[i('j4')] + q[i('swing_a')]
        e_local = np.array([-np.sin(ang) * np.cos(q[i('swing_b')]), -np.sin(q[i('swing_b')]),
                            np.cos(ang) * np.cos(q[i('swing_b')])])
        c1, s1 = np.cos(q[i('j1')]), np.sin(q[i('j1')])
        e = np.array([c1 * e_local[0] - s1 * e_local[1], s1 * e_local[0] + c1 * e_local[1], e_local[2]])
        S = problem.params['mass_payload'] * np.dot(r_ddot + [0, 0, 9.81], e)
        assert abs(problem.margins(q, v, u, a)[0] - S) <= 1e-4 * (1 + abs(S))


# --- MuJoCo from the same URDF ----------------------------------------------------------------------

def mujoco_M_Q(m, dof, qadr, q, v, u):
    import mujoco
    d = mujoco.MjData(m)
    d.qpos[qadr], d.qvel[dof], d.ctrl[:] = q, v, u
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    Q = d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias
    return M[np.ix_(dof, dof)], Q[dof]


def random_urdf(rng) -> str:
    """A tree with every URDF convention in play: joint origins with rpy, general axes, a
    prismatic joint on a slanted axis, a fixed joint with rpy, inertial frames with rpy and
    full (off-diagonal) inertia tensors, a branch."""
    def vec(lo=-0.3, hi=0.3):
        return ' '.join(repr(float(x)) for x in rng.uniform(lo, hi, 3))

    def inertial():
        lam = rng.uniform(0.05, 0.1, 3)              # principal moments (triangle inequality holds)
        A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        I = (A @ np.diag(lam) @ A.T).tolist()      # plain floats: their repr is a number
        return (f'<inertial><origin xyz="{vec()}" rpy="{vec(-3, 3)}"/>'
                f'<mass value="{float(rng.uniform(0.5, 3.0))!r}"/>'
                f'<inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" '
                f'iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/></inertial>')

    def joint(name, kind, parent, child):
        axis = rng.normal(size=3).tolist()
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{vec()}" rpy="{vec(-3, 3)}"/><axis xyz="{" ".join(map(repr, axis))}"/>'
                f'<limit lower="-3" upper="3" effort="100" velocity="10"/></joint>')
    links = ''.join(f'<link name="{n}">{inertial()}</link>' for n in 'abcdef')
    joints = (joint('ja', 'revolute', 'base', 'a') + joint('jb', 'prismatic', 'a', 'b')
              + joint('jc', 'continuous', 'b', 'c')
              + f'<joint name="jd" type="fixed"><parent link="c"/><child link="d"/>'
                f'<origin xyz="{vec()}" rpy="{vec(-3, 3)}"/></joint>'
              + joint('je', 'revolute', 'd', 'e') + joint('jf', 'revolute', 'a', 'f'))
    return f'<?xml version="1.0"?><robot name="conventions"><link name="base"/>{links}{joints}</robot>'


RANDOM_MODEL = '''urdf: conventions.urdf
actuated: {ja: ua, je: ue, jf: uf}
damping: {jc: 0.3}
springs: {jb: [40.0, 0.05]}
gravity: [0.5, -1.0, -9.7]
outputs:
  x: {link: e, axis: x, point: [0.1, 0.2, -0.1]}
  y: {link: e, axis: y, point: [0.1, 0.2, -0.1]}
  z: {link: e, axis: z, point: [0.1, 0.2, -0.1]}
'''


def test_mujoco_from_the_same_urdf_has_the_same_M_and_Q(tmp_path):
    pytest.importorskip('mujoco')
    (tmp_path / 'conventions.urdf').write_text(random_urdf(np.random.default_rng(7)))
    (tmp_path / 'conventions.yaml').write_text(RANDOM_MODEL)
    cases = [(load_model_file(CRANE), (2,)), (load_model_file(ELASTIC), ()),
             (load_model_file(ARM), ()), (load_model_file(str(tmp_path / 'conventions.yaml')), ())]
    for model, positive in cases:
        problem = Problem(model)
        m, dof, qadr = mujoco_of(model)
        worst_M = worst_Q = 0.0
        for q, v, u, _ in states(model, np.random.default_rng(5), 20, positive):
            M, Q = mujoco_M_Q(m, dof, qadr, q, v, u)
            worst_M = max(worst_M, rel(M, problem.M(q)))
            worst_Q = max(worst_Q, rel(Q, problem.Q(q, v, u)))
        assert worst_M <= 1e-9 and worst_Q <= 1e-9, (model.name, worst_M, worst_Q)


# --- the file format --------------------------------------------------------------------------------

def test_joint_order_masses_springs_damping_and_input_scale(tmp_path):
    text = open(CRANE).read().replace('urdf: overhead_crane.urdf',
                                      f'urdf: {os.path.join(MODELS, "overhead_crane.urdf")}')
    base = load_model_file(CRANE)
    P = Problem(base)
    # the order the file lists
    (tmp_path / 'order.yaml').write_text(text + 'joints: [theta2, theta1, l, s2, s1]\n')
    other = Problem(load_model_file(str(tmp_path / 'order.yaml')))
    perm = [4, 3, 2, 1, 0]
    q, v, u = np.array([0.3, -0.2, 4.0, 0.1, -0.3]), np.array([0.2, 0.1, -0.3, 0.4, 0.5]), np.array([5.0, -3.0, 20.0])
    assert rel(other.M(q[perm]), P.M(q)[np.ix_(perm, perm)]) <= 1e-14
    assert rel(other.Q(q[perm], v[perm], u), P.Q(q, v, u)[perm]) <= 1e-14
    # a heavier payload is a parameter (a plant may differ from the model)
    heavy = Problem(base, {'mass_payload': 110.0})
    assert abs(heavy.M(q)[0, 0] - P.M(q)[0, 0] - 10.0) <= 1e-9
    # a spring on one joint, a damper overriding nothing, the input scale
    (tmp_path / 'extra.yaml').write_text(text + 'springs: {theta1: [50.0, 0.1]}\ndamping: {theta2: 2.0}\n')
    extra = Problem(load_model_file(str(tmp_path / 'extra.yaml')))
    dQ = extra.Q(q, v, u) - P.Q(q, v, u)
    assert np.allclose(dQ, [0, 0, 0, -50.0 * (q[3] - 0.1), -2.0 * v[4]], atol=1e-9)
    assert abs(P.Q(q, v, np.array([0, 0, 1.0]))[2] - P.Q(q, v, np.zeros(3))[2] + 10.0) <= 1e-9
    # every parameter is a plain ROS parameter name
    assert all(p.name.isidentifier() for p in base.parameters)
    assert {'mass_girder', 'mass_trolley', 'mass_payload', 'g', 'J_w', 'rho'} == {p.name for p in base.parameters}


def test_the_model_is_built_once_and_cached_by_contents(tmp_path):
    urdf_text = open(os.path.join(MODELS, 'overhead_crane.urdf')).read()
    (tmp_path / 'overhead_crane.urdf').write_text(urdf_text)
    (tmp_path / 'm.yaml').write_text(open(CRANE).read())
    builds = urdf.STATS['builds']
    t0 = time.perf_counter()
    a = load_model_file(str(tmp_path / 'm.yaml'))
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = get_model(str(tmp_path / 'm.yaml'))
    t_cached = time.perf_counter() - t0
    assert a is b and urdf.STATS['builds'] == builds + 1
    assert t_build < 5.0 and t_cached < 0.2, (t_build, t_cached)   # (about 60 ms and 1 ms here)
    (tmp_path / 'overhead_crane.urdf').write_text(urdf_text.replace('<mass value="10"/>', '<mass value="12"/>'))
    c = load_model_file(str(tmp_path / 'm.yaml'))
    assert c is not a and dict((p.name, p.default) for p in c.parameters)['mass_trolley'] == 12.0


def test_geometry_transmissions_and_plugins_are_not_opened_or_run(tmp_path):
    text = open(os.path.join(MODELS, 'overhead_crane.urdf')).read().replace(
        '<link name="trolley">',
        '<link name="trolley"><visual><geometry><mesh filename="package://nowhere/trolley.stl"/>'
        '</geometry></visual><collision><geometry><mesh filename="file:///nonexistent.dae"/>'
        '</geometry></collision>').replace(
        '</robot>', '<gazebo><plugin name="p" filename="libnothing.so"/></gazebo>'
        '<transmission name="t"><type>transmission_interface/SimpleTransmission</type>'
        '<joint name="s1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
        '<actuator name="m1"><mechanicalReduction>1</mechanicalReduction></actuator></transmission></robot>')
    (tmp_path / 'overhead_crane.urdf').write_text(text)
    (tmp_path / 'm.yaml').write_text(open(CRANE).read())
    model = load_model_file(str(tmp_path / 'm.yaml'))
    q = np.array([0.3, -0.2, 4.0, 0.1, -0.3])
    assert rel(Problem(model).M(q), Problem(load_model_file(CRANE)).M(q)) <= 1e-15


# --- bad files: one line each, with the file and what is wrong ------------------------------------

U = 'overhead_crane.urdf'
Y = 'm.yaml'
BAD = {
    'missing link': (U, '<link name="trolley">', '<link name="carriage">', U, 'line 47', "child link 'trolley' does not exist"),
    'a cycle': (U, '<parent link="rails"/>', '<parent link="payload"/>', U, 'line ', 'form a cycle'),
    'two parents': (U, '<child link="rope_swing_x"/>', '<child link="rope"/>', U, 'line ', 'closed chain'),
    'two roots': (U, '</robot>', '<link name="lonely"/></robot>', U, 'line ', 'two root links'),
    'a massless moving leaf': (U, '<mass value="100"/>\n      <inertia ixx="0"', '<mass value="0"/>\n      <inertia ixx="0"',
                               U, 'line ', "link 'payload' has zero mass and carries nothing"),
    'negative mass': (U, '<mass value="10"/>', '<mass value="-10"/>', U, 'line 21', 'negative mass'),
    'no inertia anywhere': (U, '</robot>', '<link name="x"/><joint name="spin" type="continuous"><parent link="payload"/>'
                            '<child link="x"/></joint></robot>', U, 'line ', "link 'x' moves (joint 'spin')"),
    'unphysical inertia': (U, 'izz="0.16666666666666669"', 'izz="5"', U, 'line 21', 'not physical'),
    'bad vector': (U, '<axis xyz="1 0 0"/>', '<axis xyz="1 0"/>', U, 'line 43', 'expected 3 numbers'),
    'a floating joint': (U, 'name="s1" type="prismatic"', 'name="s1" type="floating"', U, 'line 40', 'not supported'),
    'a mimic joint': (U, '<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><mimic joint="s1"/>', U, 'line ', 'mimic'),
    'xacro': (U, '<link name="rails"/>', '<xacro:property name="a" value="1"/><link name="rails"/>', U, 'line 10', 'xacro is not run'),
    'an entity': (U, '<?xml version="1.0"?>', '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e SYSTEM "file:///etc/passwd">]>',
                  U, '', 'DOCTYPE'),
    'not XML': (U, '</robot>', '', U, 'line ', 'not valid XML'),
    'not a robot': (U, '<robot name="overhead_crane">', '<sdf name="overhead_crane">', U, '', 'not valid XML'),
    'an unknown actuated joint': (Y, 'l: Mw}', 'rope: Mw}', Y, 'line 6', "actuated: joint 'rope' does not exist"),
    'an actuated fixed joint': (U, 'name="l" type="prismatic"', 'name="l" type="fixed"', Y, 'line 6', 'is fixed'),
    'an output on a missing link': (Y, 'x: {link: payload, axis: x}', 'x: {link: hook, axis: x}', Y, 'line 14',
                                    "link 'hook' does not exist"),
    'an output axis': (Y, 'x: {link: payload, axis: x}', 'x: {link: payload, axis: w}', Y, 'line 14', 'axis must be x, y or z'),
    'outside the class': (Y, 'x: {link: payload, axis: x}\n  y: {link: payload, axis: y}', 'x: {joint: s1}\n  y: {joint: s2}',
                          Y, '', "outside the method's class: rank [C; B] = 4 < n = 5"),
    'fully actuated': (Y, 'actuated: {s1: F1, s2: F2, l: Mw}', 'actuated: {s1: F1, s2: F2, l: Mw, theta1: A, theta2: B}',
                       Y, 'line ', 'outputs for 5 inputs'),
    'an unsafe expression': (Y, '"J_w/rho**2"', '"__import__(\'os\').system(\'touch MARKER\')"', Y, 'line 10', 'not allowed'),
    'a negative reflected inertia': (Y, '"J_w/rho**2"', '"-J_w"', Y, 'line 10', '>= 0'),
    'no URDF file': (Y, 'urdf: overhead_crane.urdf', 'urdf: nowhere.urdf', Y, 'line 5', 'cannot read URDF'),
    'a xacro file': (Y, 'urdf: overhead_crane.urdf', 'urdf: crane.urdf.xacro', Y, 'line 5', 'xacro is not run'),
    'an unknown key': (Y, 'gravity: 9.81', 'gravity: 9.81\nfriction: {s1: 3}', Y, 'line ', "unknown key 'friction'"),
    'a joint list short of one': (Y, 'gravity: 9.81', 'gravity: 9.81\njoints: [s1, s2, l, theta1]', Y, 'line ', "'theta2'"),
}


@pytest.mark.parametrize('case', BAD)
def test_a_bad_urdf_or_model_file_fails_with_one_line(case, tmp_path):
    where, old, new, blamed, line, fragment = BAD[case]
    texts = {U: open(os.path.join(MODELS, 'overhead_crane.urdf')).read(), Y: open(CRANE).read()}
    assert old in texts[where], case
    texts[where] = texts[where].replace(old, new, 1)
    for name, text in texts.items():
        (tmp_path / name).write_text(text)
    with pytest.raises((ModelError, InputError)) as info:
        load_model_file(str(tmp_path / Y))
    message = str(info.value)
    assert '\n' not in message and 'Traceback' not in message
    assert message.startswith(str(tmp_path / blamed) + ':'), message
    assert line in message, message
    if fragment:
        assert fragment in message, message
    assert not (tmp_path / 'MARKER').exists()


def test_the_cli_analyzes_a_urdf_model_and_refuses_a_bad_one(tmp_path):
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'analyze', ARM],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert (out['n'], out['m'], out['k'], out['p'], out['rank_CB']) == (6, 4, 2, 2, 6)
    (tmp_path / 'overhead_crane.urdf').write_text(
        open(os.path.join(MODELS, 'overhead_crane.urdf')).read().replace('<parent link="trolley"/>', '<parent link="trolleyX"/>'))
    (tmp_path / 'm.yaml').write_text(open(CRANE).read())
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'analyze', str(tmp_path / 'm.yaml')],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    assert "overhead_crane.urdf: line " in lines[0] and "'trolleyX' does not exist" in lines[0]


# --- any edit of the files: a model or one line, never a traceback ---------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_URDF_TEXT = open(os.path.join(MODELS, 'overhead_crane.urdf')).read()
_YAML_TEXT = open(CRANE).read()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from([U, Y]), start=st.floats(0, 1), length=st.integers(0, 40),
       insert=st.text(alphabet='<>/="\' :{}[]-#0123456789.abcxyzlinkjo\n', max_size=12))
def test_any_edit_gives_a_model_or_one_line(tmp_path, which, start, length, insert):
    texts = {U: _URDF_TEXT, Y: _YAML_TEXT}
    text = texts[which]
    i = int(start * len(text))
    texts[which] = text[:i] + insert + text[i + length:]
    for name, t in texts.items():
        (tmp_path / name).write_text(t)
    try:
        load_model_file(str(tmp_path / Y))
    except (ModelError, InputError) as exc:
        message = str(exc)
        assert '\n' not in message and message.startswith(str(tmp_path)), message
