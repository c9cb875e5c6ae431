"""Baseline (a): the paper's step (5.3) as a reader of the paper writes it.

numpy throughout: unknowns y = [q, v, u] at t_{n+1}, the residual of the D-projection form
with D by coordinate partitioning (Wehage & Haug), a forward-difference Jacobian, numpy's
solve, Newton stopped on the step. M, Q, Phi, C and Cdot v come from the model's numeric
functions (one call each per residual evaluation), as a hand-written model would provide.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import qr

FD_STEP = 1e-7


class FiniteDifferenceEuler:
    def __init__(self, problem, dt: float):
        self.pr, self.h = problem, dt
        self.n, self.m = problem.model.n, problem.model.m
        self.residual_evaluations = 0

    def residual(self, y, q_prev, v_prev, gam, gamdd):
        n, m, h, pr = self.n, self.m, self.h, self.pr
        q, v, u = y[:n], y[n:2 * n], y[2 * n:]
        self.residual_evaluations += 1
        M, Q, C = pr.M(q), pr.Q(q, v, u), pr.C(q)
        _, _, piv = qr(C, pivoting=True)
        dep, ind = np.sort(piv[:m]), np.sort(piv[m:])
        D = np.zeros((n, n - m))
        D[ind, np.arange(n - m)] = 1.0
        D[dep] = -np.linalg.solve(C[:, dep], C[:, ind])
        xi = gamdd - pr.sym.f_Cdv(q, v, pr.p).full().ravel()
        return np.concatenate([
            (q - q_prev) / h - pr.A(q) @ v,
            D.T @ (M @ (v - v_prev) / h - Q),
            xi - C @ np.linalg.solve(M, Q),
            (pr.Phi(q) - gam) / h ** 2,
        ])

    def step(self, y, q_prev, v_prev, gam, gamdd, max_iter=20):
        for it in range(1, max_iter + 1):
            r = self.residual(y, q_prev, v_prev, gam, gamdd)
            J = np.empty((len(y), len(y)))
            for j in range(len(y)):
                yj = y.copy()
                dy = FD_STEP * max(1.0, abs(y[j]))
                yj[j] += dy
                J[:, j] = (self.residual(yj, q_prev, v_prev, gam, gamdd) - r) / dy
            delta = np.linalg.solve(J, -r)
            y = y + delta
            if np.max(np.abs(delta[:self.n])) < 1e-10:
                return y, it
        return y, max_iter
