"""The plant side of the loop, without ROS: forward simulation, feedback gains, plan tables.

* ``PlantSim`` integrates the model's forward dynamics q' = A v, M v' = Q(q, v, u)
  (``Symbolic.f_forward``) with the classical Runge-Kutta method of order 4 at a fixed
  step, the input held over each step (a digital controller's zero-order hold).
* ``Gains``: u = u_ff + Kp (q_d - q) + Kd (v_d - v), Kp and Kd (m x n). The default is one
  gain pair per input on the coordinate that input drives (``config/gains.yaml``); a
  system may add pairs on other coordinates (the cranes damp the payload swing through
  the rope angles). A system without an entry gets a pair on the coordinate with the
  largest entry of B = dQ/du for that input, kp = M_cc w^2, kd = 2 zeta M_cc w.
  For q' = A(q) v with A != I (ship, aircraft: body velocities) the coordinate errors are
  taken along the desired body axes, A(q_d)^-1 (q_d - q): along-track and cross-track for
  a vehicle, whatever its heading (for A = I nothing changes).
* ``PlanTable`` holds the latest received plan (times and values) and interpolates it at
  the plant's time: cubic Hermite (with the velocities for positions, Catmull-Rom slopes
  for the inputs), linear for velocities.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import casadi as ca
import numpy as np
import yaml

from ..core.solver import Problem, steady_state

AUTO_OMEGA = 2 * math.pi * 0.5     # rad/s, closed-loop bandwidth of the automatic gains
AUTO_ZETA = 1.0                    # damping ratio of the automatic gains
GAINS_FILE = 'gains.yaml'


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


def gains_key(model) -> str:
    links = model.structural.get('links') if model.structural else None
    return f'{model.name}_1link' if links == 1 else model.name


def configured_gains(model, config_dir: Path | None) -> dict | None:
    """The entry of ``config/gains.yaml`` for this model, or None."""
    if config_dir is None:
        return None
    path = Path(config_dir) / GAINS_FILE
    if not path.is_file():
        return None
    doc = yaml.safe_load(path.read_text()) or {}
    entry = doc.get(gains_key(model))
    return entry if isinstance(entry, Mapping) else None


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


# --- the plant -----------------------------------------------------------------------------

def initial_state(problem: Problem, start_outputs: np.ndarray, *,
                  output_offset: Sequence[float] = (), q_offset: Sequence[float] = (),
                  velocity: Sequence[float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q0, v0, u0): the static equilibrium with the outputs at start_outputs +
    output_offset, then q_offset added to the coordinates; at rest. With ``velocity`` (the
    outputs' rates) the steady straight motion there instead: a ship under way, an
    aircraft in trim (for the plant's own parameters)."""
    model = problem.model
    y = np.asarray(start_outputs, dtype=float).copy()
    if len(output_offset):
        off = np.asarray(output_offset, dtype=float)
        if off.shape != (model.m,):
            raise ValueError(f'initial_offset must have {model.m} values (outputs '
                             f'{", ".join(model.output_names)}), got {len(off)}')
        y = y + off
    yd = np.zeros(model.m) if velocity is None or not len(velocity) else \
        np.asarray(velocity, dtype=float)
    if yd.shape != (model.m,):
        raise ValueError(f'start_velocity must have {model.m} values (outputs '
                         f'{", ".join(model.output_names)}), got {len(yd)}')
    q, v, u = steady_state(problem, y, yd)
    if len(q_offset):
        dq = np.asarray(q_offset, dtype=float)
        if dq.shape != (model.n,):
            raise ValueError(f'initial_q_offset must have {model.n} values (coordinates '
                             f'{", ".join(model.q_names)}), got {len(dq)}')
        q = q + dq
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(u))):
        raise ValueError(f'no equilibrium found at outputs {y.tolist()}')
    if np.any(yd):
        resid = np.max(np.abs(problem.accel(q, v, u)))
        if not resid <= 1e-6 * (1.0 + np.max(np.abs(v))):
            raise ValueError(f'no steady motion found at outputs {y.tolist()}, rates '
                             f'{yd.tolist()} (accelerations {resid:.3g} left)')
    return q, v, u


