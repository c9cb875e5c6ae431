"""Inverse simulation: the servo-constraint DAE (paper eq. 5.2) solved step by step.

A solver is a stepper plus a driver (as in scipy.integrate):

* ``InverseStepper`` keeps the discrete history (BDF needs the last k positions and
  velocities), the status and the counters, and advances any number of steps per call in
  one compiled kernel call (``advance``). The contract a method must meet: given the
  history at t_n and gamma, gamma'' at t_{n+1}.., return q, v, u (and the multipliers mu,
  accelerations w) that satisfy the discretized (5.2) to Newton tolerance, or stop with a
  status code and the step where it failed. Methods: 'euler' (the paper's backward Euler,
  5.3) and 'bdf2'..'bdf4' (same DAE, higher order; index-3 BDF, Brenan-Campbell-Petzold).
* ``solve`` is the driver: consistent start, the whole trajectory, a ``Result``.

Consistent start (doc/method.md): at rest (all derivatives 1..8 of gamma vanish at t0), the
history is the static equilibrium Q(q, 0, u) = 0, Phi(q) = gamma(t0). Otherwise the history
is made by a run-in: the same method runs over [t0 - T, t0] (T = 0.1 s, at least 30 steps)
along the Taylor polynomial of gamma at t0 (degree 8), starting from a consistent point
there (``consistent_point``: for a flat system q and v are right there, and the index-3
structure settles u within a few steps; slow internal modes, like the ship's heading, rely
on that point being consistent, not on the run-in). The
state at t0 is then the discrete solution itself (no (v1 - v0)/h = q''/2 jump at the first
step), and the history before t0 is the smooth continuation of the motion, so BDF-k keeps
its order from the first step (u needs gamma in C^(k+4) across t0). A move that leaves rest
at t0 (derivatives 1..4 zero, higher ones not: a rest-to-rest move) has a run-in of 10 steps
only, from the equilibrium: internal dynamics, where a system has them, then start at rest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .kernel import (PREDICTOR_DEPTH, STATUS_MARGIN, STATUS_OK, STATUS_TEXT, Kernel,
                     WindowOut)
from .model import Model
from .symbolic import Symbolic, numeric, symbolic
from .trajectory import JOIN_ORDER, MAX_ORDER, Taylor, Trajectory, derivatives_at

METHODS = {'euler': 1, 'bdf2': 2, 'bdf3': 3, 'bdf4': 4}
DEFAULT_METHOD = 'bdf4'   # same cost per step as 'euler' (benchmarks), error O(h^4)
RTOL = 1e-10            # Newton: scaled step |dz_i| <= ATOL + RTOL |z_i| ends the iteration
ATOL = 1e-10
MAX_ITER = 12
REST_TOL = 1e-12        # |gamma^(k)(t0)| below this (k = 1..8): a start at rest
RUN_IN = 0.1            # s, length of the run-in for a start that is not at rest
RUN_IN_MIN_STEPS = 30   # the run-in has at least this many steps
RUN_IN_REST_STEPS = 10  # run-in steps for a motion that leaves rest at t0
STEADY_INPUT_WEIGHT = 1e-9   # steady_state: weight of u in the regularization (q, v: 1)
STEADY_REG = 1e-6       # steady_state: weight of the pull towards the nominal guess
EQUILIBRIUM_COND = 1e10  # rest: Newton from the nominal guess is taken where cond(J) is below
EQUILIBRIUM_NEWTON_ITERS = 20   # ... and it converges within this many iterations


class SolveError(ValueError):
    """Bad use of the solver (arguments, shapes)."""


@dataclass(frozen=True, kw_only=True)
class Options:
    dt: float = 1e-3
    method: str = DEFAULT_METHOD
    rtol: float = RTOL
    atol: float = ATOL
    max_iter: int = MAX_ITER
    run_in: float = RUN_IN
    compiled: bool | None = None
    check_margins: bool = True

    def __post_init__(self):
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise SolveError(f'dt must be a positive number of seconds, got {self.dt!r}')
        if self.method not in METHODS:
            raise SolveError(f'unknown method {self.method!r} (one of: {", ".join(METHODS)})')
        if self.max_iter < 1:
            raise SolveError(f'max_iter must be >= 1, got {self.max_iter}')


@dataclass
class Counters:
    steps: int = 0
    newton_iterations: int = 0
    residual_evaluations: int = 0
    jacobian_evaluations: int = 0

    def add(self, out: WindowOut) -> None:
        self.steps += out.steps
        self.newton_iterations += out.newton_iterations
        self.residual_evaluations += out.evaluations
        self.jacobian_evaluations += out.jacobian_evaluations


@dataclass(frozen=True)
class Result:
    """Outcome of an inverse simulation. Rows are time steps; ``t[0]`` is the start.

    status: 'success', 'infeasible' (a feasibility margin failed: slack rope, limits) or
    'failed' (Newton, singular Jacobian, non-finite values). On failure the arrays hold
    the part solved before ``t_fail``.
    """
    status: str
    message: str
    t_fail: float | None
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    mu: np.ndarray
    a: np.ndarray
    iterations: np.ndarray
    counters: Counters
    method: str
    dt: float

    @property
    def success(self) -> bool:
        return self.status == 'success'


class Problem:
    """A model with parameter values: everything but the motion."""

    def __init__(self, model: Model, params: Mapping[str, Any] | None = None, *,
                 compiled: bool | None = None):
        self.model = model
        self.params = model.parameter_values(params)
        self.p = model.parameter_vector(self.params)
        self.sym: Symbolic = symbolic(model)
        self._kernel: Kernel | None = None
        self._compiled = compiled

    @property
    def kernel(self) -> Kernel:
        if self._kernel is None:
            self._kernel = Kernel(self.sym, compiled=self._compiled)
        return self._kernel

    # numeric helpers
    def M(self, q):
        return numeric(self.sym.f_M, q, self.p)

    def Q(self, q, v, u):
        return numeric(self.sym.f_Q, q, v, u, self.p).ravel()

    def Phi(self, q):
        return numeric(self.sym.f_Phi, q, self.p).ravel()

    def C(self, q):
        return numeric(self.sym.f_C, q, self.p)

    def A(self, q):
        return numeric(self.sym.f_A, q, self.p)

    def Bt(self, q, v, u):
        return numeric(self.sym.f_Bt, q, v, u, self.p)

    def margins(self, q, v, u, a):
        return numeric(self.sym.f_margins, q, v, u, a, self.p).ravel()

    def accel(self, q, v, u):
        return np.linalg.solve(self.M(q), self.Q(q, v, u))

    def nominal(self, y0: np.ndarray, yd: np.ndarray | None = None) -> np.ndarray:
        """The model's guess of q for outputs y0 moving at yd (``Model.nominal``)."""
        if self.model.nominal is None:
            return np.zeros(self.model.n)
        return np.asarray(self.model.nominal(self.params, y0, yd), dtype=float)


