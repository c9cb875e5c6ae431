"""The plant side of the loop, without ROS: forward simulation and plan tables.

* ``PlantSim`` integrates the model's forward dynamics q' = A v, M v' = Q(q, v, u)
  (``Symbolic.f_forward``) with the classical Runge-Kutta method of order 4 at a fixed
  step, the input held over each step (a digital controller's zero-order hold); the step
  compiled as C (``plant_step.py``), CasADi's evaluation of it where there is no compiler.
* under feedback ``Gains`` (``loop/gains.py``);
* ``PlanTable`` holds the received plans (times and values) and interpolates the newest
  that covers the plant's time: cubic Hermite (with the velocities for positions,
  Catmull-Rom slopes for the inputs), linear for velocities.
"""
from __future__ import annotations

import math
from typing import Sequence

import casadi as ca
import numpy as np

from ..core.equilibrium import steady_state
from ..core.limits import Limits
from ..core.problem import Problem
from .gains import Gains
from .plant_step import compiled_step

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
    outputs, coords = ('outputs', model.output_names), ('coordinates', model.q_names)
    y = np.asarray(start_outputs, dtype=float).copy()
    if len(output_offset):
        y = y + _values('initial_offset', output_offset, *outputs)
    yd = np.zeros(model.m) if velocity is None or not len(velocity) else \
        _values('start_velocity', velocity, *outputs)
    q, v, u = steady_state(problem, y, yd)
    if len(q_offset):
        q = q + _values('initial_q_offset', q_offset, *coords)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(u))):
        raise ValueError(f'no equilibrium found at outputs {y.tolist()}')
    if np.any(yd):
        resid = np.max(np.abs(problem.accel(q, v, u)))
        if not resid <= 1e-6 * (1.0 + np.max(np.abs(v))):
            raise ValueError(f'no steady motion found at outputs {y.tolist()}, rates '
                             f'{yd.tolist()} (accelerations {resid:.3g} left)')
    return q, v, u


def _values(setting: str, values: Sequence[float], what: str, names: Sequence[str]
            ) -> np.ndarray:
    """``values`` as floats, one per name; ValueError naming the setting otherwise."""
    arr = np.asarray(values, dtype=float)
    if arr.shape != (len(names),):
        raise ValueError(f'{setting} must have {len(names)} values ({what} '
                         f'{", ".join(names)}), got {arr.size}')
    return arr


def step_function(problem: Problem) -> ca.Function:
    """One step of the closed loop: (x, w, P, h) -> (x_next, u, u_cmd, y_next) with x = [q, v],
    w = [u_ff, q_d, v_d] at the start of the step, P = [p, Kp, Kd, Ky, Kyd, u_min, u_max]
    (matrices flattened column-major). u_cmd is the feedback law of ``Gains``, u = min(max(
    u_cmd, u_min), u_max) what the drives give (saturation; +-inf: none), held over the
    step; x_next the classical RK4 step of q' = A v, v' = M^-1 Q (``Symbolic.f_forward``),
    y_next = Phi(q_next) the outputs there (what the plant publishes)."""
    sym = problem.sym
    n, m = problem.model.n, problem.model.m
    npar = sym.pvec.numel()
    x = ca.SX.sym('x', 2 * n)
    w = ca.SX.sym('w', m + 2 * n)
    P = ca.SX.sym('P', npar + 2 * m * n + 2 * m * m + 2 * m)
    h = ca.SX.sym('h')
    p = P[:npar]
    off = npar
    mats = []
    for rows, cols in ((m, n), (m, n), (m, m), (m, m)):
        mats.append(ca.reshape(P[off:off + rows * cols], rows, cols))
        off += rows * cols
    Kp, Kd, Ky, Kyd = mats
    u_min, u_max = P[off:off + m], P[off + m:off + 2 * m]
    u_ff, q_d, v_d = w[:m], w[m:m + n], w[m + n:]
    q, v = x[:n], x[n:]
    Phi = ca.Function('Phi', [sym.s.q, sym.pvec], [sym.Phi])
    C = ca.Function('C', [sym.s.q, sym.pvec], [sym.C])
    if sym.identity_A:
        dq = q_d - q
    else:                   # along the desired body axes (see Gains)
        dq = ca.solve(ca.Function('A', [sym.s.q, sym.pvec], [sym.A])(q_d, p), q_d - q)
    u_cmd = (u_ff + ca.mtimes(Kp, dq) + ca.mtimes(Kd, v_d - v)
             + ca.mtimes(Ky, Phi(q_d, p) - Phi(q, p))
             + ca.mtimes(Kyd, ca.mtimes(C(q_d, p), v_d) - ca.mtimes(C(q, p), v)))
    u = ca.fmin(ca.fmax(u_cmd, u_min), u_max)

    def f(xx):
        qd, vd = sym.f_forward(xx[:n], xx[n:], u, p)
        return ca.vertcat(qd, vd)

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function('closed_loop_step', [x, w, P, h],
                       [x_next, u, u_cmd, Phi(x_next[:n], p)])


