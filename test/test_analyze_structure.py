"""`analyze` judges the structure at generic states, not at one state that may be degenerate.

A crane's rest with the rope at length 0 has rank [C; B] = 2 < n = 3, but the structure is
fine (rank 3 anywhere else): that is a degenerate state, reported with the coordinate that
makes it so, exit status 0. A structure outside the method's class (the three-mass chain)
is still refused by analyze (exit 1) and by solve (before solving), with condition (3.3).

The CLI runs are started together at the first test (module fixture) and read as each test
needs them, so the file costs about the slowest run, not their sum.
"""
import json
import os
import re
import subprocess

import numpy as np
import pytest

from conftest import ROOT, VENV_BIN
from ul_inverse.core.analysis import (analyze_states, check_rank_condition,
                                      degenerating_coordinates, generic_structure, pointwise,
                                      rank_condition_message)
from ul_inverse.core.modelfile import load_model_file
from ul_inverse.core.problem import Problem

CLI = os.path.join(VENV_BIN, 'ul-inverse')
MODELS = os.path.join(ROOT, 'config', 'models')
CRANE = os.path.join(MODELS, 'planar_crane.yaml')
CHAIN = os.path.join(MODELS, 'three_mass_chain.yaml')

STRUCTURE_33 = (r'rank \[C; B\] = 2 < n = 3: condition \(3\.3\) fails, the outputs and inputs '
                r'do not span the configuration space, so the outputs do not determine the '
                r'motion through an index-3 DAE; choose other outputs \(or inputs\)')

# the README's table of the systems (p computed along the shipped example motions)
BUILT_IN = {
    'two_mass': dict(n=2, m=1, k=1, p=0, rank_CB=2, realization='tangent'),
    'elastic_arm': dict(n=4, m=2, k=2, p=0, rank_CB=4, realization='tangent'),
    'overhead_crane': dict(n=5, m=3, k=2, p=1, rank_CB=5, realization='mixed'),
    'rotary_crane': dict(n=5, m=3, k=2, p=1, rank_CB=5, realization='mixed'),
    'ship': dict(n=3, m=2, k=1, p=1, rank_CB=3, realization='mixed'),
    'aircraft': dict(n=6, m=4, k=2, p=2, rank_CB=6, realization='mixed'),
}
CONTRACT = {'system', 'n', 'm', 'k', 'p', 'rank_CB', 'realization', 'q', 'v', 'u', 'outputs',
            'p_along_trajectory', 'rank_CB_along_trajectory', 'samples', 'notes', 'trajectory',
            'internal_dynamics'}


def crane_text(*, start=None, keep_nominal=True, rename=None):
    """The planar crane file, without `start` (or with this one) and without `nominal`."""
    lines = []
    with open(CRANE) as f:
        for line in f:
            if line.startswith('start:') or (line.startswith('nominal:') and not keep_nominal):
                continue
            lines.append(line)
    if start is not None:
        lines.append(f'start: {start}\n')
    text = ''.join(lines)
    for old, new in (rename or {}).items():
        text = re.sub(rf'\b{old}\b', new, text)
        text = text.replace(f'{old}_dot', f'{new}_dot')
    return text


def chain_csv():
    rows = ['t,s'] + [f'{0.1 * i:.1f},{1.0 + 0.001 * i ** 2:.6f}' for i in range(21)]
    return '\n'.join(rows) + '\n'


