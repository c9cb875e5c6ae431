"""The plant in MuJoCo (ul_inverse.loop.mujoco_plant) without ROS: MujocoSim against the
model's own RK4 plant (PlantSim) on the same inputs, open loop and under the same feedback;
MuJoCo's own kinematics against the outputs; the built-in crane from an MJCF file written
from its energies alone (test/mujoco_models.py); and the plant node's one-line refusals."""
import os
import subprocess

import numpy as np
import pytest

import mujoco_models
from conftest import ROOT, VENV_BIN
from ul_inverse.core.modelfile import load_model_file
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.loop.gains import default_gains
from ul_inverse.loop.mujoco_plant import EngineError, MujocoSim, engine_model
from ul_inverse.loop.simulation import PlantSim, initial_state
from ul_inverse.paths import config_dir

mujoco = pytest.importorskip('mujoco')

MODELS = os.path.join(ROOT, 'config', 'models')
H = 1e-3                 # the plant's default rate: 1 kHz
# model file, rest-to-rest move (from, to, duration)
CASES = {
    'overhead_crane': ('overhead_crane_urdf.yaml', [0.0, 0.0, -4.0], [3.0, 2.0, -2.0], 5.0),
    'payload_arm': ('payload_arm_urdf.yaml', [0.55, 0.0, -0.1, 0.0], [0.25, 0.45, 0.05, 0.3], 3.0),
    'elastic_arm': ('elastic_arm_urdf.yaml', [-1.2, 0.4], [-0.3, 1.1], 3.0),
}
# both engines integrate the same ODE by RK4 at the same step, the input held: they differ
# by rounding in M and Q (4e-12 relative, test_urdf) amplified along the motion; measured
# 4e-14 (crane), 4e-10 (elastic arm), 3.5e-8 (payload arm, its pendulum) of the state's size
AGREE = 1e-6


def rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


def move(name: str):
    """(problem, the solved move) of a case (the feedforward at the plant's step)."""
    file, y0, y1, T = CASES[name]
    problem = Problem(load_model_file(os.path.join(MODELS, file)))
    result = solve(problem, RestToRest(y0, y1, 0.0, T), Options(dt=H))
    assert result.success, result.message
    return problem, result


def run_both(plant: Problem, result, gains=None):
    """(PlantSim, MujocoSim) runs from the move's start under its inputs (and plan)."""
    N = len(result.t) - 1
    refs = (result.u[:N], result.q[:N], result.v[:N])
    a = PlantSim(plant, result.q[0], result.v[0], h=H, gains=gains).advance(*refs)
    b = MujocoSim(plant, result.q[0], result.v[0], h=H, gains=gains).advance(*refs)
    return a, b


@pytest.mark.parametrize('name', CASES)
def test_mujoco_open_loop_agrees_with_the_rk4_plant(name):
    problem, result = move(name)
    (Xa, _), (Xb, Ub) = run_both(problem, result)
    assert rel(Xb, Xa) <= AGREE, (name, rel(Xb, Xa))
    assert np.array_equal(Ub, result.u[:-1])       # open loop: the inputs as given
    # and it moved: the open-loop run is not the rest it started from
    assert np.max(np.abs(Xa[:, :problem.model.n] - result.q[0])) > 0.1


def test_the_payload_arm_open_loop_in_mujoco_keeps_the_payload_within_1_mm_of_its_path():
    """The solved torques alone, held over each 1 ms step, no feedback: MuJoCo carries the
    payload along the path (measured 0.87 mm at most over the 3 s move)."""
    problem, result = move('payload_arm')
    N = len(result.t) - 1
    X, _ = MujocoSim(problem, result.q[0], result.v[0], h=H).advance(
        result.u[:N], result.q[:N], result.v[:N])
    path = RestToRest(*CASES['payload_arm'][1:3], 0.0, CASES['payload_arm'][3])
    payload = np.array([problem.Phi(x[:problem.model.n])[:3] for x in X])
    off = np.linalg.norm(payload - path.derivative(result.t[1:], 0)[:, :3], axis=1)
    assert off.max() <= 1e-3, off.max()
    assert np.ptp(payload, axis=0).max() > 0.4        # it moved the payload (0.45 m in y)


def test_a_plant_parameter_reaches_mujoco():
    problem, result = move('overhead_crane')
    heavy = Problem(problem.model, {'mass_payload': 110.0})
    (Xa, _), (Xb, _) = run_both(heavy, result)
    assert rel(Xb, Xa) <= AGREE, rel(Xb, Xa)
    (Xn, _), _ = run_both(problem, result)
    assert rel(Xb, Xn) > 1e3 * AGREE           # the heavier payload moves otherwise


