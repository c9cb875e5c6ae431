"""Everything the solver needs, derived once from a model's expressions.

From M, Q, Phi, A (see ``model.py``) this builds, with CasADi's automatic differentiation:

* C = Phi_q A (m x n), Cdot v = d(C v)/dq . A v, B^T = dQ/du (n x m);
* the step residual of the index-3 DAE (paper eq. 5.2/5.3) in multiplier form and its exact
  Jacobian (``step_function``), and the same in the paper's D-projection form for a given
  coordinate partition (``projection_step_function``);
* numeric functions for analysis, the consistent start and forward simulation.

The step residual, for unknowns z = [q, v, u, mu, w] at t_{n+1} (all at t_{n+1}):

    kin  A(q) v - (a q - r_q)                 = 0    (n)   q' = A v
    dyn  M (a v - r_v) - Q - C^T mu           = 0    (n)   D^T (M v' - Q) = 0
    acc  M w - Q                              = 0    (n)   w = M^-1 Q
    b    C w + Cdot v - gamma''               = 0    (m)   xi - C M^-1 Q = 0
    c    (Phi - gamma) / h^2                  = 0    (m)   servo-constraints, scaled

where q' ~ a q - r_q and v' ~ a v - r_v are the BDF formulas (a = alpha_0 / h). ``dyn`` is
equivalent to D^T (M v' - Q) = 0 for any full-rank D with C D = 0, because the null space
of D^T is the range of C^T; ``test_forms_agree`` checks it against the D-projection form.
The constraint rows are scaled by 1/h^2 (index-3 practice: u reaches q only through h^2).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import casadi as ca
import numpy as np

from .model import Model, ModelError

PERIODIC_SEED = 20080101   # random states of the periodicity test (fixed: reproducible)
PERIODIC_TOL = 1e-9        # relative change below this: unchanged by a whole turn


@dataclass(frozen=True)
class Layout:
    """Offsets of the blocks of z = [q, v, u, mu, w] and of ctx."""
    n: int
    m: int

    @property
    def nz(self) -> int:
        return 3 * self.n + 2 * self.m

    @property
    def q(self) -> slice:
        return slice(0, self.n)

    @property
    def v(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def u(self) -> slice:
        return slice(2 * self.n, 2 * self.n + self.m)

    @property
    def mu(self) -> slice:
        return slice(2 * self.n + self.m, 2 * self.n + 2 * self.m)

    @property
    def w(self) -> slice:
        return slice(2 * self.n + 2 * self.m, 3 * self.n + 2 * self.m)

    @property
    def nctx(self) -> int:
        # a, r_q (n), r_v (n), gamma (m), gamma'' (m), 1/h^2
        return 2 + 2 * self.n + 2 * self.m


class Symbolic:
    """The derived expressions and CasADi functions of one model (structure only: the
    parameter values are an input of every function, so one build serves all of them)."""

    def __init__(self, model: Model):
        self.model = model
        s, pvec = model.symbols()
        self.s, self.pvec = s, pvec
        eq = model.equations(s)
        n, m = model.n, model.m
        self.M = ca.SX(eq.M)
        self.Q = ca.SX(eq.Q)
        self.Phi = ca.SX(eq.Phi)
        self.A = ca.SX.eye(n) if eq.A is None else ca.SX(eq.A)
        self.identity_A = eq.A is None
        _check_shape('M', self.M, (n, n))
        _check_shape('Q', self.Q, (n, 1))
        _check_shape('Phi', self.Phi, (m, 1))
        _check_shape('A', self.A, (n, n))
        self.margins = eq.margins
        self.C = ca.mtimes(ca.jacobian(self.Phi, s.q), self.A)
        self.Cdv = ca.mtimes(ca.jacobian(ca.mtimes(self.C, s.v), s.q), ca.mtimes(self.A, s.v))
        self.Bt = ca.jacobian(self.Q, s.u)
        self.layout = Layout(n, m)
        for name, expr in (('Phi', self.Phi),):
            for i in range(m):
                if not ca.depends_on(expr[i], s.q):
                    raise ModelError(f'{model.name}: output {model.output_names[i]!r} '
                                     'depends on no coordinate')

    @cached_property
    def periodic(self) -> tuple[int, ...]:
        """Coordinates the equations are 2 pi-periodic in (angles): M, Q, Phi and A are
        unchanged when one of them turns by 2 pi, at random states (default parameters)."""
        model, s = self.model, self.s
        f = ca.Function('all', [s.q, s.v, s.u, self.pvec],
                        [ca.vertcat(ca.vec(self.M), self.Q, self.Phi, ca.vec(self.A))])
        try:
            p = model.parameter_vector(model.parameter_values())
        except ModelError:
            return ()
        rng = np.random.default_rng(PERIODIC_SEED)
        states = [(rng.uniform(-1, 1, model.n) + 0.5, rng.uniform(-1, 1, model.n),
                   rng.uniform(-1, 1, model.m)) for _ in range(3)]
        found = []
        for i in range(model.n):
            turn = np.zeros(model.n)
            turn[i] = 2 * np.pi
            same = True
            for q, v, u in states:
                a = np.asarray(f(q, v, u, p)).ravel()
                b = np.asarray(f(q + turn, v, u, p)).ravel()
                if not (np.all(np.isfinite(a)) and
                        np.max(np.abs(a - b)) <= PERIODIC_TOL * (1.0 + np.max(np.abs(a)))):
                    same = False
                    break
            if same:
                found.append(i)
        return tuple(found)

    # --- numeric functions -------------------------------------------------------------
    @cached_property
    def f_M(self) -> ca.Function:
        return ca.Function('M', [self.s.q, self.pvec], [self.M])

    @cached_property
    def f_Q(self) -> ca.Function:
        return ca.Function('Q', [self.s.q, self.s.v, self.s.u, self.pvec], [self.Q])

    @cached_property
    def f_Phi(self) -> ca.Function:
        return ca.Function('Phi', [self.s.q, self.pvec], [self.Phi])

    @cached_property
    def f_A(self) -> ca.Function:
        return ca.Function('A', [self.s.q, self.pvec], [self.A])

    @cached_property
    def f_C(self) -> ca.Function:
        return ca.Function('C', [self.s.q, self.pvec], [self.C])

    @cached_property
    def f_Cdv(self) -> ca.Function:
        return ca.Function('Cdv', [self.s.q, self.s.v, self.pvec], [self.Cdv])

    @cached_property
    def f_Bt(self) -> ca.Function:
        return ca.Function('Bt', [self.s.q, self.s.v, self.s.u, self.pvec], [self.Bt])

    @cached_property
    def f_margins(self) -> ca.Function:
        s = self.s
        exprs = [mg.expr for mg in self.margins] or [ca.SX(1.0)]
        return ca.Function('margins', [s.q, s.v, s.u, s.a, self.pvec], [ca.vertcat(*exprs)])

    @cached_property
    def f_forward(self) -> ca.Function:
        """(q, v, u, p) -> (q', v') = (A v, M^-1 Q): the forward dynamics."""
        s = self.s
        return ca.Function('forward', [s.q, s.v, s.u, self.pvec],
                           [ca.mtimes(self.A, s.v), ca.solve(self.M, self.Q)])

    @cached_property
    def f_forward_jac(self) -> ca.Function:
        """(x = [q, v], u, p) -> (d rhs/dx, d rhs/du) of the forward dynamics."""
        s = self.s
        x = ca.vertcat(s.q, s.v)
        rhs = ca.vertcat(ca.mtimes(self.A, s.v), ca.solve(self.M, self.Q))
        return ca.Function('forward_jac', [x, s.u, self.pvec],
                           [ca.densify(ca.jacobian(rhs, x)), ca.densify(ca.jacobian(rhs, s.u))])

    # --- the step of the index-3 DAE ------------------------------------------------------
    def step_expressions(self) -> tuple[Any, Any, Any, Any]:
        """z, ctx, residual(z, ctx, p) and its dense Jacobian, as SX."""
        L, s = self.layout, self.s
        n, m = L.n, L.m
        z = ca.SX.sym('z', L.nz)
        ctx = ca.SX.sym('ctx', L.nctx)
        q, v, u, mu, w = z[L.q], z[L.v], z[L.u], z[L.mu], z[L.w]
        a = ctx[0]
        r_q, r_v = ctx[1:1 + n], ctx[1 + n:1 + 2 * n]
        gam, gamdd = ctx[1 + 2 * n:1 + 2 * n + m], ctx[1 + 2 * n + m:1 + 2 * n + 2 * m]
        inv_h2 = ctx[1 + 2 * n + 2 * m]
        subs_from = [s.q, s.v, s.u]
        subs_to = [q, v, u]
        M, Q, Phi, A, C, Cdv = ca.substitute([self.M, self.Q, self.Phi, self.A, self.C, self.Cdv],
                                             subs_from, subs_to)
        res = ca.vertcat(
            ca.mtimes(A, v) - (a * q - r_q),
            ca.mtimes(M, a * v - r_v) - Q - ca.mtimes(C.T, mu),
            ca.mtimes(M, w) - Q,
            ca.mtimes(C, w) + Cdv - gamdd,
            (Phi - gam) * inv_h2,
        )
        jac = ca.densify(ca.jacobian(res, z))
        return z, ctx, res, jac

    @cached_property
    def f_step(self) -> ca.Function:
        z, ctx, res, jac = self.step_expressions()
        return ca.Function('ulk_rj', [z, ctx, self.pvec], [res, jac])

    @cached_property
    def f_step_margins(self) -> ca.Function:
        L, s = self.layout, self.s
        z = ca.SX.sym('z', L.nz)
        exprs = [mg.expr for mg in self.margins] or [ca.SX(1.0)]
        g = ca.substitute([ca.vertcat(*exprs)], [s.q, s.v, s.u, s.a],
                          [z[L.q], z[L.v], z[L.u], z[L.w]])[0]
        return ca.Function('ulk_g', [z, self.pvec], [g])

    def projection_step_function(self, independent: Sequence[int]) -> ca.Function:
        """The paper's form (5.3) for unknowns y = [q, v, u] with D by coordinate
        partitioning: C = [U | W] with W the columns not in ``independent``,
        D = P [I; -W^-1 U] (Wehage & Haug 1982). Residual rows:
        kin (n), D^T (M v' - Q) (k), xi - C M^-1 Q (m), (Phi - gamma)/h^2 (m)."""
        L, s = self.layout, self.s
        n, m = L.n, L.m
        dep = [i for i in range(n) if i not in independent]
        y = ca.SX.sym('y', 2 * n + m)
        ctx = ca.SX.sym('ctx', L.nctx)
        q, v, u = y[0:n], y[n:2 * n], y[2 * n:2 * n + m]
        a = ctx[0]
        r_q, r_v = ctx[1:1 + n], ctx[1 + n:1 + 2 * n]
        gam, gamdd = ctx[1 + 2 * n:1 + 2 * n + m], ctx[1 + 2 * n + m:1 + 2 * n + 2 * m]
        inv_h2 = ctx[1 + 2 * n + 2 * m]
        M, Q, Phi, A, C, Cdv = ca.substitute([self.M, self.Q, self.Phi, self.A, self.C, self.Cdv],
                                             [s.q, s.v, s.u], [q, v, u])
        U = C[:, list(independent)]
        W = C[:, dep]
        D = ca.SX.zeros(n, n - m)
        WinvU = ca.solve(W, U)
        for col in range(n - m):
            D[independent[col], col] = 1
            for r, i in enumerate(dep):
                D[i, col] = -WinvU[r, col]
        xi = gamdd - Cdv
        res = ca.vertcat(
            ca.mtimes(A, v) - (a * q - r_q),
            ca.mtimes(D.T, ca.mtimes(M, a * v - r_v) - Q),
            xi - ca.mtimes(C, ca.solve(M, Q)),
            (Phi - gam) * inv_h2,
        )
        return ca.Function('proj', [y, ctx, self.pvec], [res, ca.densify(ca.jacobian(res, y))])


def _check_shape(name: str, expr: Any, shape: tuple[int, int]) -> None:
    if expr.shape != shape:
        raise ModelError(f'model expression {name} has shape {expr.shape}, expected {shape}')


_CACHE: dict[int, Symbolic] = {}


def symbolic(model: Model) -> Symbolic:
    """The (cached) derived expressions of ``model``."""
    key = id(model)
    if key not in _CACHE:
        _CACHE[key] = Symbolic(model)
    return _CACHE[key]


def numeric(f: ca.Function, *args: Any) -> np.ndarray:
    out = f(*args)
    return np.array(out.full() if hasattr(out, 'full') else out, dtype=float)


def numeric_rows(f: ca.Function, rows: Any, *args: Any) -> np.ndarray:
    """``f`` (a column in, a column out) of each row of ``rows`` (N, n) -> (N, k), in one
    call: CasADi maps a function over the columns of an input given more of them (60x
    faster than a call per row at N = 400); ``args``, the other inputs, are the same for
    all rows."""
    n, k = f.size1_in(0), f.size1_out(0)
    rows = np.asarray(rows, dtype=float).reshape(-1, n)
    if not len(rows):
        return np.zeros((0, k))
    return numeric(f, rows.T, *args).T.reshape(len(rows), k)
