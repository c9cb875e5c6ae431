"""Property-based tests of every file input path: whatever the bytes, either a valid
result or one clear line naming the problem; never a traceback, never a NaN written."""
import io
import math
import os
import string
from contextlib import redirect_stderr, redirect_stdout

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ul_inverse.app.cli import main
from ul_inverse.core.files import InputError, read_params, read_trajectory
from ul_inverse.core.model import ModelError
from ul_inverse.core.modelfile import load_model_file

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.integers(-10 ** 6, 10 ** 6), st.sampled_from(['nan', 'inf', '-inf', '1e400', '']))
CELLS = st.one_of(NUMBERS.map(str), st.text(string.printable, max_size=8))
HEADERS = st.lists(st.sampled_from(['t', 's', 's_dot', 's_ddot', 'x', 'q1', 't ', 'S', '']),
                   min_size=0, max_size=5)


def run_cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def assert_one_clean_line(code, err):
    lines = err.strip().splitlines()
    assert code != 0
    assert len(lines) == 1, err
    assert 'Traceback' not in err and 'internal error' not in err, err


@SETTINGS
@given(header=HEADERS, rows=st.lists(st.lists(CELLS, min_size=0, max_size=5), max_size=8))
def test_any_csv_trajectory_is_read_or_refused_in_one_line(tmp_path, header, rows):
    path = tmp_path / 'traj.csv'
    path.write_text('\n'.join([','.join(header)] + [','.join(r) for r in rows]) + '\n')
    try:
        data = read_trajectory(str(path), ('s',))
    except InputError as exc:
        assert '\n' not in str(exc) and str(path) in str(exc)
        return
    assert np.all(np.isfinite(data.t)) and np.all(np.diff(data.t) > 0)
    assert np.all(np.isfinite(data.y))


@SETTINGS
@given(raw=st.binary(max_size=300))
def test_binary_garbage_is_refused_in_one_line(tmp_path, raw):
    for name in ('traj.csv', 'traj.yaml'):
        path = tmp_path / name
        path.write_bytes(raw)
        try:
            data = read_trajectory(str(path), ('s',))
        except InputError as exc:
            assert '\n' not in str(exc) and str(path) in str(exc)
            if b'\x00' in raw:
                assert 'not a text file' in str(exc)
            continue
        # read: then the bytes were a text trajectory after all, and what was read is one
        raw.decode('utf-8-sig')
        assert b'\x00' not in raw
        assert len(data.t) >= 2 and data.y.shape == (len(data.t), 1)
        assert np.all(np.isfinite(data.y)) and np.all(np.diff(data.t) > 0)


@SETTINGS
@given(doc=st.recursive(st.one_of(st.none(), st.booleans(), NUMBERS, st.text(max_size=6)),
                        lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                st.dictionaries(st.sampled_from(['t', 's', 's_dot', 'points', 'x']), inner, max_size=4)),
                        max_leaves=12))
def test_any_yaml_trajectory_is_read_or_refused(tmp_path, doc):
    import yaml
    path = tmp_path / 'traj.yaml'
    path.write_text(yaml.safe_dump(doc))
    try:
        data = read_trajectory(str(path), ('s',))
    except InputError as exc:
        assert '\n' not in str(exc)
        return
    assert np.all(np.isfinite(data.y)) and np.all(np.diff(data.t) > 0)


@SETTINGS
@given(params=st.dictionaries(st.sampled_from(['m1', 'm2', 'k', 'd', 'mass', 'links', 'system', 'dt']),
                              st.one_of(NUMBERS, st.text(max_size=5), st.booleans(), st.none(),
                                        st.lists(st.floats(), max_size=3)), max_size=4),
       ros=st.booleans())
def test_any_parameter_file_solves_or_is_refused_in_one_line(tmp_path, params, ros):
    import yaml
    doc = {'/**': {'ros__parameters': params}} if ros else params
    (tmp_path / 'p.yaml').write_text(yaml.safe_dump(doc))
    (tmp_path / 't.csv').write_text('t,s\n0,0\n0.05,0.001\n0.1,0.004\n')
    out = tmp_path / 'out.csv'
    code, _, err = run_cli('solve', 'two_mass', '--trajectory', str(tmp_path / 't.csv'),
                           '--params', str(tmp_path / 'p.yaml'), '--dt', '0.01', '--out', str(out))
    if code == 0:
        data = np.loadtxt(out, delimiter=',', skiprows=1)
        assert np.all(np.isfinite(data))
    else:
        assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err, err
        assert code in (1, 2), err


