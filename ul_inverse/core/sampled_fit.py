"""The fit behind ``Sampled``: from samples to the smoothest C4 curve within their rounding.

An interpolant that honours rounded y_i exactly has a 4th derivative off by about
eps |y| / h^4 (times the basis' constant, ~3000 for a degree-9 Hermite): 14 m/s^4 at 1 ms
spacing for a crane payload at 4 m, where the motion's own peak is 0.46. The samples are
redundant (y'' fixes the curvature, y only the slow part), so the curve is allowed to
leave each datum by a few units of its rounding where that makes it smoother: node
derivatives D_i = (gamma, ..., gamma'''') at the samples (``node_derivatives``) minimize

    kappa * integral (gamma^(5))^2 dt + sum_i sum_r ((D_i,r - y_i,r) / sigma_r)^2

over the degree-9 Hermite curves through D (C4 at the samples; the optimum is C6).
sigma_r = eps * max |y_r| is the rounding of each column; y'' is kept exactly (its
rounding costs nothing); kappa = 1 / (sigma_0^2 hbar omega_c^10) puts the cut-off of the
smoothing at omega_c = ``SMOOTHING_RATE``: content of the motion below it is kept, the
rounding noise of dense samples above it is not followed. Coarse samples (spacing above
pi / omega_c) are interpolated to within their rounding. At ends that are not at rest the
derivatives that were not given are fitted one-sidedly over ``END_SPAN``.

Every segment is then held in the local Taylor form p(tau) = sum_k c_k tau^k around its
left sample (``segment_coefficients``), with c_0..c_4 the node derivatives and c_5..c_9
computed from the *mismatches* of the data across the segment (differences first, so
that no eps |y| / h^2 enters gamma''); ``Sampled`` evaluates it by Horner.
"""
from __future__ import annotations

import math

import numpy as np

EPS = np.finfo(float).eps
SMOOTHING_RATE = 300.0   # rad/s (~50 Hz): omega_c of the smoothing within rounding
END_SPAN = 0.1           # s, samples used to estimate an end's missing derivatives (>= 6)
GUESS_END_SPAN = 0.05    # s, the fit of the first guesses near an end (_first_guesses)
POSITIONS_END_DEGREE = 6 # degree of that fit where only positions are given
HOLD_ROUNDING = 4.0      # positions alone: equal within this many roundings
HOLD_SAMPLES = 3         # positions alone: this many equal samples in a row are a hold
MAX_ROUGHNESS_WEIGHT = 1e6   # cap of kappa sigma_0^2 h^-9: the cut-off never falls below
                             # ~0.08 pi / h (dense samples), which keeps the system's condition
MAX_ROUNDING_RATIO = 1e6    # a column's rounding is at least 1e-6 of its positions' (per
                            # sample spacing): bounds the weights where a column is all zeros
REST_ROUNDING = 1e3      # a derivative within this many roundings of 0 is zero (rest)
ORDERS = 5               # node derivatives 0..4
DEGREE = 2 * ORDERS - 1  # the Hermite segments are of degree 9

# V[s, k] = k! / (k - s)!  (k = 5..9, s = 0..4): the s-th derivative of tau^k at tau = 1
_V = np.array([[math.factorial(k) / math.factorial(k - s) for k in range(5, 10)]
               for s in range(5)])
_V_INV = np.linalg.inv(_V)
# G5[j, k] = integral_0^1 (tau^j)^(5) (tau^k)^(5) dtau, j, k = 5..9
_G5 = np.array([[(math.factorial(j) / math.factorial(j - 5)) * (math.factorial(k) /
                 math.factorial(k - 5)) / (j + k - 9) for k in range(5, 10)]
                for j in range(5, 10)])
_K = _V_INV.T @ _G5 @ _V_INV    # roughness of a segment in its mismatches rho
# FALL[j, k] = j! / (j - k)! for j >= k: the k-th derivative of tau^j is FALL[j, k] tau^(j-k)
FALL = np.array([[math.factorial(j) / math.factorial(j - k) if j >= k else 0.0
                  for k in range(DEGREE + 1)] for j in range(DEGREE + 1)])


