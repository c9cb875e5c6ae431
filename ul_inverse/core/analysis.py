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

    def as_json(self) -> dict[str, Any]:
        return {
            'system': self.system, 'n': self.n, 'm': self.m, 'k': self.k, 'p': self.p,
            'rank_CB': self.rank_CB, 'realization': self.realization,
            'q': self.q, 'v': self.v, 'u': self.u, 'outputs': self.outputs,
            'p_along_trajectory': list(self.p_range),
            'rank_CB_along_trajectory': list(self.rank_CB_range),
            'samples': self.samples, 'notes': self.notes,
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
    return rank(np.vstack([C, Bt.T])), rank(C @ np.linalg.solve(M, Bt))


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
    return Structure(system=name or model.name, n=n, m=m, k=n - m, p=p_typ, rank_CB=r_typ,
                     realization=realization(p_typ, m), q=list(model.q_names),
                     v=list(model.v_names), u=list(model.u_names),
                     outputs=list(model.output_names), p_range=(min(ps), max(ps)),
                     rank_CB_range=(min(ranks), max(ranks)), samples=len(ps), notes=notes)


def rank_condition_message(structure: Structure) -> str | None:
    """None when condition (3.3) holds along the trajectory, else what it means."""
    if structure.rank_CB_range[0] >= structure.n:
        return None
    return (f'rank [C; B] = {structure.rank_CB_range[0]} < n = {structure.n}: condition (3.3) '
            'fails, the outputs and inputs do not span the configuration space, so the '
            'outputs do not determine the motion through an index-3 DAE; choose other outputs '
            '(or inputs)')
