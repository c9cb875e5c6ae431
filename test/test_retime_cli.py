"""``ul-inverse retime`` and ``solve --retime`` as a user runs them: a crane move too fast for
its drives comes back slower and within every limit, a motion within the limits comes back
as it was, and a path no timing can make feasible is refused with the reason."""
import os
import subprocess

import numpy as np
import pytest

from conftest import VENV_BIN
from ul_inverse.core.files import read_trajectory
from ul_inverse.core.limits import default_limits, evaluate
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.quasistatic import margin_reference
from ul_inverse.core.solver import solve
from ul_inverse.core.stepper import Options
from ul_inverse.core.trajectory import RestToRest
from ul_inverse.paths import config_dir

CLI = os.path.join(VENV_BIN, 'ul-inverse')
CRANE = get_model('overhead_crane')
COLUMNS = ['t', 'x', 'y', 'z', 'x_dot', 'y_dot', 'z_dot', 'x_ddot', 'y_ddot', 'z_ddot']


def write_move(path, y0, y1, duration, spacing=0.01):
    move = RestToRest(y0, y1, 0.0, duration)
    t = spacing * np.arange(int(round(duration / spacing)) + 1)
    rows = np.column_stack([t] + [move.derivative(t, k) for k in range(3)])
    path.write_text(','.join(COLUMNS) + '\n' + ''.join(
        ','.join(repr(float(x)) for x in row) + '\n' for row in rows))
    return path


def cli(*args):
    return subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, timeout=300)


def test_a_crane_move_too_fast_for_its_drives_is_retimed_within_every_limit(tmp_path):
    fast = write_move(tmp_path / 'fast.csv', [0, 0, -4], [3, 2, -2], 2.0)
    out = tmp_path / 'retimed.csv'
    proc = cli('retime', 'overhead_crane', '--trajectory', fast, '--out', out)
    assert proc.returncode == 0, proc.stderr
    assert 'retimed: duration' in proc.stderr and 'active:' in proc.stderr
    data = read_trajectory(str(out), CRANE.output_names)
    assert data.t[-1] > 3.0                        # measured 3.92 s (given 2 s)
    problem, limits, traj = Problem(CRANE), default_limits(CRANE), data.trajectory()
    result = solve(problem, traj, Options(dt=1e-3))
    assert result.success, result.message
    ev = evaluate(problem, result, limits, static=margin_reference(problem, traj, limits))
    assert ev.feasible, ev.message


def test_the_given_timing_is_refused_by_the_limits_and_solve_retime_solves_it(tmp_path):
    fast = write_move(tmp_path / 'fast.csv', [0, 0, -4], [3, 2, -2], 2.0)
    problem, limits = Problem(CRANE), default_limits(CRANE)
    traj = read_trajectory(str(fast), CRANE.output_names).trajectory()
    given = solve(problem, traj, Options(dt=1e-2))
    assert not evaluate(problem, given, limits,
                        static=margin_reference(problem, traj, limits)).feasible
    out = tmp_path / 'result.csv'
    proc = cli('solve', 'overhead_crane', '--trajectory', fast, '--retime', '--out', out)
    assert proc.returncode == 0, proc.stderr
    rows = np.loadtxt(out, delimiter=',', skiprows=1)
    assert rows[-1, 0] > 3.0 and np.all(np.isfinite(rows))


def test_a_motion_within_the_limits_comes_back_as_it_was(tmp_path):
    example = config_dir() / 'overhead_crane_example.csv'
    out = tmp_path / 'same.csv'
    proc = cli('retime', 'overhead_crane', '--trajectory', example, '--out', out)
    assert proc.returncode == 0, proc.stderr
    a = read_trajectory(str(example), CRANE.output_names)
    b = read_trajectory(str(out), CRANE.output_names)
    for x, y in ((a.t, b.t), (a.y, b.y), (a.yd, b.yd), (a.ydd, b.ydd)):
        assert np.array_equal(x, y)


def test_a_payload_above_the_rails_cannot_be_retimed_into_feasibility(tmp_path):
    up = write_move(tmp_path / 'up.csv', [0, 0, -2], [1, 0, 0.5], 4.0)
    proc = cli('retime', 'overhead_crane', '--trajectory', up, '--out', tmp_path / 'x.csv')
    assert proc.returncode == 1
    line, = proc.stderr.strip().splitlines()
    assert 'no timing makes this path feasible' in line and 'rope_length' in line


@pytest.mark.parametrize('args, match', [
    (['--limits', 'nonexistent.yaml'], 'nonexistent.yaml: cannot read'),
    (['--spacing', '-1'], 'spacing must be a positive number'),
])
def test_bad_retime_arguments_get_one_line(tmp_path, args, match):
    fast = write_move(tmp_path / 'fast.csv', [0, 0, -4], [3, 2, -2], 2.0)
    proc = cli('retime', 'overhead_crane', '--trajectory', fast, *args)
    assert proc.returncode == 2
    line, = proc.stderr.strip().splitlines()
    assert match in line