@dataclass
class State:
    """The discrete history of a stepper at one time (enough to continue from there)."""
    t: float
    qh: np.ndarray
    vh: np.ndarray
    zp: np.ndarray
    npred: int

    def copy(self) -> 'State':
        return State(self.t, self.qh.copy(), self.vh.copy(), self.zp.copy(), self.npred)

    @classmethod
    def from_rows(cls, t: float, rows: np.ndarray, k: int, layout) -> 'State':
        """The history at the last of ``rows`` (solution rows z, oldest first, at least
        max(k, 3) of them, spaced by the step of the method): continue from there."""
        need = max(k, PREDICTOR_DEPTH)
        if len(rows) < need:
            raise SolveError(f'{len(rows)} rows given, {need} needed for the history')
        recent = rows[::-1][:need]          # newest first
        # copies: the kernel advances the history in place
        return cls(t=float(t), qh=np.array(recent[:k, layout.q], order='C'),
                   vh=np.array(recent[:k, layout.v], order='C'),
                   zp=np.array(recent[:PREDICTOR_DEPTH], order='C'), npred=PREDICTOR_DEPTH)


class InverseStepper:
    """Advances the discrete solution; keeps history, status and counters."""

    def __init__(self, problem: Problem, options: Options, state: State):
        self.problem, self.options, self.state = problem, options, state
        self.k = METHODS[options.method]
        self.counters = Counters()
        self.status, self.message, self.t_fail = STATUS_OK, '', None
        self.infeasible = False
        L = problem.sym.layout
        if state.qh.shape != (self.k, L.n) or state.zp.shape != (PREDICTOR_DEPTH, L.nz):
            raise SolveError(f'state history shapes {state.qh.shape}, {state.zp.shape} do '
                             f'not fit method {options.method} (k={self.k}, nz={L.nz})')

    def advance(self, traj: Trajectory, steps: int, *, check_margins: bool | None = None
                ) -> tuple[np.ndarray, np.ndarray, WindowOut]:
        """``steps`` steps of size dt along ``traj``: (times, z rows, kernel output)."""
        h = self.options.dt
        t = self.state.t + h * np.arange(1, steps + 1)
        gam, gamdd = traj.derivative(t, 0), traj.derivative(t, 2)
        st = self.state
        out = self.problem.kernel.window(
            h=h, k=self.k, p=self.problem.p, gam=gam, gamdd=gamdd, qh=st.qh, vh=st.vh,
            zp=st.zp, npred=st.npred, rtol=self.options.rtol, atol=self.options.atol,
            max_iter=self.options.max_iter,
            check_margins=self.options.check_margins if check_margins is None else check_margins)
        self.counters.add(out)
        st.npred = min(st.npred + out.steps, PREDICTOR_DEPTH)
        st.t = float(self.state.t + h * out.steps) if out.status == STATUS_OK else \
            float(t[out.steps - 1]) if out.steps else st.t
        if out.status != STATUS_OK:
            self.status = out.status
            self.t_fail = float(t[out.steps])
            self.message = self.describe_failure(out, self.t_fail)
        return t, out.z, out

    def describe_failure(self, out: WindowOut, t_fail: float) -> str:
        """The one-line reason; a Newton or singularity failure where a feasibility margin
        is already at or below zero (a rope of length 0, a trolley at the mast) is reported
        as that infeasibility."""
        self.infeasible = out.status == STATUS_MARGIN
        if self.infeasible:
            mg = self.problem.sym.margins[out.margin_index]
            value = out.margins[out.steps, out.margin_index]
            return f'infeasible at t={t_fail:.6g} s: {mg.meaning} ({mg.name} = {value:.4g})'
        violated = violated_margin(self.problem, out.z[out.steps])
        if violated is not None:
            self.infeasible = True
            mg, value = violated
            return f'infeasible at t={t_fail:.6g} s: {mg.meaning} ({mg.name} = {value:.4g})'
        return f'failed at t={t_fail:.6g} s: {STATUS_TEXT[out.status]}'


