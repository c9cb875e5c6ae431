"""Desired outputs gamma(t): from samples, rest-to-rest moves, and smooth joins.

Every trajectory answers ``derivative(t, order)`` for order 0..4 (arrays (len(t), m)), so
the solver gets gamma and gamma'' and the consistent start gets up to gamma''''.

* ``Sampled``: quintic Hermite per interval when velocities and accelerations are given
  (C2 at the samples), else an interpolating quintic B-spline (C4) through the samples.
* ``RestToRest``: y0 -> y1 in time T with the degree-9 polynomial whose derivatives 1..4
  vanish at both ends (smooth to the 4th derivative).
* ``Join``: a degree-9 Hermite bridge on [ta, tb] that matches derivatives 0..4 of one
  trajectory at ta and of another at tb (C4 joins: run-in, goal splices).
* ``Piecewise``: trajectories one after another in time.
Outside its interval a trajectory holds its end value (derivatives 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

MAX_ORDER = 4


class Trajectory(Protocol):
    t0: float
    t_end: float
    m: int

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray: ...


def evaluate(traj: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    return traj.derivative(t, 0), traj.derivative(t, 1), traj.derivative(t, 2)


def derivatives_at(traj: Trajectory, t: float, upto: int = MAX_ORDER) -> np.ndarray:
    """(upto + 1, m): gamma, gamma', ... at the single time t."""
    return np.vstack([traj.derivative(np.array([t]), k)[0] for k in range(upto + 1)])


class _Poly:
    """A vector polynomial trajectory held at its ends outside [t0, t_end]."""

    def __init__(self, pp: PPoly, t0: float, t_end: float, m: int):
        self.pp, self.t0, self.t_end, self.m = pp, float(t0), float(t_end), m
        self._derivs = [pp] + [pp.derivative(k) for k in range(1, MAX_ORDER + 1)]

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, self.t0, self.t_end)
        out = np.asarray(self._derivs[order](tc)).reshape(len(t), self.m)
        if order > 0:
            out[(t < self.t0) | (t > self.t_end)] = 0.0
        return out


def hermite_quintic(t: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> PPoly:
    """Piecewise quintic with given values, slopes and curvatures at the samples."""
    h = np.diff(t)[:, None]
    c0, c1, c2 = y[:-1], yd[:-1], ydd[:-1] / 2
    R0 = y[1:] - (c0 + c1 * h + c2 * h ** 2)
    R1 = yd[1:] - (c1 + 2 * c2 * h)
    R2 = ydd[1:] - 2 * c2
    c3 = (20 * R0 - 8 * R1 * h + R2 * h ** 2) / (2 * h ** 3)
    c4 = (-30 * R0 + 14 * R1 * h - 2 * R2 * h ** 2) / (2 * h ** 4)
    c5 = (12 * R0 - 6 * R1 * h + R2 * h ** 2) / (2 * h ** 5)
    return PPoly(np.stack([c5, c4, c3, c2, c1, c0]), t)


class Sampled(_Poly):
    def __init__(self, t: Sequence[float], y: np.ndarray, yd: np.ndarray | None = None,
                 ydd: np.ndarray | None = None):
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        if len(t) < 2:
            raise ValueError('a trajectory needs at least two samples')
        if not np.all(np.diff(t) > 0):
            raise ValueError('trajectory times must be strictly increasing')
        if yd is not None and ydd is not None:
            pp = hermite_quintic(t, y, np.reshape(yd, y.shape), np.reshape(ydd, y.shape))
        elif yd is not None:
            # slopes only: quintic Hermite with curvatures from a C1 fit of the slopes
            yd = np.reshape(yd, y.shape)
            ydd = np.gradient(yd, t, axis=0, edge_order=2 if len(t) > 2 else 1)
            pp = hermite_quintic(t, y, yd, ydd)
        else:
            k = min(5, len(t) - 1)
            if k % 2 == 0:
                k -= 1    # odd degrees interpolate with symmetric end conditions
            pp = PPoly.from_spline(make_interp_spline(t, y, k=k))
        super().__init__(pp, t[0], t[-1], y.shape[1])


def _smoothstep9(n_derivs: int = MAX_ORDER) -> np.ndarray:
    # s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9, highest power first
    return np.array([70.0, -315.0, 540.0, -420.0, 126.0, 0, 0, 0, 0, 0])


class RestToRest(_Poly):
    def __init__(self, y0: Sequence[float], y1: Sequence[float], t0: float, duration: float):
        if not duration > 0:
            raise ValueError(f'duration must be > 0, got {duration}')
        y0, y1 = np.asarray(y0, float), np.asarray(y1, float)
        s = _smoothstep9()
        T = float(duration)
        scale = T ** -np.arange(9, -1, -1.0)          # tau = (t - t0) / T
        c = (s * scale)[:, None, None] * (y1 - y0)[None, None, :]
        c[-1, 0, :] += y0
        super().__init__(PPoly(c, np.array([t0, t0 + T])), t0, t0 + T, len(y0))


class Join(_Poly):
    """Degree-9 bridge on [ta, tb]: derivatives 0..4 equal ``da`` at ta and ``db`` at tb."""

    def __init__(self, ta: float, da: np.ndarray, tb: float, db: np.ndarray):
        T = tb - ta
        if not T > 0:
            raise ValueError('a join needs tb > ta')
        da, db = np.asarray(da, float), np.asarray(db, float)
        m = da.shape[1]
        A = np.zeros((10, 10))
        for k in range(5):            # rows: derivative k at x = 0 and at x = T
            for j in range(k, 10):
                coef = math.factorial(j) / math.factorial(j - k)
                A[k, j] = coef if j == k else 0.0
                A[5 + k, j] = coef * T ** (j - k)
        rhs = np.vstack([da[:5], db[:5]])
        coeffs = np.linalg.solve(A, rhs)        # ascending powers, (10, m)
        c = coeffs[::-1][:, None, :]
        super().__init__(PPoly(c, np.array([ta, tb])), ta, tb, m)


@dataclass
class Piecewise:
    """Trajectories in sequence: pieces[i] is used on [starts[i], starts[i+1])."""
    pieces: list
    starts: list

    @property
    def t0(self) -> float:
        return self.starts[0]

    @property
    def t_end(self) -> float:
        return self.pieces[-1].t_end

    @property
    def m(self) -> int:
        return self.pieces[0].m

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.starts, t, side='right') - 1, 0, len(self.pieces) - 1)
        out = np.empty((len(t), self.m))
        for i in np.unique(idx):
            sel = idx == i
            out[sel] = self.pieces[i].derivative(t[sel], order)
        return out


class Hold:
    """Constant y from t0 on (and before)."""

    def __init__(self, y: Sequence[float], t0: float = 0.0, t_end: float = math.inf):
        self.y = np.asarray(y, dtype=float)
        self.t0, self.t_end, self.m = float(t0), float(t_end), len(self.y)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.tile(self.y if order == 0 else np.zeros_like(self.y), (len(t), 1))
