"""Desired outputs from samples: the smoothest C4 curve through them within their rounding.

Users give motions as samples (t_i, y_i [, y'_i [, y''_i]]) — a planner's CSV at 1 kHz, a
JointTrajectory — and the solver needs gamma and gamma'' between them, with gamma'''' (on
which the inputs depend) continuous and accurate. Three things make that delicate:

* An interpolant that honours rounded y_i exactly has a 4th derivative off by about
  eps |y| / h^4: 14 m/s^4 at 1 ms spacing for a crane payload at 4 m, where the motion's
  own peak is 0.46. The curve here is allowed to leave each datum by a few units of its
  rounding where that makes it smoother: the node derivatives D_i = (gamma, ...,
  gamma'''') at the samples minimize the roughness integral of (gamma^(5))^2 plus the
  squares of the departures from the data in units of their rounding (the formula, its
  weights and its cut-off ``SMOOTHING_RATE``: ``sampled_fit``).
* Evaluating the curve must not lose what it keeps: every segment is held in the local
  Taylor form p(tau) = sum_k c_k tau^k around its left sample, with c_0..c_4 the node
  derivatives and c_5..c_9 computed from the *mismatches* of the data across the segment
  (differences first, so that no eps |y| / h^2 enters gamma''), and evaluated by Horner.
* Derivatives beyond the 4th are noise at dense spacing. The start of a solve and the
  joins of goals need them (a Taylor continuation to order 8): ``jet`` gives derivatives
  0..4 of the curve and 5..8 from a least-squares polynomial fit of the samples within
  ``JET_SPAN`` of the time, which averages the noise out.

Stops: at a sample whose given rates (y', y'') are zero within their rounding the curve is
at rest to the 4th derivative (a waypoint where the motion stops; at an end it joins a hold
C4); positions only: at an end whose samples are equal for ``REST_SPAN`` (or with
``rest_ends``). At other ends the derivatives that were not given are fitted one-sidedly
over ``END_SPAN`` (``sampled_fit``).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .sampled_fit import (DEGREE, FALL, ORDERS, REST_ROUNDING, column_rounding, fall,
                          node_derivatives, segment_coefficients)

REST_SPAN = 0.02         # s, positions alone: equal within rounding this long = at rest
JET_SPAN = 0.1           # s, half-width of the fit behind ``jet``'s derivatives 5..8
JET_SAMPLES = 8          # at least this many samples in that fit
JET_DEGREE = 11          # degree of that fit
END_REST_ROUNDING = 1e5  # REST_ROUNDING at an end sample: rates a spline evaluation left there
                         # (8e-13 of a 1.3 m/s peak: 3e3 roundings) are a rest, not a
                         # motion the solver must continue (2e-11 of the peak, at most)


class Sampled:
    """Desired outputs through samples t (N,), y (N, m) and optionally y', y'' (N, m).

    ``derivative(t, order)`` evaluates the curve (order 0..9; outside [t0, t_end] the end
    value is held, derivatives 0); ``jet(t, upto)`` gives the derivatives a continuation
    should match (see the module docstring); ``at_rest(t)`` says whether an end is at rest.
    """

    def __init__(self, t: Sequence[float], y: np.ndarray, yd: np.ndarray | None = None,
                 ydd: np.ndarray | None = None, *, rest_ends: bool = False):
        t = np.asarray(t, dtype=float).ravel()
        y = np.asarray(y, dtype=float).reshape(len(t), -1)
        if len(t) < 2:
            raise ValueError('a trajectory needs at least two samples')
        if not np.all(np.diff(t) > 0):
            raise ValueError('trajectory times must be strictly increasing')
        if ydd is not None and yd is None:
            raise ValueError('accelerations given without velocities')
        given = [y] + [np.reshape(np.asarray(a, dtype=float), y.shape)
                       for a in (yd, ydd) if a is not None]
        if not all(np.all(np.isfinite(a)) for a in given):
            raise ValueError('trajectory samples must be finite')
        self.t = t
        self.h = np.diff(t)
        self.t0, self.t_end, self.m = float(t[0]), float(t[-1]), y.shape[1]
        self.given = len(given)                     # orders 0..given-1 are data
        self.rounding = column_rounding(given, float(np.mean(self.h)))   # (given, m)
        self.rest = (self._end_at_rest(given, 0, rest_ends),
                     self._end_at_rest(given, -1, rest_ends))
        base, corr = node_derivatives(t, given, self.rounding, self.rest)
        self.D = base + corr                                            # (N, 5, m)
        self.c = segment_coefficients(self.h, base, corr)               # (N-1, 10, m)
        self._rests: list[tuple[float, float]] | None = None

    def _end_at_rest(self, given: list[np.ndarray], end: int, rest_ends: bool) -> bool:
        if len(given) == 1:
            return rest_ends or _positions_at_rest(self.t, given[0], self.rounding[0], end)
        return all(np.all(np.abs(a[end]) <= END_REST_ROUNDING * r)
                   for a, r in zip(given[1:], self.rounding[1:]))

    # --- evaluation -------------------------------------------------------------------------
    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if order > DEGREE:
            return np.zeros((len(t), self.m))
        seg = np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, len(self.h) - 1)
        h = self.h[seg]
        tau = np.clip((t - self.t[seg]) / h, 0.0, 1.0)[:, None]
        c = self.c[seg]                                  # (len(t), 10, m)
        acc = c[:, DEGREE] * FALL[DEGREE, order]
        for j in range(DEGREE - 1, order - 1, -1):
            acc = acc * tau + c[:, j] * FALL[j, order]
        out = acc / h[:, None] ** order
        if order > 0:
            out[(t < self.t0) | (t > self.t_end)] = 0.0
        return out

    def jet(self, t: float, upto: int, side: int = 0) -> np.ndarray:
        """(upto + 1, m): derivatives 0..4 of the curve at t, 5..upto from a polynomial fit
        of the samples within JET_SPAN of t; ``side`` +1 (-1): of those at or after (before)
        t only (where the motion leaves (reaches) a rest at t, the fit must not straddle
        the join)."""
        tt = np.array([min(max(float(t), self.t0), self.t_end)])
        d = np.vstack([self.derivative(tt, k) for k in range(min(upto, ORDERS - 1) + 1)])
        if not self.t0 <= float(t) <= self.t_end:
            d[1:] = 0.0                                 # held beyond the ends
            return np.vstack([d, np.zeros((max(upto - ORDERS + 1, 0), self.m))])
        if upto < ORDERS:
            return d
        return np.vstack([d, self._high_derivatives(float(t), d, upto, side)])

    def _high_derivatives(self, t: float, d: np.ndarray, upto: int, side: int = 0
                          ) -> np.ndarray:
        """Derivatives 5..upto at t: a least-squares polynomial through the samples within
        JET_SPAN of t (at least JET_SAMPLES of them), of the data minus the curve's Taylor
        polynomial of order 4 at t (so that the fit holds only the small remainder)."""
        seg = int(np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, len(self.h) - 1))
        if self.h[seg] >= JET_SPAN:
            # samples this far apart: the curve's own derivatives hold no rounding noise
            # (and a fit through a few far samples would be another curve)
            return np.vstack([self.derivative(np.array([t]), k) for k in range(ORDERS, upto + 1)])
        dist = np.abs(self.t - t)
        if side:
            dist = np.where(side * (self.t - t) >= -1e-12 * max(1.0, abs(t)), dist, np.inf)
        near = np.argsort(dist, kind='stable')
        count = max(int(np.count_nonzero(dist <= JET_SPAN)), JET_SAMPLES)
        count = min(count, int(np.count_nonzero(np.isfinite(dist))))
        idx = np.sort(near[:count])
        S = max(float(np.max(np.abs(self.t[idx] - t))), 1e-300)
        s = (self.t[idx] - t) / S
        degree = min(JET_DEGREE, self.given * len(idx) - 1)
        out = np.zeros((upto - ORDERS + 1, self.m))
        if degree < ORDERS:
            return out
        ks = np.arange(ORDERS, degree + 1)
        fact = np.array([math.factorial(r) for r in range(ORDERS)], dtype=float)
        taylor = d[:ORDERS] * (S ** np.arange(ORDERS) / fact)[:, None]   # in s
        for j in range(self.m):
            rows, rhs = [], []
            for r in range(self.given):
                # the data minus the Taylor part, its leading term first (differences first)
                data = self.D[idx, r, j] - d[r, j]
                poly = sum(taylor[k, j] * fall(k, r) * s ** (k - r)
                           for k in range(r + 1, ORDERS))
                w = S ** r / (self.rounding[r, j] / self.rounding[0, j])
                rows.append(w * np.array([fall(k, r) for k in ks])[None, :]
                            * s[:, None] ** (ks - r)[None, :] / S ** r)
                rhs.append(w * (data - poly / S ** r))
            coef, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
            for k in range(ORDERS, min(upto, degree) + 1):
                out[k - ORDERS, j] = coef[k - ORDERS] * math.factorial(k) / S ** k
        return out

    def rests(self) -> list[tuple[float, float]]:
        """Intervals [t_a, t_b] where the curve is at rest to the 4th derivative, every output
        at once: runs of stops joined by holds (a single stop: t_a = t_b). Positions alone
        place a hold's end only to within the rounding of the first moving samples, and
        their derivatives beyond the 4th are noise: none (the method is not restarted).
        Found once (the planner asks at every window)."""
        if self._rests is None:
            self._rests = self._find_rests()
        return list(self._rests)

    def _find_rests(self) -> list[tuple[float, float]]:
        if self.given == 1:
            return []
        D = self.D
        stop = np.all(D[:, 1:] == 0.0, axis=(1, 2))
        hold = np.all(np.abs(np.diff(D[:, 0], axis=0)) <= REST_ROUNDING * self.rounding[0],
                      axis=1)                                       # (N-1,)
        out, i, N = [], 0, len(self.t)
        while i < N:
            if not stop[i]:
                i += 1
                continue
            j = i
            while j + 1 < N and stop[j + 1] and hold[j]:
                j += 1
            out.append((float(self.t[i]), float(self.t[j])))
            i = j + 1
        return out

    def at_rest(self, t: float) -> bool:
        """Whether the curve is at rest (derivatives 1..4 zero) at an end or beyond it."""
        if t <= self.t0:
            return self.rest[0]
        if t >= self.t_end:
            return self.rest[1]
        return False


def _positions_at_rest(t: np.ndarray, y: np.ndarray, rounding: np.ndarray, end: int) -> bool:
    """Positions only: the samples within REST_SPAN of the end (and its neighbour) are equal
    within rounding."""
    span = np.abs(t - t[end]) <= REST_SPAN
    span[1 if end == 0 else -2] = True                  # the neighbour at least
    return bool(np.all(np.abs(y[span] - y[end]) <= REST_ROUNDING * rounding))