class Runs:
    """CLI processes started at once; result(name) -> (returncode, stdout, stderr)."""

    def __init__(self, commands):
        self.procs = {name: subprocess.Popen([CLI, *args], stdout=subprocess.PIPE,
                                             stderr=subprocess.PIPE, text=True)
                      for name, args in commands.items()}
        self.done = {}

    def result(self, name):
        if name not in self.done:
            out, err = self.procs[name].communicate(timeout=180)
            self.done[name] = (self.procs[name].returncode, out, err)
        return self.done[name]

    def close(self):
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp('analyze_structure')
    bare = d / 'planar_crane_bare.yaml'
    bare.write_text(crane_text(keep_nominal=False))
    flat = d / 'crane_rope_flat.yaml'       # the payload at the cart: cable length 0
    flat.write_text(crane_text(start='{px: 1.5, pz: 0.0}', rename={'rope': 'cable'}))
    csv = d / 'chain.csv'
    csv.write_text(chain_csv())
    commands = {name: ['analyze', name] for name in BUILT_IN}
    commands.update({
        'bare': ['analyze', str(bare)],
        'flat': ['analyze', str(flat)],
        'chain': ['analyze', CHAIN],
        'chain_solve': ['solve', CHAIN, '--trajectory', str(csv), '--dt', '0.01'],
    })
    r = Runs(commands)
    yield r
    r.close()


def analyzed(runs, name, status=0):
    code, out, err = runs.result(name)
    assert code == status, err
    doc = json.loads(out)
    assert CONTRACT <= set(doc)
    return doc, err


def test_a_model_file_without_start_or_nominal_is_judged_by_its_structure(runs):
    doc, err = analyzed(runs, 'bare')
    assert (doc['n'], doc['m'], doc['k'], doc['rank_CB'], doc['p']) == (3, 2, 1, 3, 1)
    assert doc['realization'] == 'mixed' and 'error' not in doc
    assert 'choose other outputs' not in err + ' '.join(doc['notes'])
    assert doc['generic'] == {'rank_CB': 3, 'p': 1, 'states': 8, 'seed': 0}
    # the state it rests at by default (q = 0) is degenerate, and the note says why
    assert doc['rank_CB_along_trajectory'] == [2, 2]
    assert doc['rank_drop']['coordinates'] == ['rope']
    note = ' '.join(doc['notes'])
    assert re.search(r'no trajectory and no start in the model: analyzed at the static '
                     r'equilibrium .* and at generic states', note)
    assert re.search(r'rank \[C; B\] = 2 < n = 3 at the nominal rest \(px = 0, pz = 0\), where '
                     r'cart = \S+, rope = 0, swing = \S+: the state is degenerate, not the '
                     r'structure \(rank \[C; B\] = 3 at 8 generic states\); the rank returns '
                     r'when rope alone moves from 0, so rope = 0 is what makes this state '
                     r'degenerate', note)


def test_a_degenerate_start_is_reported_with_its_coordinate_not_as_a_failure(runs):
    doc, err = analyzed(runs, 'flat')
    assert doc['q'] == ['cart', 'cable', 'swing']
    assert (doc['n'], doc['m'], doc['rank_CB'], doc['p']) == (3, 2, 3, 1)
    assert 'error' not in doc and 'choose other outputs' not in err
    drop = doc['rank_drop']
    assert drop['coordinates'] == ['cable'] and drop['rank_CB'] == 2
    assert drop['q']['cart'] == pytest.approx(1.5) and abs(drop['q']['cable']) < 1e-9
    assert drop['state'] == 'at the rest at start (px = 1.5, pz = 0)'
    assert re.search(r'rank \[C; B\] = 2 < n = 3 at the rest at start \(px = 1\.5, pz = 0\), '
                     r'where cart = 1\.5, cable = 0, swing = \S+: the state is degenerate, not '
                     r'the structure .*; the rank returns when cable alone moves from 0, so '
                     r'cable = 0 is what makes this state degenerate', ' '.join(doc['notes']))


def test_the_three_mass_chain_is_still_outside_the_class(runs):
    doc, err = analyzed(runs, 'chain', status=1)
    assert (doc['rank_CB'], doc['generic']['rank_CB']) == (2, 2)
    assert re.search(STRUCTURE_33, err) and re.search(STRUCTURE_33, doc['error'])
    assert doc['rank_drop'] is None
    assert re.search(r'rank \[C; B\] = 2 < n = 3 at every state tried \(the rest at start '
                     r'\(s = 1\) and 8 generic states\): condition \(3\.3\) fails for the '
                     r'structure', ' '.join(doc['notes']))


