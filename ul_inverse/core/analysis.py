"""Structure of the servo-constraint problem, computed along a trajectory.

n, m, k = n - m; rank [C; B] (must be n: condition 3.3 of the paper, C and B together span
the configuration space); p = rank(C M^-1 B^T) (eq. 3.4) and the realization it implies:
p = 0 tangent, 0 < p < m mixed, p = m orthogonal (then the outputs are directly actuated and
k degrees of freedom are left as internal dynamics). Ranks by SVD with a relative tolerance.

The structure is the generic (maximal) rank: rank [C; B] at GENERIC_STATES random states
(seeded, so reproducible) together with the states analyzed. A rank that is lower only at
some of the analyzed states (a crane's rope of length 0) is a degenerate state, reported with
the coordinate that makes it so, not a structure outside the method's class.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

RANK_RTOL = 1e-8    # singular values below RANK_RTOL * largest count as zero
INTERNAL_H = 1e-4   # s, step of the Euler map whose persistent modes are the internal dynamics
PERSISTENT = 0.5    # |lambda| h below this: a mode the step does not forget
INTERNAL_SAMPLES = 40   # states along the trajectory where the internal modes are computed
NEUTRAL = 1e-6      # 1/s: real parts within +-NEUTRAL count as neither decaying nor growing
MAX_PARTITIONS = 5000   # free_coordinates tries every square block W of Phi_q up to this many
REST_ACCEL_TOL = 1e-8   # a static equilibrium: |M^-1 Q(q, 0, u)| below this (units/s^2)
GENERIC_STATES = 8      # random states whose maximal ranks are the structure
GENERIC_SEED = 0        # np.random.default_rng seed of those states (reproducible answers)
PERTURB = (1e-3, -1e-3, 0.1, -0.1)  # relative moves of one coordinate that look for the one
                                    # degenerating a state (the rank returns when it moves)


@dataclass(frozen=True)
class Structure:
    system: str
    n: int
    m: int
    k: int
    p: int
    rank_CB: int
    realization: str
    q: list[str]
    v: list[str]
    u: list[str]
    outputs: list[str]
    p_range: tuple[int, int]
    rank_CB_range: tuple[int, int]
    samples: int
    notes: list[str] = field(default_factory=list)
    internal: dict[str, Any] | None = None     # see internal_dynamics (None: there is none)
    generic: dict[str, Any] | None = None      # see generic_structure
    rank_drop: dict[str, Any] | None = None    # see rank_drop (None: the rank holds everywhere)

    def as_json(self) -> dict[str, Any]:
        return {
            'system': self.system, 'n': self.n, 'm': self.m, 'k': self.k, 'p': self.p,
            'rank_CB': self.rank_CB, 'realization': self.realization,
            'q': self.q, 'v': self.v, 'u': self.u, 'outputs': self.outputs,
            'p_along_trajectory': list(self.p_range),
            'rank_CB_along_trajectory': list(self.rank_CB_range),
            'samples': self.samples, 'notes': self.notes,
            'internal_dynamics': self.internal,
            'generic': self.generic, 'rank_drop': self.rank_drop,
        }


def rank(mat: np.ndarray, rtol: float = RANK_RTOL) -> int:
    s = np.linalg.svd(np.atleast_2d(mat), compute_uv=False)
    if s.size == 0 or s[0] == 0:
        return 0
    return int(np.sum(s > rtol * s[0]))


def realization(p: int, m: int) -> str:
    return 'tangent' if p == 0 else 'orthogonal' if p == m else 'mixed'


def pointwise(problem, q, v, u) -> tuple[int, int]:
    """(rank [C; B], p) at one state, B = (dQ/du)^T."""
    C = problem.C(q)
    Bt = problem.Bt(q, v, u)
    M = problem.M(q)
    try:
        MinvBt = np.linalg.solve(M, Bt)
    except np.linalg.LinAlgError:        # a degenerate configuration (a rope of length 0)
        MinvBt = np.linalg.pinv(M) @ Bt
    return rank(np.vstack([C, Bt.T])), rank(C @ MinvBt)


def analyze_states(problem, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                   name: str | None = None, *, t: np.ndarray | None = None,
                   where: str = 'along the trajectory',
                   generic: dict[str, Any] | None = None) -> Structure:
    """The structure from the states (q, v, u) (rows; times t, if along a motion; ``where``
    says what they are, for the notes) and from generic states around the first of them.
    rank_CB is the structural (maximal) rank; p the typical p at the states where the rank
    is the structural one (the generic p where there are none)."""
    model = problem.model
    q, v, u = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, u))
    ranks, ps = [], []
    for qi, vi, ui in zip(q, v, u):
        r, p = pointwise(problem, qi, vi, ui)
        ranks.append(r)
        ps.append(p)
    n, m = model.n, model.m
    if generic is None:
        generic = generic_structure(problem, q[0], v[0], u[0])
    r_struct = max(max(ranks), generic['rank_CB'] if generic['rank_CB'] is not None else 0)
    full = [p for r, p in zip(ranks, ps) if r == r_struct]
    if full:
        p_typ = int(np.bincount(full).argmax())
    elif generic['p'] is not None:
        p_typ = int(generic['p'])
    else:
        p_typ = int(np.bincount(ps).argmax())
    notes = []
    drop = None
    if r_struct < n:
        notes.append(f'rank [C; B] = {r_struct} < n = {n} at every state tried ({where} and '
                     f'{generic["states"]} generic states): condition (3.3) fails for the '
                     'structure, not only at a state')
    elif min(ranks) < r_struct:
        drop = rank_drop(problem, q, v, u, ranks, r_struct, t=t, where=where,
                         generic_states=generic['states'])
        notes.append(drop['note'])
    if p_typ == m:
        notes.append(f'orthogonal realization (p = m = {m}): {n - m} degrees of freedom are '
                     'internal dynamics, not fixed by the outputs; check that they stay bounded')
    if p_typ != 2 * m - n:
        notes.append(f'p = {p_typ} differs from the paper\'s formula p = 2m - n = {2 * m - n}')
    internal = internal_dynamics(problem, q, v, u)
    if internal is not None:
        notes.append(internal['note'])
    return Structure(system=name or model.name, n=n, m=m, k=n - m, p=p_typ, rank_CB=r_struct,
                     realization=realization(p_typ, m), q=list(model.q_names),
                     v=list(model.v_names), u=list(model.u_names),
                     outputs=list(model.output_names), p_range=(min(ps), max(ps)),
                     rank_CB_range=(min(ranks), max(ranks)), samples=len(ps), notes=notes,
                     internal=internal, generic=generic, rank_drop=drop)


def _ranks_or_none(problem, q, v, u) -> tuple[int, int] | None:
    """pointwise, or None where the model is not finite there (log, sqrt out of range)."""
    try:
        with np.errstate(all='ignore'):
            if not (np.all(np.isfinite(problem.C(q))) and np.all(np.isfinite(problem.M(q)))
                    and np.all(np.isfinite(problem.Bt(q, v, u)))):
                return None
            return pointwise(problem, q, v, u)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, RuntimeError):
        return None


def generic_states(problem, q_ref=None, v_ref=None, u_ref=None, count: int = GENERIC_STATES,
                   seed: int = GENERIC_SEED):
    """``count`` random states (q, v, u) around a reference (default: the nominal
    configuration at rest): each entry x_ref + (1 + |x_ref|) * uniform(-1, 1), drawn from
    np.random.default_rng(seed), so the same every time."""
    model = problem.model
    n, m = model.n, model.m
    if q_ref is None:
        try:
            q_ref = problem.nominal(np.zeros(m))
        except Exception:       # a model's guess that needs real outputs: start from 0
            q_ref = np.zeros(n)
    refs = [np.asarray(x, dtype=float).ravel() if x is not None else np.zeros(size)
            for x, size in ((q_ref, n), (v_ref, n), (u_ref, m))]
    refs = [np.where(np.isfinite(x), x, 0.0) for x in refs]
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield tuple(x + (1.0 + np.abs(x)) * rng.uniform(-1.0, 1.0, x.size) for x in refs)


def generic_structure(problem, q_ref=None, v_ref=None, u_ref=None,
                      count: int = GENERIC_STATES, seed: int = GENERIC_SEED) -> dict[str, Any]:
    """The generic (maximal) rank [C; B] and p over ``count`` random states (generic_states):
    the ranks of the structure, which a particular state can only lower."""
    ranks, ps = [], []
    for q, v, u in generic_states(problem, q_ref, v_ref, u_ref, count, seed):
        rp = _ranks_or_none(problem, q, v, u)
        if rp is not None:
            ranks.append(rp[0])
            ps.append(rp[1])
    return {'rank_CB': max(ranks, default=None), 'p': max(ps, default=None),
            'states': len(ranks), 'seed': seed}


def degenerating_coordinates(problem, q, v, u, target: int) -> list[str]:
    """The coordinates whose value alone makes rank [C; B] < target at (q, v, u): those
    where moving that one coordinate (by PERTURB, relative) brings the rank back. Velocities
    ('v.<name>') and inputs ('u.<name>') are tried only where no coordinate does it."""
    model = problem.model
    state = {'q': np.asarray(q, float), 'v': np.asarray(v, float), 'u': np.asarray(u, float)}
    groups = (('q', model.q_names, ''), ('v', model.v_names, 'v.'), ('u', model.u_names, 'u.'))
    for kind, names, prefix in groups:
        found = []
        for i, name in enumerate(names):
            for d in PERTURB:
                moved = dict(state)
                moved[kind] = state[kind].copy()
                moved[kind][i] += d * (1.0 + abs(state[kind][i]))
                rp = _ranks_or_none(problem, moved['q'], moved['v'], moved['u'])
                if rp is not None and rp[0] >= target:
                    found.append(prefix + name)
                    break
        if found:
            return found
    return []


def fmt(x: float) -> str:
    """A number for a note: 4 significant digits, rounding residue (|x| < 1e-12) as 0."""
    x = float(x)
    return '0' if abs(x) < 1e-12 else f'{x:.4g}'


def _value(problem, q, v, u, label: str) -> float:
    names = problem.model
    if label.startswith('v.'):
        return float(v[list(names.v_names).index(label[2:])])
    if label.startswith('u.'):
        return float(u[list(names.u_names).index(label[2:])])
    return float(q[list(names.q_names).index(label)])


def rank_drop(problem, q, v, u, ranks, target: int, *, t=None, where: str = '',
              generic_states: int = GENERIC_STATES) -> dict[str, Any]:
    """Where rank [C; B] is below the structural ``target`` at some of the states (rows of
    q, v, u with their ranks): the first such state, its q by name, the coordinates that
    make it degenerate (degenerating_coordinates) and a note that says so."""
    model = problem.model
    low = [i for i, r in enumerate(ranks) if r < target]
    i = low[0]
    qi, vi, ui = q[i], v[i], u[i]
    coords = degenerating_coordinates(problem, qi, vi, ui, target)
    qdesc = ', '.join(f'{c} = {fmt(x)}' for c, x in zip(model.q_names, qi))
    if t is not None:
        at = (f'at t = {float(t[i]):.6g} s {where}' + (f' (and at {len(low) - 1} more of the '
              f'{len(ranks)} states there)' if len(low) > 1 else ''))
    else:
        at = f'at {where}' if where else 'at the state analyzed'
    values = {c: _value(problem, qi, vi, ui, c) for c in coords}
    if len(coords) == 1:
        c = coords[0]
        cause = (f'the rank returns when {c} alone moves from {fmt(values[c])}, so {c} = '
                 f'{fmt(values[c])} is what makes this state degenerate')
    elif coords:
        cause = ('the rank returns when any one of ' + ', '.join(coords) + ' moves ('
                 + ', '.join(f'{c} = {fmt(x)}' for c, x in values.items()) + ' here)')
    else:
        cause = ('no single coordinate, velocity or input brings the rank back: a combination '
                 'of them makes this state degenerate')
    note = (f'rank [C; B] = {ranks[i]} < n = {model.n} {at}, where {qdesc}: the state is '
            f'degenerate, not the structure (rank [C; B] = {target} at {generic_states} '
            f'generic states); {cause}')
    return {'state': at, 't': None if t is None else float(t[i]), 'rank_CB': int(ranks[i]),
            'q': {c: float(x) for c, x in zip(model.q_names, qi)}, 'coordinates': coords,
            'values': values, 'states': len(low), 'of': len(ranks), 'note': note}


def internal_modes(problem, q, v, u, h: float = INTERNAL_H) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (1/s) and q-parts of the eigenvectors of the internal dynamics at a state.

    The backward-Euler step of the DAE (symbolic.py) maps the history (q_n, v_n) to
    (q_n+1, v_n+1); its Jacobian G = -J^-1 d(res)/d(q_n, v_n) (r_q = q_n/h, r_v = v_n/h)
    has the eigenvalues 1/(1 - lambda h) for each mode lambda that the outputs leave free
    and ~0 for everything the outputs fix (an index-3 step forgets those at once). Evaluated
    at w = M^-1 Q and mu = 0 (their continuous-time values)."""
    sym = problem.sym
    L, n = sym.layout, sym.layout.n
    z = np.zeros(L.nz)
    z[L.q], z[L.v], z[L.u] = q, v, u
    try:
        z[L.w] = problem.accel(q, v, u)
    except np.linalg.LinAlgError:       # singular M (a rope of length 0): no answer
        return np.zeros(0), np.zeros((n, 0))
    ctx = np.zeros(L.nctx)
    ctx[0], ctx[-1] = 1.0 / h, 1.0 / h ** 2
    J = np.asarray(sym.f_step(z, ctx, problem.p)[1].full())
    dR = np.zeros((L.nz, 2 * n))
    dR[:n, :n] = np.eye(n) / h
    dR[n:2 * n, n:] = -problem.M(q) / h
    try:
        G = -np.linalg.solve(J, dR)[:2 * n]
        mu, vec = np.linalg.eig(G)
    except np.linalg.LinAlgError:       # singular step Jacobian (C degenerate): no answer
        return np.zeros(0), np.zeros((n, 0))
    with np.errstate(divide='ignore', invalid='ignore'):
        lam = (1.0 - 1.0 / mu) / h
    keep = np.isfinite(lam) & (np.abs(lam) * h < PERSISTENT)
    return lam[keep], vec[:n, keep]