def test_the_feedback_law_is_the_rk4_plants_with_a_mismatch_and_an_offset():
    """The crane's gains (coordinates and outputs: Kp, Kd, Ky, Kyd) on a 10 % heavier
    payload started 0.1 m off: the same states and the same applied inputs."""
    problem, result = move('overhead_crane')
    heavy = Problem(problem.model, {'mass_payload': 110.0})
    gains = default_gains(problem, config_dir(), result.q[0], result.u[0])
    assert np.any(gains.Ky) and np.any(gains.Kyd)
    q0, v0, _ = initial_state(heavy, problem.Phi(result.q[0]), output_offset=[0.1, 0, 0])
    N = len(result.t) - 1
    refs = (result.u[:N], result.q[:N], result.v[:N])
    Xa, Ua = PlantSim(heavy, q0, v0, h=H, gains=gains).advance(*refs)
    sim = MujocoSim(heavy, q0, v0, h=H, gains=gains)
    Xb, Ub = sim.advance(*refs)
    assert rel(Xb, Xa) <= AGREE and rel(Ub, Ua) <= AGREE, (rel(Xb, Xa), rel(Ub, Ua))
    assert np.max(np.abs(Ub - result.u[:N])) > 1.0      # the feedback did act
    # MuJoCo's own payload position is the model's output map at its state (after RK4
    # the positions it keeps are those of its last stage: recomputed at the state)
    mujoco.mj_kinematics(sim.mj, sim.data)
    payload = sim.data.xpos[sim.mj.body('payload').id]
    assert np.max(np.abs(payload - sim.outputs())) <= 1e-12
    assert np.allclose(sim.x, Xb[-1], rtol=0, atol=0)


def test_the_built_in_crane_from_an_mjcf_file_written_from_its_energies(tmp_path):
    path = tmp_path / 'crane.xml'
    path.write_text(mujoco_models.overhead_crane_xml())
    problem = Problem(get_model('overhead_crane'))
    result = solve(problem, RestToRest([0.0, 0.0, -4.0], [3.0, 2.0, -2.0], 0.0, 5.0),
                   Options(dt=H))
    N = len(result.t) - 1
    refs = (result.u[:N], result.q[:N], result.v[:N])
    Xa, _ = PlantSim(problem, result.q[0], result.v[0], h=H).advance(*refs)
    sim = MujocoSim(problem, result.q[0], result.v[0], h=H, mjcf_path=str(path))
    Xb, _ = sim.advance(*refs)
    # its payload is a point with 1e-12 kg m^2 of inertia (mujoco_models): 1e-10 relative
    assert rel(Xb, Xa) <= AGREE, rel(Xb, Xa)
    assert sim.mj.opt.timestep == H and sim.mj.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    with pytest.raises(EngineError, match=r"parameters \(m\) do not reach an MJCF file"):
        engine_model(Problem(problem.model, {'m': 110.0}), mjcf_path=str(path))


def _write(path, text):
    path.write_text(text)
    return str(path)


def test_mjcf_files_that_do_not_fit_the_model_are_refused(tmp_path):
    problem = Problem(get_model('overhead_crane'))
    good = mujoco_models.overhead_crane_xml()
    cases = {
        'not XML': (good.replace('</mujoco>', ''), 'MuJoCo cannot load it'),
        'a joint renamed': (good.replace('name="theta2"', 'name="phi"'),
                            "no joint 'theta2'"),
        'an actuator renamed': (good.replace('name="Mw"', 'name="drum"'),
                                r'actuators \[F1, F2, drum\], the model\'s inputs are'),
        'a ball joint': (good.replace('<joint name="theta2" type="hinge" axis="1 0 0"/>',
                                      '<joint name="theta2" type="ball"/>'),
                         "joint 'theta2' is not a hinge or slide"),
    }
    for case, (text, match) in cases.items():
        path = _write(tmp_path / 'c.xml', text)
        with pytest.raises(EngineError) as info:
            engine_model(problem, mjcf_path=path)
        message = str(info.value)
        assert '\n' not in message and message.startswith(f'mjcf: {path}: '), (case, message)
        assert __import__('re').search(match, message), (case, message)


CRANE_URDF = os.path.join(MODELS, 'overhead_crane_urdf.yaml')


@pytest.mark.parametrize('system, params, expected', [
    ('overhead_crane', {'engine': 'foo'}, "plant: engine: 'foo' is not one of model, mujoco"),
    ('overhead_crane', {'engine': 'mujoco'},
     'plant: engine mujoco: overhead_crane is a built-in system with no URDF: give system:='),
    ('overhead_crane', {'engine': 'mujoco', 'mjcf': '/nonexistent/crane.xml'},
     'plant: mjcf: /nonexistent/crane.xml: no such file'),
    (CRANE_URDF, {'engine': 'mujoco', 'urdf': '/nonexistent/crane.urdf'},
     'plant: urdf: /nonexistent/crane.urdf: no such file'),
    (CRANE_URDF, {'urdf': os.path.join(MODELS, 'overhead_crane.urdf')},
     'plant: urdf: only with engine:=mujoco (engine is model)'),
    ('ship', {'engine': 'mujoco', 'mjcf': '/nonexistent/ship.xml'},
     "plant: engine mujoco: ship has q' = A(q) v"),
])
def test_the_plant_refuses_a_bad_engine_setting_in_one_line(system, params, expected):
    from ul_inverse.loop.processes import ros_args
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'plant',
                           *ros_args({'system': system, **params})],
                          capture_output=True, text=True, timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and 'Traceback' not in proc.stderr, \
        proc.stderr
    assert lines[0].startswith(expected), lines[0]


