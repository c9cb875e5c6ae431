"""feedforward: the servo-constraint DAE solved online, in a receding window.

Subscribes ``desired_outputs`` (trajectory_msgs/JointTrajectory with the model's output
names; header.stamp 0 means now); publishes ``control`` (u_d now), ``predicted_state``
(q_d, v_d now), ``plan`` and ``control_plan`` (the window ahead), and its status on
``~/status`` (latched; ``feedforward/status`` under the default name) and ``/diagnostics``.
Goals also come as the action ``~/follow_outputs`` (:mod:`ul_inverse.ros.follow`:
accepted or rejected at once, feedback, a result; it reads the plant's ``outputs``).
Every message is stamped with the time it is planned for. The planning itself lives in
:mod:`ul_inverse.loop.planner` (no ROS there); this node converts messages and keeps time,
and takes goals as :mod:`ul_inverse.ros.feedforward_goals` says.

Time: with ``use_sim_time`` the node answers every /clock tick (the plant's lockstep:
control for the tick's time, replans and status on the tick's time), so a run is a
deterministic function of the clock and the goals; otherwise timers on the wall clock at
``publish_rate`` and ``replan_period``.

    ul-inverse feedforward [SYSTEM] [--ros-args -p name:=value ... --params-file FILE]
"""
from __future__ import annotations

import math
import queue
import sys
import threading
import time
from typing import Sequence

import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNodeMixin, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.analysis import pointwise, realization
from ..core.problem import Problem
from ..loop.goal_limits import node_limits, with_reserve
from ..loop.goalqueue import GoalQueue
from ..loop.latency import MessageLatency
from ..loop.planner import Planner, PlannerConfig
from ..loop.settings import FEEDFORWARD
from . import follow
from . import messages as msgs
from .common import node_main
from .feedforward_goals import GoalIntake
from .params import declare_model, declare_settings, model_values, refuse_changes

GOAL_POLL_S = 0.02 # s (wall): how often a goal held back by min_goal_interval is looked at
GIL_SWITCH_S = 0.0005    # s: how soon the control timer gets the interpreter back


