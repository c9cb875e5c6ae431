"""Desired outputs gamma(t): from samples, rest-to-rest moves, and smooth joins.

Every trajectory answers ``derivative(t, order)`` for order 0..8 (arrays (len(t), m)): the
solver uses gamma and gamma''; the consistent start and the joins match up to gamma^(8),
because a BDF-k step needs u (which depends on gamma^(4)) to be C^k where it starts.

* ``Sampled``: quintic Hermite per interval when velocities and accelerations are given
  (C2 at the samples), else an interpolating quintic B-spline (C4) through the samples.
* ``RestToRest``: y0 -> y1 in time T with the degree-9 polynomial whose derivatives 1..4
  vanish at both ends (smooth to the 4th derivative).
* ``Join``: a Hermite bridge on [ta, tb] that matches derivatives 0..K of one trajectory at
  ta and of another at tb (degree 2K + 1; K = 8 by default: run-in, goal splices).
* ``Piecewise``: trajectories one after another in time.
Outside its interval a trajectory holds its end value (derivatives 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

MAX_ORDER = 8      # highest derivative any trajectory answers
JOIN_ORDER = 8     # derivatives matched by Join at both ends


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
    """A vector piecewise polynomial (PPoly or BSpline) held at its ends outside [t0, t_end]."""

    def __init__(self, pp, t0: float, t_end: float, m: int, degree: int):
        self.t0, self.t_end, self.m = float(t0), float(t_end), m
        self._derivs = [pp] + [pp.derivative(k) if k <= degree else None
                               for k in range(1, MAX_ORDER + 1)]

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._derivs[order] is None:
            return np.zeros((len(t), self.m))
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
            pp, k = hermite_quintic(t, y, np.reshape(yd, y.shape), np.reshape(ydd, y.shape)), 5
        elif yd is not None:
            # slopes only: quintic Hermite with curvatures from a C1 fit of the slopes
            yd = np.reshape(yd, y.shape)
            ydd = np.gradient(yd, t, axis=0, edge_order=2 if len(t) > 2 else 1)
            pp, k = hermite_quintic(t, y, yd, ydd), 5
        else:
            k = min(5, len(t) - 1)
            if k % 2 == 0:
                k -= 1    # odd degrees interpolate with symmetric end conditions
            pp = make_interp_spline(t, y, k=k)
        super().__init__(pp, t[0], t[-1], y.shape[1], k)


class Join:
    """Bridge on [ta, tb] whose derivatives 0..K equal ``da`` at ta and ``db`` at tb
    (da, db: (K + 1, m)): the polynomial of degree n = 2K + 1.

    Held in the Bernstein basis on tau = (t - ta)/T and evaluated by de Casteljau's
    algorithm, which has no cancellation beyond the size of the control points: the solver
    turns noise in gamma into noise in u amplified by 1/h^2, and the monomial form of a
    degree-9..17 bridge loses several digits near its ends."""

    def __init__(self, ta: float, da: np.ndarray, tb: float, db: np.ndarray):
        T = tb - ta
        if not T > 0:
            raise ValueError('a join needs tb > ta')
        da, db = np.asarray(da, float), np.asarray(db, float)
        if da.shape != db.shape:
            raise ValueError(f'join ends differ in shape: {da.shape} and {db.shape}')
        K, self.m = da.shape[0] - 1, da.shape[1]
        self.t0, self.t_end, self.T = float(ta), float(tb), float(T)
        n = 2 * K + 1
        b = np.zeros((n + 1, self.m))
        # p^(r)(0) = n!/(n-r)! Delta^r b_0 / T^r, p^(r)(1) = n!/(n-r)! nabla^r b_n / T^r
        for r in range(K + 1):
            fwd = da[r] * T ** r * math.factorial(n - r) / math.factorial(n)
            bwd = db[r] * T ** r * math.factorial(n - r) / math.factorial(n)
            # b_r = Delta^r b_0 - sum_{i<r} C(r,i) (-1)^(r-i) b_i
            b[r] = fwd - sum(math.comb(r, i) * (-1) ** (r - i) * b[i] for i in range(r))
            # b_{n-r} = (-1)^r (nabla^r b_n - sum_{i<r} C(r,i) (-1)^i b_{n-i}) 
            b[n - r] = (-1) ** r * (bwd - sum(math.comb(r, i) * (-1) ** i * b[n - i]
                                              for i in range(r)))
        self._ctrl = [b]
        for r in range(1, MAX_ORDER + 1):       # control points of the derivatives in tau
            prev = self._ctrl[-1]
            deg = len(prev) - 1
            self._ctrl.append(deg * np.diff(prev, axis=0) if deg > 0 else np.zeros((1, self.m)))

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = np.clip((t - self.t0) / self.T, 0.0, 1.0)[:, None, None]
        pts = np.broadcast_to(self._ctrl[order], (len(t),) + self._ctrl[order].shape).copy()
        while pts.shape[1] > 1:                 # de Casteljau
            pts = (1.0 - tau) * pts[:, :-1] + tau * pts[:, 1:]
        out = pts[:, 0] / self.T ** order
        if order > 0:
            out[(t < self.t0) | (t > self.t_end)] = 0.0
        return out


class RestToRest(Join):
    """y0 -> y1 in ``duration`` from t0: the degree-9 polynomial with derivatives 1..4 zero at
    both ends (126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9), evaluated
    around the nearer end like every Join."""

    def __init__(self, y0: Sequence[float], y1: Sequence[float], t0: float, duration: float):
        if not duration > 0:
            raise ValueError(f'duration must be > 0, got {duration}')
        y0, y1 = np.atleast_1d(np.asarray(y0, float)), np.atleast_1d(np.asarray(y1, float))
        da, db = np.zeros((5, len(y0))), np.zeros((5, len(y0)))
        da[0], db[0] = y0, y1
        super().__init__(t0, da, t0 + duration, db)


class Taylor:
    """The Taylor polynomial of a trajectory at t0: d = (K + 1, m) derivatives 0..K there.
    Used for the run-in before a start in motion: it continues the motion smoothly
    backwards, with bounded derivatives, and meets the trajectory at t0 to order K."""

    def __init__(self, t0: float, d: np.ndarray, t_start: float | None = None):
        self.d = np.asarray(d, dtype=float)
        self.K, self.m = self.d.shape[0] - 1, self.d.shape[1]
        self.t_end = float(t0)
        self.t0 = float(t0 if t_start is None else t_start)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        x = (np.atleast_1d(np.asarray(t, dtype=float)) - self.t_end)[:, None]
        acc = np.zeros((x.shape[0], self.m))
        for j in range(self.K, order - 1, -1):     # Horner in x = t - t0
            acc = acc * x + self.d[j] / math.factorial(j - order)
        return acc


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
