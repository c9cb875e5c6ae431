"""The Python twin of the compiled window kernel (kernel_driver.c:ul_window): the same
algorithm and the same outputs over CasADi's virtual machine, about 30x slower.

It runs where there is no C compiler (or with UL_INVERSE_NO_COMPILE=1), and the tests
check the compiled kernel against it. Per step: the BDF context (alpha_0 / h, the history
terms -sum_j alpha_j q_{n+1-j} / h and -sum_j alpha_j v_{n+1-j} / h, gamma, gamma'', 1/h^2),
the polynomial predictor from the last ``PREDICTOR_DEPTH`` solutions, then chord Newton
(one Jacobian and LU at the predictor; redone by full Newton where it does not contract
faster than ``THETA_MAX``) or full Newton, and the feasibility margins of the solution.
"""
from __future__ import annotations

import numpy as np

from .kernel import (CHORD_REDUCED, NEWTON, PREDICTOR_DEPTH, QV_FLOOR, STALL, STATUS_MARGIN,
                     STATUS_NEWTON, STATUS_NONFINITE, STATUS_OK, STATUS_SINGULAR, THETA_MAX)
from .symbolic import Symbolic


class _Twin:
    """The pieces of kernel_driver.c (solver_t, jacobian, newton_full, newton_chord); the LU
    is LAPACK's (partial pivoting, as the driver's), for every variant."""

    def __init__(self, sym: Symbolic, f_r, p, ascale, rtol, atol):
        from scipy.linalg import lu_factor, lu_solve
        self.lu_factor, self.lu_solve = lu_factor, lu_solve
        self.f, self.f_r, self.p = sym.f_step, f_r, p
        self.n = sym.layout.n
        self.ascale, self.rtol, self.atol = ascale, rtol, atol
        self.lu = None
        self.evals = self.jevals = 0
        self.reduced = False     # chord: v eliminated (kernel_driver.c, UL_CHORD_REDUCED)
        self.Jxv = None
        self.a = 0.0

    def solve(self, r):
        if not self.reduced:
            return self.lu_solve(self.lu, r, check_finite=False)
        n = self.n      # dv = R_kin + a dq; (J_xq + a J_xv) dq + J_xy' dy' = R_x - J_xv R_kin
        y = self.lu_solve(self.lu, r[n:] - self.Jxv @ r[:n], check_finite=False)
        return np.concatenate([y[:n], r[:n] + self.a * y[:n], y[n:]])

    def increment(self, z, dz):
        z += dz
        err = np.abs(dz) / (self.atol * self.ascale + self.rtol * np.abs(z))
        err_qv, err_rest = np.max(err[:2 * self.n]), np.max(err[2 * self.n:])
        ok = np.isfinite(err_qv) and np.isfinite(err_rest)
        return (STATUS_OK if ok else STATUS_NONFINITE), err_qv, err_rest

    def jacobian(self, z, ctx):
        """(status, -residual); the LU of the Jacobian at z in self.lu."""
        r, J = self.f(z, ctx, self.p)
        r, J = -r.full().ravel(), J.full()
        self.evals += 1
        self.jevals += 1
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            return STATUS_NONFINITE, r
        if self.reduced:
            n, self.a = self.n, float(ctx[0])
            self.Jxv = J[n:, n:2 * n].copy()
            J = np.hstack([J[n:, :n] + self.a * self.Jxv, J[n:, 2 * n:]])
        lu = self.lu_factor(J, check_finite=False)
        if not np.all(np.diag(lu[0]) != 0.0):     # a zero pivot: a zero column below it
            return STATUS_SINGULAR, r
        self.lu = lu
        return STATUS_OK, r

    def newton_full(self, z, ctx, max_iter):
        self.reduced = False
        it, converged, status, prev_rest = 0, False, STATUS_OK, np.inf
        while not converged:
            if it >= max_iter:
                status = STATUS_NEWTON
                break
            it += 1
            status, r = self.jacobian(z, ctx)
            if status != STATUS_OK:
                break
            status, err_qv, err_rest = self.increment(z, self.solve(r))
            if status != STATUS_OK:
                break
            # u, mu, w converged, or stalled at their rounding floor once q and v have converged
            converged = err_qv <= 1.0 and (err_rest <= 1.0 or
                                           (it >= 2 and err_rest > STALL * prev_rest))
            prev_rest = err_rest
        return status, it

    def newton_chord(self, z, ctx, max_iter, reduced=False):
        """One Jacobian (at z): (converged, iterations)."""
        self.reduced = reduced
        it, converged = 0, False
        prev_qv = prev_rest = np.inf
        while not converged:
            if it >= max_iter:
                break
            it += 1
            if it == 1:
                status, r = self.jacobian(z, ctx)
                if status != STATUS_OK:
                    break
            else:
                r = -self.f_r(z, ctx, self.p).full().ravel()
                self.evals += 1
                if not np.all(np.isfinite(r)):
                    break
            status, err_qv, err_rest = self.increment(z, self.solve(r))
            if status != STATUS_OK:
                break
            if it >= 2 and prev_qv > QV_FLOOR and err_qv > THETA_MAX * prev_qv:
                break
            # the test of newton_full
            converged = err_qv <= 1.0 and (err_rest <= 1.0 or
                                           (it >= 2 and err_rest > STALL * prev_rest))
            prev_qv, prev_rest = err_qv, err_rest
        return converged, it