class FeedforwardNode(GoalIntake, Node):
    """The feedforward (see the module docstring); ``system`` overrides the parameter.
    Unmanaged: configured and active from the start (:class:`ManagedFeedforwardNode`: the
    lifecycle node)."""

    managed = False

    def __init__(self, system: str | None = None):
        super().__init__('feedforward', parameter_overrides=msgs.system_override(system))
        self.io_on, self.io_entities, self.action = False, [], None
        refuse_changes(self)
        if not self.managed:
            self.configure_feedforward()
            self.activate_feedforward()

    def configure_feedforward(self) -> None:
        """Parameters checked, the model built, its kernel compiled or loaded, the plan to
        hold solved (raises with the reason if any of it cannot be done)."""
        model, values = declare_model(self)
        self.model = model
        self.problem = Problem(model, model_values(model, values))
        self.settings = p = self._declare_settings()
        self.sim = bool(self.get_parameter('use_sim_time').value)
        self._make_planner(p)

    def activate_feedforward(self) -> None:
        """Subscribe and publish: goals, the clock or the control timer, status, the
        action (the entities made here are destroyed by ``deactivate_feedforward``)."""
        before = self._entities()
        self.io_on = True
        self._make_io(self.settings)
        self.io_entities = [e for e in self._entities() if e not in before]
        self.publish_plan(self._now())
        model = self.model
        motion = (f' moving at {np.round(self.planner.start_velocity, 6).tolist()}/s'
                  if self.planner.under_way else '')
        self.get_logger().info(
            f'{model.name}: holding {np.round(self.planner.start_outputs, 6).tolist()}'
            f'{motion}, '
            f'{self.planner.options.method} dt={self.planner.dt:g} s, horizon '
            f'{self.planner.config.horizon:g} s, realization {self.realization}, '
            f'{self._limits_phrase()}, '
            f'{"simulated time (answers every /clock tick)" if self.sim else "wall clock"}')

    def deactivate_feedforward(self) -> None:
        """Stop subscribing and publishing (the machine holds on its own; the plan is
        kept: activating again continues it)."""
        self._stop_worker()
        if self.action is not None:
            self.action.server.destroy()
            self.action = None
        for e in self.io_entities:
            kind = type(e).__name__
            if kind == 'Publisher':
                self.destroy_publisher(e)
            elif kind == 'Subscription':
                self.destroy_subscription(e)
            elif kind == 'Timer':
                self.destroy_timer(e)
        self.io_entities = []

    def _stop_worker(self) -> None:
        """End the planner's thread (wall clock) after its current job."""
        self.io_on = False
        worker = getattr(self, 'worker', None)
        if worker is not None and worker.is_alive():
            self.jobs.put(('due',))
            worker.join(timeout=5.0)

    def destroy_node(self):
        # first the planner's thread: a job still running would publish through
        # destroyed publishers ("InvalidHandle: ... destruction was requested")
        self._stop_worker()
        return super().destroy_node()

    def _entities(self) -> list:
        return [*self.publishers, *self.subscriptions, *self.timers]

    def _make_planner(self, p: dict) -> None:
        origin = p['time_origin']
        if origin < 0:
            origin = 0.0 if self.sim else math.floor(self.get_clock().now().nanoseconds / 1e9)
        self.axis = msgs.TimeAxis.make(origin, p['dt'])
        config = PlannerConfig(dt=p['dt'], horizon=p['horizon'], method=p['method'],
                               splice_lead=p['splice_lead'],
                               transition_time=p['transition_time'],
                               check_horizon=p['check_horizon'],
                               full_resolve=p['full_resolve'],
                               limits=with_reserve(node_limits(self.model, p['limits_file']),
                                                   p['feedback_reserve']),
                               retime=p['retime'])
        self.replan_period = p['replan_period']
        self.stride = max(1, int(round(p['plan_step'] / p['dt'])))
        self.planner = Planner(self.problem, config, t_now=self._now(),
                               start_outputs=p['start_outputs'] or None,
                               start_velocity=p['start_velocity'] or None)
        z0 = self.planner.row(self.planner.k_root)
        L = self.problem.sym.layout
        _, p_rank = pointwise(self.problem, z0[L.q], z0[L.v], z0[L.u])
        self.realization = realization(p_rank, self.model.m)
        self.next_replan = self._now() + self.replan_period
        self.last_tick: float | None = None
        self.goal_info = {'goal': 'none', 'goal_status': 'none', 'goal_note': '',
                          'goal_latency_ms': 0.0}
        self.level, self.message = 'ok', 'holding the start outputs'
        self.published = 0
        self.clock_latency = MessageLatency()   # /clock from the plant (sim time)
        self.goals = GoalQueue(min_interval=p['min_goal_interval'])   # goalqueue.py
        self.status_dirty, self.refusal_status_at = False, -math.inf
        self.refusal_logged = (-math.inf, 0)    # (when, refusals not logged since)

    def _limits_phrase(self) -> str:
        cfg = self.planner.config
        if cfg.limits is None:
            return 'no limits'
        return (f'limits from {cfg.limits.where} '
                f'(retime {"on" if cfg.retime else "off"})')

    def _make_io(self, p: dict) -> None:
        self.plan_lock = threading.RLock()      # the planner: its thread and the action's
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_control = msgs.publisher(self, JointState, 'control', msgs.STREAM_DEPTH)
        self.pub_state = msgs.publisher(self, JointState, 'predicted_state',
                                        msgs.STREAM_DEPTH)
        self.pub_plan = msgs.publisher(self, JointTrajectory, 'plan', latched)
        self.pub_control_plan = msgs.publisher(self, JointTrajectory, 'control_plan', latched)
        self.pub_status = msgs.StatusPublisher(self, self.model.name)  # ~/status, /diagnostics
        # goals: one volatile reader, which every sender matches (a transient-local one
        # would make each default publisher warn of incompatible QoS); a sender that may
        # send a goal again (ul-inverse goal, when discovery lags) marks its copies with
        # one send id in header.frame_id, and the first copy is taken
        self.seen: list[str] = []
        self.create_subscription(JointTrajectory, 'desired_outputs', self.on_goal,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.VOLATILE))
        if self.sim:
            msgs.subscription(self, ClockMsg, '/clock', self.on_clock,
                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        else:
            # wall clock: the control timer only publishes from a snapshot of the plan;
            # replans and goals run in a worker thread, so that a long solve never
            # delays a control message (the compiled kernel releases the GIL)
            sys.setswitchinterval(GIL_SWITCH_S)
            self.jobs: queue.Queue = queue.Queue()
            self.snap = self.planner.snapshot()
            self.worker = threading.Thread(target=self._work, name='planner', daemon=True)
            self.worker.start()
            self.create_timer(1.0 / p['publish_rate'], self.on_timer)
        self.action = None
        action_type = follow.interface()
        if action_type is None:
            self.get_logger().warning('no action ~/follow_outputs: ul_inverse_interfaces '
                                      'is not installed (./setup.sh builds it); goals on '
                                      'desired_outputs only')
        else:
            self.action = follow.FollowOutputsServer(self, action_type)
        self.create_timer(1.0 / p['status_rate'], self.on_status_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(GOAL_POLL_S, self.on_goal_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _declare_settings(self) -> dict:
        return declare_settings(self, FEEDFORWARD)

    # --- time ---------------------------------------------------------------------
    def _now(self) -> float:
        return self.axis.seconds(self.get_clock().now().nanoseconds)

    def on_clock(self, msg, info) -> None:
        self.clock_latency.add_info(info)
        t = self.axis.seconds(msgs.stamp_ns(msg.clock))
        if self.last_tick is not None and t <= self.last_tick:
            if t == self.last_tick:     # the clock repeated (our answer may be lost)
                self.publish_now(t)
            return
        self.last_tick = t
        self.tick(t)

    def on_timer(self) -> None:
        t = self._now()
        if t >= self.next_replan - 1e-9:
            self.jobs.put(('replan', t))
            self.next_replan = t + self.replan_period
        k0, rows = self.snap
        k = int(round(t / self.planner.dt))
        self._publish_row(k, rows[min(max(k - k0, 0), len(rows) - 1)])

    def _work(self) -> None:
        """The planner's thread (wall clock): replans and goals, one at a time."""
        while rclpy.ok() and self.io_on:
            try:
                job = self.jobs.get(timeout=self.goals.wait_time(time.monotonic(), 0.2))
            except queue.Empty:
                job = ('due',)
            try:
                with self.plan_lock:    # (the action's goals are solved in its callback)
                    if job[0] == 'replan':
                        self.replan(job[1])
                    self._solve_due()       # the newest of the goals taken so far
            except Exception as exc:        # keep planning; say what happened
                self.level, self.message = 'error', f'{type(exc).__name__}: {exc}'
                self.get_logger().error(self.message)
            with self.plan_lock:
                self.snap = self.planner.snapshot()

    def tick(self, t: float) -> None:
        if t >= self.next_replan - 1e-9:
            self.replan(t)
            self.next_replan = t + self.replan_period
        self.publish_now(t)

    # --- the plan: its time, its outputs, replans, publishing ------------------------
    def plan_time(self) -> float:
        """The plan's present: the last /clock tick under use_sim_time, else now."""
        return self.last_tick if (self.sim and self.last_tick is not None) else self._now()

    def desired_outputs(self, t: float) -> np.ndarray | None:
        """The plan's outputs at ``t`` (the grid time at or before it), None off the plan."""
        if self.sim:
            k = self.planner.grid_floor(t)
            z = self.planner.row(k) if self.planner.k_first <= k <= self.planner.k_last \
                else None
        else:
            k0, rows = self.snap
            k = int(math.floor(t / self.planner.dt + 1e-6))
            z = rows[k - k0] if 0 <= k - k0 < len(rows) else None
        if z is None or not np.all(np.isfinite(z)):
            return None
        return np.asarray(self.problem.Phi(z[self.problem.sym.layout.q]), dtype=float)

    def replan(self, t: float) -> None:
        report = self.planner.replan(t)
        if not report.ok:
            self.level, self.message = 'error', self.planner.last_error
            self.get_logger().error(self.planner.last_error)
            self.publish_status()
        self.publish_plan(t)

    def publish_now(self, t: float) -> None:
        k = self.planner.grid_floor(t) if self.sim else int(round(t / self.planner.dt))
        z = self.planner.row(k)
        if not np.all(np.isfinite(z)):      # never published (the planner keeps none)
            return
        self._publish_row(k, z)

    def _publish_row(self, k: int, z) -> None:
        if not np.all(np.isfinite(z)):
            return
        L = self.problem.sym.layout
        ns = self.axis.grid_ns(k)
        self.pub_control.publish(msgs.joint_state(ns, self.model.u_names, effort=z[L.u]))
        self.pub_state.publish(msgs.joint_state(ns, self.model.q_names, position=z[L.q],
                                                velocity=z[L.v]))
        self.published += 1

    def publish_plan(self, t: float) -> None:
        ks, rows = self.planner.window(t, self.stride)
        L = self.problem.sym.layout
        times = [self.axis.grid_ns(k) for k in ks]
        self.pub_plan.publish(msgs.trajectory_msg(times[0], times, self.model.q_names,
                                                  positions=rows[:, L.q],
                                                  velocities=rows[:, L.v]))
        self.pub_control_plan.publish(msgs.trajectory_msg(times[0], times,
                                                          self.model.u_names,
                                                          efforts=rows[:, L.u]))

    def on_status_timer(self) -> None:
        self.publish_status()

    def publish_status(self) -> None:
        self.status_dirty = False
        s = self.planner.summary()
        t = self.last_tick if self.sim else self._now()
        t = t if t is not None else 0.0
        values = {'system': self.model.name, 'method': self.planner.options.method,
                  'dt': self.planner.dt, 'horizon': self.planner.config.horizon,
                  'realization': self.realization, 't': t,
                  'plan_end': self.planner.t_last, 'plan_lead_s': self.planner.t_last - t,
                  'published': self.published, **s, **self.goal_info,
                  **self.goals.counts()}
        values['goals_refused'] = s['goals_refused'] + \
            values['goals_refused_on_arrival']
        if self.sim:        # how late the plant's ticks arrive (loop/latency.py)
            values.update(self.clock_latency.summary('clock'))
        w = self.planner.last_window
        if w is not None:
            values['last_window_steps'] = w.steps
            values['last_window_us_per_step'] = w.us_per_step
        self.pub_status.publish(self.axis.ns(t), self.level, self.message, values)


class ManagedFeedforwardNode(LifecycleNodeMixin, FeedforwardNode):
    """The feedforward as a managed (lifecycle) node (``--managed``): unconfigured at
    start; configure = parameters checked, the model built, the kernel compiled or
    loaded, the hold solved; activate = subscribe and publish; deactivate = stop (the
    machine holds); cleanup = model and plan dropped (the parameters stay: read-only)."""

    managed = True

    def __init__(self, system: str | None = None):
        FeedforwardNode.__init__(self, system)
        LifecycleNodeMixin.__init__(self, enable_communication_interface=True)

    def on_configure(self, state) -> TransitionCallbackReturn:
        return self._transition('configure', self.configure_feedforward)

    def on_activate(self, state) -> TransitionCallbackReturn:
        result = self._transition('activate', self.activate_feedforward)
        return super().on_activate(state) if result == TransitionCallbackReturn.SUCCESS \
            else result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        result = self._transition('deactivate', self.deactivate_feedforward)
        return super().on_deactivate(state) if result == TransitionCallbackReturn.SUCCESS \
            else result

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        return self._transition('cleanup', self._drop)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        return self._transition('shutdown', self.deactivate_feedforward)

    def _drop(self) -> None:
        for name in ('planner', 'problem', 'model', 'settings'):
            self.__dict__.pop(name, None)

    def _transition(self, name: str, step) -> TransitionCallbackReturn:
        try:
            step()
        except Exception as exc:        # one line with the reason, the node stays up
            self.get_logger().error(f'{name} failed: {type(exc).__name__}: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info(f'{name}: done')
        return TransitionCallbackReturn.SUCCESS


def main(argv: Sequence[str] | None = None) -> int:
    return node_main('feedforward', FeedforwardNode, FEEDFORWARD, argv,
                     description='The feedforward node: inverse dynamics of the desired '
                     'outputs, online.', managed_class=ManagedFeedforwardNode)
