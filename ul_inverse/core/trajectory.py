"""Desired outputs gamma(t): from samples, rest-to-rest moves, and smooth joins.

Every trajectory answers ``derivative(t, order)`` for order 0..8 (arrays (len(t), m)): the
solver uses gamma and gamma''; the consistent start and the joins match up to gamma^(8),
because a BDF-k step needs u (which depends on gamma^(4)) to be C^k where it starts.

* ``Sampled`` (in ``sampled.py``): through samples, the smoothest C4 curve within their
  rounding.
* ``RestToRest``: y0 -> y1 in time T with the degree-9 polynomial whose derivatives 1..4
  vanish at both ends (smooth to the 4th derivative).
* ``Join``: a Hermite bridge on [ta, tb] that matches derivatives 0..K of one trajectory at
  ta and of another at tb (degree 2K + 1; K = 8 by default: run-in, goal splices).
* ``Piecewise``: trajectories one after another in time (spliced and trimmed by the
  planner); ``Shifted``: one delayed; ``OnGrid``: one sampled at exact grid times.
* ``Hold``, ``Steady``: constant outputs; outputs moving straight at a constant rate.
Outside its interval a trajectory holds its end value (derivatives 0).

A trajectory may also answer ``jet(t, upto)``: the derivatives 0..upto at one time that a
Taylor continuation or a join should match, where its own high derivatives are not fit for
that (samples: noise beyond the 4th); ``derivatives_at`` uses it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

MAX_ORDER = 8      # highest derivative any trajectory answers
JOIN_ORDER = 8     # derivatives matched by Join at both ends
REST_TOL = 1e-12   # derivatives below this (relative to 1 + |gamma|): at rest


class Trajectory(Protocol):
    t0: float
    t_end: float
    m: int

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray: ...


def derivatives_at(traj: Trajectory, t: float, upto: int = MAX_ORDER, side: int = 0
                   ) -> np.ndarray:
    """(upto + 1, m): gamma, gamma', ... at the single time t (the trajectory's ``jet``
    where it has one; ``side`` +1 / -1: as seen from after / before t, where t is a join)."""
    jet = getattr(traj, 'jet', None)
    if jet is not None:
        return jet(float(t), upto, side)
    return np.vstack([traj.derivative(np.array([t]), k)[0] for k in range(upto + 1)])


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
        self.m = da.shape[1]
        self.t0, self.t_end, self.T = float(ta), float(tb), float(T)
        b = bernstein_from_ends(da, db, T)
        self._ctrl = derivative_controls(b)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = np.clip((t - self.t0) / self.T, 0.0, 1.0)
        ctrl = self._ctrl[order]
        out = de_casteljau(np.broadcast_to(ctrl, (len(t),) + ctrl.shape), tau) / self.T ** order
        if order > 0:
            out[(t < self.t0) | (t > self.t_end)] = 0.0
        return out


def bernstein_from_ends(da: np.ndarray, db: np.ndarray, T) -> np.ndarray:
    """Control points (..., 2K + 2, m) of the degree-(2K + 1) polynomial on [0, T] whose
    derivatives 0..K are da at 0 and db at T (da, db: (..., K + 1, m); T scalar or (...)):
    p^(r)(0) = n!/(n-r)! Delta^r b_0 / T^r,  p^(r)(T) = n!/(n-r)! nabla^r b_n / T^r."""
    K = da.shape[-2] - 1
    n = 2 * K + 1
    T = np.asarray(T, dtype=float)[..., None]
    b = np.zeros(da.shape[:-2] + (n + 1, da.shape[-1]))
    for r in range(K + 1):
        c = T ** r * math.factorial(n - r) / math.factorial(n)
        b[..., r, :] = da[..., r, :] * c - sum(math.comb(r, i) * (-1) ** (r - i) * b[..., i, :]
                                               for i in range(r))
        b[..., n - r, :] = (-1) ** r * (db[..., r, :] * c - sum(
            math.comb(r, i) * (-1) ** i * b[..., n - i, :] for i in range(r)))
    return b


def derivative_controls(b: np.ndarray) -> list[np.ndarray]:
    """Control points of the derivatives 0..MAX_ORDER (in the local variable tau)."""
    out = [b]
    for _ in range(MAX_ORDER):
        prev = out[-1]
        deg = prev.shape[-2] - 1
        out.append(deg * np.diff(prev, axis=-2) if deg > 0 else np.zeros_like(prev[..., :1, :]))
    return out


def de_casteljau(pts: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """pts (N, n + 1, m) control points, tau (N,) in [0, 1] -> (N, m)."""
    tau = tau[:, None, None]
    pts = np.array(pts, dtype=float)
    while pts.shape[1] > 1:
        pts = (1.0 - tau) * pts[:, :-1] + tau * pts[:, 1:]
    return pts[:, 0]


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


@dataclass(frozen=True)
class Piecewise:
    """Trajectories in sequence: ``pieces[i]`` is used from ``starts[i]`` until
    ``starts[i + 1]``; the last one holds its end afterwards (the planner's gamma(t))."""
    pieces: tuple
    starts: tuple

    def __post_init__(self):
        object.__setattr__(self, 'pieces', tuple(self.pieces))
        object.__setattr__(self, 'starts', tuple(float(x) for x in self.starts))

    @property
    def t0(self) -> float:
        return self.starts[0]

    @property
    def t_end(self) -> float:
        """When the last piece comes to rest (its end; held afterwards)."""
        return max(self.starts[-1], self.pieces[-1].t_end)

    @property
    def m(self) -> int:
        return self.pieces[0].m

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        return piecewise_derivative(self.starts, self.pieces, t, order)

    def jet(self, t: float, upto: int, side: int = 0) -> np.ndarray:
        i = piece_index(self.starts, t)
        if side < 0 and i > 0 and t <= self.starts[i]:
            i -= 1                              # the piece that ends at t
        return derivatives_at(self.pieces[i], t, upto, side)

    def rests(self) -> list[tuple[float, float]]:
        """Where the sequence is at rest to the 4th derivative, as intervals [t_a, t_b] (see
        ``start.restarts``): the Hold pieces whose neighbours join them at rest, and the
        rests of the other pieces within their spans (the last piece's, if it ends at rest,
        until +inf: its end is held)."""
        out = []
        n = len(self.pieces)
        for i, piece in enumerate(self.pieces):
            ta = self.starts[i]
            tb = self.starts[i + 1] if i + 1 < n else math.inf
            if isinstance(piece, Hold):
                before = self.pieces[i - 1] if i else None
                after = self.pieces[i + 1] if i + 1 < n else None
                if all(p is None or rest_at(p, t) for p, t in ((before, ta), (after, tb))):
                    out.append((ta, tb))
                continue
            inner = getattr(piece, 'rests', None)
            for a, b in (inner() if inner is not None else []):
                if i + 1 == n and b >= piece.t_end:
                    b = math.inf                    # held at rest after its end
                a, b = max(a, ta), min(b, tb)
                if a <= b:
                    out.append((a, b))
        return out

    def spliced(self, t_s: float, starts: Sequence[float], pieces: Sequence) -> 'Piecewise':
        """This sequence until t_s, then ``pieces`` (the first starting at t_s)."""
        keep = [i for i, s in enumerate(self.starts) if s < t_s] or [0]
        return Piecewise(tuple(self.pieces[i] for i in keep) + tuple(pieces),
                         tuple(self.starts[i] for i in keep) + tuple(starts))

    def trimmed(self, t: float) -> 'Piecewise':
        """Without the pieces that ended before t (the one in use at t is kept)."""
        first = max(int(np.searchsorted(self.starts, t, side='right')) - 1, 0)
        return Piecewise(self.pieces[first:], self.starts[first:])


class Shifted:
    """A trajectory delayed by ``shift`` seconds."""

    def __init__(self, traj: Trajectory, shift: float):
        self.traj, self.shift = traj, float(shift)
        self.t0, self.t_end, self.m = traj.t0 + shift, traj.t_end + shift, traj.m

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        return self.traj.derivative(self._local(np.asarray(t, dtype=float)), order)

    def jet(self, t: float, upto: int, side: int = 0) -> np.ndarray:
        return derivatives_at(self.traj, float(self._local(np.array([t]))[0]), upto, side)

    def rests(self) -> list[tuple[float, float]]:
        inner = getattr(self.traj, 'rests', None)
        return [] if inner is None else [(a + self.shift, b + self.shift) for a, b in inner()]

    def _local(self, t: np.ndarray) -> np.ndarray:
        tt = t - self.shift
        # t >= t0 must not fall before the piece's start by a rounding error (a piece
        # reports derivatives 0 before its start)
        return np.where((t >= self.t0) & (tt < self.traj.t0), self.traj.t0, tt)


class OnGrid:
    """gamma sampled at exactly k dt: the same float time for the same grid index, however
    the stepper computed it (root + j dt), so re-rooted windows repeat bit for bit."""

    def __init__(self, traj: Trajectory, dt: float):
        self.traj, self.dt = traj, dt
        self.t0, self.t_end, self.m = traj.t0, traj.t_end, traj.m

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        k = np.round(np.asarray(t, dtype=float) / self.dt)
        return self.traj.derivative(k * self.dt, order)

    def jet(self, t: float, upto: int, side: int = 0) -> np.ndarray:
        return derivatives_at(self.traj, round(t / self.dt) * self.dt, upto, side)


def rest_at(traj: Trajectory, t: float) -> bool:
    """Derivatives 1..4 of ``traj`` vanish at t (relative to 1 + |gamma|)."""
    d = derivatives_at(traj, t, 4)
    return bool(np.all(np.abs(d[1:]) <= REST_TOL * (1.0 + np.max(np.abs(d[0])))))


def piece_index(starts: Sequence[float], t: float) -> int:
    """The piece in use at t: the last one that starts at or before t."""
    return int(min(max(np.searchsorted(starts, t, side='right') - 1, 0), len(starts) - 1))


def piecewise_derivative(starts: Sequence[float], pieces: Sequence, t: np.ndarray,
                         order: int) -> np.ndarray:
    """Derivatives of pieces in sequence: pieces[i] on [starts[i], starts[i+1])."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    idx = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(pieces) - 1)
    out = np.empty((len(t), pieces[0].m))
    for i in np.unique(idx):
        sel = idx == i
        out[sel] = pieces[i].derivative(t[sel], order)
    return out


class Hold:
    """Constant y from t0 on (and before)."""

    def __init__(self, y: Sequence[float], t0: float = 0.0, t_end: float = math.inf):
        self.y = np.asarray(y, dtype=float)
        self.t0, self.t_end, self.m = float(t0), float(t_end), len(self.y)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.tile(self.y if order == 0 else np.zeros_like(self.y), (len(t), 1))


class Steady:
    """Outputs moving straight at the constant rate ``velocity``: y(t) = y0 + velocity
    (t - t0), for every t (before t0 too): the steady motion of a vehicle (a Hold when the
    velocity is 0)."""

    def __init__(self, y0: Sequence[float], velocity: Sequence[float], t0: float = 0.0):
        self.y = np.asarray(y0, dtype=float)
        self.velocity = np.asarray(velocity, dtype=float)
        if self.velocity.shape != self.y.shape:
            raise ValueError(f'velocity has shape {self.velocity.shape}, the outputs '
                             f'{self.y.shape}')
        self.t0, self.t_end, self.m = float(t0), math.inf, len(self.y)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if order == 0:
            return self.y + (t - self.t0)[:, None] * self.velocity
        if order == 1:
            return np.tile(self.velocity, (len(t), 1))
        return np.zeros((len(t), self.m))