def window_python(sym: Symbolic, f_r, N, k, alpha, h, p, gam, gamdd, qh, vh, zp, npred, rtol,
                   atol, max_iter, check_margins, newton, zout, gout, iters, info) -> None:
    """The Python twin of kernel_driver.c:ul_window (same algorithm, same outputs)."""
    L = sym.layout
    n, m = L.n, L.m
    fg = sym.f_step_margins
    ascale = np.concatenate([np.ones(n), np.full(n, 1 / h), np.full(L.nz - 2 * n, 1 / h ** 2)])
    s = _Twin(sym, f_r, p, ascale, rtol, atol)
    status, total, step, redone = STATUS_OK, 0, 0, 0
    info[2] = -1
    for step in range(N):
        ctx = np.empty(L.nctx)
        ctx[0] = alpha[0] / h
        ctx[1:1 + n] = -(alpha[1:k + 1] @ qh[:k]) / h
        ctx[1 + n:1 + 2 * n] = -(alpha[1:k + 1] @ vh[:k]) / h
        ctx[1 + 2 * n:1 + 2 * n + m] = gam[step]
        ctx[1 + 2 * n + m:1 + 2 * n + 2 * m] = gamdd[step]
        ctx[-1] = 1.0 / (h * h)
        z0 = _predict(zp, npred)
        z = z0.copy()
        if newton in (NEWTON['chord'], CHORD_REDUCED):
            ok, it = s.newton_chord(z, ctx, max_iter, reduced=newton == CHORD_REDUCED)
            if not ok:               # redo the step by full Newton, from the predictor
                redone += 1
                z = z0.copy()
                status, it_full = s.newton_full(z, ctx, max_iter)
                it += it_full
        else:
            status, it = s.newton_full(z, ctx, max_iter)
        total += it
        iters[step] = it
        zout[step] = z
        if status != STATUS_OK:
            break
        if check_margins:
            gout[step] = fg(z, p).full().ravel()
            bad = np.flatnonzero(~(gout[step] > 0.0))
            if bad.size:
                status, info[2] = STATUS_MARGIN, int(bad[0])
                break
        qh[1:] = qh[:-1].copy()
        qh[0] = z[L.q]
        vh[1:] = vh[:-1].copy()
        vh[0] = z[L.v]
        zp[1:] = zp[:-1].copy()
        zp[0] = z
        npred = min(npred + 1, PREDICTOR_DEPTH)
    else:
        step = N
    info[0] = N if status == STATUS_OK else step
    info[1], info[3], info[4], info[5], info[6] = status, s.evals, total, s.jevals, redone


def _predict(zp: np.ndarray, npred: int) -> np.ndarray:
    if npred >= 3:
        return 3.0 * zp[0] - 3.0 * zp[1] + zp[2]
    if npred == 2:
        return 2.0 * zp[0] - zp[1]
    return zp[0].copy()
