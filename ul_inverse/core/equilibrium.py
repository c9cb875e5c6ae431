"""Consistent states at one time: the static equilibrium, the quasi-steady state of a
motion, and the point consistent with gamma and its derivatives (doc/method.md).

``steady_state`` solves Q(q, 0, u) = 0, Phi(q) = gamma at rest (Newton on the square
system where it is regular, least squares towards the model's nominal guess where it is
not) and Phi(q) = gamma, C v = gamma', Q(q, v, u) = 0 in motion; ``consistent_point``
solves the derivative array of the DAE up to the third derivative of the
servo-constraints. The CasADi functions of each are built once per model (cached by the
id of its ``Symbolic``).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .problem import Problem
from .symbolic import Symbolic

STEADY_INPUT_WEIGHT = 1e-9   # steady_state: weight of u in the regularization (q, v: 1)
STEADY_REG = 1e-6       # steady_state: weight of the pull towards the nominal guess
EQUILIBRIUM_COND = 1e10  # rest: Newton from the nominal guess is taken where cond(J) is below
EQUILIBRIUM_NEWTON_ITERS = 20   # ... and it converges within this many iterations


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
