"""The feedforward node's goals: taken as they arrive, queued, solved, accepted or refused.

A goal on ``desired_outputs`` is checked on arrival (cheap: ``loop.goals.check_goal``) and
refused at once if unusable, else queued (``loop.goalqueue.GoalQueue``: the newest
supersedes the waiting ones; one is solved at most every ``min_goal_interval``); a sender
that may send a goal again marks its copies with one send id in header.frame_id, and the
first copy is taken (the last ``SEEN`` ids are remembered). A queued goal is then fitted to
the limits (retimed where ``retime``) and spliced into the plan (``Planner.fit``,
``Planner.submit``), or refused with the reason, in the status and the log. Refusals in a
burst share one status message (within ``REFUSAL_STATUS_S``) and one log line a second
(``REFUSAL_LOG_S``; logging costs ~1 ms in rclpy). Goals of the action ``~/follow_outputs``
come through ``accept_goal``, ``refuse`` and ``stop_motion`` (:mod:`ul_inverse.ros.follow`).

``GoalIntake`` holds these methods of ``FeedforwardNode``; it uses the node's planner, goal
queue, time axis, locks and publishers (``planner``, ``goals``, ``axis``, ``plan_lock``,
``snap``, ``jobs``, ``publish_plan``, ``publish_status``, ``plan_time``), so it is not used
on its own.
"""
from __future__ import annotations

import math
import time

from ..loop.goalqueue import QueueFull, Waiting
from ..loop.goals import GoalError, check_goal
from . import messages as msgs

SEEN = 32          # send ids remembered, to take a goal sent again once
REFUSAL_STATUS_S = 0.05  # s (wall): refusals closer than this share one status message
REFUSAL_LOG_S = 1.0      # s (wall): refusals closer than this to a logged one: counted only


class GoalIntake:
    """The goal methods of ``FeedforwardNode`` (module docstring)."""

    def on_goal(self, msg, info) -> None:
        self._take_goal(msg, info)      # cheap, here; the solve: below or the thread
        if self.sim:
            self._solve_due()
        elif self.jobs.empty():
            self.jobs.put(('due',))     # wake the planner thread

    def _take_goal(self, msg, info) -> None:
        """A goal as it arrives: refused at once if unusable, else queued to be solved
        (loop/goalqueue.py: cheap, so that a flood of goals never backs up)."""
        received = time.perf_counter()
        digest = msgs.goal_digest(msg)
        send_id = msgs.send_id(msg)
        if send_id is not None:
            if send_id in self.seen:
                return              # a copy sent again of a goal taken already
            self.seen = (self.seen + [send_id])[-SEEN:]
        if isinstance(info, dict) and info.get('source_timestamp') and \
                info.get('received_timestamp'):   # sender -> middleware, wall clocks
            self.goal_info['goal_transport_ms'] = \
                (info['received_timestamp'] - info['source_timestamp']) / 1e6
        try:
            goal = check_goal(msgs.goal_from_msg(msg, self.axis), self.model.output_names,
                              moving_end=self.planner.under_way)
            gone = self.goals.push(Waiting(goal, (digest, received)))
        except (GoalError, QueueFull) as exc:
            self.goals.reject()         # (the planner's own counts: its thread)
            self.planner.last_error = f'goal refused: {exc}'
            self._refused(digest, exc, now=time.monotonic())
            return
        for w in gone:
            self.get_logger().debug(f'goal {w.tag[0]} superseded by {digest}')

    def on_goal_timer(self) -> None:
        if self.sim:        # (wall clock: the planner thread comes back by itself)
            self._solve_due()
        if self.status_dirty:
            self.publish_status()

    def _solve_due(self) -> None:
        """Solve the oldest waiting goal once min_goal_interval has passed."""
        item = self.goals.pop(time.monotonic())
        if item is not None:
            try:
                self._solve_goal(item)
            finally:
                self.goals.finished(time.monotonic())

    def _refused(self, digest: str, exc: Exception, now: float | None = None) -> None:
        """Status and log; with ``now`` (a refusal on arrival), refusals in a burst
        share one status message (sent at once, or by on_goal_timer) and one log line
        a second (logging costs ~1 ms in rclpy)."""
        self.goal_info.update(goal=digest, goal_status='refused', goal_note=str(exc))
        if now is None or now - self.refusal_logged[0] >= REFUSAL_LOG_S:
            more = self.refusal_logged[1]
            self.get_logger().error(f'goal {digest} refused: {exc}' + (
                f' ({more} more refused since the last such line)' if more else ''))
            self.refusal_logged = (now if now is not None else -math.inf, 0)
        else:
            self.refusal_logged = (self.refusal_logged[0], self.refusal_logged[1] + 1)
        self.level, self.message = 'warn', f'goal refused: {exc}'
        if now is not None and now - self.refusal_status_at < REFUSAL_STATUS_S:
            self.status_dirty = True
            return
        self.refusal_status_at = now if now is not None else -math.inf
        self.publish_status()

    def _solve_goal(self, item) -> None:
        digest, received = item.tag
        try:
            self.accept_goal(item.goal, digest, received)
        except GoalError as exc:
            self._refused(digest, exc)

    def accept_goal(self, goal, digest: str, received: float | None = None):
        """Fit and splice ``goal`` into the plan now (GoalError if refused: the plan stays);
        the plan and the status published, a running action goal preempted. The report."""
        received = time.perf_counter() if received is None else received
        with self.plan_lock:
            fitted = self.planner.fit(goal)     # retimed to the limits (retime:=true)
            t = self.plan_time()
            report = self.planner.submit(fitted.goal, t, note=fitted.note)
            self.publish_plan(t)
            if not self.sim:
                self.snap = self.planner.snapshot()
        if self.action is not None:
            self.action.preempt(digest)
        latency = 1e3 * (time.perf_counter() - received)
        self.goal_info.update(goal=digest, goal_status='accepted', goal_note=report.note,
                              goal_latency_ms=latency, goal_t_accepted=t,
                              goal_t_splice=report.t_splice,
                              goal_t_first=report.t_first, goal_t_end=report.t_end,
                              goal_duration=report.t_end - report.t_first,
                              goal_given_duration=fitted.retiming.original_duration
                              if fitted.changed else report.t_end - report.t_first,
                              goal_retimed=fitted.changed)
        self.level, self.message = 'ok', (
            f'goal {digest} from t={report.t_splice:.6g} s, reaches its first point at '
            f'{report.t_first:.6g} s, ends {report.t_end:.6g} s: {report.note}')
        self.get_logger().info(self.message + f' (checked {report.check.steps} steps in '
                               f'{1e3 * report.check.solve_time:.1f} ms)')
        self.publish_status()
        return report

    def refuse(self, digest: str, exc: Exception) -> None:
        """A goal refused (logged, in the status)."""
        self._refused(digest, exc)

    def stop_motion(self, t: float, digest: str) -> float:
        """Stop along a stop that solves (a cancelled action goal); when it is at rest."""
        with self.plan_lock:
            t_end = self.planner.stop(t)
            self.publish_plan(t)
            if not self.sim:
                self.snap = self.planner.snapshot()
        self.level, self.message = 'ok', f'goal {digest} cancelled: at rest from ' \
            f't={t_end:.6g} s'
        self.get_logger().info(self.message)
        self.publish_status()
        return t_end
