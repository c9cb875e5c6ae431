"""Models from files: agreement with the built-in models, a closed form, and refusals."""
import os
import subprocess

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import ROOT, VENV_BIN
from helpers import Sinusoid, fitted_order
from ul_inverse.core.model import ModelError
from ul_inverse.core.modelfile import load_model_file
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest

MODELS = os.path.join(ROOT, 'config', 'models')


def model_file(name):
    return load_model_file(os.path.join(MODELS, name))


class Planar:
    """A planar motion (px, pz) seen by the 3-D crane as (x, 0, z)."""

    def __init__(self, motion):
        self.motion, self.t0, self.t_end, self.m = motion, motion.t0, motion.t_end, 3

    def derivative(self, t, order):
        d = self.motion.derivative(t, order)
        return np.column_stack([d[:, 0], np.zeros(len(d)), d[:, 1]])


PLANAR_MOTIONS = {
    'rest_to_rest_lowering': RestToRest([0.0, -4.0], [3.0, -6.0], 0.0, 5.0),
    'hoisting_fast': RestToRest([1.0, -6.0], [-1.0, -3.0], 0.0, 3.0),
    'in_motion': Sinusoid(c=[0.0, -5.0], b=[0.4, 0.1], a=[0.3, 0.5], w=[1.0, 0.8], phi=[0.0, 0.5], t_end=4.0),
}


@pytest.mark.parametrize('name', PLANAR_MOTIONS)
def test_the_planar_crane_file_is_the_overhead_crane_in_the_x_z_plane(name):
    motion = PLANAR_MOTIONS[name]
    planar = Problem(model_file('planar_crane.yaml'))
    crane = Problem(get_model('overhead_crane'))
    options = Options(dt=1e-3, method='euler')    # euler: the least rounding in u
    a = solve(planar, motion, options)
    b = solve(crane, Planar(motion), options)
    assert a.success and b.success, (a.message, b.message)
    assert np.max(np.abs(a.q - b.q[:, [0, 2, 3]])) <= 1e-9
    assert np.max(np.abs(b.q[:, [1, 4]])) <= 1e-9           # y = 0: no trolley motion, no out-of-plane swing
    for i, j in ((0, 0), (1, 2)):                             # push = F1, winch = Mw
        assert np.max(np.abs(a.u[:, i] - b.u[:, j])) <= 1e-8 * np.max(np.abs(b.u[:, j]))


def test_the_overhead_crane_file_reproduces_the_built_in_crane():
    motion = Sinusoid(c=[0.0, 0.0, -5.0], b=[0.3, 0.2, 0.1], a=[0.4, 0.3, 0.5], w=[1.0, 1.3, 0.8],
                      phi=[0.0, 0.3, 0.5], t_end=3.0)
    # at dt = 2 ms: u carries rounding of eps |q| / h^2 (~1e-9 of the peak at 1 ms), which
    # differently ordered but equal expressions round differently
    options = Options(dt=2e-3, method='euler')
    a = solve(Problem(model_file('overhead_crane.yaml')), motion, options)
    b = solve(Problem(get_model('overhead_crane')), motion, options)
    assert a.success and b.success
    assert np.max(np.abs(a.q - b.q)) <= 1e-9
    assert np.max(np.abs(a.u - b.u) / np.max(np.abs(b.u), axis=0)) <= 1e-9


def damped_two_mass_oracle(motion, t, m1, m2, k, d, c):
    """c x1' + k x1 = r(t), r = m2 s'' + k (s - d) + c s' (from m2 s'' = -k(s - x1 - d) - c(s' - x1')),
    x1(0) = s(0) - d at rest; F = m1 x1'' - k (s - x1 - d) - c (s' - x1')."""
    def r_of(tt, order=0):
        s = [motion.derivative(np.atleast_1d(tt), j)[:, 0] for j in range(4)]
        if order == 0:
            return m2 * s[2] + k * (s[0] - d) + c * s[1]
        return m2 * s[3] + k * s[1] + c * s[2]
    sol = solve_ivp(lambda tt, x: (r_of(tt) - k * x) / c, (t[0], t[-1]),
                    [motion.derivative(np.array([t[0]]), 0)[0, 0] - d], t_eval=t,
                    rtol=1e-12, atol=1e-14, method='DOP853')
    x1 = sol.y[0]
    s = [motion.derivative(t, j)[:, 0] for j in range(3)]
    x1d = (r_of(t) - k * x1) / c
    x1dd = (r_of(t, 1) - k * x1d) / c
    F = m1 * x1dd - k * (s[0] - x1 - d) - c * (s[1] - x1d)
    return x1, F


def test_the_damped_two_mass_file_matches_its_closed_form_and_converges_first_order():
    params = dict(m1=1.0, m2=1.0, k=100.0, d=0.5, c=5.0)
    motion = RestToRest([0.0], [1.0], 0.0, 2.0)
    dts, ex, ef = [4e-3, 2e-3, 1e-3], [], []
    for dt in dts:
        result = solve(Problem(model_file('two_mass_damped.yaml')), motion,
                       Options(dt=dt, method='euler'))
        assert result.success
        x1, F = damped_two_mass_oracle(motion, result.t, **params)
        ex.append(np.max(np.abs(result.q[:, 0] - x1)))
        ef.append(np.max(np.abs(result.u[:, 0] - F)) / np.max(np.abs(F)))
    assert ef[-1] <= 0.01 and ex[-1] <= 1e-4
    assert 0.9 <= fitted_order(dts, ef) <= 1.1
    assert fitted_order(dts, ex) >= 0.9