def step_function(problem: Problem) -> ca.Function:
    """One step of the closed loop: (x, w, P, h) -> (x_next, u) with x = [q, v],
    w = [u_ff, q_d, v_d] at the start of the step, P = [p, Kp, Kd, Ky, Kyd] (matrices
    flattened column-major). u is the feedback law of ``Gains``, held over the step; x_next
    the classical RK4 step of q' = A v, v' = M^-1 Q (``Symbolic.f_forward``)."""
    sym = problem.sym
    n, m = problem.model.n, problem.model.m
    npar = sym.pvec.numel()
    x = ca.SX.sym('x', 2 * n)
    w = ca.SX.sym('w', m + 2 * n)
    P = ca.SX.sym('P', npar + 2 * m * n + 2 * m * m)
    h = ca.SX.sym('h')
    p = P[:npar]
    off = npar
    mats = []
    for rows, cols in ((m, n), (m, n), (m, m), (m, m)):
        mats.append(ca.reshape(P[off:off + rows * cols], rows, cols))
        off += rows * cols
    Kp, Kd, Ky, Kyd = mats
    u_ff, q_d, v_d = w[:m], w[m:m + n], w[m + n:]
    q, v = x[:n], x[n:]
    Phi = ca.Function('Phi', [sym.s.q, sym.pvec], [sym.Phi])
    C = ca.Function('C', [sym.s.q, sym.pvec], [sym.C])
    if sym.identity_A:
        dq = q_d - q
    else:                   # along the desired body axes (see Gains)
        dq = ca.solve(ca.Function('A', [sym.s.q, sym.pvec], [sym.A])(q_d, p), q_d - q)
    u = (u_ff + ca.mtimes(Kp, dq) + ca.mtimes(Kd, v_d - v)
         + ca.mtimes(Ky, Phi(q_d, p) - Phi(q, p))
         + ca.mtimes(Kyd, ca.mtimes(C(q_d, p), v_d) - ca.mtimes(C(q, p), v)))

    def f(xx):
        qd, vd = sym.f_forward(xx[:n], xx[n:], u, p)
        return ca.vertcat(qd, vd)

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function('closed_loop_step', [x, w, P, h], [x_next, u])


