"""The fast paths give what the slow ones gave: chord Newton against full Newton (and the old
row-wise LU), the result-CSV writer and the plain-CSV reader against their reference, the
kernel cache found without generating the kernel's source."""
import csv
import io

import numpy as np
import pytest

from helpers import cubic_output_model, rel_max_error
from ul_inverse.app import cli
from ul_inverse.core import files, kernel, kernel_build
from ul_inverse.core.files import read_trajectory, result_csv_header, write_result_csv
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.core.solver import solve
from ul_inverse.core.start import consistent_start
from ul_inverse.core.stepper import InverseStepper, Options
from ul_inverse.core.trajectory import Hold, Piecewise, RestToRest
from ul_inverse.paths import example_trajectory

SYSTEMS = {   # example file -> (system, structural overrides)
    'two_mass': ('two_mass', {}),
    'elastic_arm_1link': ('elastic_arm', {'links': 1}),
    'elastic_arm': ('elastic_arm', {}),
    'overhead_crane': ('overhead_crane', {}),
    'rotary_crane': ('rotary_crane', {}),
    'ship': ('ship', {}),
    'aircraft': ('aircraft', {}),
}
_PROBLEMS = {}


def problem_and_example(example):
    if example not in _PROBLEMS:
        system, structural = SYSTEMS[example]
        model = get_model(system, structural)
        traj = read_trajectory(str(example_trajectory(example)), model.output_names).trajectory()
        _PROBLEMS[example] = Problem(model), traj
    return _PROBLEMS[example]


def run(problem, traj, options, newton, steps=None, start=None):
    """The kernel from one start (the start itself is not the kernel's: computed once)."""
    start = start or consistent_start(problem, traj, options)
    steps = steps or int(np.floor((traj.t_end - traj.t0) / options.dt + 1e-9))
    problem.kernel.newton = newton
    try:
        stepper = InverseStepper(problem, options, start.state.copy())
        _, z, out = stepper.advance(traj, steps)
    finally:
        problem.kernel.newton = kernel.default_newton()
    return z[:out.steps], out, stepper


def compare(problem, z_a, z_b):
    L = problem.sym.layout
    assert z_a.shape == z_b.shape
    return (float(np.max(np.abs(z_a[:, L.q] - z_b[:, L.q]))),
            float(np.max(rel_max_error(z_a[:, L.u], z_b[:, L.u]))))


# --- chord Newton gives full Newton's solutions -----------------------------------------

def check_chord_against_full(example, dt, steps=None):
    """Chord and full Newton from one start; full Newton at tolerance 1e-12 as reference.
    q agree to 1e-12. u agree to 1e-9 relative (per input, of its peak), or to twice what
    full Newton's own u is from the reference where that is more: u's rounding floor
    (eps |M q| / h^2, 1e-8 of the crane's forces at 1 ms) and its Newton tolerance
    (atol / h^2, 6e-6 of the ship's rudder angle at 10 ms) can be above 1e-9 of u, so below
    that full Newton's u itself is not reproducible. And chord is as close to the reference
    as full Newton is: its solution is as accurate."""
    problem, traj = problem_and_example(example)
    options = Options(dt=dt)
    start = consistent_start(problem, traj, options)
    z_full, out_full, _ = run(problem, traj, options, 'full', steps=steps, start=start)
    z_chord, out_chord, _ = run(problem, traj, options, 'chord', steps=steps, start=start)
    z_ref, out_ref, _ = run(problem, traj, Options(dt=dt, rtol=1e-12, atol=1e-12, max_iter=40),
                            'full', steps=steps, start=start)
    assert out_full.status == out_chord.status == out_ref.status == kernel.STATUS_OK
    L = problem.sym.layout
    u_full, u_chord, u_ref = z_full[:, L.u], z_chord[:, L.u], z_ref[:, L.u]
    assert np.max(np.abs(z_chord[:, L.q] - z_full[:, L.q])) <= 1e-12
    full_off = rel_max_error(u_full, u_ref)
    assert np.all(rel_max_error(u_chord, u_full) <= np.maximum(1e-9, 2 * full_off))
    assert np.all(rel_max_error(u_chord, u_ref) <= 1.5 * full_off + 1e-9)
    return out_full, out_chord


@pytest.mark.parametrize('example', SYSTEMS)
def test_chord_newton_gives_the_full_newton_solution_on_every_system(example):
    out_full, out_chord = check_chord_against_full(example, 1e-2)
    # one Jacobian per step (and a few more where a step was redone by full Newton)
    assert out_chord.jacobian_evaluations <= out_chord.steps + 3 * out_chord.redone
    assert out_full.jacobian_evaluations == out_full.evaluations == out_full.newton_iterations
    # and hardly more iterations (each a residual, not a Jacobian and an LU)
    assert out_chord.newton_iterations <= 1.05 * out_full.newton_iterations + 3 * out_chord.redone


