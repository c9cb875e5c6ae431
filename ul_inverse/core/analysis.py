"""Structure of the servo-constraint problem, computed along a trajectory.

n, m, k = n - m; rank [C; B] (must be n: condition 3.3 of the paper, C and B together span
the configuration space); p = rank(C M^-1 B^T) (eq. 3.4) and the realization it implies:
p = 0 tangent, 0 < p < m mixed, p = m orthogonal (then the outputs are directly actuated and
k degrees of freedom are left as internal dynamics). Ranks by SVD with a relative tolerance.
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

    def as_json(self) -> dict[str, Any]:
        return {
            'system': self.system, 'n': self.n, 'm': self.m, 'k': self.k, 'p': self.p,
            'rank_CB': self.rank_CB, 'realization': self.realization,
            'q': self.q, 'v': self.v, 'u': self.u, 'outputs': self.outputs,
            'p_along_trajectory': list(self.p_range),
            'rank_CB_along_trajectory': list(self.rank_CB_range),
            'samples': self.samples, 'notes': self.notes,
            'internal_dynamics': self.internal,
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
                   name: str | None = None) -> Structure:
    model = problem.model
    ranks, ps = [], []
    for qi, vi, ui in zip(q, v, u):
        r, p = pointwise(problem, qi, vi, ui)
        ranks.append(r)
        ps.append(p)
    n, m = model.n, model.m
    p_typ = int(np.bincount(ps).argmax())
    r_typ = int(np.bincount(ranks).argmax())
    notes = []
    if min(ranks) < n:
        notes.append(f'rank [C; B] = {min(ranks)} < n = {n} somewhere along the trajectory: '
                     'condition (3.3) fails there')
    if p_typ == m:
        notes.append(f'orthogonal realization (p = m = {m}): {n - m} degrees of freedom are '
                     'internal dynamics, not fixed by the outputs; check that they stay bounded')
    if p_typ != 2 * m - n:
        notes.append(f'p = {p_typ} differs from the paper\'s formula p = 2m - n = {2 * m - n}')
    internal = internal_dynamics(problem, q, v, u)
    if internal is not None:
        notes.append(internal['note'])
    return Structure(system=name or model.name, n=n, m=m, k=n - m, p=p_typ, rank_CB=r_typ,
                     realization=realization(p_typ, m), q=list(model.q_names),
                     v=list(model.v_names), u=list(model.u_names),
                     outputs=list(model.output_names), p_range=(min(ps), max(ps)),
                     rank_CB_range=(min(ranks), max(ranks)), samples=len(ps), notes=notes,
                     internal=internal)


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
    z[L.w] = problem.accel(q, v, u)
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
    """None when condition (3.3) holds along the trajectory, else what it means."""
    if structure.rank_CB_range[0] >= structure.n:
        return None
    return (f'rank [C; B] = {structure.rank_CB_range[0]} < n = {structure.n}: condition (3.3) '
            'fails, the outputs and inputs do not span the configuration space, so the '
            'outputs do not determine the motion through an index-3 DAE; choose other outputs '
            '(or inputs)')


def rest_equilibrium(problem, y) -> tuple[np.ndarray, np.ndarray] | None:
    """(q, u) of a static equilibrium with the outputs at y, or None where the model cannot
    rest there: Q(q, 0, u) = 0 and Phi(q) = y to a small residual (the accelerations below
    REST_ACCEL_TOL), with every feasibility margin > 0. Generic: the Navion comes out as
    unable to rest (the only equilibrium the solve finds hovers on its thrust, pitched up
    90 degrees, beyond its Euler-angle margin), the ship and the mechanical systems can."""
    from .solver import steady_state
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
    solve: the static equilibrium at rest, the steady motion otherwise (an aircraft)."""
    from .solver import steady_state
    yd = np.zeros(problem.model.m) if yd is None else np.asarray(yd, float)
    try:
        q, v, u = steady_state(problem, np.asarray(y0, float), yd)
        structure = analyze_states(problem, q[None], v[None], u[None])
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None     # no steady state to judge by: the solver reports what goes wrong
    return rank_condition_message(structure)
