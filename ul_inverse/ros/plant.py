"""plant: the simulated machine, closing the loop around the feedforward .

Integrates the model's forward dynamics M v' = Q (RK4 at ``rate``) with its own parameter
set (so a model mismatch can be set: ``-p m:=110.0``), or with ``engine:=mujoco`` the
machine's URDF (or ``mjcf``) in MuJoCo (:mod:`ul_inverse.loop.mujoco_plant`), under
u = u_ff + feedback (``config/gains/<system>.yaml``, ``gains.<input>.<name>:=[kp, kd]``).
u_ff, q_d, v_d are the feedforward's ``control_plan``/``plan`` interpolated at the plant's
time (falling back to the latest ``control``/``predicted_state``:
:mod:`ul_inverse.loop.plant_inputs`). Publishes ``joint_states``, ``outputs``,
``applied_control`` every ``step_period``, ``visualization``
(the machine, drawn by :mod:`ul_inverse.ros.markers`), ``/clock`` with ``sim_time``, and
its status on ``~/status`` (``plant/status``) and ``/diagnostics`` (controls received, how
late they came, steps without a plan: :mod:`ul_inverse.loop.latency`).

Simulated time (``sim_time:=true``): the plant owns the clock. It publishes /clock(t),
waits until the feedforward has answered for t (a ``control`` stamped after the previous
tick), advances one ``step_period`` and publishes the next tick: a lockstep that is
deterministic and as fast as the two processes allow (``real_time_factor`` > 0 paces it).
Without an answer within ``lockstep_timeout`` s (wall) it advances anyway and warns.

Wall clock: the plant's time begins at its first tick (not when the node is made, which
would leave it behind its clock by its set-up); a timer every ``step_period`` advances it
to its clock; held up (a busy core), it catches up in pieces, taking the plans that came in
between, and calls again at once until it has caught up (:mod:`ul_inverse.loop.pacing`).

    ul-inverse plant [SYSTEM] [--ros-args -p sim_time:=true -p m:=110.0 ...]
"""
from __future__ import annotations

import time
from typing import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ..core.problem import Problem
from ..loop.gains import default_gains, gain_targets, gains_from_mapping
from ..loop.goal_limits import newly_saturated, node_limits, saturation_phrase
from ..loop.latency import LatencyStats, MessageLatency
from ..loop.mujoco_plant import make_engine
from ..loop.pacing import Pacing
from ..loop.plant_inputs import PlantInputs
from ..loop.settings import PLANT
from ..loop.simulation import initial_state
from ..loop.start_point import default_rest, start_motion
from ..paths import config_dir
from . import messages as msgs
from .common import node_main
from .params import (declare, declare_model, declare_settings, float_list, model_values,
                     refuse_changes)

RESEND_S = 0.2      # s (wall): a tick not answered by then is sent again
PLAN_DEPTH = 20     # plans kept until taken: after a hold-up, those for its times too
GAINS_USAGE = (('gains.<input>.<name>', '[kp, kd] of an input on a coordinate or output '
                '(defaults: config/gains/<system>.yaml)'),)