def fall(j: int, k: int) -> float:
    """j! / (j - k)!: the k-th derivative of x^j is fall(j, k) x^(j - k)."""
    return math.factorial(j) / math.factorial(j - k) if j >= k else 0.0


def column_rounding(given: list[np.ndarray], hbar: float) -> np.ndarray:
    """sigma_r (given, m): the rounding eps max |y_r| of each column; a column of zeros (an
    output that does not move) gets that of its positions over one sample spacing, at
    most MAX_ROUNDING_RATIO finer, so that no weight of the smoothing is infinite."""
    scale = [np.max(np.abs(a), axis=0) for a in given]
    s0 = np.maximum.reduce([scale[r] * hbar ** r for r in range(len(given))])
    s0 = np.maximum(s0, 1e-300)
    return np.array([EPS * np.maximum(scale[r], s0 / hbar ** r / MAX_ROUNDING_RATIO)
                     for r in range(len(given))])


# --- the node derivatives ------------------------------------------------------------------

def node_derivatives(t: np.ndarray, given: list[np.ndarray], rounding: np.ndarray,
                     rest: tuple[bool, bool]) -> tuple[np.ndarray, np.ndarray]:
    """(D, E), each (N, 5, m): D + E are the derivatives 0..4 at the samples of the
    smoothest curve through the data within their rounding (module docstring). D holds the
    data (and first guesses of the orders not given, fixed at the ends), E the correction:
    kept apart, since E is about the rounding of D and would be lost in the sum."""
    N, m = given[0].shape
    D = np.zeros((N, ORDERS, m))
    for r, a in enumerate(given):
        D[:, r] = a
    hard = np.zeros((N, ORDERS, m), dtype=bool)
    hard[:, 2] = len(given) == 3                         # y'' kept exactly
    if len(given) > 1:
        # a sample whose given rates are all zero (within rounding) is a stop: at rest to
        # the 4th derivative there (a waypoint at rest, not a turning point of a spline)
        stop = np.all([np.abs(a) <= REST_ROUNDING * r for a, r in
                       zip(given[1:], rounding[1:])], axis=0)          # (N, m)
    else:
        stop = _holds(given[0], rounding[0])
    _first_guesses(t, given, rounding, stop, rest, D)
    D[:, 1:] = np.where(stop[:, None, :], 0.0, D[:, 1:])
    hard[:, 1:] |= stop[:, None, :]
    for end, at_rest in zip((0, -1), rest):
        if at_rest:
            D[end, 1:] = 0.0
            hard[end, 1:] = True
        else:
            _, fit = _end_fit(t, given, rounding, end)
            g = len(given)
            # at the end the fit's derivatives are kept (nearer the end than the guess's
            # fit over twice the span, which is less exact at its edge)
            D[end, g:] = np.where(hard[end, g:], D[end, g:], fit[0])
            hard[end, g:] = True
    E = np.zeros_like(D)
    if N > 2:
        rough = _roughness(np.diff(t))
        for j in range(m):
            E[:, :, j] = _smoothing_correction(t, D[:, :, j], hard[:, :, j], len(given),
                                               rounding[:, j], rough)
    return D, E


def _holds(y: np.ndarray, rounding: np.ndarray) -> np.ndarray:
    """(N, m): positions alone, the samples of runs of at least HOLD_SAMPLES equal ones
    (within HOLD_ROUNDING roundings: a move that starts at rest to the 4th order already
    leaves that within a sample or two): a hold, at rest to the 4th derivative there."""
    same = np.abs(np.diff(y, axis=0)) <= HOLD_ROUNDING * rounding            # (N-1, m)
    stop = np.zeros(y.shape, dtype=bool)
    for j in range(y.shape[1]):
        i = 0
        while i < len(same):
            if not same[i, j]:
                i += 1
                continue
            k = i
            while k < len(same) and same[k, j]:
                k += 1
            if k - i + 1 >= HOLD_SAMPLES:
                stop[i:k + 1, j] = True
            i = k
    return stop


