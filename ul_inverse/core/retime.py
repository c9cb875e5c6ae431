"""Retiming: the shortest time law along a path that keeps a machine within its limits.

A path gamma(s) (any trajectory: samples, a rest-to-rest move, a goal) is followed with a
time law s(t), t(s) = t0 + integral c(sigma) d sigma, where c = dt/ds >= 1 is the local
slowdown: never faster than given, so a motion within its limits is left as it is. c is a
degree-5 B-spline (``TimeLaw``: C4, no flat spots, within the range of its control values),
so s(t) is C5 and gamma o s stays C4 (the inputs depend on gamma''''; they stay
continuous). Since u depends on the 4th derivative the constraints are not TOPP's
second-order ones, so every candidate law is *solved* and checked on the solution
(``limits.evaluate``):

1. The quasi-static check (``quasistatic``): along the path (``STATIC_POINTS`` points)
   the state of infinitely slow motion (rest; for a vehicle, steady motion at the path's
   velocity) must satisfy every limit. If it does not (a payload above the rails, a trolley through the mast, a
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

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .files import TrajectoryData, sample
from .limits import Constraint, Evaluation, Limits, evaluate
from .problem import Problem
from .quasistatic import StaticProfile, rate_mask, static_profile, static_violation
from .solver import Result, solve
from .stepper import Options
from .timelaw import Retimed, TimeLaw
from .trajectory import RestToRest, Trajectory

MAX_FACTOR = 64.0       # the slowest uniform slowdown tried before refusing
UNIFORM_RTOL = 0.01     # bisection of the uniform factor stops at this relative width
NODE_RTOL = 0.03        # bisection of a node's factor stops at this relative width
NODES = 6               # control values of the non-uniform law
SWEEPS = 1              # passes over the nodes (each costs about NODES x 6 solves)
SEARCH_TIGHTEN = 2e-3   # share of each limit's scale the search keeps in reserve for the
                        # interpolation of the written samples (within 2e-6 of the peak of u)
BACKOFF = 0.02          # slow the law by this share when its written samples miss a limit
BACKOFF_TRIES = 4
DEFAULT_SPACING = 0.01  # s, samples of a retimed path that was not given as samples
GOAL_GUESS = 1.0        # s, first duration of a goal's rest-to-rest move (halved while feasible)
GOAL_SHORTEST = 0.05    # s, the shortest goal move tried
ACTIVITY_SHARE = 1e-3   # the path "accelerates" where a derivative 2..4 exceeds this share
ACTIVITY_POINTS = 2001  # of its peak, looked at on this many points
ACTIVITY_ROOM = 0.5     # the law's nodes span that part widened by this share each side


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
