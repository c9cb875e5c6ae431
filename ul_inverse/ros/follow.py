"""The feedforward's action ``~/follow_outputs`` (ul_inverse_interfaces/action/FollowOutputs).

Like control_msgs/FollowJointTrajectory, for the model's outputs:

- **Goal**: ``trajectory`` (the semantics of the topic ``desired_outputs``) and tolerances.
  The goal callback checks and solves it at once, as a goal on the topic is (retimed with
  ``retime:=true``): a goal the feedforward cannot follow is *rejected*, the reason in the
  node's log, ``~/status`` and ``/diagnostics`` (the action protocol's answer has no room for
  it); an accepted goal is in the plan already.
- **Feedback** at ``FEEDBACK_HZ`` (wall clock): the outputs desired by the plan, the
  measured ones (topic ``outputs``, subscribed while a goal runs; empty until one
  arrives) and their difference, at the
  stamp of the measurement (else at the plan's time), and the time from the goal's first
  point and to its end.
- **Result** (``error_code``, ``error_string``): SUCCESSFUL once the plan's time passes the
  goal's end (within ``goal_tolerance`` of its last point, where given, by
  ``goal_time_tolerance``); PATH_TOLERANCE_VIOLATED (the machine is stopped) or
  GOAL_TOLERANCE_VIOLATED; PREEMPTED when a newer goal (action or topic) replaces it;
  CANCELED once a cancelled goal has come to rest along a stop that solves
  (``Planner.stop``).

An accepted goal is EXECUTING at once (``handle.execute()``), but its execute callback is
scheduled only when its result is known (:class:`DeferredActionServer`): rclpy's executor
resumes a waiting coroutine on every turn, so an execute callback that waited for the
end would keep the node's single thread busy. Nothing here blocks and no callback waits
for another.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from ..loop.goals import GoalError, check_goal
from . import messages as msgs

FEEDBACK_HZ = 25.0      # feedback and the goals' checks [Hz, wall clock]


def interface():
    """The action type, or None where ul_inverse_interfaces is not built (./setup.sh)."""
    try:
        from ul_inverse_interfaces.action import FollowOutputs
    except ImportError:
        return None
    return FollowOutputs


class DeferredActionServer(ActionServer):
    """An ActionServer whose ``handle.execute()`` moves the goal to EXECUTING (status
    published) but holds its execute callback until :meth:`finish` is called, when the
    result is known (see the module docstring)."""

    def __init__(self, *args, **kwargs):
        self.held: dict[bytes, Any] = {}     # goal id -> its execute callback, held
        super().__init__(*args, **kwargs)

    def notify_execute(self, goal_handle, execute_callback):
        self.held[bytes(goal_handle.goal_id.uuid)] = execute_callback

    def finish(self, goal_handle) -> None:
        """Run the held execute callback (it sets the terminal state and the result)."""
        callback = self.held.pop(bytes(goal_handle.goal_id.uuid), None)
        super().notify_execute(goal_handle, callback)


@dataclass
class Running:
    """One accepted goal of the action."""
    digest: str
    t_first: float
    t_end: float
    target: np.ndarray                      # the last point's outputs
    path_tol: np.ndarray | None
    goal_tol: np.ndarray | None
    time_tol: float
    handle: Any = None
    result: tuple[int, str] | None = None   # (error_code, error_string) once it is over
    stop_end: float | None = None           # cancelled: when the stop is at rest
    extra: dict = field(default_factory=dict)


class FollowOutputsServer:
    """``~/follow_outputs`` of a FeedforwardNode (see the module docstring)."""

    def __init__(self, node, action_type):
        self.node, self.A = node, action_type
        self.R = action_type.Result
        self.m = node.model.m
        self.names = list(node.model.output_names)
        self.pending: dict[int, Running] = {}       # accepted, handle not yet given
        self.running: dict[bytes, Running] = {}
        self.finished: dict[bytes, Running] = {}
        self.actual: tuple[float, np.ndarray] | None = None     # (t, outputs) measured
        self.outputs_sub = None     # subscribed while goals run (200 Hz from the plant)
        self.server = DeferredActionServer(node, action_type, '~/follow_outputs',
                                   execute_callback=self.on_execute,
                                   goal_callback=self.on_goal,
                                   handle_accepted_callback=self.on_accepted,
                                   cancel_callback=self.on_cancel)
        node.create_timer(1.0 / FEEDBACK_HZ, self.on_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def name(self) -> str:
        return self.node.resolve_action_name('~/follow_outputs')

    # --- callbacks of the action server ---------------------------------------------------
    def on_goal(self, request) -> GoalResponse:
        node = self.node
        digest = msgs.goal_digest(request.trajectory)
        try:
            path_tol = self._tolerance(request.path_tolerance, 'path_tolerance')
            goal_tol = self._tolerance(request.goal_tolerance, 'goal_tolerance')
            time_tol = float(request.goal_time_tolerance)
            if not (math.isfinite(time_tol) and time_tol >= 0):
                raise GoalError(f'goal_time_tolerance must be >= 0, got {time_tol!r}')
            goal = check_goal(msgs.goal_from_msg(request.trajectory, node.axis),
                              node.model.output_names, moving_end=node.planner.under_way)
        except GoalError as exc:
            node.goals.reject()             # counted as the topic's refusals on arrival
            node.planner.last_error = f'goal refused: {exc}'
            node.refuse(digest, exc)
            return GoalResponse.REJECT
        try:
            report = node.accept_goal(goal, digest)     # (the planner counts refusals)
        except GoalError as exc:
            node.refuse(digest, exc)
            return GoalResponse.REJECT
        target = np.asarray(goal.positions[-1], dtype=float)
        self.pending[id(request)] = Running(digest, report.t_first, report.t_end, target,
                                            path_tol, goal_tol, time_tol)
        return GoalResponse.ACCEPT

    def on_accepted(self, handle) -> None:
        run = self.pending.pop(id(handle.request))
        run.handle = handle
        self.running[bytes(handle.goal_id.uuid)] = run
        handle.execute(self.on_execute)     # EXECUTING; the callback runs at the end
        if self.outputs_sub is None:
            self.outputs_sub = msgs.subscription(self.node, JointState, 'outputs',
                                                 self.on_outputs, 10)
        self.node.get_logger().info(f'action goal {run.digest} accepted: ends at '
                                    f't={run.t_end:.6g} s')

    def on_cancel(self, handle) -> CancelResponse:
        run = self.running.get(bytes(handle.goal_id.uuid))
        return CancelResponse.ACCEPT if run is not None and run.result is None else \
            CancelResponse.REJECT

    def on_execute(self, handle):
        """Called once the result is known (``server.finish``): the terminal state."""
        run = self.finished.pop(bytes(handle.goal_id.uuid))
        code, text = run.result
        if code == self.R.CANCELED and handle.is_cancel_requested:
            handle.canceled()
        elif code == self.R.SUCCESSFUL:
            handle.succeed()
        else:
            handle.abort()
        return self.R(error_code=code, error_string=text)

    # --- from the node ------------------------------------------------------------------
    def preempt(self, digest: str) -> None:
        """A newer goal was accepted (action or topic): every running goal is over."""
        for run in list(self.running.values()) + list(self.pending.values()):
            if run.result is None and run.digest != digest:
                run.result = (self.R.PREEMPTED, f'preempted by goal {digest}')

    def on_outputs(self, msg) -> None:
        ns, y, _, _ = msgs.joint_state_arrays(msg, self.names)
        if y is not None and np.all(np.isfinite(y)):
            self.actual = (self.node.axis.seconds(ns), y)

    def on_timer(self) -> None:
        if not self.running:
            return
        t = self.node.plan_time()
        for key, run in list(self.running.items()):
            if run.result is None:
                self._follow(run, t)
            if run.result is not None:
                del self.running[key]
                self.finished[key] = run
                code, text = run.result
                if code in (self.R.SUCCESSFUL, self.R.PREEMPTED):
                    self.node.get_logger().info(f'action goal {run.digest}: {text}')
                else:
                    self.node.get_logger().warning(f'action goal {run.digest}: {text}')
                self.server.finish(run.handle)
        if not self.running and not self.pending and self.outputs_sub is not None:
            self.node.destroy_subscription(self.outputs_sub)
            self.outputs_sub, self.actual = None, None

    # --- the checks ---------------------------------------------------------------------
    def _tolerance(self, values, name: str) -> np.ndarray | None:
        v = np.asarray(values, dtype=float)
        if v.size == 0:
            return None
        if v.shape != (self.m,) or not np.all(np.isfinite(v)) or np.any(v < 0):
            raise GoalError(f'{name} must be empty or {self.m} numbers >= 0 (one per '
                            f'output: {", ".join(self.names)}), got {v.tolist()}')
        return v

    def _follow(self, run: Running, t: float) -> None:
        """Feedback at ``t`` (the plan's present), then the checks. The measured outputs are
        compared with the plan at their own time; outputs from before the plan's kept past
        (a plant far behind) are too old to compare: the feedback then carries the plan at
        ``t`` alone, and the checks wait for newer outputs."""
        t_y, y = self.actual if self.actual is not None else (t, None)
        desired = self.node.desired_outputs(t_y)
        stale = desired is None and y is not None
        if stale:
            t_y, y = t, None
            desired = self.node.desired_outputs(t)
        error = None if desired is None or y is None else y - desired
        if desired is not None:
            self._feedback(run, t, t_y, desired, y, error)
        if run.stop_end is not None:
            if t >= run.stop_end:
                run.result = (self.R.CANCELED, f'cancelled: at rest from t={run.stop_end:.6g} s')
            return
        if run.handle.is_cancel_requested:
            self._stop(run, t, 'cancelled')
            return
        if run.t_first <= t_y <= run.t_end and error is not None and \
                run.path_tol is not None and self._off_the_path(run, t, t_y, error):
            return
        if t >= run.t_end:
            self._at_the_end(run, t, t_y, y, stale)

    def _feedback(self, run: Running, t: float, t_y: float, desired, y, error) -> None:
        fb = self.A.Feedback()
        fb.stamp = msgs.time_msg(self.node.axis.ns(t_y))
        fb.output_names = self.names
        fb.desired = desired.tolist()
        fb.time_from_start = t - run.t_first
        fb.time_to_end = run.t_end - t
        if y is not None:
            fb.actual, fb.error = y.tolist(), error.tolist()
        run.handle.publish_feedback(fb)

    def _off_the_path(self, run: Running, t: float, t_y: float, error) -> bool:
        """Stops the motion with PATH_TOLERANCE_VIOLATED if an output is off its tolerance."""
        bad = [i for i in range(self.m)
               if run.path_tol[i] > 0 and abs(error[i]) > run.path_tol[i]]
        if not bad:
            return False
        what = ', '.join(f'{self.names[i]} off by {error[i]:+.4g} (tolerance '
                         f'{run.path_tol[i]:g})' for i in bad)
        self._stop(run, t, None)
        run.result = (self.R.PATH_TOLERANCE_VIOLATED,
                      f'path tolerance violated at t={t_y:.6g} s: {what}; stopping')
        return True

    def _at_the_end(self, run: Running, t: float, t_y: float, y, stale: bool) -> None:
        """At or after the goal's end: success, or the goal tolerance once time_tol lapsed."""
        if run.goal_tol is None:
            run.result = (self.R.SUCCESSFUL, f'reached the end at t={run.t_end:.6g} s')
            return
        off = None if y is None else np.abs(y - run.target)
        within = off is not None and t_y >= run.t_end and all(
            run.goal_tol[i] <= 0 or off[i] <= run.goal_tol[i] for i in range(self.m))
        if within:
            run.result = (self.R.SUCCESSFUL, f'within the goal tolerance at t={t_y:.6g} s')
        elif t > run.t_end + run.time_tol:
            if off is not None:
                what = ', '.join(f'{self.names[i]} off by {off[i]:.4g} (tolerance '
                                 f'{run.goal_tol[i]:g})' for i in range(self.m)
                                 if run.goal_tol[i] > 0 and off[i] > run.goal_tol[i])
            elif stale:
                what = (f'the last measured outputs (topic outputs) are from '
                        f't={self.actual[0]:.6g} s, before the plan kept')
            else:
                what = 'no measured outputs (topic outputs)'
            run.result = (self.R.GOAL_TOLERANCE_VIOLATED,
                          f'not within the goal tolerance {run.time_tol:g} s after the end '
                          f'(t={run.t_end:.6g} s): {what}')

    def _stop(self, run: Running, t: float, why: str | None) -> None:
        try:
            run.stop_end = self.node.stop_motion(t, run.digest)
        except GoalError as exc:
            run.result = (self.R.FAILED, f'{why or "stopping"}: {exc}')
