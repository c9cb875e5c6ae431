"""The loop across hosts: feedforward on one host, plant + recorder on another.

Two hosts on this machine (test/cross_host_support.py): two network namespaces made here,
joined by a veth pair with addresses of their own (10.231.71.1/24 and .2), deleted again
at the end, even on failure. Processes run in them under ``ip netns exec``
(``Loop(wrap=...)``); what crosses between them goes over the veth (UDP; the bytes are
counted), as between two machines.

- SUBNET discovery (multicast on the veth) closes the loop: the overhead crane with its
  +10 % payload mass, in simulated time (a lockstep round trip over the link every tick).
- The default discovery (LOCALHOST) keeps the hosts apart; ``ROS_STATIC_PEERS`` opens them.
- A slow, lossy link, 20 +- 5 ms each way and 2 % loss: netem is missing here, so a third
  namespace routes between the two and passes every packet through a userspace relay
  (test/lossy_link.py, a tun device); multicast does not cross a router, so discovery is by
  ``ROS_STATIC_PEERS``; the loop runs on the wall clock (a lockstep over 40 ms round trips
  would run ~8x slower than real time), the plant applying the plan at its own time.

Needs root (``ip netns``, veth, tun); skipped with the reason otherwise.
"""
from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from cross_host_support import Hosts, remove_stale, why_not
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.loop.tracking import tracking
from ul_inverse.app.loop_run import run_loop
from ul_inverse.app.scenarios import scenario
from ul_inverse.loop.processes import Loop, ros_args

pytestmark = pytest.mark.ros

DELAY_S, JITTER_S, LOSS = 0.020, 0.005, 0.02    # the slow link, each way
PROBE_WAIT = 20.0       # s wall: for a plant on the feedforward's host to get control
APART_WAIT = 3.0        # s more for the other host's plant to (not) get it
GOAL_AFTER = 3.0        # s from sending the goal to its start (goal --after)
SETTLE = 2.0            # s after the goal's end
FIRST = 'first control from the feedforward'        # the plant's log line


@pytest.fixture(scope='module')
def can_make_hosts():
    why = why_not()
    if why:
        pytest.skip(f'two hosts as network namespaces: {why}')
    remove_stale()


@pytest.fixture
def link(can_make_hosts):
    hosts = Hosts('l', 'link')
    try:
        yield hosts
    finally:
        hosts.close()
    assert not hosts.left_over()


@pytest.fixture
def routed(can_make_hosts):
    if not os.path.exists('/dev/net/tun'):
        pytest.skip('no /dev/net/tun: the lossy link needs a tun device')
    hosts = Hosts('r', 'routed')
    try:
        yield hosts
    finally:
        hosts.close()
    assert not hosts.left_over()


# --- discovery across the hosts -----------------------------------------------------------