@SETTINGS
@given(t=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=12),
       y=st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=12, max_size=12))
def test_values_far_out_of_range_never_write_a_nan(tmp_path, t, y):
    here = Path(tempfile.mkdtemp(dir=tmp_path))      # one folder per example
    path = here / 'traj.csv'
    path.write_text('t,s\n' + ''.join(f'{ti!r},{yi!r}\n' for ti, yi in zip(t, y)))
    out = here / 'out.csv'
    # about 200 steps whatever the span (a span of 2e6 s at 0.5 s wrote 4e6 rows)
    dt = max(0.5, (max(t) - min(t)) / 200)
    code, _, err = run_cli('solve', 'two_mass', '--trajectory', str(path), '--dt', repr(dt),
                           '--out', str(out))
    if code != 0:
        assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err, err
    for f in here.glob('out*.csv'):
        data = np.loadtxt(f, delimiter=',', skiprows=1, ndmin=2)
        assert np.all(np.isfinite(data))


def test_a_trajectory_of_100000_points_is_read_and_solved_to_the_closed_form(tmp_path):
    """s = 0.5 sin t with its rates (dense positions alone from a start in motion are a
    documented limit: doc/sampled_motions.md), solved to two_mass's closed form (eq. 4.4):
    x1 = s - 0.005 sin t - 0.5, F = -0.995 sin t."""
    t = np.linspace(0.0, 10.0, 100_000)
    path = tmp_path / 'long.csv'
    np.savetxt(path, np.column_stack([t, 0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)]),
               delimiter=',', header='t,s,s_dot,s_ddot', comments='')
    out = tmp_path / 'out.csv'
    code, _, err = run_cli('solve', 'two_mass', '--trajectory', str(path), '--dt', '0.01',
                           '--out', str(out))
    assert code == 0, err
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    assert data.shape == (1001, 6)
    t = data[:, 0]
    np.testing.assert_allclose(t, 0.01 * np.arange(1001), rtol=0, atol=1e-12)
    s = 0.5 * np.sin(t)
    # measured: x 2.2e-16, v 1.0e-9, F 2.0e-9 N (first row 3.6e-11)
    assert np.max(np.abs(data[:, 1] - (s - 0.005 * np.sin(t) - 0.5))) <= 1e-12
    assert np.max(np.abs(data[:, 2] - s)) <= 1e-12
    assert np.max(np.abs(data[:, 3] - 0.495 * np.cos(t))) <= 3e-9
    assert np.max(np.abs(data[:, 4] - 0.5 * np.cos(t))) <= 3e-9
    assert np.max(np.abs(data[:, 5] + 0.995 * np.sin(t))) <= 6e-9


EXPR_ATOMS = st.sampled_from(['x1', 'x2', 'x1_dot', 'k', 'F', '2', '0.5', 'pi', 'sin(x1)',
                              '__import__("os")', 'x1.real', 'lambda: 1', '[1]', 'x1 if x2 else 0',
                              'open("f")', 'exec("1")', '"s"', 'x1^2', '()', 'x1[0]', 'foo'])


@SETTINGS
@given(parts=st.lists(st.tuples(EXPR_ATOMS, st.sampled_from(['+', '-', '*', '/', '**', ' '])),
                      min_size=1, max_size=4))
def test_any_potential_energy_expression_is_built_or_refused_with_its_line(tmp_path, parts):
    expr = ''.join(a + op for a, op in parts).rstrip('+-*/ ')
    text = ('coordinates: [x1, x2]\ninputs: [F]\nparameters: {k: 100.0}\n'
            'kinetic_energy: "x1_dot**2/2 + x2_dot**2/2"\n'
            f'potential_energy: {expr!r}\n'
            'generalized_forces: {x1: "F"}\noutputs: {s: "x2"}\n')
    path = tmp_path / 'm.yaml'
    path.write_text(text)
    marker = tmp_path / 'MARKER'
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        load_model_file(str(path))
    except ModelError as exc:
        assert '\n' not in str(exc) and ('line 5' in str(exc) or 'YAML' in str(exc)), str(exc)
    finally:
        os.chdir(cwd)
    assert not marker.exists()
