"""The paper's own form of the step (eq. 5.3): D-projection with coordinate partitioning.

Unknowns y = [q, v, u]; D = P [I; -W^-1 U] from the split C = [U | W] (Wehage & Haug 1982),
the columns of W chosen by QR with column pivoting on C, and chosen again when W becomes
ill-conditioned (cond(W) > COND_REPARTITION). Newton with the exact Jacobian of the
residual for the current partition (CasADi AD; one function per partition, cached).

This is the reference the compiled multiplier form (symbolic.py) is tested against: both
give the same discrete solution, since null(D^T) = range(C^T). It runs in Python over
CasADi's virtual machine: use it for checks, not for speed.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import qr

from .kernel import BDF_ALPHA, STATUS_TEXT
from .problem import Problem
from .solver import Result, _result
from .start import consistent_start
from .stepper import METHODS, Counters, Options, SolveError
from .trajectory import Trajectory

COND_REPARTITION = 1e4   # choose W again when its condition number exceeds this


def choose_partition(C: np.ndarray) -> tuple[int, ...]:
    """Independent coordinates: those left out of the m best-conditioned columns of C."""
    m, n = C.shape
    _, _, piv = qr(C, pivoting=True)
    dependent = set(int(i) for i in piv[:m])
    return tuple(i for i in range(n) if i not in dependent)


def _cond_W(C: np.ndarray, independent: tuple[int, ...]) -> float:
    dep = [i for i in range(C.shape[1]) if i not in independent]
    return float(np.linalg.cond(C[:, dep]))


def solve_projection(problem: Problem, traj: Trajectory, options: Options | None = None
                     ) -> tuple[Result, list[tuple[float, tuple[int, ...]]]]:
    """(result, partitions used as (time, independent coordinates))."""
    options = options or Options()
    sym, L = problem.sym, problem.sym.layout
    n, m = L.n, L.m
    k = METHODS[options.method]
    alpha = np.asarray(BDF_ALPHA[k])
    h = options.dt
    steps = int(np.floor((traj.t_end - traj.t0) / h + 1e-9))
    if steps < 1:
        raise SolveError('the trajectory is shorter than one step')
    start = consistent_start(problem, traj, options)
    qh, vh = start.state.qh.copy(), start.state.vh.copy()
    z0 = start.z0
    y = np.concatenate([z0[L.q], z0[L.v], z0[L.u]])
    rows = [z0]
    iters = [0]
    counters = Counters()
    independent = choose_partition(problem.C(y[:n]))
    partitions = [(traj.t0, independent)]
    functions = {}
    ascale = np.concatenate([np.ones(n), np.full(n, 1 / h), np.full(m, 1 / h ** 2)])
    for i in range(1, steps + 1):
        t = traj.t0 + i * h
        C_now = problem.C(y[:n])
        if _cond_W(C_now, independent) > COND_REPARTITION:
            independent = choose_partition(C_now)
            partitions.append((t, independent))
        f = functions.get(independent)
        if f is None:
            f = functions[independent] = sym.projection_step_function(independent)
        ctx = np.concatenate([[alpha[0] / h], -(alpha[1:] @ qh) / h, -(alpha[1:] @ vh) / h,
                              traj.derivative(np.array([t]), 0)[0],
                              traj.derivative(np.array([t]), 2)[0], [1 / h ** 2]])
        yk, it = _newton(f, y, ctx, problem.p, options, ascale, counters)
        if yk is None:
            res = _result(problem, options, 'failed', f'failed at t={t:.6g} s: '
                          f'{STATUS_TEXT[1]}', t, np.array([traj.t0 + j * h for j in range(i)]),
                          np.array(rows), np.array(iters), counters)
            return res, partitions
        counters.steps += 1
        counters.newton_iterations += it
        y = yk
        qh = np.vstack([y[:n], qh[:-1]])
        vh = np.vstack([y[n:2 * n], vh[:-1]])
        z = np.zeros(L.nz)
        z[L.q], z[L.v], z[L.u] = y[:n], y[n:2 * n], y[2 * n:]
        z[L.w] = problem.accel(y[:n], y[n:2 * n], y[2 * n:])
        rows.append(z)
        iters.append(it)
    times = traj.t0 + h * np.arange(steps + 1)
    return _result(problem, options, 'success', f'solved {steps} steps', None, times,
                   np.array(rows), np.array(iters), counters), partitions


def _newton(f, y: np.ndarray, ctx: np.ndarray, p, options: Options, ascale: np.ndarray,
            counters: Counters) -> tuple[np.ndarray | None, int]:
    """Newton on the projected step from ``y``: (solution, iterations), (None, max_iter) when
    the update does not fall within the tolerances (``ascale``: the unknowns' scale)."""
    yk = y.copy()
    for it in range(1, options.max_iter + 1):
        r, J = (a.full() for a in f(yk, ctx, p))
        counters.residual_evaluations += 1
        counters.jacobian_evaluations += 1
        dy = np.linalg.solve(J, -r.ravel())
        yk = yk + dy
        if np.max(np.abs(dy) / (options.atol * ascale + options.rtol * np.abs(yk))) <= 1:
            return yk, it
    return None, options.max_iter