def test_solve_refuses_the_three_mass_chain_before_solving(runs):
    code, out, err = runs.result('chain_solve')
    assert code == 2 and out == ''
    assert re.fullmatch(r'ul-inverse: \S*three_mass_chain\.yaml: ' + STRUCTURE_33 + r'\n', err)


@pytest.mark.parametrize('system', BUILT_IN)
def test_the_built_in_systems_keep_their_structure(runs, system):
    doc, _ = analyzed(runs, system)
    assert {k: doc[k] for k in BUILT_IN[system]} == BUILT_IN[system]
    assert doc['generic']['rank_CB'] == doc['n'] and doc['rank_drop'] is None
    assert doc['rank_CB_along_trajectory'] == [doc['n'], doc['n']]
    assert doc['samples'] > 10 and doc['trajectory'].endswith(f'{system}_example.csv')


# --- the functions behind it, in process ---------------------------------------------------

@pytest.fixture(scope='module')
def crane():
    return Problem(load_model_file(CRANE))


def test_generic_ranks_are_reproducible_and_maximal(crane):
    a, b = generic_structure(crane), generic_structure(crane)
    assert a == b == {'rank_CB': 3, 'p': 1, 'states': 8, 'seed': 0}
    # at rope = 0 a single state has rank 2; the generic rank does not depend on the reference
    zero = np.zeros(3), np.zeros(3), np.zeros(2)
    assert pointwise(crane, *zero)[0] == 2
    assert generic_structure(crane, *zero)['rank_CB'] == 3


def test_the_degenerating_coordinate_is_the_one_whose_move_restores_the_rank(crane):
    v, u = np.zeros(3), np.array([0.0, 98.1])
    assert degenerating_coordinates(crane, np.array([0.7, 0.0, 0.2]), v, u, 3) == ['rope']
    assert degenerating_coordinates(crane, np.array([0.7, 0.0, 0.2]), v, u, 4) == []


def test_check_rank_condition_tells_structure_from_a_degenerate_start(crane):
    chain = Problem(load_model_file(CHAIN))
    msg = check_rank_condition(chain, [1.0])
    assert re.fullmatch(STRUCTURE_33, msg)
    assert check_rank_condition(crane, [0.0, -5.0]) is None
    # degenerate only at the start (rope 0): left to the solver, which names the margin
    assert check_rank_condition(crane, [1.5, 0.0]) is None


def test_a_drop_along_a_motion_names_the_time_and_the_coordinate(crane):
    # the payload hoisted up to the cart at t = 0.2 (rope 0 there), then lowered again
    rope = np.array([2.0, 1.0, 0.0, 1.0])
    q = np.column_stack([np.full(4, 0.5), rope, np.zeros(4)])
    v, u = np.zeros((4, 3)), np.tile([0.0, 98.1], (4, 1))
    s = analyze_states(crane, q, v, u, t=np.array([0.0, 0.1, 0.2, 0.3]), where='along up.csv')
    assert (s.rank_CB, s.rank_CB_range, s.p) == (3, (2, 3), 1)
    assert rank_condition_message(s) is None
    assert s.rank_drop['t'] == pytest.approx(0.2) and s.rank_drop['coordinates'] == ['rope']
    assert re.fullmatch(r'rank \[C; B\] = 2 < n = 3 at t = 0\.2 s along up\.csv, where cart = '
                        r'0\.5, rope = 0, swing = 0: the state is degenerate, not the structure '
                        r'\(rank \[C; B\] = 3 at 8 generic states\); the rank returns when rope '
                        r'alone moves from 0, so rope = 0 is what makes this state degenerate',
                        s.rank_drop['note'])
    assert s.notes == [s.rank_drop['note']]