@pytest.mark.parametrize('example, dt', [('overhead_crane', 1e-3), ('rotary_crane', 2e-3)])
def test_chord_newton_gives_the_full_newton_solution_at_fine_steps(example, dt):
    check_chord_against_full(example, dt)


@pytest.mark.parametrize('example, dt', [('overhead_crane', 1e-3), ('elastic_arm', 1e-3),
                                        ('rotary_crane', 2e-3), ('two_mass', 1e-2)])
def test_eliminating_v_gives_the_solutions_of_the_whole_lu(example, dt):
    """Chord with v eliminated from its LU (A = I) against chord with the LU of all rows: the
    same iterations and Jacobians step by step, q to 1e-12, u to 1e-9 of its peak or to
    what chord-dense itself is from a tight full-Newton reference (u's rounding floor)."""
    problem, traj = problem_and_example(example)
    assert problem.sym.identity_A
    options = Options(dt=dt)
    start = consistent_start(problem, traj, options)
    z_red, out_red, _ = run(problem, traj, options, 'chord', start=start)
    z_dense, out_dense, _ = run(problem, traj, options, 'chord-dense', start=start)
    z_ref, _, _ = run(problem, traj, Options(dt=dt, rtol=1e-12, atol=1e-12, max_iter=40),
                      'full', start=start)
    assert out_red.status == out_dense.status == kernel.STATUS_OK
    assert np.array_equal(out_red.iters, out_dense.iters)
    assert out_red.jacobian_evaluations == out_dense.jacobian_evaluations
    L = problem.sym.layout
    assert np.max(np.abs(z_red[:, L.q] - z_dense[:, L.q])) <= 1e-12
    floor = rel_max_error(z_dense[:, L.u], z_ref[:, L.u])
    assert np.all(rel_max_error(z_red[:, L.u], z_dense[:, L.u]) <= np.maximum(1e-9, 2 * floor))
    # v follows from q through the BDF formula in both: the same to rounding
    assert np.max(np.abs(z_red[:, L.v] - z_dense[:, L.v])) <= 1e-9 * (
        1.0 + np.max(np.abs(z_dense[:, L.v])))


@pytest.mark.parametrize('example', ['ship', 'aircraft'])
def test_where_a_is_not_the_identity_chord_is_the_whole_lu(example):
    problem, traj = problem_and_example(example)
    assert not problem.sym.identity_A
    options = Options(dt=1e-2)
    start = consistent_start(problem, traj, options)
    z_red, _, _ = run(problem, traj, options, 'chord', steps=300, start=start)
    z_dense, _, _ = run(problem, traj, options, 'chord-dense', steps=300, start=start)
    assert np.array_equal(z_red, z_dense)


@pytest.mark.parametrize('example', ['overhead_crane', 'aircraft'])
def test_the_column_wise_lu_gives_the_numbers_of_the_row_wise_one(example):
    problem, traj = problem_and_example(example)
    options = Options(dt=2e-3)
    start = consistent_start(problem, traj, options)
    z_full, _, _ = run(problem, traj, options, 'full', steps=1500, start=start)
    z_rows, _, _ = run(problem, traj, options, 'full-rowwise', steps=1500, start=start)
    assert np.array_equal(z_full, z_rows)


def test_the_python_twin_runs_chord_newton_as_the_compiled_kernel():
    problem, traj = problem_and_example('overhead_crane')
    twin = Problem(problem.model, compiled=False)
    options = Options(dt=1e-3)
    start = consistent_start(problem, traj, options)
    z_c, out_c, _ = run(problem, traj, options, 'chord', steps=300, start=start)
    z_p, out_p, _ = run(twin, traj, options, 'chord', steps=300, start=start)
    assert not twin.kernel.compiled
    dq, du = compare(problem, z_p, z_c)
    assert dq <= 1e-12 and du <= 1e-7, (dq, du)
    assert out_p.jacobian_evaluations == out_c.jacobian_evaluations == 300


# --- failures at the same step ----------------------------------------------------------

def drop(y0, depth, hold=0.5, duration=1.0):
    y1 = [y0[0], y0[1], y0[2] - depth]
    return Piecewise([Hold(y0, 0.0, hold), RestToRest(y0, y1, hold, duration)], [0.0, hold])


