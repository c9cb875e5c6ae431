"""Closed-form inverse dynamics of the two cranes: the test oracle (numpy only).

The payload is a point mass on a massless rope, so its own equation of motion
m r'' = S e - m g e_z fixes the rope: with w = r'' + g e_z,

    S = m |w|,   e = w / |w|        (e: unit vector from the payload to the suspension point)

and the suspension point lies at height 0: P = r + l e with l = -z / e_z, so that
P = [x - z w_x / w_z, y - z w_y / w_z, 0] and l = -z |w| / w_z. The coordinates follow from
P and e (doc/models.md, overhead_crane and rotary_crane), their derivatives from r''' and
r'''' (w', w''). Once q'' is known the remaining equations of motion (girder, trolley, jib,
drum; the rope force on the suspension point is -S e) give the inputs:

overhead crane   F1 = (m_g + m_t) s1'' + m x'',   F2 = m_t s2'' + m y'',
                 Mw = rho (S - (J_w / rho^2) l'');
rotary crane     Mb = J_b phi'' + m_t s (s phi'' + 2 s' phi') + m (x y'' - y x''),
                 F  = m_t (s'' - s phi'^2) + m (x'' cos phi + y'' sin phi),
                 Mw = rho (S - (J_w / rho^2) l'').

(The payload terms are m (r'' + g e_z) . dr/dq_i for the coordinate q_i of each input:
dr/ds1 = e_x, dr/ds2 = e_y, dr/dl = -e, dr/dphi = e_z x r, dr/ds = e_r.) This is the flat
parametrization of the cranes (the payload position is a flat output; Blajer &
Kolodziejczyk 2008, section 4, and doc/method.md: the payload acceleration fixes the rope
direction); it needs r up to its 4th derivative. Derivatives are propagated
exactly by second-order Taylor arithmetic (``Jet``), so nothing here is approximated and
nothing is shared with the DAE code.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

G = 9.81
OVERHEAD_DEFAULTS = {'m_g': 100.0, 'm_t': 10.0, 'm': 100.0, 'J_w': 0.1, 'rho': 0.1}
ROTARY_DEFAULTS = {'J_b': 500.0, 'm_t': 10.0, 'm': 100.0, 'J_w': 0.1, 'rho': 0.1}


@dataclass(frozen=True)
class Jet:
    """A function of time with its first two time derivatives (arrays of one shape)."""
    f: np.ndarray
    d: np.ndarray
    dd: np.ndarray

    def __add__(self, o: Any) -> 'Jet':
        o = _jet(o, self)
        return Jet(self.f + o.f, self.d + o.d, self.dd + o.dd)

    __radd__ = __add__

    def __neg__(self) -> 'Jet':
        return Jet(-self.f, -self.d, -self.dd)

    def __sub__(self, o: Any) -> 'Jet':
        return self + (-_jet(o, self))

    def __rsub__(self, o: Any) -> 'Jet':
        return _jet(o, self) - self

    def __mul__(self, o: Any) -> 'Jet':
        o = _jet(o, self)
        return Jet(self.f * o.f, self.d * o.f + self.f * o.d,
                   self.dd * o.f + 2 * self.d * o.d + self.f * o.dd)

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> 'Jet':
        o = _jet(o, self)
        f = self.f / o.f
        d = (self.d - f * o.d) / o.f
        dd = (self.dd - 2 * d * o.d - f * o.dd) / o.f
        return Jet(f, d, dd)


def _jet(x: Any, like: Jet) -> Jet:
    if isinstance(x, Jet):
        return x
    c = np.broadcast_to(np.asarray(x, dtype=float), like.f.shape)
    return Jet(c, np.zeros_like(c), np.zeros_like(c))


def sqrt(a: Jet) -> Jet:
    f = np.sqrt(a.f)
    d = a.d / (2 * f)
    return Jet(f, d, (a.dd - 2 * d ** 2) / (2 * f))


def sin(a: Jet) -> Jet:
    s, c = np.sin(a.f), np.cos(a.f)
    return Jet(s, c * a.d, c * a.dd - s * a.d ** 2)


def cos(a: Jet) -> Jet:
    s, c = np.sin(a.f), np.cos(a.f)
    return Jet(c, -s * a.d, -s * a.dd - c * a.d ** 2)


def asin(a: Jet) -> Jet:
    k = 1.0 / np.sqrt(1.0 - a.f ** 2)
    return Jet(np.arcsin(a.f), k * a.d, k * a.dd + a.f * k ** 3 * a.d ** 2)


def atan2(y: Jet, x: Jet) -> Jet:
    """The angle of (x, y), unwrapped along the time axis (axis 0) to stay continuous."""
    r2 = x.f ** 2 + y.f ** 2
    num = x.f * y.d - y.f * x.d                    # r2 * angle'
    d = num / r2
    num_d = x.f * y.dd - y.f * x.dd
    dd = (num_d - d * 2 * (x.f * x.d + y.f * y.d)) / r2
    return Jet(np.unwrap(np.arctan2(y.f, x.f), axis=0), d, dd)


@dataclass(frozen=True)
class FlatSolution:
    """q, q' and u in closed form at the times t; S the rope tension (N)."""
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    S: np.ndarray


