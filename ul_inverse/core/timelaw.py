"""The time law of a retiming and the path followed with it (see ``retime.py``).

``TimeLaw``: t(s) = t0 + the integral of the slowdown c(sigma) >= 1, a degree-5 B-spline
(C4), so s(t) is C5 and gamma o s stays C4 (the inputs depend on the 4th derivative).
``Retimed``: the path gamma(s(t)) with its derivatives by the chain rule on the Taylor
series of s(t), or for the outputs retimed through their velocity y' = gamma'(s(t))
integrated by Gauss-Legendre quadrature.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from .trajectory import Trajectory, derivatives_at

END_FLAT = 0.1          # s, the law is constant this near the path's ends (at most 1/8 of it):
                        # the samples' jet (derivatives 5..8 for the start) is fitted over
                        # 0.1 s and does not follow a law that bends there
QUAD_PIECE = 0.05       # s, longest piece of the Gauss-Legendre integral of rate outputs
QUAD_POINTS = 10        # points per piece: exact for degree-9 samples times the law's c'
                        # (degree 4) on pieces between their knots
NEWTON_ITERS = 8        # inverse of t(s), from a cubic guess (converges in 2-3)
INVERSE_TABLE = 32      # points per node of the table behind that guess
_DEGREE = 5             # the law's B-spline: C4, so s(t) is C5 and gamma o s stays C4
_PAD = _DEGREE          # copies of the end values beyond the nodes
_CONST_SPAN = 2         # node spacings beyond the outer nodes after which c is constant
_GL_X, _GL_W = np.polynomial.legendre.leggauss(QUAD_POINTS)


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