FAILURES = {
    'newton': (lambda: Problem(get_model('elastic_arm')),
               RestToRest([-1.5, 0.0], [-0.7, -0.6], 0.0, 1.0), dict(dt=1e-2, max_iter=1),
               'failed', 'Newton did not converge'),
    'singular': (lambda: Problem(cubic_output_model()), RestToRest([1.0], [-1.0], 0.0, 2.0),
                 dict(dt=1e-3), 'failed', 'failed at t='),
    'slack_rope': (lambda: Problem(get_model('overhead_crane')), drop([0.5, 0.2, -2.0], 8.0),
                   dict(dt=1e-3), 'infeasible', 'slack rope'),
    'rope_length': (lambda: Problem(get_model('rotary_crane')),
                    RestToRest([4.0, 1.0, -2.0], [4.0, 1.0, 1.0], 0.0, 3.0), dict(dt=1e-3),
                    'infeasible', 'rope length not positive'),
}


@pytest.mark.parametrize('name', FAILURES)
def test_failures_are_reported_at_the_same_step(name):
    make, motion, kwargs, status, words = FAILURES[name]
    results = {}
    for newton in ('full', 'chord'):
        problem = make()
        problem.kernel.newton = newton
        results[newton] = solve(problem, motion, Options(**kwargs))
    full, chord = results['full'], results['chord']
    assert full.status == chord.status == status
    assert words in chord.message
    assert chord.message == full.message
    assert chord.t_fail == full.t_fail and len(chord.t) == len(full.t)
    # (near the singular point q is ill-conditioned: relative to its size)
    assert np.all(np.abs(chord.q - full.q) <= 1e-12 * (1.0 + np.abs(full.q)))


# --- the result CSV ---------------------------------------------------------------------

def awkward_rows(n=2000, seed=3):
    rng = np.random.default_rng(seed)
    data = rng.normal(size=(n, 6)) * 10.0 ** rng.integers(-300, 300, size=(n, 6))
    data[:, 0] = np.arange(n) * 1e-3
    data[1, 1:] = [0.0, -0.0, 5e-324, np.finfo(float).max, -np.finfo(float).tiny]
    data[2, 1:] = [0.1, 1 / 3, 2 / 3, 1e16, 1e-5]
    return data


def test_the_result_csv_reads_back_to_the_same_floats_and_bytes(tmp_path):
    data = awkward_rows()
    path = tmp_path / 'out.csv'
    write_result_csv(str(path), data[:, 0], data[:, 1:3], data[:, 3:5], data[:, 5:],
                     ['a', 'b'], ['a', 'b'], ['F'])
    raw = path.read_bytes()
    # the bytes of csv.writer with repr per value (the writer before)
    ref = io.StringIO(newline='')
    w = csv.writer(ref)
    w.writerow(result_csv_header(['a', 'b'], ['a', 'b'], ['F']))
    for row in data:
        w.writerow([repr(float(x)) for x in row])
    assert raw == ref.getvalue().encode()
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    assert rows[0] == ['t', 'q.a', 'q.b', 'v.a', 'v.b', 'u.F']
    back = np.array([[float(x) for x in r] for r in rows[1:]])
    assert np.array_equal(back.view(np.int64), data.view(np.int64))   # bit for bit


def test_the_result_csv_on_stdout_is_the_file(tmp_path, capsys):
    problem, traj = problem_and_example('two_mass')
    result = solve(problem, traj, Options(dt=1e-2))
    path = tmp_path / 'r.csv'
    cli.write_result(str(path), problem.model, result)
    cli.write_result(None, problem.model, result)
    with open(path, newline='') as f:
        assert capsys.readouterr().out == f.read()


# --- the plain-CSV reader of the command line -------------------------------------------

def same_trajectory(a, b):
    return a.names == b.names and all(
        (getattr(a, k) is None and getattr(b, k) is None) or
        np.array_equal(getattr(a, k), getattr(b, k)) for k in ('t', 'y', 'yd', 'ydd'))


@pytest.mark.parametrize('example', SYSTEMS)
def test_the_plain_csv_reader_reads_the_examples_as_read_trajectory(example):
    model = get_model(*SYSTEMS[example])
    path = str(example_trajectory(example))
    fast = cli.read_plain_csv_trajectory(path, model.output_names)
    assert fast is not None
    assert same_trajectory(fast, read_trajectory(path, model.output_names))


