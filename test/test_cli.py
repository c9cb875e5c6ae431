"""The command line as a user meets it: analyze, solve, and every kind of bad input."""
import csv
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import VENV_BIN

CLI = os.path.join(VENV_BIN, 'ul-inverse')


def run(*args, cwd=None):
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def write(path, text):
    path.write_text(text)
    return str(path)


def good_csv(tmp_path, name='traj.csv'):
    """s = 0.5 + 0.4 t^2 on [0, 1], exact in its samples: s'' = 0.8 and s'''' = 0, so
    two_mass needs F = (m1 + m2) 0.8 and x1 = (m2/k) 0.8 + s - d throughout (eq. 4.4)."""
    rows = ['t,s'] + [f'{0.05 * i:.2f},{0.5 + 0.01 * i ** 2 / 10:.6f}' for i in range(21)]
    return write(tmp_path / name, '\n'.join(rows) + '\n')


def read_result(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def assert_the_quadratics_closed_form(data, m1=1.0, m2=1.0, k=100.0, d=0.5, tol_F=3.5e-7):
    """Columns t, x1, x2, v1, v2, F against the closed form of ``good_csv``'s motion."""
    t = data[:, 0]
    s = 0.5 + 0.4 * t ** 2
    assert np.max(np.abs(data[:, 2] - s)) <= 1e-12                      # measured 4.7e-14
    assert np.max(np.abs(data[:, 1] - (m2 / k * 0.8 + s - d))) <= 1e-10  # 2.5e-12, 5.0e-12
    assert np.max(np.abs(data[:, 3:5] - 0.8 * t[:, None])) <= 3e-9      # 3.5e-10, 7.0e-10
    assert np.max(np.abs(data[:, 5] - (m1 + m2) * 0.8)) <= tol_F


@pytest.mark.parametrize('system, expected', [
    ('two_mass', dict(n=2, m=1, k=1, p=0, rank_CB=2, realization='tangent')),
    ('elastic_arm', dict(n=4, m=2, k=2, p=0, rank_CB=4, realization='tangent')),
])
def test_analyze_prints_the_structure_as_json(system, expected):
    proc = run('analyze', system)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert {k: doc[k] for k in expected} == expected
    assert doc['samples'] > 10     # computed along a trajectory, not taken from a table


def test_solve_writes_the_result_csv_with_the_contract_header(tmp_path):
    out = tmp_path / 'out.csv'
    proc = run('solve', 'two_mass', '--trajectory', good_csv(tmp_path), '--dt', '0.01',
               '--out', str(out))
    assert proc.returncode == 0, proc.stderr
    header, data = read_result(out)
    assert header == ['t', 'q.x1', 'q.x2', 'v.x1', 'v.x2', 'u.F']
    assert len(data) == 101
    np.testing.assert_allclose(data[:, 0], 0.01 * np.arange(101), rtol=0, atol=1e-12)
    # F = 1.6 N throughout, first row included: measured within 1.1e-7 N
    assert_the_quadratics_closed_form(data)


def test_solve_reads_parameters_from_a_flat_or_a_ros_file(tmp_path):
    flat = write(tmp_path / 'flat.yaml', 'm1: 2.0\nk: 50.0\n')
    ros = write(tmp_path / 'ros.yaml', '/**:\n  ros__parameters:\n    m1: 2.0\n    k: 50.0\n')
    outs = []
    for params in (flat, ros):
        out = tmp_path / f'{os.path.basename(params)}.csv'
        proc = run('solve', 'two_mass', '--trajectory', good_csv(tmp_path), '--dt', '0.01',
                   '--params', params, '--out', str(out))
        assert proc.returncode == 0, proc.stderr
        outs.append(out.read_text())
        # both files are read: m1 = 2, k = 50 give F = 2.4 N and x1 = s - 0.484 (the
        # defaults: 1.6 N and s - 0.492); F measured within 4.5e-7 N
        assert_the_quadratics_closed_form(read_result(out)[1], m1=2.0, k=50.0, tol_F=1.5e-6)
    assert outs[0] == outs[1]


def test_a_parameter_at_the_largest_magnitude_taken_still_solves_exactly(tmp_path):
    """k = 1e15 N/m (PARAM_MAX, core/model.py; beyond it a parameter is refused) against
    the closed form: F = 1.6 N throughout (measured within 3.5e-11 N), no warnings."""
    from ul_inverse.core.model import PARAM_MAX
    params = write(tmp_path / 'stiff.yaml', f'k: {PARAM_MAX!r}\n')
    out = tmp_path / 'out.csv'
    proc = run('solve', 'two_mass', '--trajectory', good_csv(tmp_path), '--dt', '0.01',
               '--params', params, '--out', str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count('\n') <= 1 and 'Warning' not in proc.stderr, proc.stderr
    data = read_result(out)[1]
    assert np.max(np.abs(data[:, 5] - 1.6)) <= 1e-10, np.max(np.abs(data[:, 5] - 1.6))
    assert np.max(np.abs(data[:, 2] - (0.5 + 0.4 * data[:, 0] ** 2))) <= 1e-12


BAD_TRAJECTORIES = {
    'missing_column': ('t,x\n0,0\n1,1\n', "missing column 's'"),
    'unknown_column': ('t,s,bogus\n0,0,0\n1,1,1\n', "unknown column 'bogus'"),
    'no_t': ('s\n0\n1\n', "missing column 't'"),
    'times_not_increasing': ('t,s\n0,0\n0.5,0.1\n0.5,0.2\n1,0.3\n', r'row 4, column .t.: times must be strictly increasing'),
    'times_unsorted': ('t,s\n0,0\n0.6,0.1\n0.5,0.2\n', 'row 4'),
    'nan': ('t,s\n0,0\n0.5,nan\n1,0.3\n', r"row 3, column 's': nan is not a finite number"),
    'inf': ('t,s\n0,0\n0.5,0.1\n1,inf\n', r"row 4, column 's': inf is not a finite number"),
    # finite, but its derivatives overflow in the fit (was: an internal error of scipy)
    'huge': ('t,s\n0,0\n1,1e308\n2,-1e308\n3,0\n',
             r"row 3, column 's': 1e\+308 is beyond \+-1e\+07"),
    'huge_rate': ('t,s,s_dot\n0,0,0\n1,1,2e7\n2,0,0\n',
                  r"row 3, column 's_dot': 2e\+07 is beyond \+-1e\+07"),
    'semicolons': ('t;s\n0;0\n1;1\n', r"row 1: the header 't;s' is one column: the "
                   r"columns are separated by semicolons, not commas"),
    'tabs': ('t\ts\n0\t0\n1\t1\n', 'separated by tabs, not commas'),
    'text': ('t,s\n0,0\n0.5,abc\n1,1\n', r"row 3, column 's': not a number: 'abc'"),
    'ragged': ('t,s\n0,0\n0.5\n1,1\n', r'row 3: 1 values for 2 columns'),
    'empty': ('', 'empty file'),
    'one_row': ('t,s\n0,0\n', 'at least 2'),
    'partial_derivatives': ('t,s,s_ddot\n0,0,0\n1,1,0\n', 'give _ddot for every output, together with _dot'),
}


@pytest.mark.parametrize('name', BAD_TRAJECTORIES)
def test_a_bad_trajectory_gets_one_line_naming_the_place_and_writes_nothing(tmp_path, name):
    text, match = BAD_TRAJECTORIES[name]
    path = write(tmp_path / f'{name}.csv', text)
    out = tmp_path / 'result.csv'
    proc = run('solve', 'two_mass', '--trajectory', path, '--out', str(out))
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert path in lines[0]
    import re
    assert re.search(match, lines[0]), lines[0]
    assert not out.exists() and not list(tmp_path.glob('result*'))


@pytest.mark.parametrize('args, match', [
    (['solve', 'no_such_system', '--trajectory', 'X'], "unknown system 'no_such_system'"),
    (['solve', 'two_mass', '--trajectory', 'X', '--dt', '0'], 'dt must be a positive'),
    (['solve', 'two_mass', '--trajectory', 'X', '--dt', '-0.001'], 'dt must be a positive'),
    (['solve', 'two_mass', '--trajectory', 'X', '--dt', '5'], 'shorter than one step'),
    (['solve', 'two_mass', '--trajectory', '/nonexistent/traj.csv'], "/nonexistent/traj.csv: cannot read"),
    (['solve', 'two_mass', '--trajectory', 'X', '--params', 'P_UNKNOWN'], "unknown parameter 'mass'"),
    (['solve', 'two_mass', '--trajectory', 'X', '--params', 'P_NAN'], "parameter 'k' must be finite"),
    (['solve', 'two_mass', '--trajectory', 'X', '--params', 'P_TEXT'], "parameter 'k' must be a number"),
    (['solve', 'two_mass', '--trajectory', 'BINARY'], 'not a text file'),
    (['analyze', 'elastic_arm', '--params', 'P_LINKS'], 'links must be 1 or 2'),
    (['solve', 'two_mass', '--trajectory', 'X', '--params', 'P_NEG'],
     "parameter 'm2' (mass 2 (output), kg) must be > 0, got -1"),
    (['analyze', 'elastic_arm', '--params', 'P_ZERO_LINK'],
     "parameter 'l' (link lengths, m) must be > 0, got 0"),
    (['solve', 'two_mass', '--trajectory', 'X', '--params', 'P_HUGE'],
     "parameter 'k' is 1e+50, beyond +-1e+15"),
    (['analyze', 'elastic_arm', '--params', 'P_HUGE_LINK'],
     "parameter 'l' is -2e+16, beyond +-1e+15"),
    (['goal', 'two_mass', '--to', '1', '--after', '-1'], '--after must be >= 0 s, got -1.0'),
    (['goal', 'two_mass', '--to', '1', '--after', 'nan'], '--after must be >= 0 s, got nan'),
])
def test_bad_arguments_get_one_clear_line(tmp_path, args, match):
    files = {
        'X': good_csv(tmp_path),
        'P_UNKNOWN': write(tmp_path / 'unknown.yaml', 'mass: 3\n'),
        'P_NAN': write(tmp_path / 'nan.yaml', 'k: .nan\n'),
        'P_TEXT': write(tmp_path / 'text.yaml', 'k: stiff\n'),
        'P_LINKS': write(tmp_path / 'links.yaml', 'links: 3\n'),
        'P_NEG': write(tmp_path / 'neg.yaml', 'm2: -1\n'),
        'P_ZERO_LINK': write(tmp_path / 'zero.yaml', 'l: [0.5, 0.0]\n'),
        'P_HUGE': write(tmp_path / 'huge.yaml', 'k: 1.0e+50\n'),
        'P_HUGE_LINK': write(tmp_path / 'huge_link.yaml', 'l: [0.5, -2.0e+16]\n'),
    }
    (tmp_path / 'binary.csv').write_bytes(b'\x00\x01\x02garbage\xff')
    files['BINARY'] = str(tmp_path / 'binary.csv')
    out = tmp_path / 'out.csv'
    proc = run(*[files.get(a, a) for a in args], '--out', str(out)) if args[0] == 'solve' \
        else run(*[files.get(a, a) for a in args])
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    assert match in lines[0]
    assert not out.exists()


def test_yaml_trajectories_are_read_like_csv(tmp_path):
    """The motion of ``good_csv`` as YAML lists: the same result, and it is the closed form
    (a reader that dropped or shifted samples would not give F = 1.6 N throughout)."""
    t = [round(0.05 * i, 2) for i in range(21)]
    s = [round(0.5 + 0.01 * i ** 2 / 10, 6) for i in range(21)]
    y = write(tmp_path / 'traj.yaml', f't: {t}\ns: {s}\n')
    outs = []
    for path in (y, good_csv(tmp_path)):
        out = tmp_path / (os.path.basename(path) + '.out.csv')
        proc = run('solve', 'two_mass', '--trajectory', path, '--dt', '0.01', '--out', str(out))
        assert proc.returncode == 0, proc.stderr
        outs.append(out.read_text())
        assert_the_quadratics_closed_form(read_result(out)[1])
    assert outs[0] == outs[1]


def test_the_core_imports_no_ros():
    code = ('import sys, ul_inverse.core.solver, ul_inverse.core.analysis, '
            'ul_inverse.core.projection, ul_inverse.core.files, ul_inverse.core.models; '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "rosidl", "rcl"))]; '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([os.path.join(VENV_BIN, 'python'), '-c', code], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