def input_bounds(model, limits: Limits | None) -> tuple[np.ndarray, np.ndarray]:
    """(u_min, u_max) of the drives from the limits' input ranges (+-inf: unlimited)."""
    lo, hi = np.full(model.m, -np.inf), np.full(model.m, np.inf)
    for name, (a, b) in (limits.inputs.items() if limits is not None else ()):
        j = model.u_names.index(name)
        lo[j], hi[j] = a, b
    return lo, hi


class PlantSim:
    """The simulated machine: state (q, v) advanced by fixed RK4 steps of ``h`` seconds
    under u = u_ff + feedback (``Gains``) saturated at the input ranges of ``limits``, the
    input held over each step. ``saturated`` counts the steps each input was cut."""

    def __init__(self, problem: Problem, q0: np.ndarray, v0: np.ndarray, *, h: float,
                 gains: Gains | None = None, limits: Limits | None = None,
                 compiled: bool | None = None):
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f'the integration step must be positive, got {h!r}')
        self.problem, self.h = problem, float(h)
        self.n, self.m = problem.model.n, problem.model.m
        self.x = np.concatenate([np.asarray(q0, float), np.asarray(v0, float)])
        self._step = step_function(problem)
        self._runs: dict[int, ca.Function] = {}
        # the step generated as C (plant_step.py), else CasADi's own evaluation of it
        self._compiled = compiled_step(problem.model.name, self._step, compiled=compiled)
        self.compiled = self._compiled is not None
        self.bounds = input_bounds(problem.model, limits)
        self.saturated = np.zeros(self.m, dtype=np.int64)
        self._y: np.ndarray | None = None       # Phi(q) of the current state, once known
        self.set_gains(gains or Gains.zeros(self.n, self.m))
        self.steps = 0

    def set_gains(self, gains: Gains) -> None:
        self.gains = gains
        self._P = np.concatenate([self.problem.p] + [np.asarray(a, float).ravel(order='F')
                                                     for a in (gains.Kp, gains.Kd,
                                                               gains.Ky, gains.Kyd)]
                                 + list(self.bounds))

    @property
    def q(self) -> np.ndarray:
        return self.x[:self.n]

    @property
    def v(self) -> np.ndarray:
        return self.x[self.n:]

    def outputs(self) -> np.ndarray:
        """Phi(q) now (from the last step: no CasADi call, ~0.4 ms from Python)."""
        if self._y is None:
            self._y = self.problem.Phi(self.q)
        return self._y

    def _run(self, steps: int) -> ca.Function:
        if steps not in self._runs:
            acc = self._step.mapaccum('acc', steps, [0], [0])
            x = ca.MX.sym('x', 2 * self.n)
            W = ca.MX.sym('W', self.m + 2 * self.n, steps)
            P = ca.MX.sym('P', len(self._P))
            X, U, C, Y = acc(x, W, ca.repmat(P, 1, steps), ca.repmat(ca.MX(self.h), 1, steps))
            self._runs[steps] = ca.Function('run', [x, W, P], [X, U, C, Y[:, -1]])
        return self._runs[steps]

    def advance(self, u_ff: np.ndarray, q_d: np.ndarray, v_d: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """len(u_ff) steps; row j of the arguments is the reference at the start of step j.
        Returns (states after each step (N, 2n), inputs applied (N, m))."""
        W = np.hstack([np.atleast_2d(u_ff), np.atleast_2d(q_d), np.atleast_2d(v_d)])
        steps = W.shape[0]
        if self._compiled is not None:
            X, U, C, y = self._compiled.run(self.x, W, self._P, self.h)
        else:
            X, U, C, y = self._run(steps)(self.x, W.T, self._P)
            X = np.asarray(X).reshape(2 * self.n, steps, order='F').T
            U = np.asarray(U).reshape(self.m, steps, order='F').T
            C = np.asarray(C).reshape(self.m, steps, order='F').T
            y = np.asarray(y).ravel()
        self.saturated += np.count_nonzero(C != U, axis=0)
        if len(X) < steps or not np.all(np.isfinite(X)):
            raise FloatingPointError(f'the simulation diverged (non-finite state) after '
                                     f'{self.steps} steps')
        self.x = X[-1].copy()
        self._y = y
        self.steps += steps
        return X, U


# --- plans received ------------------------------------------------------------------------

class PlanTable:
    """Values at increasing times (a received plan), interpolated in between.

    ``update`` keeps the earlier tables for times before the new one starts: a plant that
    lags behind the planner (a busy core) asks for times before the latest plan begins, and
    the plan made for those times is still there. A table is dropped once a newer one has
    answered for a time and reaches at least as far (the plant's times only move on), and
    at most ``KEEP`` are kept. The slopes of the cubic Hermite interpolation (the rates
    given, else Catmull-Rom) are computed once per table, and each query touches only the
    intervals it falls in (the plant asks every tick)."""

    KEEP = 64

    def __init__(self):
        self._tables: list[tuple] = []       # newest first

    @property
    def t(self) -> np.ndarray | None:
        return self._tables[0][0] if self._tables else None

    def update(self, t: np.ndarray, values: np.ndarray, rates: np.ndarray | None = None
               ) -> None:
        t = np.asarray(t, dtype=float)
        if len(t) < 1 or np.any(np.diff(t) <= 0):
            return
        values = np.asarray(values, dtype=float)
        rates = None if rates is None else np.asarray(rates, dtype=float)
        slopes = rates if rates is not None else _catmull_rom(t, values)
        self._tables = [(t, values, slopes, rates)] + self._tables[:self.KEEP - 1]

    def covers(self, t: float) -> bool:
        return self.t is not None and self.t[0] - 1e-12 <= t <= self.t[-1] + 1e-12

    def at_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray | None] | None:
        """(values, rates) at the times t (N,): the newest table that covers them all, or
        None. Values by cubic Hermite (with the rates, else Catmull-Rom slopes), rates
        linear."""
        t = np.asarray(t, dtype=float)
        for k, (tt, vals, slopes, rates) in enumerate(self._tables):
            if tt[0] - 1e-12 <= t[0] and t[-1] <= tt[-1] + 1e-12:
                self._tables[k + 1:] = [old for old in self._tables[k + 1:]
                                        if old[0][-1] > tt[-1]]
                return _hermite(tt, vals, slopes, rates, np.clip(t, tt[0], tt[-1]))
        return None