GOOD = 't,x,x_dot\n0.0,1.5,0\n1e-3,-2.5e-300,+3.25\n2E-3,7,-0.0\n'
ODD = {   # what the plain reader leaves to read_trajectory (same data, or the same message)
    'comment': '# a comment, with "quotes"\n' + GOOD,
    'comments': '# a comment\n  # another\n' + GOOD,
    'comment_below': GOOD.replace('\n1e-3', '\n# here\n1e-3'),
    'blank_line': GOOD.replace('\n1e-3', '\n\n1e-3'),
    'crlf': GOOD.replace('\n', '\r\n'),
    'cr': GOOD.replace('\n', '\r'),
    'mixed_ends': GOOD.replace('\n', '\r\n', 2),
    'quotes': GOOD.replace('1.5', '"1.5"'),
    'spaces': GOOD.replace('1.5', ' 1.5 '),
    'underscore': GOOD.replace('7', '1_0'),
    'nan': GOOD.replace('7', 'nan'),
    'overflow': GOOD.replace('7', '1e999'),
    'letters': GOOD.replace('7', 'x7'),
    'short_row': GOOD.replace(',-0.0', ''),
    'empty_cell': GOOD.replace('7', ''),
    'bad_number': GOOD.replace('7', '1e5e3'),
    'header_only': 't,x,x_dot\n',
    'no_newline': GOOD.rstrip('\n'),
    'two_newlines': GOOD + '\n',
    'times_back': GOOD.replace('2E-3', '5e-4'),
    'comment_times_back': '# c\n# d\n' + GOOD.replace('2E-3', '5e-4').replace('\n', '\r\n'),
    'unknown_column': GOOD.replace('x_dot', 'x_dott'),
    'duplicate': GOOD.replace('x_dot', 'x'),
}


def read_or_message(reader, path):
    try:
        return reader(path, ('x',))
    except files.InputError as exc:
        return str(exc)


@pytest.mark.parametrize('case', ['good', *ODD])
def test_the_plain_csv_reader_gives_read_trajectory_results_and_messages(tmp_path, case):
    path = tmp_path / f'{case}.csv'
    path.write_bytes((GOOD if case == 'good' else ODD[case]).encode())
    via_cli = read_or_message(lambda p, n: cli.read_plain_csv_trajectory(p, n) or
                              read_trajectory(p, n), str(path))
    canonical = read_or_message(read_trajectory, str(path))
    if isinstance(canonical, str):
        assert via_cli == canonical
    else:
        assert same_trajectory(via_cli, canonical)
    if case in ('good', 'comments', 'crlf', 'mixed_ends', 'no_newline', 'times_back',
                'comment_times_back', 'unknown_column'):   # the plain ones
        assert read_or_message(cli.read_plain_csv_trajectory, str(path)) is not None


# --- the kernel cache -------------------------------------------------------------------

def test_a_cached_kernel_loads_without_generating_its_source(monkeypatch, tmp_path):
    monkeypatch.setenv('UL_INVERSE_CACHE', str(tmp_path))
    first = Problem(get_model('two_mass')).kernel          # builds it into tmp_path
    assert first.compiled and len(list(tmp_path.glob('two_mass-*.so'))) == 1

    def no_source(sym):
        raise AssertionError('the source was generated for a cached kernel')
    monkeypatch.setattr(kernel_build, 'kernel_source', no_source)
    again = Problem(get_model('two_mass')).kernel
    assert again.compiled
    sym = again.sym
    assert kernel_build.structure_key(sym) == kernel_build.structure_key(first.sym)
    assert kernel_build.structure_key(sym) != kernel_build.structure_key(
        Problem(get_model('elastic_arm', {'links': 1})).sym)


# --- the start-up of ul-inverse solve ----------------------------------------------------

def test_solve_of_a_rest_to_rest_csv_imports_no_scipy_optimize(tmp_path):
    """scipy.optimize's import costs 0.2-0.5 s of every start: a solve from rest (the
    equilibrium by Newton from the nominal guess) needs none of it."""
    import subprocess
    import sys
    traj = RestToRest([0.0, 0.0, -5.0], [1.0, 0.5, -4.5], 0.0, 4.0)
    t = np.round(np.arange(201) * 2e-2, 12)
    names = ['x', 'y', 'z']
    header = ['t'] + names + [n + '_dot' for n in names] + [n + '_ddot' for n in names]
    cols = [t] + [traj.derivative(t, k)[:, i] for k in range(3) for i in range(3)]
    path = tmp_path / 'move.csv'
    path.write_text(','.join(header) + '\n' + '\n'.join(
        ','.join(map(repr, row)) for row in np.column_stack(cols).tolist()) + '\n')
    code = ('import sys\nfrom ul_inverse.app import cli\n'
            f'status = cli.main(["solve", "overhead_crane", "--trajectory", {str(path)!r}, '
            f'"--out", {str(tmp_path / "out.csv")!r}])\n'
            'print(status, sorted(m for m in sys.modules if m.startswith("scipy.optimize")))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ['0', '[]'], out
    assert (tmp_path / 'out.csv').read_text().count('\n') == 4002   # header, t0, 4000 steps
