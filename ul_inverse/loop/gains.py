"""Feedback gains of the plant simulator, without ROS.

``Gains``: u = u_ff + Kp (q_d - q) + Kd (v_d - v) (+ pairs on the outputs), Kp and Kd
(m x n). The default is one gain pair per input on the coordinate that input drives
(``config/gains/<system>.yaml``: ROS parameter files, ``/**: {ros__parameters: {gains:
{<input>: {<coordinate or output>: [kp, kd]}}}}``, so that one can be passed to the plant
with ``--params-file`` as it is; closed-loop stability about the rest states is checked in
test/test_online.py); a system may add pairs on other coordinates (the cranes damp the
payload swing through the rope angles). A system without an entry gets a pair on the
coordinate with the largest entry of B = dQ/du for that input, kp = M_cc w^2,
kd = 2 zeta M_cc w. For q' = A(q) v with A != I (ship, aircraft: body velocities) the
coordinate errors are taken along the desired body axes, A(q_d)^-1 (q_d - q): along-track
and cross-track for a vehicle, whatever its heading (for A = I nothing changes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import yaml

from ..core.problem import Problem
from ..paths import example_name

AUTO_OMEGA = 2 * math.pi * 0.5     # rad/s, closed-loop bandwidth of the automatic gains
AUTO_ZETA = 1.0                    # damping ratio of the automatic gains
GAINS_DIR = 'gains'           # config/gains/<system>.yaml


class GainsError(ValueError):
    """Gains that do not fit the model (unknown names, wrong shapes, not finite)."""


@dataclass(frozen=True)
class Gains:
    """Feedback u = u_ff + Kp (q_d - q) + Kd (v_d - v) + Ky (y_d - y) + Kyd (y_d' - y'),
    y = Phi(q) the outputs, y' = C(q) v. Kp, Kd (m, n); Ky, Kyd (m, m). Where A != I the
    coordinate error is A(q_d)^-1 (q_d - q) (in the frame of the velocities)."""
    Kp: np.ndarray
    Kd: np.ndarray
    Ky: np.ndarray
    Kyd: np.ndarray

    @classmethod
    def zeros(cls, n: int, m: int) -> 'Gains':
        return cls(np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, m)), np.zeros((m, m)))

    def as_mapping(self, model) -> dict[str, dict[str, list[float]]]:
        """{input: {name: [kp, kd]}} for the non-zero pairs (coordinates, then outputs)."""
        out: dict[str, dict[str, list[float]]] = {}
        for i, u in enumerate(model.u_names):
            pairs = {}
            for name, (kind, j) in gain_targets(model).items():
                P, D = (self.Kp, self.Kd) if kind == 'q' else (self.Ky, self.Kyd)
                if P[i, j] != 0 or D[i, j] != 0:
                    pairs[name] = [float(P[i, j]), float(D[i, j])]
            out[u] = pairs
        return out

    def state_matrices(self, C: np.ndarray, A: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
        """(Kp A^-1 + Ky C A^-1, Kd + Kyd C): the gains on (q, v) to first order about a
        state at rest (A: the kinematics there, None for A = I)."""
        Kp = self.Kp if A is None else np.linalg.solve(A.T, self.Kp.T).T
        Py = self.Ky @ (C if A is None else np.linalg.solve(A.T, C.T).T)
        return Kp + Py, self.Kd + self.Kyd @ C


def gain_targets(model) -> dict[str, tuple[str, int]]:
    """Names a gain pair may act on: the coordinates, then the outputs whose names are
    not coordinate names (an output named like a coordinate is that coordinate in every
    built-in model)."""
    targets = {c: ('q', j) for j, c in enumerate(model.q_names)}
    for j, y in enumerate(model.output_names):
        targets.setdefault(y, ('y', j))
    return targets


def gains_from_mapping(model, table: Mapping[str, Mapping[str, Sequence[float]]]) -> Gains:
    """Gains from {input: {coordinate or output: [kp, kd]}} (missing pairs are 0)."""
    g = Gains.zeros(model.n, model.m)
    targets = gain_targets(model)
    for u_name, pairs in table.items():
        if u_name not in model.u_names:
            raise GainsError(f'gains: unknown input {u_name!r} (inputs of {model.name}: '
                             f'{", ".join(model.u_names)})')
        if not isinstance(pairs, Mapping):
            raise GainsError(f'gains: {u_name} must map coordinates to [kp, kd]')
        i = model.u_names.index(u_name)
        for c_name, pair in pairs.items():
            if c_name not in targets:
                raise GainsError(f'gains: {u_name}: unknown coordinate or output {c_name!r} '
                                 f'(known: {", ".join(targets)})')
            vals = list(pair) if isinstance(pair, (list, tuple)) else None
            if (vals is None or len(vals) != 2 or
                    not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                            and math.isfinite(x) for x in vals)):
                raise GainsError(f'gains: {u_name}.{c_name} must be [kp, kd] (two finite '
                                 f'numbers), got {pair!r}')
            kind, j = targets[c_name]
            P, D = (g.Kp, g.Kd) if kind == 'q' else (g.Ky, g.Kyd)
            P[i, j], D[i, j] = float(vals[0]), float(vals[1])
    return g


def configured_gains(model, config_dir: Path | None) -> dict | None:
    """The gains of ``config/gains/<system>.yaml`` for this model ({input: {name: [kp,
    kd]}}), or None. The file is a ROS parameter file: its one node section's
    ``ros__parameters: {gains: ...}``."""
    if config_dir is None:
        return None
    path = Path(config_dir) / GAINS_DIR / f'{example_name(model)}.yaml'
    if not path.is_file():
        return None
    doc = yaml.safe_load(path.read_text()) or {}
    sections = [v.get('ros__parameters') for v in doc.values() if isinstance(v, Mapping)]
    entry = next((s.get('gains') for s in sections if isinstance(s, Mapping)), None)
    if not isinstance(entry, Mapping):
        raise GainsError(f'{path}: expected /**: {{ros__parameters: {{gains: {{<input>: '
                         f'{{<name>: [kp, kd]}}}}}}}}')
    return entry


def automatic_gains(problem: Problem, q: np.ndarray, u: np.ndarray) -> Gains:
    """One PD pair per input on the coordinate it moves most (largest |B| entry)."""
    model = problem.model
    n = model.n
    Bt = problem.Bt(q, np.zeros(n), u)          # (n, m) = dQ/du
    M = problem.M(q)
    g = Gains.zeros(n, model.m)
    for i in range(model.m):
        j = int(np.argmax(np.abs(Bt[:, i])))
        b = Bt[j, i]
        mass = abs(M[j, j]) / abs(b) if b else 1.0
        g.Kp[i, j] = np.sign(b) * mass * AUTO_OMEGA ** 2
        g.Kd[i, j] = np.sign(b) * 2 * AUTO_ZETA * mass * AUTO_OMEGA
    return g


def default_gains(problem: Problem, config_dir: Path | None, q: np.ndarray, u: np.ndarray
                  ) -> Gains:
    entry = configured_gains(problem.model, config_dir)
    if entry is not None:
        return gains_from_mapping(problem.model, entry)
    return automatic_gains(problem, q, u)


def linearize(problem: Problem, q: np.ndarray, v: np.ndarray, u: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x' = f(x, u), x = [q, v] (q' = A v, v' = M^-1 Q), at (q, v, u)."""
    A, B = problem.sym.f_forward_jac(np.concatenate([q, v]), u, problem.p)
    return np.array(A.full()), np.array(B.full())


def closed_loop_matrix(problem: Problem, gains: Gains, q: np.ndarray, v: np.ndarray,
                       u: np.ndarray) -> np.ndarray:
    """The error dynamics of the plant under ``gains`` about the state (q, v, u) (a rest,
    or a steady motion, about which the vehicles' dynamics do not depend on the position
    and heading), to first order: A - B [Kp A(q)^-1, Kd] (no output pairs)."""
    A, B = linearize(problem, q, v, u)
    Kq = gains.Kp if problem.sym.identity_A else \
        np.linalg.solve(problem.A(q).T, gains.Kp.T).T
    return A - B @ np.hstack([Kq, gains.Kd])