def test_the_loop_closes_across_two_hosts(link, tmp_path):
    """SUBNET discovery, sim time: feedforward on A, plant + recorder + goal on B."""
    sc = scenario('overhead_crane')
    assert sc.plant_params == {'m': 110.0} and sc.initial_offset == (0.1, 0.0, 0.0)
    model = get_model(sc.system)
    problem = Problem(model)
    rx0 = link.bytes_received(link.b, link.dev_b)
    res = run_loop(sc, tmp_path / 'run.mcap', log_dir=tmp_path / 'logs',
                   env={'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                   wrap={'feedforward': link.exec_(link.a), '*': link.exec_(link.b)})
    crossed = link.bytes_received(link.b, link.dev_b) - rx0
    run = read_loop_bag(res.bag).arrays(model)
    rms = tracking(problem, run, 2.0)['rms']
    ps, ff = run['plant_status'][-1], run['status'][-1]
    print(f'\nacross two hosts (SUBNET): RMS after 2 s {rms:.4g} m, wall {res.wall:.1f} s, '
          f'{crossed / 1e6:.2f} MB A -> B over the veth; control one-way latency mean '
          f'{ps.get("control_latency_ms_mean")} ms (p95 {ps.get("control_latency_ms_p95")}, '
          f'transport {ps.get("control_transport_ms_mean")}), lockstep round trip mean '
          f'{ps.get("lockstep_rtt_ms_mean")} ms (p95 {ps.get("lockstep_rtt_ms_p95")}); '
          f'/clock at the feedforward {ff.get("clock_latency_ms_mean")} ms; '
          f'{ps.get("controls")} controls')
    assert rms <= 0.02
    assert tracking(problem, run, 0.0)['rms'] > rms         # the offset was there
    assert crossed > 500_000        # the plans and controls went over the link
    assert len(run['control'].t) > 1000             # the recorder on B got A's topics
    assert int(ps['controls']) > 1000 and int(ps['lockstep_timeouts']) == 0
    assert 0 < float(ps['control_latency_ms_mean']) < 100
    assert 0 < float(ps['lockstep_rtt_ms_mean']) < 100
    assert 0 < float(ff['clock_latency_ms_mean']) < 100
    assert int(ps['fallback_steps']) == 0           # always a plan for the plant's time


def _default_discovery(loop: Loop) -> None:
    """Leave discovery to the nodes' own default (nodes/common.py: LOCALHOST)."""
    loop.env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)
    loop.env.pop('ROS_STATIC_PEERS', None)


PLANT = ['plant', *ros_args({'system': 'overhead_crane'})]
FEEDFORWARD = ['feedforward', *ros_args({'system': 'overhead_crane'})]


def test_with_the_default_discovery_the_hosts_do_not_see_each_other(link, tmp_path):
    with Loop(tmp_path / 'logs', wrap={'feedforward': link.exec_(link.a),
                                       'plant_a': link.exec_(link.a),
                                       'plant_b': link.exec_(link.b)}) as loop:
        _default_discovery(loop)
        loop.start('feedforward', FEEDFORWARD)
        loop.start('plant_a', PLANT)
        loop.start('plant_b', PLANT)
        assert loop.wait_for_log('plant_a', FIRST, PROBE_WAIT), loop.tail('plant_a')
        assert loop.wait_for_log('plant_b', 'start at outputs', PROBE_WAIT), \
            loop.tail('plant_b')
        # the positive signals first: A got control, and B runs (its node is up); then B
        # is given three times as long from its own start-up as A needed from its own (at
        # least APART_WAIT), by the nodes' log times, so that neither a slow discovery nor
        # a B slower to start than A (a busy machine) passes for "apart"
        a_ready = _log_time(loop.tail('plant_a', 200), 'start at outputs')
        t_local = _log_time(loop.tail('plant_a', 200), FIRST) - a_ready
        b_ready = _log_time(loop.tail('plant_b', 200), 'start at outputs')
        while time.time() < b_ready + max(APART_WAIT, 3.0 * t_local):
            time.sleep(0.1)
        log_b = loop.tail('plant_b', 200)
        apart = time.time() - b_ready
    print(f'\nLOCALHOST: the plant on A had control {t_local:.1f} s after it was up, the plant '
          f'on B none in {apart:.1f} s after it was up')
    assert 'start at outputs' in log_b                  # it ran all along
    assert FIRST not in log_b, log_b


def _log_time(log: str, text: str) -> float:
    """The wall time (s since the epoch) of the first ROS log line with ``text``."""
    for line in log.splitlines():
        if text in line:
            m = re.search(r'\[(\d+\.\d+)\]', line)
            assert m, line
            return float(m.group(1))
    raise AssertionError(f'no line with {text!r}:\n{log}')


def test_static_peers_on_one_host_alone_join_them(link, tmp_path):
    """The feedforward keeps the default; the plant names A in ROS_STATIC_PEERS."""
    with Loop(tmp_path / 'logs', wrap={
            'feedforward': link.exec_(link.a),
            'plant': link.exec_(link.b, ROS_STATIC_PEERS=link.addr_a)}) as loop:
        _default_discovery(loop)
        loop.start('feedforward', FEEDFORWARD)
        loop.start('plant', PLANT)
        assert loop.wait_for_log('plant', FIRST, PROBE_WAIT), loop.tail('plant')
        t_peers = time.monotonic() - loop.procs['plant'].started
    print(f'\nROS_STATIC_PEERS={link.addr_a} on B only: control {t_peers:.1f} s after the '
          'plant started')


# --- a slow, lossy link -------------------------------------------------------------------

@dataclass
class WallRun:
    bag: Path
    origin: float           # s, the feedforward's planner time 0 (ROS time)
    t_goal: float           # s, the goal's stamp (as recorded)
    t_splice: float         # s, where the feedforward spliced it in
    cpu: dict


def run_wall_clock(hosts: Hosts, sc, folder: Path) -> WallRun:
    """Feedforward on A, recorder + plant + goal on B, all on the wall clock, discovery by
    static peers (LOCALHOST + the other host); the goal sent after the plant's first
    control (a positive signal) and stamped GOAL_AFTER after it is sent (``goal --after``:
    the time the sender takes to start and find the feedforward on a busy machine does not
    count; stamped 6 s after the first control instead, it was once 0.25 s late beside
    another copy of the suite), so that it is planned before it is due; ends 2 s after the
    goal's end."""
    bag = folder / 'run.mcap'
    on_a = hosts.exec_(hosts.a, ROS_STATIC_PEERS=hosts.addr_b)
    on_b = hosts.exec_(hosts.b, ROS_STATIC_PEERS=hosts.addr_a)
    origin = float(math.floor(time.time()))
    with Loop(folder / 'logs', wrap={'feedforward': on_a, '*': on_b}) as loop:
        _default_discovery(loop)
        loop.start('recorder', ['record', '-o', str(bag)])
        loop.start('feedforward', ['feedforward', *ros_args({'system': sc.system,
                                                             'time_origin': origin})])
        loop.start('plant', ['plant', *ros_args({'system': sc.system, **sc.plant_params,
                                                 'initial_offset': list(sc.initial_offset)})])
        for name, text in (('feedforward', 'holding'), ('plant', FIRST)):
            assert loop.wait_for_log(name, text, 90.0), loop.tail(name)
        loop.start('goal', ['goal', sc.system, '--to', *[repr(float(x)) for x in sc.to],
                            '--duration', repr(sc.duration), '--after', repr(GOAL_AFTER),
                            '--wait', '--timeout', '30'])
        assert loop.wait_for_log('goal', 'accepted:', 45.0), loop.tail('goal')
        m = re.search(r'from t=(\S+) s, .* ends (\S+) s', loop.tail('feedforward', 200))
        assert m, loop.tail('feedforward')
        t_splice, end = origin + float(m.group(1)), origin + float(m.group(2)) + SETTLE
        while time.time() < end:
            assert loop.procs['plant'].running(), loop.tail('plant')
            time.sleep(0.1)
        for name in ('plant', 'feedforward'):
            loop.stop(name)
        loop.stop('recorder', grace=10.0)
        cpu = {k: round(v, 1) for k, v in loop.cpu.items()}
    goal = read_loop_bag(bag, topics=['desired_outputs']).records['desired_outputs'][0]
    return WallRun(bag, origin, goal.msg.header.stamp.sec + goal.msg.header.stamp.nanosec
                   * 1e-9, t_splice, cpu)


def test_a_slow_lossy_link_costs_the_wall_clock_loop_no_tracking(routed, tmp_path):
    """20 +- 5 ms each way, 2 % packet loss: the plant applies the feedforward planned for
    its own time, so the crane tracks as without the delay (3.3 mm here either way)."""
    sc = scenario('overhead_crane')
    model = get_model(sc.system)
    routed.start_relay(tmp_path / 'relay.log', DELAY_S, JITTER_S, LOSS)
    w = run_wall_clock(routed, sc, tmp_path)
    counts = routed.relay_counts()
    assert counts, (tmp_path / 'relay.log').read_text()
    run = read_loop_bag(w.bag).arrays(model)
    tr = tracking(Problem(model), run, w.t_splice, reference='plans')
    ps = run['plant_status'][-1]
    lost = counts['dropped'] / max(counts['in'], 1)
    print(f'\nslow lossy link ({DELAY_S * 1e3:g} +- {JITTER_S * 1e3:g} ms, {LOSS:.0%} loss, '
          f'wall clock): RMS from the splice {tr["rms"]:.4g} m (max {tr["max"]:.3g}, '
          f'{tr["samples"]} samples); relay {counts} ({lost:.2%} dropped); control one-way '
          f'latency mean {ps.get("control_latency_ms_mean")} ms (transport '
          f'{ps.get("control_transport_ms_mean")}), p50 {ps.get("control_latency_ms_p50")}, '
          f'p95 {ps.get("control_latency_ms_p95")}, max {ps.get("control_latency_ms_max")}; '
          f'stamp age mean {ps.get("control_stamp_age_ms_mean")} ms; control_plan latency '
          f'mean {ps.get("control_plan_latency_ms_mean")} ms; plan lead min '
          f'{ps.get("plan_lead_ms_min")} ms; {ps.get("fallback_steps")} steps without a plan; '
          f'plant time behind the wall clock at most {ps.get("wall_lag_ms_max")} ms; '
          f'{ps.get("controls")} controls received ({len(run["control"].t)} recorded); goal '
          f'spliced {w.t_splice - w.t_goal:+.2f} s from its stamp; CPU s {w.cpu}')
    assert tr['samples'] > 100 and len(run['control'].t) > 1000
    assert tr['rms'] <= 0.02
    assert abs(w.t_splice - w.t_goal) < 0.01           # planned before it was due
    assert 0.01 < lost < 0.04                           # the link did lose packets
    # and delayed them: every packet by at least 15 ms (no upper bound: what the stack adds
    # on top depends on the load; measured 21-24 ms mean, doc/cross_host.md)
    assert float(ps['control_transport_ms_mean']) > 15.0
    # from the splice on, the plan always reached ahead, and no step was without one. At
    # start-up, while the crane holds, plans can lapse: discovery over the lossy link takes
    # seconds, and beside another copy of the suite no plan came for 2.5 s (a plan lead of
    # -498 ms, 245 steps on the latest control, while the plant held at rest). The lead is
    # the least seen so far: one below its value at the splice was seen after it. (Once,
    # beside more than one other copy of the suite, 54 steps after the splice had no plan,
    # with a least lead of +243 ms: the plant, held up for ~1.7 s, caught up on the plan it
    # held before it took the newer ones. It now takes them while catching up:
    # test_loop_hold_up.py.)
    at_splice = next(p for p in run['plant_status'] if float(p['_stamp']) >= w.t_splice)
    lead, lead_at_splice = float(ps['plan_lead_ms_min']), float(at_splice['plan_lead_ms_min'])
    assert lead == lead_at_splice or lead > 100.0, (lead, lead_at_splice)
    assert int(ps['fallback_steps']) == int(at_splice['fallback_steps'])