def _first_guesses(t: np.ndarray, given: list[np.ndarray], rounding: np.ndarray,
                   stop: np.ndarray, rest: tuple[bool, bool], D: np.ndarray) -> None:
    """D[:, g:] (the orders not given) guessed, in place: by repeated differences
    (``_gradient``), but within GUESS_END_SPAN / 2 of an end that is not at rest (where
    the differences' formulas are one-sided) from the one-sided fit of ``_end_fit`` over
    GUESS_END_SPAN, unless that span holds a stop (the fit would smear the motion's start).
    The smoothing solve is only as exact as its start is near (its normal equations are
    ill-conditioned at dense spacing): with np.gradient's guesses the 4th derivative of
    0.5 sin t sampled every 1 ms was off by 1.7e2 near the ends, with these by 8e-6;
    positions alone every 1 ms from a crane in motion gave inputs off by 112 % (or no
    start at all), now by 2e-6 of their peak. (Centred fits inside, and wider spans,
    were tried: across a motion's start or arrival at rest they smear it, and that error
    stays in the result.)"""
    g = len(given)
    for r in range(g, ORDERS):
        D[:, r] = _gradient(D[:, r - 1], t)
    for end, at_rest in zip((0, -1), rest):
        if at_rest:
            continue
        idx, fit = _end_fit(t, given, rounding, end, span=GUESS_END_SPAN)
        near = idx[:max(len(idx) // 2, 1)]
        if len(idx) < 2 * (POSITIONS_END_DEGREE + 1):
            continue                    # too few samples for the fit to be a guess
        clear = ~np.any(stop[idx], axis=0)                              # (m,)
        D[near, g:] = np.where(clear[None, None, :], fit[:len(near)], D[near, g:])


def _gradient(a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """d a / dt (along axis 0): on a uniform grid of at least 5 samples by the 5-point
    central formula (error h^4 a^(5) / 30: the 3-point one's h^2 a^(3) / 6 was 8e-8 of a
    velocity at 1 ms, 7e5 roundings of the positions over a step) with np.gradient's
    second-order formulas at the two samples of each end; else np.gradient."""
    if len(t) <= 2:
        return np.repeat(((a[1] - a[0]) / (t[1] - t[0]))[None], 2, axis=0)
    out = np.gradient(a, t, axis=0, edge_order=2)
    h = np.diff(t)
    hbar = float(np.mean(h))
    if len(t) >= 5 and np.ptp(h) <= 1e-9 * hbar:
        out[2:-2] = (8.0 * (a[3:-1] - a[1:-3]) - (a[4:] - a[:-4])) / (12.0 * hbar)
    return out


def _end_fit(t: np.ndarray, given: list[np.ndarray], rounding: np.ndarray, end: int,
             span: float = END_SPAN) -> tuple[np.ndarray, np.ndarray]:
    """(idx, F): the samples within ``span`` of an end (at least 6; the end first) and the
    derivatives len(given)..4 there, F (len(idx), 5 - len(given), m), of a one-sided
    least-squares polynomial through the given orders of those samples, with the end's
    data subtracted first (the fit then has no large part to lose digits to)."""
    g = len(given)
    N = len(t)
    count = int(np.searchsorted(np.abs(t - t[end])[::(1 if end == 0 else -1)], span,
                                side='right'))
    count = min(max(count, 6), N)
    idx = np.arange(count) if end == 0 else np.arange(N - 1, N - 1 - count, -1)
    S = abs(t[idx[-1]] - t[end])
    s = (t[idx] - t[end]) / S
    # positions alone: a lower degree (a one-sided fit's end derivatives amplify the
    # positions' rounding by its degree to the 2r-th power)
    degree = min(DEGREE if g > 1 else POSITIONS_END_DEGREE, g * count - 1)
    ks = np.arange(g, degree + 1)
    rows, rhs = [], []
    for r in range(g):
        # data minus the end's Taylor part in the given orders: d^r/dt^r of sum_{j<g} D_j dt^j/j!
        taylor = sum(given[j][end] * (s[:, None] * S) ** (j - r) / math.factorial(j - r)
                     for j in range(r, g))
        diff = given[r][idx] - given[r][end]           # differences first
        resid = diff - (taylor - given[r][end])
        weight = S ** r / (rounding[r] / rounding[0])   # (m,): in units of sigma_0
        basis = FALL[ks, r][None, :] * np.where(ks >= r, s[:, None], 1.0) ** \
            np.maximum(ks - r, 0)[None, :] / S ** r
        rows.append((basis, weight))
        rhs.append(resid)
    m = given[0].shape[1]
    out = np.zeros((count, ORDERS - g, m))
    for j in range(m):
        A = np.vstack([b * w[j] for b, w in rows])
        bvec = np.concatenate([rr[:, j] * w[j] for rr, (_, w) in zip(rhs, rows)])
        coef, *_ = np.linalg.lstsq(A, bvec, rcond=None)
        for r in range(g, min(ORDERS, degree + 1)):      # higher ones: 0 (few samples)
            # d^r/dt^r of the fit, sum_k coef_k s^k (k = g..degree), at the samples s; the
            # orders below g would add the end's Taylor part: beyond r >= g it has none
            terms = [coef[k - g] * fall(k, r) * s ** (k - r) for k in ks if k >= r]
            out[:, r - g, j] = sum(terms) / S ** r
    return idx, out


def _mismatch_maps(h: np.ndarray, hbar: float) -> np.ndarray:
    """L (N-1, 5, 10): rho_s = b_s - sum_{r>=s} a_r / (r - s)! of each segment (length h) in
    the node unknowns x (D_i,r = x_i,r sigma_0 / hbar^r, then D_i+1,r), over sigma_0."""
    ratio = (h / hbar)[:, None] ** np.arange(ORDERS)[None, :]      # (N-1, 5)
    L = np.zeros((len(h), ORDERS, 2 * ORDERS))
    for s in range(ORDERS):
        L[:, s, ORDERS + s] = ratio[:, s]
        for r in range(s, ORDERS):
            L[:, s, r] -= ratio[:, r] / math.factorial(r - s)
    return L


def _h_powers(h: np.ndarray) -> np.ndarray:
    """h^r (N-1, 5), r = 0..4, of each segment."""
    return h[:, None] ** np.arange(ORDERS)


def _mismatches(h: np.ndarray, D: np.ndarray, hp: np.ndarray | None = None) -> np.ndarray:
    """rho (N-1, 5[, m]) of each segment from node derivatives D (N, 5[, m]), differences
    first; hp: ``_h_powers(h)`` where the caller has it."""
    hp = _h_powers(h) if hp is None else hp
    if D.ndim == 3:
        hp = hp[:, :, None]
    a = D[:-1] * hp
    diff = (D[1:] - D[:-1]) * hp
    rho = np.empty_like(a)
    for s in range(ORDERS):
        rho[:, s] = diff[:, s] - sum(a[:, r] / math.factorial(r - s) for r in range(s + 1, ORDERS))
    return rho


class _Roughness:
    """The roughness term of the objective, the same for every output: per segment
    B_i = c_i L_i^T K L_i (in the node unknowns x) and the maps L_i, c_i its weight."""

    def __init__(self, h: np.ndarray):
        self.hbar = float(np.mean(h))
        self.hp = _h_powers(h)                                     # (N-1, 5)
        self.L = _mismatch_maps(h, self.hbar)                     # (N-1, 5, 10)
        # kappa sigma_0^2 h^-9 in the unknowns x, kappa = 1 / (sigma_0^2 hbar omega_c^10)
        self.c = np.minimum((self.hbar / h) ** 9 / (self.hbar * SMOOTHING_RATE) ** 10,
                            MAX_ROUGHNESS_WEIGHT)
        KL = np.matmul(_K, self.L)                                 # (N-1, 5, 10)
        self.KL = KL
        B = self.c[:, None, None] * np.matmul(self.L.transpose(0, 2, 1), KL)
        N = len(h) + 1
        self.band = np.zeros((2 * ORDERS, ORDERS * N))            # upper band layout
        cols = ORDERS * np.arange(N - 1)
        for a in range(2 * ORDERS):
            for b in range(a, 2 * ORDERS):
                self.band[2 * ORDERS - 1 - (b - a), cols + b] += B[:, a, b]


def _roughness(h: np.ndarray) -> _Roughness:
    return _Roughness(h)


def _smoothing_correction(t: np.ndarray, D: np.ndarray, hard: np.ndarray, g: int,
                          rounding: np.ndarray, rough: _Roughness) -> np.ndarray:
    """E (N, 5) minimizing the objective of the module docstring around D for one output:
    banded normal equations in x = E hbar^r / sigma_0 (hard entries stay 0)."""
    N = len(t)
    h = np.diff(t)
    hbar = rough.hbar
    sigma0 = float(rounding[0])
    rho = _mismatches(h, D, rough.hp) / sigma0            # (N-1, 5)
    # gradient of the roughness at E = 0: c_i L_i^T K rho_i
    part = -rough.c[:, None] * np.einsum('isk,is->ik', rough.KL, rho)   # (N-1, 10)
    rhs = np.zeros(ORDERS * N)
    rhs[:ORDERS * (N - 1)] += part[:, :ORDERS].ravel()
    rhs[ORDERS:] += part[:, ORDERS:].ravel()
    H = rough.band.copy()
    # data: (E_r / sigma_r)^2 = (x_r sigma_0 / (hbar^r sigma_r))^2 for the given orders
    for r in range(g):
        H[-1, r::ORDERS] += (sigma0 / (hbar ** r * rounding[r])) ** 2
    _fix(H, rhs, np.flatnonzero(hard.ravel()))
    from scipy.linalg import solve_banded, solveh_banded   # here: only a fit needs them
    try:
        x = solveh_banded(H, rhs)
    except np.linalg.LinAlgError:
        x = solve_banded((2 * ORDERS - 1, 2 * ORDERS - 1), _full_band(H), rhs)
    E = x.reshape(N, ORDERS) * sigma0 / hbar ** np.arange(ORDERS)
    E[hard] = 0.0
    return E


def _fix(H: np.ndarray, rhs: np.ndarray, fixed: np.ndarray) -> None:
    """Rows and columns of the fixed unknowns replaced by the identity (their x is 0)."""
    u, n = H.shape[0] - 1, H.shape[1]
    for d in range(1, u + 1):
        right = fixed[fixed + d < n]
        H[u - d, right + d] = 0.0           # H[k, k + d]
        left = fixed[fixed - d >= 0]
        H[u - d, left] = 0.0                # H[k - d, k]
    H[u, fixed] = 1.0
    rhs[fixed] = 0.0


def _full_band(H: np.ndarray) -> np.ndarray:
    """The symmetric upper band (u + 1, n) as the (2u + 1, n) band solve_banded takes."""
    u, n = H.shape[0] - 1, H.shape[1]
    ab = np.zeros((2 * u + 1, n))
    ab[:u + 1] = H
    for d in range(1, u + 1):
        ab[u + d, :n - d] = H[u - d, d:]
    return ab


def segment_coefficients(h: np.ndarray, D: np.ndarray, E: np.ndarray) -> np.ndarray:
    """c (N-1, 10, m): p(tau) = sum_k c_k tau^k on each segment for the node derivatives
    D + E (N, 5, m): c_0..c_4 the left node's scaled Taylor coefficients, c_5..c_9 =
    V^-1 rho with the mismatches rho of D and of E taken apart and added."""
    N, _, m = D.shape
    c = np.zeros((N - 1, DEGREE + 1, m))
    hp = h[:, None, None] ** np.arange(ORDERS)[None, :, None]
    fact = np.array([math.factorial(r) for r in range(ORDERS)], dtype=float)[None, :, None]
    c[:, :ORDERS] = (D[:-1] + E[:-1]) * hp / fact
    powers = _h_powers(h)
    rho = _mismatches(h, D, powers) + _mismatches(h, E, powers)       # (N-1, 5, m)
    for j in range(m):
        c[:, ORDERS:, j] = np.ascontiguousarray(rho[:, :, j]) @ _V_INV.T
    return c