def _payload_jets(r: np.ndarray, r1: np.ndarray, r2: np.ndarray, r3: np.ndarray,
                  r4: np.ndarray) -> tuple[list[Jet], list[Jet]]:
    """Jets of the payload coordinates [x, y, z] and of w = r'' + g e_z."""
    pos = [Jet(r[:, i], r1[:, i], r2[:, i]) for i in range(3)]
    w = [Jet(r2[:, i] + (G if i == 2 else 0.0), r3[:, i], r4[:, i]) for i in range(3)]
    return pos, w


def _rope(pos: list[Jet], w: list[Jet]) -> tuple[Jet, Jet, Jet, list[Jet], Jet]:
    """Suspension point (Px, Py), rope length l, unit vector e, |w|."""
    x, y, z = pos
    norm = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    e = [wi / norm for wi in w]
    Px = x - z * w[0] / w[2]
    Py = y - z * w[1] / w[2]
    l = -z * norm / w[2]
    return Px, Py, l, e, norm


def _derivs(traj: Any, t: np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(traj.derivative(t, k), dtype=float) for k in range(5))


def _stack(jets: list[Jet]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.column_stack([j.f for j in jets]), np.column_stack([j.d for j in jets]),
            np.column_stack([j.dd for j in jets]))


def overhead_crane(traj: Any, t: np.ndarray, params: Mapping[str, float] | None = None
                   ) -> FlatSolution:
    """Closed-form q, v, u of the overhead crane for the payload motion ``traj`` (3 outputs,
    derivatives 0..4) at times t (doc/models.md, overhead_crane)."""
    p = {**OVERHEAD_DEFAULTS, **(params or {})}
    t = np.asarray(t, dtype=float)
    r, r1, r2, r3, r4 = _derivs(traj, t)
    pos, w = _payload_jets(r, r1, r2, r3, r4)
    s1, s2, l, e, norm = _rope(pos, w)
    theta1 = atan2(-e[0], e[2])
    theta2 = asin(-e[1])
    q, v, a = _stack([s1, s2, l, theta1, theta2])
    S = p['m'] * norm.f
    F1 = (p['m_g'] + p['m_t']) * s1.dd + p['m'] * r2[:, 0]
    F2 = p['m_t'] * s2.dd + p['m'] * r2[:, 1]
    Mw = p['rho'] * (S - p['J_w'] / p['rho'] ** 2 * l.dd)
    return FlatSolution(t=t, q=q, v=v, a=a, u=np.column_stack([F1, F2, Mw]), S=S)


def rotary_crane(traj: Any, t: np.ndarray, params: Mapping[str, float] | None = None
                 ) -> FlatSolution:
    """Closed-form q, v, u of the rotary crane (doc/models.md, rotary_crane); phi is continuous in
    time and starts in (-pi, pi]."""
    p = {**ROTARY_DEFAULTS, **(params or {})}
    t = np.asarray(t, dtype=float)
    r, r1, r2, r3, r4 = _derivs(traj, t)
    pos, w = _payload_jets(r, r1, r2, r3, r4)
    Px, Py, l, e, norm = _rope(pos, w)
    phi = atan2(Py, Px)
    s = sqrt(Px * Px + Py * Py)
    c, sn = cos(phi), sin(phi)
    e_r = e[0] * c + e[1] * sn          # e . e_r
    e_t = e[1] * c - e[0] * sn          # e . e_t
    theta1 = atan2(-e_r, e[2])
    theta2 = asin(-e_t)
    q, v, a = _stack([phi, s, l, theta1, theta2])
    S = p['m'] * norm.f
    x, y = r[:, 0], r[:, 1]
    xdd, ydd = r2[:, 0], r2[:, 1]
    Mb = (p['J_b'] * phi.dd + p['m_t'] * s.f * (s.f * phi.dd + 2 * s.d * phi.d)
          + p['m'] * (x * ydd - y * xdd))
    F = p['m_t'] * (s.dd - s.f * phi.d ** 2) + p['m'] * (xdd * c.f + ydd * sn.f)
    Mw = p['rho'] * (S - p['J_w'] / p['rho'] ** 2 * l.dd)
    return FlatSolution(t=t, q=q, v=v, a=a, u=np.column_stack([Mb, F, Mw]), S=S)