def _hermite(tt: np.ndarray, vals: np.ndarray, slopes: np.ndarray, rates: np.ndarray | None,
             t: np.ndarray):
    """The cubic Hermite interpolant of (tt, vals, slopes) at t within [tt[0], tt[-1]], and
    the rates linear in between."""
    if len(tt) == 1:
        return (np.repeat(vals[:1], len(t), axis=0),
                None if rates is None else np.repeat(rates[:1], len(t), axis=0))
    i = np.clip(np.searchsorted(tt, t, side='right') - 1, 0, len(tt) - 2)
    h = (tt[i + 1] - tt[i])[:, None]
    s = (t - tt[i])[:, None] / h
    s2, s3 = s * s, s * s * s
    values = ((2 * s3 - 3 * s2 + 1) * vals[i] + (s3 - 2 * s2 + s) * h * slopes[i]
              + (3 * s2 - 2 * s3) * vals[i + 1] + (s3 - s2) * h * slopes[i + 1])
    if rates is None:
        return values, None
    return values, (1 - s) * rates[i] + s * rates[i + 1]


def _catmull_rom(tt: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """Central differences (one-sided at the ends)."""
    lo = np.maximum(np.arange(len(tt)) - 1, 0)
    hi = np.minimum(np.arange(len(tt)) + 1, len(tt) - 1)
    return (vals[hi] - vals[lo]) / np.maximum(tt[hi] - tt[lo], 1e-300)[:, None]