class PlantSim:
    """The simulated machine: state (q, v) advanced by fixed RK4 steps of ``h`` seconds
    under u = u_ff + feedback (``Gains``), the input held over each step."""

    def __init__(self, problem: Problem, q0: np.ndarray, v0: np.ndarray, *, h: float,
                 gains: Gains | None = None):
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f'the integration step must be positive, got {h!r}')
        self.problem, self.h = problem, float(h)
        self.n, self.m = problem.model.n, problem.model.m
        self.x = np.concatenate([np.asarray(q0, float), np.asarray(v0, float)])
        self._step = step_function(problem)
        self._runs: dict[int, ca.Function] = {}
        self.set_gains(gains or Gains.zeros(self.n, self.m))
        self.steps = 0

    def set_gains(self, gains: Gains) -> None:
        self.gains = gains
        self._P = np.concatenate([self.problem.p] + [np.asarray(a, float).ravel(order='F')
                                                     for a in (gains.Kp, gains.Kd,
                                                               gains.Ky, gains.Kyd)])

    @property
    def q(self) -> np.ndarray:
        return self.x[:self.n]

    @property
    def v(self) -> np.ndarray:
        return self.x[self.n:]

    def outputs(self) -> np.ndarray:
        return self.problem.Phi(self.q)

    def _run(self, steps: int) -> ca.Function:
        if steps not in self._runs:
            acc = self._step.mapaccum('acc', steps, [0], [0])
            x = ca.MX.sym('x', 2 * self.n)
            W = ca.MX.sym('W', self.m + 2 * self.n, steps)
            P = ca.MX.sym('P', len(self._P))
            X, U = acc(x, W, ca.repmat(P, 1, steps), ca.repmat(ca.MX(self.h), 1, steps))
            self._runs[steps] = ca.Function('run', [x, W, P], [X, U])
        return self._runs[steps]

    def advance(self, u_ff: np.ndarray, q_d: np.ndarray, v_d: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """len(u_ff) steps; row j of the arguments is the reference at the start of step j.
        Returns (states after each step (N, 2n), inputs applied (N, m))."""
        W = np.hstack([np.atleast_2d(u_ff), np.atleast_2d(q_d), np.atleast_2d(v_d)]).T
        steps = W.shape[1]
        X, U = self._run(steps)(self.x, W, self._P)
        X = np.asarray(X).reshape(2 * self.n, steps, order='F').T
        U = np.asarray(U).reshape(self.m, steps, order='F').T
        if not np.all(np.isfinite(X)):
            raise FloatingPointError(f'the simulation diverged (non-finite state) after '
                                     f'{self.steps} steps')
        self.x = X[-1].copy()
        self.steps += steps
        return X, U


# --- plans received ------------------------------------------------------------------------

class PlanTable:
    """Values at increasing times (a received plan), interpolated in between.

    ``update`` keeps the previous table for times before the new one starts (a plan that
    arrives late still leaves the recent past covered)."""

    def __init__(self):
        self.t: np.ndarray | None = None
        self.values: np.ndarray | None = None
        self.rates: np.ndarray | None = None
        self._previous: tuple | None = None

    def update(self, t: np.ndarray, values: np.ndarray, rates: np.ndarray | None = None
               ) -> None:
        t = np.asarray(t, dtype=float)
        if len(t) < 1 or np.any(np.diff(t) <= 0):
            return
        if self.t is not None:
            self._previous = (self.t, self.values, self.rates)
        self.t, self.values = t, np.asarray(values, dtype=float)
        self.rates = None if rates is None else np.asarray(rates, dtype=float)

    def covers(self, t: float) -> bool:
        return self.t is not None and self.t[0] - 1e-12 <= t <= self.t[-1] + 1e-12

    def at_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None] | None:
        """(values (N, k), rates or None) at the times t, or None unless one table covers
        all of them."""
        t = np.asarray(t, dtype=float)
        for table in ((self.t, self.values, self.rates), self._previous):
            if table is None or table[0] is None:
                continue
            tt, vals, rates = table
            if tt[0] - 1e-12 <= t[0] and t[-1] <= tt[-1] + 1e-12:
                return _interpolate_many(tt, vals, rates, t)
        return None

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray | None] | None:
        """(value, rate) at t, or None when no table covers t."""
        for table in ((self.t, self.values, self.rates), self._previous):
            if table is None or table[0] is None:
                continue
            tt, vals, rates = table
            if tt[0] - 1e-12 <= t <= tt[-1] + 1e-12:
                return _interpolate(tt, vals, rates, t)
        return None


def _interpolate(tt: np.ndarray, vals: np.ndarray, rates: np.ndarray | None, t: float):
    """Cubic Hermite between the samples around t: with the given rates, or (no rates)
    with Catmull-Rom slopes (central differences; one-sided at the ends). The rate returned
    is the given rates interpolated linearly (None without rates)."""
    if len(tt) == 1:
        return vals[0].copy(), None if rates is None else rates[0].copy()
    i = int(np.clip(np.searchsorted(tt, t, side='right') - 1, 0, len(tt) - 2))
    h = tt[i + 1] - tt[i]
    s = (t - tt[i]) / h
    if s <= 1e-12:
        return vals[i].copy(), None if rates is None else rates[i].copy()
    if rates is None:
        d0 = _slope(tt, vals, i)
        d1 = _slope(tt, vals, i + 1)
    else:
        d0, d1 = rates[i], rates[i + 1]
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1
    h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2
    h11 = s ** 3 - s ** 2
    val = h00 * vals[i] + h10 * h * d0 + h01 * vals[i + 1] + h11 * h * d1
    return val, None if rates is None else (1 - s) * rates[i] + s * rates[i + 1]