def test_the_three_mass_chain_is_rejected_with_the_rank_condition():
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'analyze',
                           os.path.join(MODELS, 'three_mass_chain.yaml')],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert 'rank [C; B] = 2 < n = 3: condition (3.3) fails' in proc.stderr
    assert 'choose other outputs' in proc.stderr


BROKEN = {
    'python_call': ('potential_energy: "__import__(\'os\').system(\'touch MARKER\')"', 5, 'is not allowed'),
    'dunder_import': ('potential_energy: "__import__(\'os\')"', 5, "function '__import__' is not allowed"),
    'attribute': ('potential_energy: "x1.__class__"', 5, "'x1.__class__' is not allowed"),
    'lambda': ('potential_energy: "(lambda: 0)()"', 5, 'not allowed'),
    'undefined': ('potential_energy: "k*(x2 - x1 - dd)**2/2"', 5, "undefined name 'dd'"),
    'caret': ('potential_energy: "k*(x2 - x1 - d)^2/2"', 5, "'\\^' is not a power here"),
    'string_constant': ('potential_energy: "\'abc\'"', 5, 'only numbers may stand as constants'),
    'syntax': ('potential_energy: "k*(x2 - "', 5, 'not an expression'),
}
BASE = """coordinates: [x1, x2]
inputs: [F]
parameters: {m1: 1.0, m2: 1.0, k: 100.0, d: 0.5}
kinetic_energy: "m1*x1_dot**2/2 + m2*x2_dot**2/2"
POTENTIAL
generalized_forces: {x1: "F"}
outputs: {s: "x2"}
"""


@pytest.mark.parametrize('name', BROKEN)
def test_a_broken_or_malicious_expression_is_refused_with_its_line(tmp_path, name):
    line, line_no, match = BROKEN[name]
    path = tmp_path / f'{name}.yaml'
    path.write_text(BASE.replace('POTENTIAL', line))
    os.chdir(tmp_path)
    with pytest.raises(ModelError, match=rf'line {line_no}: .*({match})'):
        load_model_file(str(path))
    assert not (tmp_path / 'MARKER').exists()


@pytest.mark.parametrize('text, match', [
    (BASE.replace('POTENTIAL', 'potential_energy: "0"').replace('outputs: {s: "x2"}', 'outputs: {s: "x2", r: "x1"}'),
     '2 outputs for 1 inputs'),
    (BASE.replace('POTENTIAL', 'potential_energy: "0"').replace('outputs: {s: "x2"}', 'outputs: {s: "3.0"}'),
     "output 's' depends on no coordinate"),
    (BASE.replace('POTENTIAL', 'potential_energy: "0"').replace('{x1: "F"}', '{x3: "F"}'),
     "'x3' is not a coordinate"),
    (BASE.replace('POTENTIAL', 'potential_energy: "0"').replace('inputs: [F]', 'inputs: [F, G]'),
     'not an underactuated system|outputs for 2 inputs'),
    (BASE.replace('POTENTIAL', ''), "missing key 'potential_energy'"),
    (BASE.replace('POTENTIAL', 'potential_energy: "0"\nbogus: 1'), "unknown key 'bogus'"),
    ('coordinates: [x1, x2\ninputs: [F]\n', 'not valid YAML'),
    ('- just\n- a list\n', 'a model file is a YAML mapping'),
])
def test_a_model_file_of_the_wrong_shape_gets_a_clear_message(tmp_path, text, match):
    path = tmp_path / 'model.yaml'
    path.write_text(text)
    with pytest.raises(ModelError, match=match):
        load_model_file(str(path))


def test_a_binary_model_file_is_refused(tmp_path):
    path = tmp_path / 'model.yaml'
    path.write_bytes(b'\x00\x01garbage')
    with pytest.raises(ModelError, match='binary'):
        load_model_file(str(path))


def test_the_cli_reports_a_broken_model_file_in_one_line(tmp_path):
    path = tmp_path / 'evil.yaml'
    path.write_text(BASE.replace('POTENTIAL', 'potential_energy: "__import__(\'os\')"'))
    proc = subprocess.run([os.path.join(VENV_BIN, 'ul-inverse'), 'analyze', str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'line 5' in lines[0] and 'Traceback' not in proc.stderr


def test_parameters_of_a_model_file_can_be_overridden(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('c: 20.0\nm1: 2.0\n')
    model = model_file('two_mass_damped.yaml')
    values = model.parameter_values({'c': 20.0, 'm1': 2.0})
    assert values['c'] == 20.0 and values['m1'] == 2.0 and values['k'] == 100.0
    with pytest.raises(ModelError, match="unknown parameter 'mass'"):
        model.parameter_values({'mass': 1.0})


def test_an_empty_value_is_a_missing_key_not_an_internal_error(tmp_path):
    path = tmp_path / 'empty.yaml'
    path.write_text('name:\ncoordinates: [x]\n')
    with pytest.raises(ModelError, match=r"empty.yaml: missing key 'inputs'"):
        load_model_file(str(path))