def free_coordinates(problem, q) -> list[int]:
    """The k coordinates the outputs do not fix: the complement of the best-conditioned
    square block W of Phi_q (the coordinate partition of the D projection)."""
    from itertools import combinations
    from math import comb
    n, m = problem.model.n, problem.model.m
    Phi_q = problem.C(q) @ np.linalg.pinv(problem.A(q))
    if comb(n, m) > MAX_PARTITIONS:         # large systems: pivoted QR picks W instead
        from scipy.linalg import qr
        best = tuple(qr(Phi_q, pivoting=True)[2][:m])
    else:
        best = min(combinations(range(n), m), key=lambda cols: np.linalg.cond(Phi_q[:, cols]))
    return [i for i in range(n) if i not in best]


def internal_dynamics(problem, q, v, u, samples: int = INTERNAL_SAMPLES) -> dict[str, Any] | None:
    """The internal dynamics along a trajectory (None where the outputs fix everything):
    its dimension, the eigenvalues' real parts, the coordinates the outputs leave free
    and their ranges, and whether it stays bounded (all real parts < 0 along the way;
    frozen-time eigenvalues, so a guide rather than a proof)."""
    model = problem.model
    idx = np.unique(np.linspace(0, len(q) - 1, min(samples, len(q))).astype(int))
    dims, reals, shares = [], [], np.zeros(model.n)
    for i in idx:
        lam, vec = internal_modes(problem, q[i], v[i], u[i])
        dims.append(len(lam))
        if len(lam):
            reals.extend(np.real(lam))
            shares += np.max(np.abs(vec) / np.max(np.abs(vec), axis=0), axis=1)
    if max(dims) == 0:
        return None
    free = free_coordinates(problem, q[idx[0]])
    ranges = {model.q_names[i]: [float(np.min(q[:, i])), float(np.max(q[:, i]))] for i in free}
    lo, hi = float(min(reals)), float(max(reals))
    stable = hi < -NEUTRAL
    moving = [model.q_names[i] for i in np.flatnonzero(shares >= 0.1 * shares.max())]
    span = ', '.join(f'{k} in [{a:.4g}, {b:.4g}]' for k, (a, b) in ranges.items())
    verdict = ('stays bounded: every mode decays' if stable else
               f'unbounded: a mode grows e-fold every {1.0 / hi:.3g} s' if hi > NEUTRAL else
               'neutral: a mode neither decays nor grows (a drift is not corrected)')
    note = (f'internal dynamics of dimension {max(dims)} (moving {", ".join(moving)}), not '
            f'fixed by the outputs; eigenvalues\' real parts in [{lo:.4g}, {hi:.4g}] 1/s along '
            f'the trajectory: {verdict}; free coordinates along the solved part: {span}')
    return {'dimension': int(max(dims)), 'moving': moving,
            'free_coordinates': list(ranges), 'ranges': ranges,
            'real_part_range': [lo, hi], 'bounded': bool(stable), 'note': note}