def test_a_diverging_mujoco_run_raises_instead_of_returning_a_reset_state(tmp_path,
                                                                         monkeypatch):
    """MuJoCo resets a run whose accelerations blow up and zeroes a huge input (each with a
    warning, the run going on): the plant must stop (FloatingPointError, as PlantSim), not
    publish that state."""
    monkeypatch.chdir(tmp_path)
    problem, result = move('overhead_crane')
    # beyond MuJoCo's 1e10 (zeroed); an acceleration blowing up
    for u, what in ((1e300, 'CTRL'), (1e9, 'QACC')):
        sim = MujocoSim(problem, result.q[0], result.v[0], h=H)
        with pytest.raises(FloatingPointError, match=rf'diverged after 0 steps \(MuJoCo: Nan, '
                           rf'Inf or huge value in {what}'):
            sim.advance(np.full((200, problem.model.m), u), result.q[:200], result.v[:200])
    assert not list(tmp_path.iterdir())        # no MUJOCO_LOG.TXT in the working folder


def test_geometry_in_the_urdf_changes_nothing_in_mujoco(tmp_path):
    """Meshes that do not exist, a collision box on the trolley and another on the payload
    overlapping it: MuJoCo builds the plant (no geometry, no contacts) with the plain URDF's
    dynamics."""
    text = open(os.path.join(MODELS, 'overhead_crane.urdf')).read()
    box = '<collision><geometry><box size="4 4 4"/></geometry></collision>'
    text = text.replace('<link name="trolley">', '<link name="trolley"><visual><geometry><mesh '
                        'filename="package://nowhere/trolley.stl"/></geometry></visual><collision>'
                        '<geometry><mesh filename="file:///nonexistent.dae"/></geometry>'
                        f'</collision>{box}').replace('<link name="payload">',
                                                      f'<link name="payload">{box}')
    (tmp_path / 'overhead_crane.urdf').write_text(text)
    problem, result = move('overhead_crane')
    N = len(result.t) - 1
    refs = (result.u[:N], result.q[:N], result.v[:N])
    Xa, _ = MujocoSim(problem, result.q[0], result.v[0], h=H).advance(*refs)
    sim = MujocoSim(problem, result.q[0], result.v[0], h=H,
                    urdf_path=str(tmp_path / 'overhead_crane.urdf'))
    Xb, _ = sim.advance(*refs)
    assert sim.mj.ngeom == 0 and sim.source == f'urdf {tmp_path / "overhead_crane.urdf"}'
    assert rel(Xb, Xa) <= 1e-15, rel(Xb, Xa)


def test_the_demo_refuses_a_built_in_system_on_mujoco_in_one_line_before_starting(tmp_path):
    env = dict(os.environ, UL_INVERSE_BAGS=str(tmp_path / 'bags'))
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'demo', 'overhead_crane',
                           '--engine', 'mujoco'], env=env, capture_output=True, text=True,
                          timeout=120)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and 'Traceback' not in proc.stderr, \
        proc.stderr
    assert 'demo: engine mujoco: overhead_crane is a built-in system with no URDF' in lines[0]
    assert not (tmp_path / 'bags').exists()


def test_mujoco_saturates_at_the_limits_as_the_rk4_plant_does():
    from ul_inverse.core.limits import Limits
    problem, result = move('overhead_crane')
    model = problem.model
    peak = np.max(np.abs(result.u), axis=0)
    # ranges that cut every input's peak (the drum torque around its static value)
    limits = Limits(system=model.name, inputs={
        name: (-0.5 * peak[j], 0.5 * peak[j]) if name != 'Mw' else
        (float(np.min(result.u[:, j])) + 1.0, float(np.max(result.u[:, j])) - 1.0)
        for j, name in enumerate(model.u_names)})
    N = 2000
    refs = (result.u[:N], result.q[:N], result.v[:N])
    a = PlantSim(problem, result.q[0], result.v[0], h=H, limits=limits)
    b = MujocoSim(problem, result.q[0], result.v[0], h=H, limits=limits)
    (Xa, Ua), (Xb, Ub) = a.advance(*refs), b.advance(*refs)
    assert np.all(a.saturated > 0) and a.saturated.tolist() == b.saturated.tolist()
    np.testing.assert_allclose(Ub, Ua, rtol=0, atol=1e-9 * np.max(np.abs(Ua)))
    assert rel(Xb, Xa) <= AGREE
    for j, name in enumerate(model.u_names):
        lo, hi = limits.inputs[name]
        assert lo <= Ub[:, j].min() and Ub[:, j].max() <= hi
