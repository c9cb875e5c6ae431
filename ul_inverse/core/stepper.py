"""The stepper of the inverse simulation: the servo-constraint DAE (paper eq. 5.2) advanced
step by step in the compiled kernel.

``InverseStepper`` keeps the discrete history (BDF needs the last k positions and
velocities), the status and the counters, and advances any number of steps per call in
one compiled kernel call (``advance``). The contract a method must meet: given the
history at t_n and gamma, gamma'' at t_{n+1}.., return q, v, u (and the multipliers mu,
accelerations w) that satisfy the discretized (5.2) to Newton tolerance, or stop with a
status code and the step where it failed. Methods: 'euler' (the paper's backward Euler,
5.3) and 'bdf2'..'bdf4' (same DAE, higher order; index-3 BDF, Brenan-Campbell-Petzold).
The driver that starts it and runs it over a whole trajectory is ``solver.solve``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .kernel import PREDICTOR_DEPTH, STATUS_MARGIN, STATUS_OK, STATUS_TEXT, WindowOut
from .problem import Problem
from .trajectory import Trajectory

METHODS = {'euler': 1, 'bdf2': 2, 'bdf3': 3, 'bdf4': 4}
DEFAULT_METHOD = 'bdf4'   # same cost per step as 'euler' (benchmarks), error O(h^4)
RTOL = 1e-10            # Newton: scaled step |dz_i| <= ATOL + RTOL |z_i| ends the iteration
ATOL = 1e-10
MAX_ITER = 12
RUN_IN = 0.1            # s, length of the run-in for a start that is not at rest (start.py)


class SolveError(ValueError):
    """Bad use of the solver (arguments, shapes)."""


@dataclass(frozen=True, kw_only=True)
class Options:
    dt: float = 1e-3
    method: str = DEFAULT_METHOD
    rtol: float = RTOL
    atol: float = ATOL
    max_iter: int = MAX_ITER
    run_in: float = RUN_IN
    compiled: bool | None = None
    check_margins: bool = True

    def __post_init__(self):
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise SolveError(f'dt must be a positive number of seconds, got {self.dt!r}')
        if self.method not in METHODS:
            raise SolveError(f'unknown method {self.method!r} (one of: {", ".join(METHODS)})')
        if self.max_iter < 1:
            raise SolveError(f'max_iter must be >= 1, got {self.max_iter}')


@dataclass
class Counters:
    steps: int = 0
    newton_iterations: int = 0
    residual_evaluations: int = 0
    jacobian_evaluations: int = 0

    def add(self, out: WindowOut) -> None:
        self.steps += out.steps
        self.newton_iterations += out.newton_iterations
        self.residual_evaluations += out.evaluations
        self.jacobian_evaluations += out.jacobian_evaluations


@dataclass
class State:
    """The discrete history of a stepper at one time (enough to continue from there)."""
    t: float
    qh: np.ndarray
    vh: np.ndarray
    zp: np.ndarray
    npred: int

    def copy(self) -> 'State':
        return State(self.t, self.qh.copy(), self.vh.copy(), self.zp.copy(), self.npred)

    @classmethod
    def from_rows(cls, t: float, rows: np.ndarray, k: int, layout) -> 'State':
        """The history at the last of ``rows`` (solution rows z, oldest first, at least
        max(k, 3) of them, spaced by the step of the method): continue from there."""
        need = max(k, PREDICTOR_DEPTH)
        if len(rows) < need:
            raise SolveError(f'{len(rows)} rows given, {need} needed for the history')
        recent = rows[::-1][:need]          # newest first
        # copies: the kernel advances the history in place
        return cls(t=float(t), qh=np.array(recent[:k, layout.q], order='C'),
                   vh=np.array(recent[:k, layout.v], order='C'),
                   zp=np.array(recent[:PREDICTOR_DEPTH], order='C'), npred=PREDICTOR_DEPTH)


class InverseStepper:
    """Advances the discrete solution; keeps history, status and counters."""

    def __init__(self, problem: Problem, options: Options, state: State):
        self.problem, self.options, self.state = problem, options, state
        self.k = METHODS[options.method]
        self.counters = Counters()
        self.status, self.message, self.t_fail = STATUS_OK, '', None
        self.infeasible = False
        L = problem.sym.layout
        if state.qh.shape != (self.k, L.n) or state.zp.shape != (PREDICTOR_DEPTH, L.nz):
            raise SolveError(f'state history shapes {state.qh.shape}, {state.zp.shape} do '
                             f'not fit method {options.method} (k={self.k}, nz={L.nz})')

    def advance(self, traj: Trajectory, steps: int, *, check_margins: bool | None = None
                ) -> tuple[np.ndarray, np.ndarray, WindowOut]:
        """``steps`` steps of size dt along ``traj``: (times, z rows, kernel output).

        With the margins checked, the motion's own (``Model.motion_margins``) are checked
        first over these times: the steps stop before the first time one fails, which is
        then the failure (status STATUS_MARGIN), also when the solve stops on the way."""
        h = self.options.dt
        t = self.state.t + h * np.arange(1, steps + 1)
        gam, gamdd = traj.derivative(t, 0), traj.derivative(t, 2)
        check = self.options.check_margins if check_margins is None else check_margins
        hit = motion_violation(self.problem, traj, t, gam, gamdd) if check else None
        n_run = steps if hit is None else hit[0]
        st = self.state
        out = self.problem.kernel.window(
            h=h, k=self.k, p=self.problem.p, gam=gam[:n_run], gamdd=gamdd[:n_run], qh=st.qh,
            vh=st.vh, zp=st.zp, npred=st.npred, rtol=self.options.rtol,
            atol=self.options.atol, max_iter=self.options.max_iter,
            check_margins=check) if n_run else self._no_steps()
        self.counters.add(out)
        st.npred = min(st.npred + out.steps, PREDICTOR_DEPTH)
        st.t = float(self.state.t + h * out.steps) if out.status == STATUS_OK else \
            float(t[out.steps - 1]) if out.steps else st.t
        if out.status != STATUS_OK:
            self.status = out.status
            self.t_fail = float(t[out.steps])
            self.message = self.describe_failure(out, self.t_fail)
        if hit is not None:
            j, mg, value = hit
            why = motion_message(float(t[j]), mg, value)
            if out.status != STATUS_OK:
                why += f'; the solve stopped before it: {self.message}'
            else:
                out = replace(out, status=STATUS_MARGIN)
                self.status, self.t_fail = STATUS_MARGIN, float(t[j])
            self.message, self.infeasible = why, True
        return t, out.z, out

    def _no_steps(self) -> WindowOut:
        L, ng = self.problem.sym.layout, self.problem.kernel.ng
        return WindowOut(z=np.zeros((0, L.nz)), margins=np.zeros((0, ng)),
                         iters=np.zeros(0, dtype=int), steps=0, status=STATUS_OK,
                         margin_index=-1, evaluations=0, newton_iterations=0)

    def describe_failure(self, out: WindowOut, t_fail: float) -> str:
        """The one-line reason; a Newton or singularity failure where a feasibility margin
        is already at or below zero (a rope of length 0, a trolley at the mast) is reported
        as that infeasibility."""
        self.infeasible = out.status == STATUS_MARGIN
        if self.infeasible:
            mg = self.problem.sym.margins[out.margin_index]
            value = out.margins[out.steps, out.margin_index]
            return f'infeasible at t={t_fail:.6g} s: {mg.meaning} ({mg.name} = {value:.4g})'
        violated = violated_margin(self.problem, out.z[out.steps])
        if violated is not None:
            self.infeasible = True
            mg, value = violated
            return f'infeasible at t={t_fail:.6g} s: {mg.meaning} ({mg.name} = {value:.4g})'
        return f'failed at t={t_fail:.6g} s: {STATUS_TEXT[out.status]}'


def motion_violation(problem: Problem, traj: Trajectory, t: np.ndarray,
                     gam: np.ndarray | None = None, gamdd: np.ndarray | None = None):
    """(index into t, MotionMargin, value) of the first of the times ``t`` where one of the
    model's motion margins is <= 0 (or not finite) along ``traj``, or None. ``gam``,
    ``gamdd``: the motion and its second derivative at t, if already at hand."""
    margins = problem.model.motion_margins
    if not margins or not len(t):
        return None
    y = traj.derivative(t, 0) if gam is None else gam
    ydd = traj.derivative(t, 2) if gamdd is None else gamdd
    yd = traj.derivative(t, 1) if any(mg.uses_velocity for mg in margins) else None
    first = None
    for mg in margins:
        g = np.asarray(mg.value(y, yd, ydd, problem.params), dtype=float)
        bad = np.flatnonzero(~(g > 0.0))
        if bad.size and (first is None or bad[0] < first[0]):
            first = (int(bad[0]), mg, float(g[bad[0]]))
    return first


def motion_message(t: float, mg, value: float) -> str:
    """The one-line reason of a motion margin failed at ``t``."""
    return f"infeasible at t={t:.6g} s: {mg.meaning} (the motion's {mg.name} = {value:.4g})"


def violated_margin(problem: Problem, z: np.ndarray):
    """(Margin, value) of the first margin <= 0 at the solution row z, or None."""
    if not problem.sym.margins or not np.all(np.isfinite(z)):
        return None
    g = problem.sym.f_step_margins(z, problem.p).full().ravel()
    bad = np.flatnonzero(~(g > 0.0))
    if bad.size == 0:
        return None
    finite = [i for i in bad if np.isfinite(g[i])]   # a NaN margin follows from another one
    i = int(finite[0] if finite else bad[0])
    return problem.sym.margins[i], float(g[i])