def rank_condition_message(structure: Structure) -> str | None:
    """None when condition (3.3) holds for the structure (the generic rank [C; B] is n, even
    where a degenerate state lowers it: see rank_drop), else what it means."""
    if structure.rank_CB >= structure.n:
        return None
    return (f'rank [C; B] = {structure.rank_CB} < n = {structure.n}: condition (3.3) '
            'fails, the outputs and inputs do not span the configuration space, so the '
            'outputs do not determine the motion through an index-3 DAE; choose other outputs '
            '(or inputs)')


def rest_equilibrium(problem, y) -> tuple[np.ndarray, np.ndarray] | None:
    """(q, u) of a static equilibrium with the outputs at y, or None where the model cannot
    rest there: Q(q, 0, u) = 0 and Phi(q) = y to a small residual (the accelerations below
    REST_ACCEL_TOL), with every feasibility margin > 0. Generic: the Navion comes out as
    unable to rest (the only equilibrium the solve finds hovers on its thrust, pitched up
    90 degrees, beyond its Euler-angle margin), the ship and the mechanical systems can."""
    from .equilibrium import steady_state
    y = np.asarray(y, dtype=float)
    n, m = problem.model.n, problem.model.m
    try:
        q, v, u = steady_state(problem, y, np.zeros(m))
        a = problem.accel(q, np.zeros(n), u)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(u)) and np.all(np.isfinite(a))):
        return None
    if np.max(np.abs(a), initial=0.0) > REST_ACCEL_TOL:
        return None
    if np.max(np.abs(problem.Phi(q) - y)) > 1e-8 * (1.0 + np.max(np.abs(y))):
        return None
    if problem.sym.margins and not np.all(problem.margins(q, np.zeros(n), u, a) > 0):
        return None
    return q, u


def can_rest(problem, y) -> bool:
    """Whether the model has a static equilibrium with its outputs at y (rest_equilibrium)."""
    return rest_equilibrium(problem, y) is not None


def check_rank_condition(problem, y0, yd=None) -> str | None:
    """Condition (3.3) at the steady state for the outputs y0 (moving at yd), before any
    solve: the static equilibrium at rest, the steady motion otherwise (an aircraft). A
    structure outside the class gets rank_condition_message (None: in the class)."""
    from .equilibrium import steady_state
    yd = np.zeros(problem.model.m) if yd is None else np.asarray(yd, float)
    y0 = np.asarray(y0, float)
    outs = ', '.join(f'{o} = {fmt(x)}' for o, x in zip(problem.model.output_names, y0))
    try:
        q, v, u = steady_state(problem, y0, yd)
        structure = analyze_states(problem, q[None], v[None], u[None],
                                   where=f'the start (the steady state at {outs})')
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None     # no steady state to judge by: the solver reports what goes wrong
    # a structure in the class whose rank drops only at this state (a rope of length 0) is
    # left to the solver, which names the margin that fails there
    return rank_condition_message(structure)