def violated_margin(problem: Problem, z: np.ndarray):
    """(Margin, value) of the first margin <= 0 at the solution row z, or None."""
    if not problem.sym.margins or not np.all(np.isfinite(z)):
        return None
    g = problem.sym.f_step_margins(z, problem.p).full().ravel()
    bad = np.flatnonzero(~(g > 0.0))
    if bad.size == 0:
        return None
    finite = [i for i in bad if np.isfinite(g[i])]   # a NaN margin follows from another one
    i = int(finite[0] if finite else bad[0])
    return problem.sym.margins[i], float(g[i])


# --- consistent start -------------------------------------------------------------------

def is_at_rest(traj: Trajectory, t0: float, upto: int = MAX_ORDER) -> bool:
    """Derivatives 1..upto vanish at t0 (upto = 4: state and input are the equilibrium).
    A trajectory that knows its own rest (samples: at rest within their rounding, see
    ``Sampled.at_rest``) answers for the orders up to 4; beyond, its ``jet`` is used."""
    d = derivatives_at(traj, t0, upto)
    scale = 1.0 + np.max(np.abs(d[0]))
    at_rest = getattr(traj, 'at_rest', None)
    if at_rest is not None:
        if not at_rest(t0):
            return False
        d = d[5:]
    else:
        d = d[1:]
    return bool(np.all(np.abs(d) <= REST_TOL * scale))


