"""Retiming: the shortest time law along a path that keeps a machine within its limits.

A path gamma(s) (any trajectory: samples, a rest-to-rest move, a goal) is followed with a
time law s(t), t(s) = t0 + integral c(sigma) d sigma, where c = dt/ds >= 1 is the local
slowdown: never faster than given, so a motion within its limits is left as it is. c is a
degree-5 B-spline (``TimeLaw``: C4, no flat spots, within the range of its control values),
so s(t) is C5 and gamma o s stays C4 (the inputs depend on gamma''''; they stay
continuous). Since u depends on the 4th derivative the constraints are not TOPP's
second-order ones, so every candidate law is *solved* and checked on the solution
(``limits.evaluate``):

1. The quasi-static check: along the path (``STATIC_POINTS`` points) the state of infinitely
   slow motion (rest; for a vehicle, steady motion at the path's velocity) must satisfy
   every limit. If it does not (a payload above the rails, a trolley through the mast, a
   torque beyond the limit even at rest, a speed the thrust cannot hold), no timing helps:
   ``PathInfeasible`` with that reason (checked only once the given timing failed).
2. The given timing: solved and checked; within its limits it is returned unchanged.
3. Uniform slowdown c: doubled until the limits hold, then bisected (``UNIFORM_RTOL``).
4. Non-uniform: ``NODES`` control values over the part of the path that accelerates
   (``activity``, widened by ``ACTIVITY_ROOM``), all at the uniform factor; each in turn is
   lowered as far as the limits allow (1 first, then bisection to ``NODE_RTOL``), so the
   motion is slow only where a limit is active.
5. The result is sampled (the input's spacing or ``spacing``; the same columns), the samples
   are read back as the solver would read the written file, solved and checked again
   (slowed by ``BACKOFF`` or replaced by the uniform law if they miss a limit).

Vehicles. A uniform time-scaling of a ship's or an aircraft's track changes its speed; for
the linear manoeuvring model of the ship the rudder needed along a given track does not
depend on the speed at all (forces and damping scale with U^2 and U: the rudder of the 20 s
90-degree turn is 3.487 rad at 3, 1.5 and 1 m/s), so slowing along the same track cannot
fix a turn too tight for the rudder. Outputs listed in the limits' ``retime.rate_outputs``
are therefore retimed through their velocity: y'(t) = gamma'(s(t)), y = y0 + integral.
The vehicle passes through the same velocities (the same speeds and courses) more slowly:
a turn becomes wider at the same speed, an acceleration longer; with the non-uniform law
s' = 1 away from the active part, the track after it is the original one shifted. The
velocity at the start is kept (so the loop can splice a retimed plan onto the current
state). Other outputs (an aircraft's altitude and bank) are retimed as positions.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Sequence

import numpy as np

from .files import InputError, TrajectoryData
from .limits import Constraint, Evaluation, Limits, evaluate
from .solver import Options, Problem, Result, solve, steady_state
from .trajectory import RestToRest, Trajectory, derivatives_at

MAX_FACTOR = 64.0       # the slowest uniform slowdown tried before refusing
UNIFORM_RTOL = 0.01     # bisection of the uniform factor stops at this relative width
NODE_RTOL = 0.03        # bisection of a node's factor stops at this relative width
NODES = 6               # control values of the non-uniform law
SWEEPS = 1              # passes over the nodes (each costs about NODES x 6 solves)
STATIC_POINTS = 41      # points of the quasi-static check along the path
STATIC_RESERVE = 0.005  # the quasi-static state must keep this share of each limit's scale
SEARCH_TIGHTEN = 2e-3   # share of each limit's scale the search keeps in reserve for the
                        # interpolation of the written samples (within 2e-6 of the peak of u)
BACKOFF = 0.02          # slow the law by this share when its written samples miss a limit
BACKOFF_TRIES = 4
DEFAULT_SPACING = 0.01  # s, samples of a retimed path that was not given as samples
END_FLAT = 0.1          # s, the law is constant this near the path's ends (at most 1/8 of it):
                        # the samples' jet (derivatives 5..8 for the start) is fitted over
                        # 0.1 s and does not follow a law that bends there
GOAL_GUESS = 1.0        # s, first duration of a goal's rest-to-rest move (halved while feasible)
GOAL_SHORTEST = 0.05    # s, the shortest goal move tried
QUAD_PIECE = 0.05       # s, longest piece of the Gauss-Legendre integral of rate outputs
QUAD_POINTS = 10        # points per piece: exact for degree-9 samples times the law's c'
                        # (degree 4) on pieces between their knots
NEWTON_ITERS = 8        # inverse of t(s), from a cubic guess (converges in 2-3)
ACTIVITY_SHARE = 1e-3   # the path "accelerates" where a derivative 2..4 exceeds this share
ACTIVITY_POINTS = 2001  # of its peak, looked at on this many points
ACTIVITY_ROOM = 0.5     # the law's nodes span that part widened by this share each side
INVERSE_TABLE = 32      # points per node of the table behind that guess

_DEGREE = 5             # the law's B-spline: C4, so s(t) is C5 and gamma o s stays C4
_PAD = _DEGREE          # copies of the end values beyond the nodes
_CONST_SPAN = 2         # node spacings beyond the outer nodes after which c is constant
_GL_X, _GL_W = np.polynomial.legendre.leggauss(QUAD_POINTS)


class PathInfeasible(ValueError):
    """No timing of the path meets the limits; the message (one line) says why."""


@dataclass(frozen=True)
class RetimeOptions:
    dt: float = 0.01            # s, solver step of the search and of the check
    method: str = 'bdf4'
    nonuniform: bool = True     # refine the uniform factor per node
    nodes: int = NODES
    spacing: float | None = None   # s, of the samples written; None: the input's
    orders: int | None = None      # columns per output written (1: y; 2: y, y'; 3: y, y',
                                   # y''); None: those the input gave
    max_factor: float = MAX_FACTOR


# --- the time law ----------------------------------------------------------------------

@dataclass(frozen=True)
class TimeLaw:
    """t(s) = t0 + integral_{s0}^{s} c(sigma) d sigma over the path's interval [s0, s_end].

    c is a degree-5 B-spline (C4) on uniform knots with the control points ``values``, the
    k-th centred at ``nodes[k]``, padded with copies of the end values so that c is exactly
    constant from two node spacings beyond the outer nodes on. No flat spots at the nodes
    (a smoothstep between each pair of nodes has a large third derivative, and u depends on
    it), and the convex hull keeps c within the range of the values (>= 1)."""
    s0: float
    s_end: float
    nodes: tuple[float, ...]
    values: tuple[float, ...]
    t0: float

    @classmethod
    def uniform(cls, s0: float, s_end: float, factor: float, t0: float | None = None
                ) -> 'TimeLaw':
        return cls(s0, s_end, (s0,), (float(factor),), s0 if t0 is None else t0)

    @classmethod
    def on_nodes(cls, s0: float, s_end: float, values: Sequence[float],
                 t0: float | None = None, span: tuple[float, float] | None = None
                 ) -> 'TimeLaw':
        """Nodes evenly spaced such that c varies only within ``span`` (default: the
        path) and is constant within ``flat`` of the ends (flat: END_FLAT, at most 1/8 of
        the path)."""
        flat = min(END_FLAT, 0.125 * (s_end - s0))
        lo, hi = span if span is not None else (s0, s_end)
        lo, hi = max(lo, s0 + flat), min(hi, s_end - flat)
        if not hi > lo:
            lo, hi = s0 + flat, s_end - flat
        K = len(values)
        h = (hi - lo) / (K - 1 + 2 * _CONST_SPAN)
        start = lo + _CONST_SPAN * h
        nodes = tuple((start + h * np.arange(K)).tolist())
        return cls(s0, s_end, nodes, tuple(float(v) for v in values), s0 if t0 is None else t0)

    @property
    def is_uniform(self) -> bool:
        return max(self.values) == min(self.values)

    @property
    def t_end(self) -> float:
        return float(self.t_of_s(np.array([self.s_end]))[0])

    @property
    def duration(self) -> float:
        return self.t_end - self.t0

    @cached_property
    def _spline(self):
        """The B-spline of c, its derivatives 1..5, its antiderivative and the interval
        [a, b] where it is defined (c constant beyond)."""
        from scipy.interpolate import BSpline
        m, v = np.asarray(self.nodes), list(self.values)
        h = m[1] - m[0]
        ctrl = [v[0]] * _PAD + v + [v[-1]] * _PAD
        knots = m[0] + h * (np.arange(len(ctrl) + _DEGREE + 1) - _PAD - (_DEGREE + 1) / 2)
        spl = BSpline(knots, np.asarray(ctrl, float), _DEGREE, extrapolate=False)
        a, b = knots[_DEGREE], knots[len(ctrl)]
        ders = [spl.derivative(j) for j in range(1, _DEGREE + 1)]
        return spl, ders, spl.antiderivative(), a, b

    @property
    def knots(self) -> np.ndarray:
        """Where the law's polynomial pieces join (none for a uniform law)."""
        if len(self.values) == 1:
            return np.zeros(0)
        spl, _, _, a, b = self._spline
        k = np.unique(spl.t)
        return k[(k >= a) & (k <= b)]

    def c(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        """The slowdown dt/ds (order 0) or its order-th derivative in s."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if len(self.values) == 1:
            return np.full(len(s), self.values[0]) if order == 0 else np.zeros(len(s))
        if order > _DEGREE:
            return np.zeros(len(s))
        spl, ders, _, a, b = self._spline
        inside = (s > a) & (s < b)
        out = np.zeros(len(s)) if order else np.where(s <= a, self.values[0], self.values[-1])
        f = ders[order - 1] if order else spl
        out[inside] = f(s[inside])
        return out

    def _integral(self, s: np.ndarray) -> np.ndarray:
        """integral_a^s c (a: where the spline starts), for any s."""
        _, _, F, a, b = self._spline
        sc = np.clip(s, a, b)
        return (F(sc) - F(a) + self.values[0] * np.minimum(s - a, 0.0)
                + self.values[-1] * np.maximum(s - b, 0.0))

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, s, ds/dt) on a grid, for the first guess of the inverse."""
        s = np.linspace(self.s0, self.s_end, INVERSE_TABLE * len(self.nodes) + 1)
        return self.t_of_s(s), s, 1.0 / self.c(s)

    def t_of_s(self, s: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if len(self.values) == 1:
            return self.t0 + self.values[0] * (s - self.s0)
        return self.t0 + self._integral(s) - self._integral(np.array([self.s0]))[0]

    def s_of_t(self, t: np.ndarray) -> np.ndarray:
        """The inverse of t(s) (Newton from a table), held at the ends outside them."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if len(self.values) == 1:
            s = self.s0 + (t - self.t0) / self.values[0]
            return np.clip(s, self.s0, self.s_end)
        tt, ss, slope = self._table
        tc = np.clip(t, tt[0], tt[-1])
        i = np.clip(np.searchsorted(tt, tc, side='right') - 1, 0, len(tt) - 2)
        h = tt[i + 1] - tt[i]
        x = (tc - tt[i]) / h              # cubic Hermite through the table: a close guess
        s = (ss[i] * (1 + 2 * x) * (1 - x) ** 2 + ss[i + 1] * x ** 2 * (3 - 2 * x)
             + h * (slope[i] * x * (1 - x) ** 2 - slope[i + 1] * x ** 2 * (1 - x)))
        tol = 4 * np.finfo(float).eps * (1.0 + np.max(np.abs(tc)))
        for _ in range(NEWTON_ITERS):
            step = (self.t_of_s(s) - tc) / self.c(s)
            s = s - step
            if np.max(np.abs(step)) <= tol:
                break
        return np.clip(s, self.s0, self.s_end)

    def s_series(self, s: np.ndarray, K: int) -> np.ndarray:
        """(N, K + 1): Taylor coefficients in h of s(t* + h) - s* where s(t*) = s*: the
        reversion of t(s* + d) - t* = sum_j c^(j)(s*) d^(j+1) / (j + 1)!."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        N = len(s)
        cj = np.column_stack([self.c(s, j) / math.factorial(j) for j in range(K)]) \
            if K else np.zeros((N, 0))
        h = np.zeros((N, K + 1))
        if K >= 1:
            h[:, 1] = 1.0
        d = h / cj[:, :1] if K else h
        for _ in range(1, K):              # each pass fixes one more order of d
            acc = h.copy()
            power = d
            for j in range(1, K):
                power = _series_mul(power, d)                 # d^(j+1)
                acc -= cj[:, j:j + 1] / (j + 1) * power
            d = acc / cj[:, :1]
        return d


_CONV: dict[int, np.ndarray] = {}


def _series_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of truncated power series (N, K + 1)."""
    K = a.shape[1] - 1
    if K not in _CONV:
        conv = np.zeros(((K + 1) ** 2, K + 1))
        for i in range(K + 1):
            for j in range(K + 1 - i):
                conv[i * (K + 1) + j, i + j] = 1.0
        _CONV[K] = conv
    return (a[:, :, None] * b[:, None, :]).reshape(len(a), -1) @ _CONV[K]


def _powers(delta: np.ndarray, upto: int) -> list[np.ndarray]:
    """delta^0 .. delta^upto as series (N, K + 1)."""
    one = np.zeros_like(delta)
    one[:, 0] = 1.0
    out = [one]
    for _ in range(upto):
        out.append(_series_mul(out[-1], delta))
    return out


def _compose(ders: Sequence[np.ndarray], powers: Sequence[np.ndarray], order: int
             ) -> np.ndarray:
    """order! [h^order] of sum_j ders[j] / j! delta(h)^j; ders[j] (N, m), powers[j] the
    series of delta^j (delta(0) = 0, so j <= order suffices)."""
    out = np.zeros_like(ders[0])
    for j in range(min(order, len(ders) - 1) + 1):
        out += ders[j] * (powers[j][:, order:order + 1] / math.factorial(j))
    return out * math.factorial(order)


# --- the retimed trajectory ----------------------------------------------------------------

class Retimed:
    """gamma o s for the path outputs, y0 + integral gamma'(s(t)) dt for the rate outputs
    (``rate``: a boolean per output). A trajectory (``derivative``, ``jet``, ``at_rest``)."""

    def __init__(self, path: Trajectory, law: TimeLaw, rate: Sequence[bool] | None = None):
        self.path, self.law = path, law
        self.m = path.m
        self.rate = np.zeros(self.m, bool) if rate is None else np.asarray(rate, bool)
        self.t0, self.t_end = law.t0, law.t_end
        self.y0 = path.derivative(np.array([law.s0]), 0)[0]
        self._table, self._last = None, None
        if self.rate.any() and not law.is_uniform:
            self._table = self._quadrature_table()
        if hasattr(path, 'at_rest'):
            self.at_rest = lambda t: path.at_rest(float(self.law.s_of_t([t])[0]))

    # the integral of the rate outputs: y0 + int gamma' c = y0 + c gamma - c(s0) y0 - J,
    # J(s) = int_{s0}^{s} gamma c' (by parts), nonzero only where the law bends
    def _breaks(self) -> np.ndarray:
        law = self.law
        count = max(int(math.ceil((law.s_end - law.s0) / QUAD_PIECE)), 1)
        parts = [np.linspace(law.s0, law.s_end, count + 1), law.knots]
        knots = getattr(self.path, 't', None)
        if knots is not None and len(knots) <= 2 * count + 2:
            parts.append(np.asarray(knots, dtype=float))
        b = np.unique(np.concatenate(parts))
        return b[(b >= law.s0) & (b <= law.s_end)]

    def _gauss(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Gauss-Legendre of gamma(s) c'(s) over [a_i, b_i], (N, m)."""
        half = 0.5 * (b - a)
        pts = ((0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]).ravel()
        f = self.path.derivative(pts, 0) * self.law.c(pts, 1)[:, None]
        f = f.reshape(len(a), QUAD_POINTS, self.m)
        return np.einsum('ngm,g->nm', f, _GL_W) * half[:, None]

    def _quadrature_table(self):
        b = self._breaks()
        k = self.law.knots
        bends = (b[1:] > k[0]) & (b[:-1] < k[-1])    # pieces where c may vary
        pieces = np.zeros((len(b) - 1, self.m))
        if bends.any():
            pieces[bends] = self._gauss(b[:-1][bends], b[1:][bends])
        return b, bends, np.vstack([np.zeros((1, self.m)), np.cumsum(pieces, axis=0)])

    def _integral(self, s: np.ndarray) -> np.ndarray:
        """y0 + integral_{s0}^{s} gamma'(sigma) c(sigma) d sigma (N, m)."""
        g = self.path.derivative(s, 0)
        if self._table is None:
            return self.y0 + self.law.values[0] * (g - self.y0)
        b, bends, cum = self._table
        i = np.clip(np.searchsorted(b, s, side='right') - 1, 0, len(b) - 2)
        J = cum[i].copy()
        inside = bends[i]
        if inside.any():
            J[inside] += self._gauss(b[i[inside]], s[inside])
        c0 = self.law.c(np.array([self.law.s0]))[0]
        return self.y0 + self.law.c(s)[:, None] * g - c0 * self.y0 - J

    def _s(self, t: np.ndarray) -> np.ndarray:
        """s(t), remembered for the last t (the solver asks for gamma and gamma'' at the
        same times)."""
        last = self._last
        if last is not None and last[0].shape == t.shape and np.array_equal(last[0], t):
            return last[1]
        s = self.law.s_of_t(t)
        self._last = (t.copy(), s)
        return s

    # evaluation
    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = self._s(t)
        out = self._path_derivative(s, order)
        if self.rate.any():
            out[:, self.rate] = self._rate_derivative(s, order)[:, self.rate]
        if order > 0:
            out[(t < self.t0) | (t > self.t_end)] = 0.0
        return out

    def _path_derivative(self, s: np.ndarray, order: int) -> np.ndarray:
        g = self.path
        if order == 0:
            return g.derivative(s, 0)
        c = self.law.c(s)[:, None]
        if order == 1:
            return g.derivative(s, 1) / c
        if order == 2:
            dc = self.law.c(s, 1)[:, None]
            return g.derivative(s, 2) / c ** 2 - g.derivative(s, 1) * dc / c ** 3
        ders = [g.derivative(s, j) for j in range(order + 1)]
        return _compose(ders, _powers(self.law.s_series(s, order), order), order)

    def _rate_derivative(self, s: np.ndarray, order: int) -> np.ndarray:
        g = self.path
        if order == 0:
            return self._integral(s)
        if order == 1:
            return g.derivative(s, 1)
        if order == 2:
            return g.derivative(s, 2) / self.law.c(s)[:, None]
        ders = [g.derivative(s, j + 1) for j in range(order)]
        return _compose(ders, _powers(self.law.s_series(s, order - 1), order - 1), order - 1)

    def jet(self, t: float, upto: int, side: int = 0) -> np.ndarray:
        """Derivatives 0..upto at t from the path's own jet (its high derivatives without
        the samples' noise) composed with the law; ``side`` as in ``derivatives_at`` (s(t)
        increases, so the same side of the path)."""
        s = float(self.law.s_of_t([t])[0])
        d = (derivatives_at(self.path, s, upto, side) if side
             else derivatives_at(self.path, s, upto))
        powers = _powers(self.law.s_series(np.array([s]), upto), upto)
        ders = [x[None] for x in d]
        out = np.zeros((upto + 1, self.m))
        out[0] = d[0]
        for k in range(1, upto + 1):
            out[k] = _compose(ders[:k + 1], powers, k)[0]
        if self.rate.any():
            out[0, self.rate] = self._integral(np.array([s]))[0, self.rate]
            for k in range(1, upto + 1):
                out[k, self.rate] = _compose(ders[1:k + 1], powers, k - 1)[0, self.rate]
        if not self.t0 <= t <= self.t_end:
            out[1:] = 0.0
        return out


# --- the quasi-static profile ------------------------------------------------------------

@dataclass(frozen=True)
class StaticProfile:
    """The state of infinitely slow motion along the path: rest, or for the rate outputs
    steady motion at the path's velocity. Rows at the path times ``s``."""
    s: np.ndarray
    q: np.ndarray
    u: np.ndarray
    margins: np.ndarray
    moving: bool

    def margins_at(self, s: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.column_stack([np.interp(s, self.s, self.margins[:, j])
                                for j in range(self.margins.shape[1])]) \
            if self.margins.shape[1] else np.zeros((len(s), 0))


def static_profile(problem: Problem, path: Trajectory, rate: np.ndarray,
                   points: int = STATIC_POINTS) -> StaticProfile:
    """Rest (or steady motion) along the path, each point continued from the last."""
    s = np.linspace(path.t0, path.t_end, points)
    y, yd = path.derivative(s, 0), path.derivative(s, 1) * rate[None, :]
    n, m = problem.model.n, problem.model.m
    Q, U, G = np.zeros((points, n)), np.zeros((points, m)), []
    guess = None
    for i in range(points):
        direction = yd[i] if np.any(yd[i]) else None
        q, v, u = steady_state(problem, y[i], yd[i], guess_q=guess, direction=direction)
        a = problem.accel(q, v, u)
        G.append(problem.margins(q, v, u, a) if problem.sym.margins else np.zeros(0))
        Q[i], U[i], guess = q, u, q
    return StaticProfile(s, Q, U, np.array(G).reshape(points, -1), bool(rate.any()))


def margin_reference(problem: Problem, path: Trajectory, limits: Limits):
    """t -> (N, margins): the margins' quasi-static values along ``path`` at its times t,
    what ``limits.evaluate(..., static=...)`` needs for the ``fraction`` bounds."""
    profile = static_profile(problem, path, rate_mask(problem, limits))
    return profile.margins_at


def static_violation(problem: Problem, profile: StaticProfile, limits: Limits) -> str | None:
    """Why the quasi-static motion along the path breaks a limit, or None."""
    model = problem.model
    state = 'the steady motion' if profile.moving else 'the rest'
    for i, s in enumerate(profile.s):
        for name, (lo, hi) in limits.inputs.items():
            u = profile.u[i, model.u_names.index(name)]
            reserve = STATIC_RESERVE * (hi - lo)
            if not lo + reserve <= u <= hi - reserve:
                return (f'input {name} must be {u:.5g} to hold {state} at t = {s:.4g} s of '
                        f'the path, outside its limits [{lo:g}, {hi:g}]')
        for j, mg in enumerate(problem.sym.margins):
            g = profile.margins[i, j]
            spec = limits.margins.get(mg.name)
            bound = max(spec.minimum, spec.fraction * g) if spec else 0.0
            if g <= 0:
                return (f'{mg.meaning} ({mg.name} = {g:.4g} in {state} at t = {s:.4g} s '
                        f'of the path)')
            if g - bound < STATIC_RESERVE * max(abs(g), abs(bound)):
                return (f'{mg.name} = {g:.4g} in {state} at t = {s:.4g} s of the path, '
                        f'below the {bound:.4g} that {limits.where} requires (the margin '
                        f'against: {mg.meaning})')
    return None


def activity(path: Trajectory, points: int = ACTIVITY_POINTS) -> tuple[float, float]:
    """The part of the path where it accelerates (derivatives 2..4 of some output above
    ACTIVITY_SHARE of their peak over all outputs; rests and steady straight motion lie
    outside), widened by ACTIVITY_ROOM of its length on each side: room for the law to
    change where no limit is near."""
    s = np.linspace(path.t0, path.t_end, points)
    busy = np.zeros(points, dtype=bool)
    for k in (2, 3, 4):
        d = np.abs(path.derivative(s, k))
        peak = np.max(d)                  # over all outputs: an output that does not
        if peak > 0:                      # accelerate holds only the samples' rounding
            busy |= np.any(d > ACTIVITY_SHARE * peak, axis=1)
    if not busy.any():
        return path.t0, path.t_end
    i, j = np.flatnonzero(busy)[[0, -1]]
    a, b = float(s[max(i - 1, 0)]), float(s[min(j + 1, points - 1)])
    room = ACTIVITY_ROOM * (b - a)
    return max(a - room, path.t0), min(b + room, path.t_end)


# --- the search ---------------------------------------------------------------------------

@dataclass
class _Search:
    problem: Problem
    path: Trajectory
    limits: Limits
    options: RetimeOptions
    rate: np.ndarray
    profile: StaticProfile
    solves: int = 0
    span: tuple[float, float] | None = None

    def run(self, traj: Trajectory, law: TimeLaw | None, tighten: float
            ) -> tuple[Evaluation, Result]:
        self.solves += 1
        res = solve(self.problem, traj, Options(dt=self.options.dt, method=self.options.method))
        to_s = (lambda t: t) if law is None else law.s_of_t
        ev = evaluate(self.problem, res, self.limits,
                      static=lambda t: self.profile.margins_at(to_s(t)), tighten=tighten)
        return ev, res

    def feasible(self, law: TimeLaw) -> bool:
        return self.run(Retimed(self.path, law, self.rate), law, SEARCH_TIGHTEN)[0].feasible

    def uniform(self) -> float:
        """The smallest uniform slowdown (to UNIFORM_RTOL) with the limits met."""
        s0, s1 = self.path.t0, self.path.t_end
        lo, c = 1.0, 2.0
        while not self.feasible(TimeLaw.uniform(s0, s1, c)):
            lo, c = c, 2.0 * c
            if c > self.options.max_factor:
                law = TimeLaw.uniform(s0, s1, lo)
                ev, _ = self.run(Retimed(self.path, law, self.rate), law, SEARCH_TIGHTEN)
                raise PathInfeasible(f'even {lo:g} times slower the motion breaks a limit: '
                                     f'{ev.message or ev.worst.describe()}')
        hi = c
        while hi - lo > UNIFORM_RTOL * hi:
            mid = 0.5 * (lo + hi)
            if self.feasible(TimeLaw.uniform(s0, s1, mid)):
                hi = mid
            else:
                lo = mid
        return hi

    def refine(self, factor: float) -> TimeLaw:
        """Per node, from the uniform factor down to where a limit becomes active."""
        s0, s1 = self.path.t0, self.path.t_end
        self.span = activity(self.path)
        values = [factor] * max(self.options.nodes, 2)
        for _ in range(SWEEPS):
            for k in range(len(values)):
                lo, hi = 1.0, values[k]
                if hi - lo <= NODE_RTOL * hi:
                    continue
                if self._try(values, k, lo, s0, s1):
                    continue
                while hi - lo > NODE_RTOL * hi:
                    mid = 0.5 * (lo + hi)
                    if self._try(values, k, mid, s0, s1):
                        hi = mid
                    else:
                        lo = mid
                values[k] = hi
        return TimeLaw.on_nodes(s0, s1, values, span=self.span)

    def _try(self, values: list, k: int, value: float, s0: float, s1: float) -> bool:
        trial = list(values)
        trial[k] = value
        if self.feasible(TimeLaw.on_nodes(s0, s1, trial, span=self.span)):
            values[k] = value
            return True
        return False


# --- the result ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Retiming:
    """What ``retime`` found. ``trajectory`` is the motion to solve (the input itself when
    it was within its limits, else the retimed samples read back), ``result`` its solution
    and ``evaluation`` that solution against the limits; ``samples`` what to write."""
    changed: bool
    trajectory: Trajectory
    result: Result
    evaluation: Evaluation
    original: Evaluation
    original_duration: float
    duration: float
    uniform_factor: float
    uniform_duration: float
    law: TimeLaw | None = None
    samples: TrajectoryData | None = None
    solves: int = 0
    note: str = ''

    @property
    def active(self) -> tuple[Constraint, ...]:
        return self.evaluation.active()

    def path_time(self, t: float) -> float:
        """The time of the original path at time t of the retimed motion."""
        return t if self.law is None else float(self.law.s_of_t([t])[0])

    def report(self) -> list[str]:
        """Lines for a user: the duration, how it compares, the active limits and where."""
        if not self.changed:
            return [f'within its limits: unchanged, duration {self.duration:.6g} s',
                    *[f'tightest: {c.describe()}' for c in self.active]]
        lines = [f'retimed: duration {self.duration:.6g} s (given {self.original_duration:.6g} s,'
                 f' refused: {self.original.message or self.original.worst.describe()})',
                 f'uniform slowdown {self.uniform_factor:.4g}x: {self.uniform_duration:.6g} s']
        if self.law is not None and not self.law.is_uniform:
            gain = 100.0 * (1.0 - self.duration / self.uniform_duration)
            values = ', '.join(f'{v:.3g}' for v in self.law.values)
            nodes = ', '.join(f'{x:.3g}' for x in self.law.nodes)
            lines.append(f'non-uniform law (slowdown {values} at path times {nodes} s): '
                         f'{gain:.1f} % shorter than uniform')
        if self.note:
            lines.append(f'note: {self.note}')
        for c in self.active:
            lines.append(f'active: {c.describe()} (path time {self.path_time(c.t):.4g} s)')
        return lines


# --- the entry points ---------------------------------------------------------------------

def rate_mask(problem: Problem, limits: Limits) -> np.ndarray:
    names = problem.model.output_names
    return np.array([n in limits.rate_outputs for n in names], dtype=bool)


def retime(problem: Problem, path: Trajectory, limits: Limits,
           options: RetimeOptions | None = None) -> Retiming:
    """The shortest timing of ``path`` within ``limits`` (module docstring); raises
    PathInfeasible when no timing helps."""
    options = options or RetimeOptions()
    rate = rate_mask(problem, limits)
    profile = static_profile(problem, path, rate)
    search = _Search(problem, path, limits, options, rate, profile)
    original, res0 = search.run(path, None, 0.0)
    T0 = path.t_end - path.t0
    if original.feasible:
        return Retiming(False, path, res0, original, original, T0, T0, 1.0, T0,
                        solves=search.solves)
    why = static_violation(problem, profile, limits)
    if why:
        raise PathInfeasible(f'no timing makes this path feasible: {why}')
    factor = search.uniform()
    law = search.refine(factor) if options.nonuniform else TimeLaw.uniform(
        path.t0, path.t_end, factor)
    if law.duration > factor * T0:       # never longer than the uniform law
        law = TimeLaw.uniform(path.t0, path.t_end, factor)
    return _deliver(search, law, original, factor)


def _deliver(search: _Search, law: TimeLaw, original: Evaluation, factor: float) -> Retiming:
    """Sample the law, read the samples back, solve and check; slow down a little if the
    samples miss a limit that the law met, and fall back to the uniform law (which the
    samples follow best) if that does not help."""
    path, T0 = search.path, search.path.t_end - search.path.t0
    uniform = TimeLaw.uniform(path.t0, path.t_end, factor)
    tries = BACKOFF_TRIES // 2 + 1
    laws = [(_slower(law, j), j) for j in range(tries)]
    if not law.is_uniform:
        laws += [(_slower(uniform, j), j) for j in range(tries)]
    for trial, steps in laws:
        data = sample(Retimed(path, trial, search.rate), _spacing(path, search.options),
                      _orders(path, search.options), search.problem.model.output_names)
        traj = data.trajectory()
        ev, res = search.run(traj, trial, 0.0)
        if ev.feasible:
            note = '' if trial.is_uniform == law.is_uniform else (
                'the samples of the non-uniform law missed a limit: uniform law used')
            if steps:
                note = (note + '; ' if note else '') + (
                    f'slowed by {100 * ((1 + BACKOFF) ** steps - 1):.0f} % for the samples')
            return Retiming(True, traj, res, ev, original, T0, trial.duration, factor,
                            factor * T0, trial, data, search.solves, note)
    raise PathInfeasible(f'the retimed samples (spacing {_spacing(path, search.options):g} s) '
                         f'do not hold the limits: {ev.message}; give a finer --spacing')


def _slower(law: TimeLaw, steps: int) -> TimeLaw:
    """The law slowed by (1 + BACKOFF)^steps everywhere."""
    return replace(law, values=tuple(v * (1.0 + BACKOFF) ** steps for v in law.values))


def _spacing(path: Trajectory, options: RetimeOptions) -> float:
    if options.spacing is not None:
        return float(options.spacing)
    knots = getattr(path, 't', None)
    return float(np.median(np.diff(knots))) if knots is not None and len(knots) > 1 \
        else DEFAULT_SPACING


def _orders(path: Trajectory, options: RetimeOptions) -> int:
    """How many columns per output the samples carry (y; y, y'; y, y', y'')."""
    if options.orders is not None:
        return int(options.orders)
    return int(getattr(path, 'given', 3))


def sample(traj: Trajectory, spacing: float, orders: int,
           names: Sequence[str]) -> TrajectoryData:
    """Samples of ``traj`` every ``spacing`` from its start, its end included."""
    if not spacing > 0:
        raise InputError(f'spacing must be a positive number of seconds, got {spacing!r}')
    count = int(math.floor((traj.t_end - traj.t0) / spacing + 1e-9))
    t = traj.t0 + spacing * np.arange(count + 1)
    if traj.t_end - t[-1] > 1e-9 * spacing:
        t = np.append(t, traj.t_end)
    cols = [traj.derivative(t, k) for k in range(orders)]
    return TrajectoryData(t=t, y=cols[0], yd=cols[1] if orders > 1 else None,
                          ydd=cols[2] if orders > 2 else None, names=tuple(names))


def retime_data(problem: Problem, data: TrajectoryData, limits: Limits,
                options: RetimeOptions | None = None) -> tuple[TrajectoryData, Retiming]:
    """For files: the samples to write (the input's own when unchanged) and the Retiming."""
    out = retime(problem, data.trajectory(), limits, options)
    return (data if not out.changed else out.samples), out


def retime_goal(problem: Problem, y0: Sequence[float], y1: Sequence[float], limits: Limits,
                options: RetimeOptions | None = None, t0: float = 0.0) -> Retiming:
    """The fastest rest-to-rest move y0 -> y1 (degree-9 polynomial) within the limits."""
    T = GOAL_GUESS
    while T / 2 >= GOAL_SHORTEST:
        out = retime(problem, RestToRest(y0, y1, t0, T), limits, options)
        if out.changed:
            return out
        T /= 2
    return retime(problem, RestToRest(y0, y1, t0, T), limits, options)


def trajectory_table(data: TrajectoryData) -> tuple[list[str], np.ndarray]:
    """(header, rows) of samples as a trajectory file: t, the outputs, then _dot and _ddot
    where present."""
    names = list(data.names)
    header = ['t'] + names
    cols = [data.t[:, None], data.y]
    if data.yd is not None:
        header += [f'{n}_dot' for n in names]
        cols.append(data.yd)
    if data.ydd is not None:
        header += [f'{n}_ddot' for n in names]
        cols.append(data.ydd)
    return header, np.hstack(cols)


def write_trajectory_csv(path: str | None, data: TrajectoryData) -> None:
    """The samples as a trajectory file at ``path`` (written whole, then renamed), or on
    stdout (None), every value at full precision."""
    import csv
    import sys
    header, table = trajectory_table(data)
    if path is None:
        w = csv.writer(sys.stdout)
        w.writerow(header)
        w.writerows([repr(float(x)) for x in row] for row in table)
        return
    tmp = path + '.part'
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([repr(float(x)) for x in row] for row in table)
    os.replace(tmp, path)