def _interpolate_many(tt, vals, rates, t):
    """``_interpolate`` at several times at once (same formulas, vectorized)."""
    if len(tt) == 1:
        return (np.repeat(vals[:1], len(t), axis=0),
                None if rates is None else np.repeat(rates[:1], len(t), axis=0))
    i = np.clip(np.searchsorted(tt, t, side='right') - 1, 0, len(tt) - 2)
    h = (tt[i + 1] - tt[i])[:, None]
    s = ((t - tt[i]) / h[:, 0])[:, None]
    if rates is None:
        lo0, hi0 = np.maximum(i - 1, 0), np.minimum(i + 1, len(tt) - 1)
        lo1, hi1 = i, np.minimum(i + 2, len(tt) - 1)
        d0 = (vals[hi0] - vals[lo0]) / (tt[hi0] - tt[lo0])[:, None]
        d1 = (vals[hi1] - vals[lo1]) / (tt[hi1] - tt[lo1])[:, None]
    else:
        d0, d1 = rates[i], rates[i + 1]
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1
    h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2
    h11 = s ** 3 - s ** 2
    val = h00 * vals[i] + h10 * h * d0 + h01 * vals[i + 1] + h11 * h * d1
    return val, None if rates is None else (1 - s) * rates[i] + s * rates[i + 1]


def _slope(tt: np.ndarray, vals: np.ndarray, i: int) -> np.ndarray:
    lo, hi = max(i - 1, 0), min(i + 1, len(tt) - 1)
    return (vals[hi] - vals[lo]) / (tt[hi] - tt[lo])


def linearize(problem: Problem, q: np.ndarray, v: np.ndarray, u: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x' = f(x, u), x = [q, v] (q' = A v, v' = M^-1 Q), at (q, v, u)."""
    sym = problem.sym
    n = problem.model.n
    x = ca.SX.sym('x', 2 * n)
    uu = ca.SX.sym('u', problem.model.m)
    qd, vd = sym.f_forward(x[:n], x[n:], uu, problem.p)
    f = ca.vertcat(qd, vd)
    jac = ca.Function('lin', [x, uu], [ca.jacobian(f, x), ca.jacobian(f, uu)])
    A, B = (np.array(a.full()) for a in jac(np.concatenate([q, v]), u))
    return A, B


def closed_loop_matrix(problem: Problem, gains: Gains, q: np.ndarray, v: np.ndarray,
                       u: np.ndarray) -> np.ndarray:
    """The error dynamics of the plant under ``gains`` about the state (q, v, u) (a rest,
    or a steady motion, about which the vehicles' dynamics do not depend on the position
    and heading), to first order: A - B [Kp A(q)^-1, Kd] (no output pairs)."""
    A, B = linearize(problem, q, v, u)
    Kq = gains.Kp if problem.sym.identity_A else \
        np.linalg.solve(problem.A(q).T, gains.Kp.T).T
    return A - B @ np.hstack([Kq, gains.Kd])


def lqr_gains(problem: Problem, q: np.ndarray, u: np.ndarray, *, q_weights: Sequence[float],
              v_weights: Sequence[float], u_weights: Sequence[float],
              v: np.ndarray | None = None) -> Gains:
    """LQR state feedback about the equilibrium (q, 0, u), or about the steady motion
    (q, v, u) (a design aid for gains.yaml). Where A != I the coordinate gains are turned
    into the frame of the velocities (Kp A(q): see Gains), so that the same numbers hold
    for every heading."""
    from scipy.linalg import solve_continuous_are
    n = problem.model.n
    v = np.zeros(n) if v is None else np.asarray(v, dtype=float)
    A, B = linearize(problem, q, v, u)
    Qw = np.diag(np.concatenate([q_weights, v_weights]))
    Rw = np.diag(u_weights)
    P = solve_continuous_are(A, B, Qw, Rw)
    K = np.linalg.solve(Rw, B.T @ P)
    m = problem.model.m
    Kp = K[:, :n] if problem.sym.identity_A else K[:, :n] @ problem.A(q)
    return Gains(Kp, K[:, n:], np.zeros((m, m)), np.zeros((m, m)))