def steady_state(problem: Problem, y: np.ndarray, yd: np.ndarray, *,
                 guess_q: np.ndarray | None = None, direction: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, u) with Phi(q) = y, C v = yd and Q(q, v, u) = 0 as nearly as possible.

    At rest (yd = 0) this is the static equilibrium, solved exactly; in motion it is the
    quasi-steady state that starts the run-in (the run-in removes what is left).
    ``direction``: where a motion from rest will go (the first nonzero derivative of gamma),
    for models whose equilibrium is not unique (a ship at rest may head anywhere).
    Least squares with the exact Jacobian (CasADi), regularized towards the model's nominal
    guess; angles (coordinates the model is 2 pi-periodic in) come out nearest the model's
    nominal (0 where it has none). At rest, where the square system Q(q, 0, u) = 0,
    Phi(q) = y is regular (cond(J) < EQUILIBRIUM_COND) near the guess, Newton from the guess
    solves it directly (the root the regularized least squares converges to, without it);
    where it is singular (a ship's free heading) the least squares chooses."""
    n, m = problem.model.n, problem.model.m
    y, yd = np.asarray(y, dtype=float), np.asarray(yd, dtype=float)
    hint = yd if np.any(yd) or direction is None else direction
    nominal = problem.nominal(y, hint)
    q0 = nominal if guess_q is None else np.asarray(guess_q, dtype=float)
    fixed_v = not np.any(yd)
    if fixed_v:
        q, u, found = _equilibrium_newton(problem, y, q0, np.zeros(m),
                                          max_cond=EQUILIBRIUM_COND)
        if found:
            q, u = _polish_equilibrium(problem, y, q, u)
            return wrap_angles(problem, q, nominal), np.zeros(n), u
    from scipy.optimize import least_squares   # here: its import costs 0.2-0.5 s
    v0 = np.zeros(n) if fixed_v else np.linalg.lstsq(problem.C(q0), yd, rcond=None)[0]
    f = _steady_function(problem.sym, moving=not fixed_v)
    x0 = np.concatenate([q0, np.zeros(m)] if fixed_v else [q0, v0, np.zeros(m)])
    target = np.concatenate([y, yd])

    def resid(x):
        return f(x, x0, target, problem.p)[0].full().ravel()

    def jac(x):
        return f(x, x0, target, problem.p)[1].full()

    sol = least_squares(resid, x0, jac=jac, method='lm', xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200)
    x = sol.x if np.all(np.isfinite(sol.x)) else x0
    q = x[:n]
    v = np.zeros(n) if fixed_v else x[n:2 * n]
    u = x[n:n + m] if fixed_v else x[2 * n:]
    if fixed_v:
        q, u = _polish_equilibrium(problem, y, q, u)
    return wrap_angles(problem, q, nominal), v, u


def wrap_angles(problem: Problem, q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """q with its angles (coordinates the model is 2 pi-periodic in) moved by whole turns
    to lie within pi of ``reference`` (the nominal guess; 0 where there is none)."""
    q = np.array(q, dtype=float)
    for i in problem.sym.periodic:
        q[i] = reference[i] + math.remainder(q[i] - reference[i], 2 * math.pi)
    return q


_STEADY: dict[tuple[int, bool], Any] = {}


def _steady_function(sym: Symbolic, *, moving: bool):
    """(x, x0, [y; yd], p) -> (residual, Jacobian) of the steady-state least squares:
    Phi(q) - y, Q(q, v, u), at motion also C v - yd and the steady rates, and the
    regularization towards x0 (weight 1e-6; u hardly pulled: Q = 0 fixes it once q, v are
    chosen, and a pull on u would trade the inputs against the free motions)."""
    key = (id(sym), moving)
    if key in _STEADY:
        return _STEADY[key][1]
    import casadi as ca
    s, n, m = sym.s, sym.model.n, sym.model.m
    v = s.v if moving else ca.SX.zeros(n)
    x = ca.vertcat(s.q, s.v, s.u) if moving else ca.vertcat(s.q, s.u)
    x0 = ca.SX.sym('x0', x.numel())
    target = ca.SX.sym('target', 2 * m)
    Q = ca.substitute(sym.Q, s.v, v)
    parts = [sym.Phi - target[:m], Q]
    weight = [1.0] * n + ([1.0] * n if moving else []) + [STEADY_INPUT_WEIGHT] * m
    if moving:
        parts.append(ca.mtimes(sym.C, s.v) - target[m:])
        if not sym.identity_A:
            parts.append(_steady_rates(sym))
    parts.append(STEADY_REG * ca.DM(weight) * (x - x0))
    res = ca.vertcat(*parts)
    f = ca.Function('steady', [x, x0, target, sym.pvec], [res, ca.densify(ca.jacobian(res, x))])
    _STEADY[key] = (sym, f)
    return f


def _steady_rates(sym: Symbolic):
    """q'' = d(A v)/dq A v at v' = 0 (SX in q, v). For q' = A(q) v with A != I (ship,
    aircraft) Q = 0 alone leaves steady turns with the outputs momentarily straight (a
    family); the steady motion is the one with q' constant: rates of the free angles 0."""
    import casadi as ca
    qdot = ca.mtimes(sym.A, sym.s.v)
    return ca.mtimes(ca.jacobian(qdot, sym.s.q), qdot)


def consistent_point(problem: Problem, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, u) consistent with gamma and its derivatives d[0..3] at one time.

    Least squares on the derivative array of the DAE up to the third derivative of the
    servo-constraints: Phi = gamma, C v = gamma', C a + Cdot v = gamma'' with M a = Q, and
    their time derivative (unknowns q, v, u, a, u', a'), started from ``steady_state``.
    For a flat system this fixes q and v; the run-in that follows settles the rest."""
    sym = problem.sym
    n, m = problem.model.n, problem.model.m
    f = _derivative_array(sym)
    q, v, u = steady_state(problem, d[0], d[1])
    x0 = np.concatenate([q, v, u, np.zeros(n), np.zeros(m), np.zeros(n)])
    gam = np.concatenate([d[0], d[1], d[2], d[3]])
    weight = np.concatenate([np.ones(2 * n), np.full(m, STEADY_INPUT_WEIGHT), np.ones(n),
                             np.full(m, STEADY_INPUT_WEIGHT), np.ones(n)])
    reg = 1e-6

    def resid(x):
        return np.concatenate([f(x, gam, problem.p)[0].full().ravel(), reg * weight * (x - x0)])

    def jac(x):
        J = f(x, gam, problem.p)[1].full()
        return np.vstack([J, np.diag(reg * weight)])

    from scipy.optimize import least_squares   # here: its import costs 0.2-0.5 s
    sol = least_squares(resid, x0, jac=jac, method='lm', xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200)
    x = sol.x if np.all(np.isfinite(sol.x)) else x0
    return x[:n], x[n:2 * n], x[2 * n:2 * n + m]


_DERIV_ARRAYS: dict[int, Any] = {}


def _derivative_array(sym: Symbolic):
    key = id(sym)
    if key in _DERIV_ARRAYS:
        return _DERIV_ARRAYS[key][1]
    import casadi as ca
    s, n, m = sym.s, sym.model.n, sym.model.m
    u1, a1 = ca.SX.sym('u1', m), ca.SX.sym('a1', n)
    gam = ca.SX.sym('gam', 4 * m)
    qdot = ca.mtimes(sym.A, s.v)

    def ddt(expr):
        return (ca.mtimes(ca.jacobian(expr, s.q), qdot) + ca.mtimes(ca.jacobian(expr, s.v), s.a)
                + ca.mtimes(ca.jacobian(expr, s.u), u1) + ca.mtimes(ca.jacobian(expr, s.a), a1))
    acc = ca.mtimes(sym.C, s.a) + sym.Cdv
    dyn = ca.mtimes(sym.M, s.a) - sym.Q
    res = ca.vertcat(sym.Phi - gam[0:m], ca.mtimes(sym.C, s.v) - gam[m:2 * m],
                     acc - gam[2 * m:3 * m], ddt(acc) - gam[3 * m:4 * m], dyn, ddt(dyn))
    x = ca.vertcat(s.q, s.v, s.u, s.a, u1, a1)
    f = ca.Function('derivative_array', [x, gam, sym.pvec], [res, ca.densify(ca.jacobian(res, x))])
    _DERIV_ARRAYS[key] = (sym, f)
    return f


def _polish_equilibrium(problem: Problem, y, q, u, iters: int = 20):
    """Newton on the square system Q(q, 0, u) = 0, Phi(q) = y (removes the regularization)."""
    q, u, _ = _equilibrium_newton(problem, y, q, u, iters=iters, tol=1e-14)
    return q, u


def _equilibrium_newton(problem: Problem, y, q, u, *, iters: int = EQUILIBRIUM_NEWTON_ITERS,
                        tol: float = 1e-12, max_cond: float | None = None):
    """(q, u, converged): Newton on Q(q, 0, u) = 0, Phi(q) = y from (q, u), until a step is
    below ``tol`` of the size of x (least-squares steps). With ``max_cond``, strict: not
    converged (and the start returned) where the Jacobian at the start or at the root has
    cond >= max_cond (the rest is not isolated: the least squares must choose), where a
    value is not finite or within ``iters`` iterations (square solves)."""
    sym, n = problem.sym, problem.model.n
    f = _equilibrium_function(sym)
    x0 = np.concatenate([np.asarray(q, dtype=float), np.asarray(u, dtype=float)])
    target = np.concatenate([np.zeros(n), y])
    strict = max_cond is not None
    failed = (x0[:n], x0[n:], False)
    xk = x0
    for it in range(iters):
        r, J = (np.array(a.full()) for a in f(xk, problem.p))
        if strict and not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
            return failed
        if strict and it == 0 and not np.linalg.cond(J) < max_cond:
            return failed
        try:
            dx = np.linalg.solve(J, target - r.ravel()) if strict else \
                np.linalg.lstsq(J, target - r.ravel(), rcond=None)[0]
        except np.linalg.LinAlgError:
            if strict:
                return failed
            break
        xk = xk + dx
        if strict and not np.all(np.isfinite(xk)):
            return failed
        if np.max(np.abs(dx)) <= tol * (1.0 + np.max(np.abs(xk))):
            if strict and not np.linalg.cond(np.array(f(xk, problem.p)[1].full())) < max_cond:
                return failed
            return xk[:n], xk[n:], True
    return (failed if strict else (xk[:n], xk[n:], False))


_EQUILIBRIUM: dict[int, Any] = {}


def _equilibrium_function(sym: Symbolic):
    key = id(sym)
    if key not in _EQUILIBRIUM:
        import casadi as ca
        s, n = sym.s, sym.model.n
        x = ca.vertcat(s.q, s.u)
        F = ca.vertcat(ca.substitute(sym.Q, s.v, ca.DM.zeros(n)), sym.Phi)
        _EQUILIBRIUM[key] = (sym, ca.Function('eq', [x, sym.pvec], [F, ca.jacobian(F, x)]))
    return _EQUILIBRIUM[key][1]


def rest_state(problem: Problem, options: Options, t0: float, q, u) -> State:
    k, L = METHODS[options.method], problem.sym.layout
    z = np.zeros(L.nz)
    z[L.q], z[L.u] = q, u
    return State(t=t0, qh=np.tile(q, (k, 1)), vh=np.zeros((k, L.n)),
                 zp=np.tile(z, (PREDICTOR_DEPTH, 1)), npred=1)


def steady_history(problem: Problem, options: Options, t: float, q, v, u) -> State:
    k, L = METHODS[options.method], problem.sym.layout
    qdot = problem.A(q) @ v
    h = options.dt
    qh = np.array([q - j * h * qdot for j in range(k)])
    z = np.zeros(L.nz)
    z[L.q], z[L.v], z[L.u] = q, v, u
    zp = np.array([z] * PREDICTOR_DEPTH)
    for j in range(PREDICTOR_DEPTH):
        zp[j, L.q] = q - j * h * qdot
    return State(t=t, qh=qh, vh=np.tile(v, (k, 1)), zp=zp, npred=PREDICTOR_DEPTH)


@dataclass(frozen=True)
class Start:
    state: State
    z0: np.ndarray          # the solution row at t0 (q, v, u, mu, w)
    at_rest: bool
    run_in: InverseStepper | None = None


def first_motion(d: np.ndarray) -> np.ndarray | None:
    """The first derivative of gamma (order >= 1) that is not zero: where the motion goes."""
    scale = 1.0 + np.max(np.abs(d[0]))
    for row in d[1:]:
        if np.any(np.abs(row) > REST_TOL * scale):
            return row
    return None


def consistent_start(problem: Problem, traj: Trajectory, options: Options,
                     t0: float | None = None) -> Start:
    """The discrete history at t0 that continues the motion without a start-up jump."""
    t0 = traj.t0 if t0 is None else t0
    d = derivatives_at(traj, t0, JOIN_ORDER)
    L = problem.sym.layout
    direction = first_motion(d)
    if is_at_rest(traj, t0):
        q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=direction)
        state = rest_state(problem, options, t0, q, u)
        return Start(state=state, z0=state.zp[0].copy(), at_rest=True)
    leaves_rest = is_at_rest(traj, t0, 4)
    if leaves_rest:
        # leaves rest at t0: start from the equilibrium a few steps before, so that internal
        # dynamics (if any) see rest, and BDF sees the smooth continuation of the motion
        tries = [RUN_IN_REST_STEPS]
    else:
        T = max(options.run_in, RUN_IN_MIN_STEPS * options.dt)
        steps = int(math.ceil(T / options.dt - 1e-9))
        # shorter run-ins if the Taylor continuation leaves the feasible region backwards
        tries = [steps] + [s for s in (steps // 3, steps // 9) if s >= 2 * METHODS[options.method] + 2]
    for attempt, steps in enumerate(tries):
        ts = t0 - steps * options.dt
        continuation = Taylor(t0, d, t_start=ts)
        ds = derivatives_at(continuation, ts, 3)
        if leaves_rest:
            q, _, u = steady_state(problem, ds[0], np.zeros_like(ds[0]), direction=direction)
            history = rest_state(problem, options, ts, q, u)
        else:
            history = steady_history(problem, options, ts, *consistent_point(problem, ds))
        stepper = InverseStepper(problem, options, history)
        _, z, out = stepper.advance(continuation, steps, check_margins=False)
        if out.status == STATUS_OK:
            break
    else:
        raise StartError(f'no consistent start at t={t0:.6g} s: the run-in '
                         f'{stepper.message.split(":", 1)[-1].strip()}')
    stepper.state.t = t0
    z0 = z[-1].copy()
    if leaves_rest:
        # state and input at t0 are the equilibrium exactly (derivatives 1..4 vanish); the
        # run-in only gives BDF the smooth history through t0
        q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=direction)
        z0 = rest_state(problem, options, t0, q, u).zp[0].copy()
    return Start(state=stepper.state, z0=z0, at_rest=False, run_in=stepper)


class StartError(RuntimeError):
    pass


# --- the driver -------------------------------------------------------------------------

def solve(problem: Problem, traj: Trajectory, options: Options | None = None, *,
          t_end: float | None = None) -> Result:
    """Inverse simulation of ``traj`` from its start to ``t_end`` (default: its end).

    Where the motion comes to rest or leaves it (a hold in a trajectory file: the
    trajectory's ``rests()``), the solution is the static equilibrium exactly, and the
    method restarts there (``restart_state``): u' jumps at such a join, which would cost
    BDF-k its order for k steps."""
    options = options or Options()
    t0 = traj.t0
    t_end = traj.t_end if t_end is None else t_end
    steps = int(math.floor((t_end - t0) / options.dt + 1e-9))
    if steps < 1:
        raise SolveError(f'the trajectory ({t_end - t0:.6g} s) is shorter than one step '
                         f'(dt = {options.dt:g} s)')
    L = problem.sym.layout
    try:
        start = consistent_start(problem, traj, options)
    except StartError as exc:
        return _result(problem, options, 'failed', str(exc), t0, np.array([t0]),
                       np.full((1, L.nz), np.nan)[:0], np.zeros(0, int), Counters())
    if options.check_margins:
        violated = violated_margin(problem, start.z0)
        if violated is not None:
            mg, value = violated
            return _result(problem, options, 'infeasible', f'infeasible at t={t0:.6g} s: '
                           f'{mg.meaning} ({mg.name} = {value:.4g})', t0, np.array([t0]),
                           np.zeros((0, L.nz)), np.zeros(0, int), Counters())
    stepper = InverseStepper(problem, options, start.state)
    counters = stepper.counters
    times, rows, iters = [np.array([t0])], [start.z0[None]], [np.zeros(1, int)]
    done = 0
    for k, event in restarts(traj, t0, steps, options.dt) + [(steps, None)]:
        t, z, out = stepper.advance(traj, k - done)
        times.append(t[:out.steps])
        rows.append(z[:out.steps])
        iters.append(out.iters[:out.steps])
        if out.status != STATUS_OK:
            status = 'infeasible' if stepper.infeasible else 'failed'
            return _result(problem, options, status, stepper.message, stepper.t_fail,
                           np.concatenate(times), np.vstack(rows), np.concatenate(iters),
                           counters)
        done = k
        if event is not None:
            state, z_k = restart_state(problem, traj, options, t0 + k * options.dt, event)
            rows[-1][-1] = z_k
            stepper = InverseStepper(problem, options, state)
            stepper.counters = counters
    return _result(problem, options, 'success', f'solved {steps} steps', None,
                   np.concatenate(times), np.vstack(rows), np.concatenate(iters), counters)


def restarts(traj: Trajectory, t0: float, steps: int, dt: float
             ) -> list[tuple[int, tuple[str, float]]]:
    """(step, ('arrive' | 'leave', time)): the grid steps inside the trajectory's rests where
    it comes to rest (the first step at or after the arrival) or leaves it (the last step at
    or before the departure); one per step, a departure before an arrival."""
    rests = getattr(traj, 'rests', None)
    if rests is None:
        return []
    out: dict[int, tuple[str, float]] = {}
    for ta, tb in rests():
        # (an end at infinity: a rest that has no arrival or no departure)
        ka = int(math.ceil((ta - t0) / dt - 1e-9)) if math.isfinite(ta) else -1
        kb = int(math.floor((tb - t0) / dt + 1e-9)) if math.isfinite(tb) else steps
        if kb < ka:
            continue                # no step inside the rest
        if 0 < ka < steps:
            out.setdefault(ka, ('arrive', ta))
        if 0 < kb < steps:
            out[kb] = ('leave', tb)
    return sorted(out.items())


def restart_state(problem: Problem, traj: Trajectory, options: Options, t_k: float,
                  event: tuple[str, float]) -> tuple[State, np.ndarray]:
    """The history at the grid time t_k inside a rest, and the solution row there (the
    static equilibrium): at rest behind it after an arrival; before a departure at t_b,
    the run-in along the Taylor continuation of the motion that follows (as at a start
    that leaves rest)."""
    kind, t_b = event
    d = derivatives_at(traj, t_b, JOIN_ORDER, side=1)     # the motion's side of the join
    q, _, u = steady_state(problem, d[0], np.zeros_like(d[0]), direction=first_motion(d))
    rest = rest_state(problem, options, t_k, q, u)
    if kind == 'arrive':
        return rest, rest.zp[0].copy()
    steps = RUN_IN_REST_STEPS
    ts = t_k - steps * options.dt
    continuation = Taylor(t_b, d, t_start=ts)
    ds = derivatives_at(continuation, ts, 0)
    qs, _, us = steady_state(problem, ds[0], np.zeros_like(ds[0]), direction=first_motion(d))
    run_in = InverseStepper(problem, options, rest_state(problem, options, ts, qs, us))
    _, _, out = run_in.advance(continuation, steps, check_margins=False)
    if out.status != STATUS_OK:         # keep the plain rest history
        return rest, rest.zp[0].copy()
    run_in.state.t = t_k
    return run_in.state, rest.zp[0].copy()


def _result(problem, options, status, message, t_fail, t, rows, iters, counters) -> Result:
    L = problem.sym.layout
    rows = rows.reshape(-1, L.nz)
    return Result(status=status, message=message, t_fail=t_fail, t=t[:len(rows)],
                  q=rows[:, L.q], v=rows[:, L.v], u=rows[:, L.u], mu=rows[:, L.mu],
                  a=rows[:, L.w], iterations=iters, counters=counters,
                  method=options.method, dt=options.dt)