class PlantNode(Node):
    """The plant simulator (see the module docstring); ``system`` overrides the parameter."""

    def __init__(self, system: str | None = None):
        super().__init__('plant', parameter_overrides=msgs.system_override(system))
        refuse_changes(self)
        model, values = declare_model(self, plant=True)
        self.model = model
        self.problem = Problem(model, model_values(model, values))
        self.nominal = Problem(model, {k: v for k, v in values.items()
                                       if k in model.structural})
        p = declare_settings(self, PLANT)
        self._make_sim(p)
        self._make_io(p)
        self.publish_state(self.t_ns, None)
        own = {k: v for k, v in self.problem.params.items()
               if v != self.nominal.params.get(k)}
        self.get_logger().info(
            f'{model.name}: start at outputs {np.round(self.sim.outputs(), 6).tolist()}'
            + (f' moving at {np.round(self.start_rates, 6).tolist()}/s'
               if np.any(self.start_rates) else '')
            + (f', own parameters {own}' if own else '') + ', '
            f'{self.engine_note} at {p["rate"]:g} Hz, tick {self.period_ns / 1e9:g} s, '
            f'{"simulated time (lockstep)" if self.sim_time else "wall clock"}, '
            f'{saturation_phrase(self.limits)}; '
            f'gains {self.sim.gains.as_mapping(model)}')

    def _make_sim(self, p: dict) -> None:
        model, nominal = self.model, self.nominal
        self.sim_time, self.lockstep = p['sim_time'], p['lockstep']
        if self.get_parameter('use_sim_time').value and not self.sim_time:
            raise ValueError('use_sim_time:=true would wait for a /clock that only the '
                             'plant itself can publish: give the plant -p sim_time:=true '
                             '(it then owns the clock and publishes /clock) and the other '
                             'nodes -p use_sim_time:=true')
        self.h = 1.0 / p['rate']
        self.substeps = max(1, int(round(p['step_period'] / self.h)))
        self.period_ns = int(round(self.substeps * self.h * 1e9))
        self.timeout = p['lockstep_timeout']
        self.rtf = p['real_time_factor']
        self.duration_ns = int(round(p['duration'] * 1e9))
        y0, yd0 = start_motion(model, p['start_outputs'] or None,
                               p['start_velocity'] or None,
                               lambda: default_rest(nominal))
        q0, v0, u0 = initial_state(self.problem, y0, output_offset=p['initial_offset'],
                                   q_offset=p['initial_q_offset'], velocity=yd0)
        self.start_rates = yd0
        gains = self._declare_gains(nominal, q0, u0)
        if not p['feedback']:
            gains = gains_from_mapping(model, {})
        self.limits = node_limits(model, p['limits_file'])
        self.sim, self.engine_note = make_engine(
            self.problem, p['engine'], q0, v0, h=self.h, gains=gains, limits=self.limits,
            urdf_path=p['urdf'], mjcf_path=p['mjcf'])
        self.saturated_seen = self.sim.saturated.copy()     # at the last status
        self.inputs = PlantInputs(q0, v0, u0)    # what it applies besides its feedback
        now = 0 if self.sim_time else self.get_clock().now().nanoseconds
        # plans' times are seconds from epoch_ns; the plant's run from t0_ns, which on the
        # wall clock is its first tick: set up (discovery, the latched plans) it would
        # otherwise begin behind its clock, on times no plan covers (0.26-0.34 s idle,
        # 1.9-2.5 s under load, measured)
        self.epoch_ns = self.t0_ns = self.t_ns = now - now % self.period_ns
        self.begun = self.sim_time
        self.pacing = Pacing(self.period_ns)    # on the wall clock (loop/pacing.py)
        self.answered_ns = -1       # stamp of the latest control received
        self.any_answer = False
        # wall time the current tick was first sent, and last sent (re-sends)
        self.tick_since = self.sent_at = self.wall0 = time.monotonic()
        self.timeouts = 0
        # what arrives from the feedforward, and how late (loop/latency.py)
        self.lat = {'control': MessageLatency(), 'plan': MessageLatency(),
                    'control_plan': MessageLatency()}
        self.stamp_age = LatencyStats()     # wall clock: arrival - header stamp
        self.rtt = LatencyStats()           # sim_time: tick sent -> its control
        self.rtt_ns = -1                    # the tick whose round trip was taken
        self.controls = 0
        self.first_control_wall: float | None = None
        self.free_since: tuple[float, int] | None = None
        self.clock_sent_ns = -1
        self.done = self.failed = False
        self.wait_for_goals = p['wait_for_goals'] if self.sim_time else 0
        self.started = self.wait_for_goals == 0

    def _make_io(self, p: dict) -> None:
        self.markers = self._markers(p['visualization'])
        self.pub_js = msgs.publisher(self, JointState, 'joint_states', msgs.STREAM_DEPTH)
        self.pub_y = msgs.publisher(self, JointState, 'outputs', msgs.STREAM_DEPTH)
        self.pub_u = msgs.publisher(self, JointState, 'applied_control', msgs.STREAM_DEPTH)
        if self.sim_time:       # the clock source: /clock only when simulating time
            self.pub_clock = msgs.publisher(
                self, ClockMsg, '/clock',
                QoSProfile(depth=msgs.STREAM_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        plans = QoSProfile(depth=PLAN_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_status = msgs.StatusPublisher(self, self.model.name)  # ~/status, /diagnostics
        # the stream of "now" samples: under sim_time every answer counts (reliable);
        # on the wall clock the newest one does: best effort, so that over a lossy link
        # a lost sample is not waited for (reliable delivery holds the later ones back
        # until it is repaired), and the plans are what the plant applies anyway
        stream = 10 if self.sim_time else QoSProfile(
            depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        msgs.subscription(self, JointState, 'control', self.on_control, stream)
        msgs.subscription(self, JointState, 'predicted_state', self.on_state, stream)
        msgs.subscription(self, JointTrajectory, 'plan', self.on_plan, plans)
        msgs.subscription(self, JointTrajectory, 'control_plan', self.on_control_plan, plans)
        if not self.started:
            # the feedforward's latched status says when it has taken a goal (the goal
            # message itself may come before this node has matched its sender)
            msgs.subscription(self, DiagnosticArray, 'feedforward/status', self.on_ff_status,
                              latched)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / p['status_rate'], self.publish_status, clock=steady)
        if self.sim_time:
            self.create_timer(0.05, self.on_watchdog, clock=steady)
        else:
            self.create_timer(self.period_ns / 1e9, self.on_wall_timer)
            self.catch_up = self.create_guard_condition(self.on_wall_timer)

    def _markers(self, wanted: bool):
        try:
            from .markers import MarkerPublisher
            return MarkerPublisher(self, self.model, self.problem.params) if wanted else None
        except Exception as exc:        # drawing is optional: never stop the plant
            self.get_logger().warning(f'no visualization: {exc}')

    def _declare_gains(self, nominal, q0, u0):
        base = default_gains(nominal, config_dir(), q0, u0).as_mapping(self.model)
        table = {}
        for u_name in self.model.u_names:
            table[u_name] = {}
            for name in gain_targets(self.model):
                default = base.get(u_name, {}).get(name, [0.0, 0.0])
                value = declare(self, f'gains.{u_name}.{name}',
                                [float(x) for x in default],
                                f'[kp, kd] of {u_name} on {name}', array_of=float)
                if len(value) != 2:
                    raise ValueError(f'gains.{u_name}.{name} must be [kp, kd], got '
                                     f'{value!r}')
                value = float_list(value)
                if any(value):
                    table[u_name][name] = value
        return gains_from_mapping(self.model, table)

    # --- inputs from the feedforward ----------------------------------------------
    def _sec(self, ns) -> float:
        return (np.asarray(ns, dtype=np.int64) - self.epoch_ns) / 1e9

    def on_control(self, msg, info) -> None:
        self.lat['control'].add_info(info)
        ns, _, _, u = msgs.joint_state_arrays(msg, self.model.u_names)
        if u is None:
            return
        self._note_control(ns)
        self.inputs.last_u = u
        self.answered_ns = max(self.answered_ns, ns)
        self.any_answer = True
        if self.sim_time:
            self.try_advance()

    def on_state(self, msg) -> None:
        _, q, v, _ = msgs.joint_state_arrays(msg, self.model.q_names)
        if q is not None and v is not None:
            self.inputs.last_qv = (q, v)

    def on_plan(self, msg, info) -> None:
        self.lat['plan'].add_info(info)
        a = msgs.trajectory_arrays(msg, self.model.q_names)
        if a and a['positions'] is not None and a['velocities'] is not None:
            self.inputs.plan_x.update(self._sec(a['t_ns']), a['positions'], a['velocities'])
            if self.markers is not None:
                self.markers.set_planned_path(a['positions'])

    def on_control_plan(self, msg, info) -> None:
        self.lat['control_plan'].add_info(info)
        a = msgs.trajectory_arrays(msg, self.model.u_names)
        if a and a['efforts'] is not None:
            if self.inputs.plan_u.t is None:
                self.get_logger().info(f'first control plan from the feedforward, '
                                       f'{time.monotonic() - self.wall0:.2f} s after start')
            self.inputs.plan_u.update(self._sec(a['t_ns']), a['efforts'])

    def _note_control(self, ns: int) -> None:
        """Counts, the first arrival (logged), the stamp age or the lockstep round trip."""
        self.controls += 1
        if self.first_control_wall is None:
            self.first_control_wall = time.monotonic()
            self.get_logger().info(f'first control from the feedforward, '
                                   f'{self.first_control_wall - self.wall0:.2f} s after '
                                   'start')
        if not self.sim_time:
            self.stamp_age.add_ms((self.get_clock().now().nanoseconds - ns) / 1e6)
        elif ns >= self.clock_sent_ns > self.rtt_ns and \
                ns < self.clock_sent_ns + self.period_ns:
            self.rtt_ns = self.clock_sent_ns        # the answer to the tick we sent
            self.rtt.add_ms(1e3 * (time.monotonic() - self.tick_since))

    def publish_status(self) -> None:
        """plant/status: what came from the feedforward and how late (latched, 2 Hz)."""
        values = {'system': self.model.name, 't': (self.t_ns - self.t0_ns) / 1e9,
                  'controls': self.controls, 'fallback_steps': self.inputs.fallback_steps,
                  'lockstep_timeouts': self.timeouts}
        if self.inputs.plan_lead is not None:
            values['plan_lead_ms_min'] = 1e3 * self.inputs.plan_lead
        if not self.sim_time:
            values['wall_lag_ms_max'] = self.pacing.lag_ns_max / 1e6
        for name, lat in self.lat.items():
            values.update(lat.summary(name))
        if self.sim_time:
            values.update(self.rtt.summary('lockstep_rtt'))
        else:
            values.update(self.stamp_age.summary('control_stamp_age'))
        level, message = ('ok', 'following the feedforward') if self.controls else \
            ('warn', 'no control from the feedforward yet')
        for name, count in zip(self.model.u_names, self.sim.saturated):
            values[f'saturated_steps_{name}'] = int(count)
        cut = newly_saturated(self.model.u_names, self.sim.saturated, self.saturated_seen,
                              self.limits)
        self.saturated_seen = self.sim.saturated.copy()
        if cut:
            level, message = 'warn', cut
        self.pub_status.publish(self.t_ns, level, message, values)

    def on_ff_status(self, msg) -> None:
        values = msgs.status_values(msg)
        accepted = int(values.get('goals_accepted', '0') or 0)
        if not self.started and accepted >= self.wait_for_goals:
            self.started = True
            self.wall0 = time.monotonic()   # real_time_factor counts from here
            self.get_logger().info(f'the feedforward has accepted {accepted} goal(s): '
                                   'starting the clock')
            self.try_advance()

    # --- time -----------------------------------------------------------------------
    def answered(self) -> bool:
        return self.answered_ns > self.t_ns - self.period_ns

    def try_advance(self) -> None:
        if self.done or not self.started or not self.answered():
            return
        if self.rtf > 0 and (self.t_ns - self.t0_ns) / 1e9 > \
                (time.monotonic() - self.wall0) * self.rtf:
            return                  # paced: the watchdog comes back
        self.advance()

    def on_watchdog(self) -> None:
        """Every 50 ms (wall): re-send a tick nobody answered, pace, or go on alone."""
        if self.done:
            return
        now = time.monotonic()
        if not self.started:
            if now - self.sent_at > RESEND_S:
                self.publish_clock()
            return
        if not self.lockstep or self.answered():
            self.free_since = None
            self.try_advance()
            if not self.lockstep:
                while not self.done and self.rtf == 0 and \
                        time.monotonic() - now < 0.04:
                    self.advance()
            return
        if not self.any_answer or now - self.tick_since <= self.timeout:
            if now - self.sent_at > RESEND_S:
                self.publish_clock()   # the feedforward may have missed it (start-up)
            return
        # no answer within the timeout: go on at real time (plans held, or the last
        # control) until the feedforward answers a tick again
        if self.free_since is None:
            self.free_since = (now, self.t_ns)
            self.timeouts += 1
            self.get_logger().warning(
                f'no control for t={self.t_ns / 1e9:.3f} s within {self.timeout:g} s: '
                f'going on at real time without ({self.timeouts} times)')
        wall0, t0 = self.free_since
        while not self.done and self.t_ns - t0 < (now - wall0) * 1e9:
            self.advance()

    def on_wall_timer(self) -> None:
        """Advance to the wall clock, in pieces: still behind, trigger ``catch_up``, whose
        call (this one again) the executor makes right after taking the messages that came
        meanwhile, not a period later."""
        now = self.get_clock().now().nanoseconds
        if not self.begun:              # (see _make_sim)
            self.begun = True
            self.t0_ns = self.t_ns = now - (now - self.epoch_ns) % self.period_ns
        until = self.pacing.until(now, self.t_ns)
        stop = getattr(self, 'stop', None)      # (node_main's StopFlag: SIGINT, SIGTERM)

        def halted() -> bool:
            return self.done or (stop is not None and stop.requested)

        while not halted() and self.pacing.behind(until, self.t_ns):
            self.advance()
        if halted():
            return
        if self.pacing.behind(now, self.t_ns):
            self.catch_up.trigger()
        elif (note := self.pacing.caught_up()) is not None:
            self.get_logger().info(note)

    # --- simulation -----------------------------------------------------------------
    def advance(self) -> None:
        t = (self.t_ns - self.epoch_ns) / 1e9
        U_ff, Qd, Vd = self.inputs.at(t + self.h * np.arange(self.substeps))
        try:
            _, U = self.sim.advance(U_ff, Qd, Vd)
        except FloatingPointError as exc:
            self.get_logger().error(f'{exc}: stopping')
            self.done = self.failed = True
            return
        self.pub_u.publish(msgs.joint_state(self.t_ns, self.model.u_names, effort=U[0]))
        self.t_ns += self.period_ns
        self.publish_state(self.t_ns, U[-1])
        if self.duration_ns and self.t_ns - self.t0_ns >= self.duration_ns:
            self.done = True
            self.get_logger().info(f'ran {self.duration_ns / 1e9:g} s: done'
                                   + (f' ({self.timeouts} lockstep timeouts)'
                                      if self.timeouts else ''))
        if self.sim_time:
            self.publish_clock()

    def publish_clock(self) -> None:
        self.sent_at = time.monotonic()
        if self.t_ns != self.clock_sent_ns:
            self.tick_since, self.clock_sent_ns = self.sent_at, self.t_ns
        self.pub_clock.publish(ClockMsg(clock=msgs.time_msg(self.t_ns)))

    def publish_state(self, ns: int, u) -> None:
        q, v = self.sim.q, self.sim.v
        self.pub_js.publish(msgs.joint_state(ns, self.model.q_names, position=q,
                                             velocity=v))
        self.pub_y.publish(msgs.joint_state(ns, self.model.output_names,
                                            position=self.sim.outputs()))
        if self.markers is not None:
            try:
                self.markers.publish(q, ns)
            except Exception as exc:
                self.get_logger().warning(f'visualization off: {exc}')
                self.markers = None
        if self.sim_time and ns == self.t0_ns:
            self.publish_clock()


def main(argv: Sequence[str] | None = None) -> int:
    return node_main('plant', PlantNode, PLANT, argv, extra_usage=GAINS_USAGE,
                     description='The plant simulator: forward dynamics under feedforward + '
                     'feedback.')
