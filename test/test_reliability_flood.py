"""The feedforward under a flood of goals, malformed goals, a plant killed and restarted,
and a goal the crane cannot follow, all in one run over DDS (wall clock, overhead crane,
payload +10 % in the plant); each test below looks at one aspect of that run.

The run: a first goal; then 10 s of goals at 1 kHz, six in ten malformed (names that are
not the outputs, NaN, inf, ragged, empty, times not increasing), the others valid moves
(each a little different); 2 s into the flood the plant is killed (SIGKILL) and 1 s later
started again where the machine is; after the flood a hoisting goal, and while it runs a
drop faster than gravity (the rope would go slack)."""
from __future__ import annotations

import json
import math
import os
import re
import signal
import time

import numpy as np
import pytest

from reliability_support import GOAL_COUNTS, MALFORMED, start_helper
from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.loop.processes import Loop, ros_args
from ul_inverse.loop.tracking import tracking

pytestmark = pytest.mark.ros

SYSTEM = 'overhead_crane'
FIRST = (1.0, 0.5, -2.5)        # the first goal, and where the restarted plant starts
HOIST = (1.0, 0.5, -1.5)        # after the flood
DROP = (1.0, 0.5, -4.0)         # 2.5 m down in 0.5 s: faster than g
KINDS = ['valid', 'wrong_names', 'nan', 'valid', 'ragged', 'empty', 'valid', 'unsorted',
         'inf', 'valid']
RATE, FLOOD_S = 1000.0, 10.0
START = 60.0                    # s, generous for start-up on a loaded machine
SETTLED_S = 1.0                 # s of feedforward statuses with the goal counts unchanged


def goal_args(to, duration) -> list[str]:
    return ['goal', SYSTEM, '--to', *[repr(x) for x in to], '--duration', repr(duration),
            '--wait', '--linger', '0', '--timeout', '30']


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('flood')
    t: dict[str, float] = {}
    with Loop(tmp / 'logs') as loop:
        loop.start('recorder', ['record', '-o', str(tmp / 'run.mcap')])
        # about the flood, not the limits: the first goal needs 3700 N/s of F1 (measured),
        # beyond config/limits/overhead_crane.yaml, so neither node applies limits here
        loop.start('feedforward', ['feedforward', *ros_args({'system': SYSTEM,
                                                             'limits_file': 'none'})])
        loop.start('plant', ['plant', *ros_args({'system': SYSTEM, 'm': 110.0,
                                                 'limits_file': 'none'})])
        for name, text in (('feedforward', 'holding'), ('plant', 'start at outputs'),
                           ('recorder', 'recording /control ')):
            assert loop.wait_for_log(name, text, START), loop.tail(name)
        loop.start('goal', goal_args(FIRST, 3.0))
        assert loop.wait('goal', START) == 0, loop.tail('goal')
        t['first'] = time.time()        # from here to the flood: the baseline of control
        spec = {'rate': RATE, 'duration': FLOOD_S, 'names': ['x', 'y', 'z'],
                'target': list(FIRST), 'goal_duration': 3.0, 'kinds': KINDS,
                'out': str(tmp / 'flood.json')}
        flood = start_helper(loop, 'flood', 'flood', spec)
        try:
            assert loop.wait_for_log('flood', 'matched', START), flood.tail()
            t['flood'] = time.time()
            time.sleep(2.0)
            os.kill(loop.procs['plant'].pid, signal.SIGKILL)
            t['kill'] = time.time()
            time.sleep(1.0)
            loop.start('plant2', ['plant', *ros_args({'system': SYSTEM, 'm': 110.0,
                                                      'limits_file': 'none',
                                                      'start_outputs': list(FIRST)})])
            t['restart'] = time.time()
            assert flood.wait(FLOOD_S + 30) == 0, flood.tail()
        finally:
            loop.stop('flood')
        t['flood_end'] = json.loads((tmp / 'flood.json').read_text())['wall'][1]
        assert loop.wait_for_log('plant2', 'start at outputs', START), loop.tail('plant2')
        # the feedforward takes what is still on its way, then its status says so: no goal
        # waiting, the counts unchanged for a second (a positive signal, not a time)
        settle = start_helper(loop, 'settled', 'settled', {'quiet': SETTLED_S, 'timeout': START})
        assert settle.wait(START + 30) == 0, settle.tail()
        t['hoist'] = time.time()
        loop.start('hoist', goal_args(HOIST, 3.0))
        assert loop.wait('hoist', START) == 0, loop.tail('hoist')
        time.sleep(0.5)
        t['drop'] = time.time()
        loop.start('drop', goal_args(DROP, 0.5))
        drop_rc = loop.wait('drop', START)
        time.sleep(4.0)
        t['end'] = time.time()
        loop.stop('plant2')
        loop.stop('feedforward')
        loop.stop('recorder', grace=15.0)
        logs = {name: loop.tail(name, 60) for name in loop.procs}
    model = get_model(SYSTEM)
    bag = read_loop_bag(tmp / 'run.mcap', ('control', 'predicted_state', 'outputs', 'plan',
                                           'feedforward/status', 'plant/status'))
    return {'t': t, 'bag': bag, 'arrays': bag.arrays(model),
            'status': bag.statuses('feedforward/status'),
            'plant_status': bag.statuses('plant/status'), 'logs': logs, 'drop_rc': drop_rc,
            'flood': json.loads((tmp / 'flood.json').read_text()), 'problem': Problem(model)}


def plant2_report(run) -> str:
    """What the restarted plant said of itself (its last status, its log): the message of
    an assertion about its tracking."""
    keys = ('t', 'controls', 'fallback_steps', 'plan_lead_ms_min', 'wall_lag_ms_max',
            'control_stamp_age_ms_max')
    mine = [s for s in run['plant_status'] if s.received >= run['t']['restart']]
    last = {k: mine[-1].values.get(k) for k in keys} if mine else 'no plant/status'
    return f'plant2 status {last}; its log:\n{run["logs"].get("plant2", "")}'


# Fast DDS 2.14 (the Jazzy middleware) locks a shared-memory port's queue with an
# interprocess mutex (not a robust one) whose lock gives up after 1000 ms, compiled in
# (thirdparty/boost/include/boostconfig.hpp: BOOST_INTERPROCESS_TIMEOUT_WHEN_LOCKING_DURATION_MS).
# A plant SIGKILLed while it holds its port's mutex (taking a message) leaves it locked for
# good: every send of the feedforward to that port waits the second out, and the whole
# process with it (rclpy publishes synchronously and holds the GIL), until the port
# watchdog, which looks every 1 s at ports not checked for 1 s and itself waits a second on
# the mutex, marks it bad (up to 3 s after the kill); the next send then waits once more,
# and the port's regeneration, locking the same mutex, once again (SharedMemGlobal.hpp
# Port::try_push, SharedMemManager.hpp, SharedMemWatchdog.hpp of Fast DDS 2.14): at most 5
# of those seconds from the kill. Seen beside another copy of the suite: no control for
# 1.036 s (twice in 12 runs), 2.78 s (once in 10), from within 25 ms of the kill; never idle.
SHM_LOCK_TIMEOUT = 1.0          # s
SHM_STALL_MAX = 5 * SHM_LOCK_TIMEOUT
KILL_WINDOW = 0.2               # s either side of the kill: where that wait begins


def test_control_keeps_coming_through_the_flood(run):
    """Against a baseline of the same run (the control between the first goal and the
    flood, on the same machine under the same load), not against the clock alone: the rate
    through the flood at least a quarter of it (measured idle 194 Hz against 196 Hz; the
    flood's sender and the parsing of 1000 goals/s share the two cores), the longest gap
    within 5x the baseline's or 1 s (measured 38 ms against 13 ms). Times are the control's
    header stamps, when the feedforward published it (its wall clock, to its 1 ms grid),
    not when the recorder, which takes the flood too, got round to it: with another copy of
    the suite beside it, a 2 s gap in the receive times had failed this test.

    The one gap that begins at the plant's SIGKILL may be longer by the middleware's lock
    timeouts (SHM_STALL_MAX above): by at most max(0.15 s, 5x the baseline's) beyond them
    (measured 1.036 s twice, 2.78 s once)."""
    t = run['t']
    times = np.sort(run['arrays']['control'].t)

    def rate_and_gaps(a, b):
        inside = times[(times >= a) & (times < b)]
        return len(inside) / (b - a), inside[:-1], np.diff(inside)
    rate0, _, gaps0 = rate_and_gaps(t['first'], t['flood'])
    rate, starts, gaps = rate_and_gaps(t['flood'], t['flood_end'])
    gap0 = float(gaps0.max())
    at_kill = np.abs(starts - t['kill']) <= KILL_WINDOW
    gap = float(gaps[~at_kill].max())
    gap_kill = float(gaps[at_kill].max()) if at_kill.any() else 0.0
    bound = max(1.0, 5 * gap0)
    print(f'flood of {run["flood"]["rate"]:.0f} goals/s for {FLOOD_S:g} s: control at '
          f'{rate:.0f} Hz (200 asked; {rate0:.0f} Hz before it, over '
          f'{t["flood"] - t["first"]:.1f} s), longest gap {1e3 * gap:.0f} ms, '
          f'{1e3 * gap_kill:.0f} ms at the kill ({1e3 * gap0:.0f} ms before)')
    assert rate >= 0.25 * rate0, (rate, rate0)
    assert gap <= bound, (gap, gap0)
    assert gap_kill <= SHM_STALL_MAX + max(0.15, 5 * gap0), (gap_kill, gap0)


def test_the_status_accounts_for_every_goal_it_received(run):
    last = run['status'][-1].values
    n = {k: int(last[k]) for k in ('goals_received', 'goals_accepted', 'goals_refused',
                                   'goals_superseded', 'goals_waiting',
                                   'goals_refused_on_arrival')}
    sent = run['flood']['sent']
    malformed = sum(sent[k] for k in MALFORMED)
    print(f'sent {run["flood"]["total"]} (+3 goal commands), received {n["goals_received"]}: '
          f'accepted {n["goals_accepted"]}, refused {n["goals_refused"]} '
          f'({n["goals_refused_on_arrival"]} on arrival of {malformed} malformed sent), '
          f'superseded {n["goals_superseded"]}, waiting {n["goals_waiting"]}')
    assert n['goals_received'] == (n['goals_accepted'] + n['goals_refused']
                                   + n['goals_superseded'] + n['goals_waiting'])
    assert n['goals_waiting'] == 0
    # how many of the flood reach the feedforward depends on how fast it takes them (DDS
    # keep-last drops the rest: 8 in 10 idle, 1 in 10 with another copy of the suite
    # beside it); the kinds come in turn, so what reached it is malformed in the share
    # sent (measured 59.8 % of 984 received, 6 in 10 sent), and every one is refused on
    # arrival
    flood_received = n['goals_received'] - 3
    assert flood_received > 0.01 * run['flood']['total']
    share = n['goals_refused_on_arrival'] / flood_received
    assert abs(share - malformed / run['flood']['total']) < 0.1, share
    assert n['goals_refused_on_arrival'] <= malformed
    assert n['goals_received'] <= run['flood']['total'] + 3
    assert n['goals_accepted'] >= 3          # the first, flood goals, the hoist


def test_no_goal_of_the_flood_is_left_over_once_it_has_settled(run):
    """The fixture waited for a live reader of the feedforward's status to see no goal
    waiting and the counts unchanged for SETTLED_S s; the bag's statuses (the recorder's
    copy) say the same up to the hoist. How long after the flood it took depends on the
    load (idle 0.15 s; 0.08-0.24 s beside another copy of the suite, and once more than
    the 1 s this test used to allow): printed, not bounded by the clock."""
    t = run['t']
    keys = GOAL_COUNTS
    after = [s for s in run['status'] if t['flood_end'] <= s.received < t['hoist']]
    assert after, 'no status between the flood and the next goal'
    counts = [tuple(s.values[k] for k in keys) for s in after]
    changed = max([0] + [k for k in range(1, len(counts)) if counts[k] != counts[k - 1]])
    final = after[changed:]
    assert counts[-1][-1] == '0', counts[-1]
    assert final[-1].stamp - final[0].stamp >= SETTLED_S - 0.01, [
        (s.stamp, c) for s, c in zip(after, counts)][-8:]
    print(f'the last goal of the flood was taken {final[0].received - t["flood_end"]:+.2f} s '
          f'after it; settled at {dict(zip(keys, counts[-1]))}')


def test_nothing_non_finite_is_published(run):
    arrays = run['arrays']
    for topic, field_ in (('control', 'effort'), ('predicted_state', 'position')):
        assert np.all(np.isfinite(arrays[topic].values[field_])), topic
    for plan in arrays['plan']:
        assert np.all(np.isfinite(plan.values['positions']))


def test_a_restarted_plant_picks_up_the_plan_and_tracks_it(run):
    t = run['t']
    tr = tracking(run['problem'], run['arrays'], reference='interpolated')
    recv, err = tr['received'], tr['err']
    after = recv >= t['restart']
    first = recv[after][0]
    # the new plant starts at rest at FIRST, where the plan need not be (the flood's small
    # moves): the first 2 s after its first message close that gap under the PD gains, and
    # how large it is depends on when it starts (5.4 s after its start beside another copy
    # of the suite, 2.5-3.4 s idle). Its tracking: the 3 s after those, on the plan (the
    # hoist, if it comes that soon, included)
    window = (recv >= first + 2.0) & (recv < first + 5.0)
    picked_up = (recv >= first) & (recv < first + 5.0)
    print(f'plant killed {t["restart"] - t["kill"]:.1f} s; the new one published '
          f'{first - t["restart"]:.1f} s after its start (process start-up); tracking '
          f'from 2 s after it for 3 s: RMS {1e3 * np.sqrt(np.mean(err[window] ** 2)):.1f} mm; '
          f'max from its start {1e3 * err[picked_up].max():.1f} mm')
    # against the same run's first goal (a 3 s move, the same machine under the same load,
    # on the wall clock): within 1 cm RMS and 5 cm at most, or 3x the first goal's (5.9 cm
    # through the flood was seen on a machine running two copies of the suite at once)
    print(plant2_report(run).splitlines()[0])
    # it began its clock at its first tick, not when it was made (plant.py: _make_sim): a
    # plant that began behind its clock ran its first steps on times no plan covered (14,
    # 37 steps idle, 120 under load, before that). Now at most the one step it may begin
    # before the start of the first plan it gets (the plan made for the feedforward's now,
    # a few ms after the plant's step began: 1, once in 10 runs under load). Held up since
    # by more than the plans reach ahead of it (1.7 s), it may run out of them; less, never.
    # Nor when the feedforward was held up that long: the middleware's stall at the kill
    # (SHM_STALL_MAX) left the restarted plant with a latched plan ending 0.15 s before its
    # time (2.1 s without control, 30 steps without a plan: a fresh clone beside two other
    # copies of the suite).
    # (both plants: each status counts from its plant's start)
    both = [s.values for s in run['plant_status']]
    assert any(s.received >= t['restart'] for s in run['plant_status'])
    ff_held_up = float(np.max(np.diff(np.sort(run['arrays']['control'].t))))
    for values in both:
        if float(values['wall_lag_ms_max']) < 1000.0 and ff_held_up < 1.5:
            assert int(values['fallback_steps']) <= 1, (values, plant2_report(run))
    print(f'steps without a plan {[v["fallback_steps"] for v in both[-1:]]}; the longest '
          f'the feedforward went without control {ff_held_up:.2f} s')
    baseline = (recv >= t['first']) & (recv < t['flood'])
    rms0, max0 = np.sqrt(np.mean(err[baseline] ** 2)), err[baseline].max()
    assert window.sum() > 100, plant2_report(run)
    assert np.sqrt(np.mean(err[window] ** 2)) < max(0.01, 3.0 * rms0), plant2_report(run)
    assert err[picked_up].max() < max(0.05, 3.0 * max0), plant2_report(run)
    # through the flood until the kill (the flood's goals are small moves)
    before = (recv > t['flood']) & (recv < t['kill'])
    print(f'through the flood until the kill: max {1e3 * err[before].max():.1f} mm (first '
          f'goal: RMS {1e3 * rms0:.1f} mm, max {1e3 * max0:.1f} mm)')
    assert err[before].max() < max(0.05, 3.0 * max0)


def test_a_drop_faster_than_gravity_is_refused_and_the_hoist_carried_out(run):
    t = run['t']
    assert run['drop_rc'] == 1, run['logs']['drop']
    # straight down (the hoist's x, y), faster than gravity: the motion's own margin,
    # z'' + g > 0, is checked before the solve, so the reason is the slack rope wherever the
    # plan is when the goal comes (after the flood, by the wall clock); the solver may stop
    # a few steps before it (Newton, as the rope turns horizontal), which the message adds.
    # Never the limits or the goal queue.
    assert re.search(r"refused: the solver cannot follow it: infeasible at t=\S+ s: slack rope: "
                     r"the rope tension is not positive \(the payload would need z'' <= -g\) "
                     r"\(the motion's z'' \+ g = -", run['logs']['drop']), run['logs']['drop']
    last = run['arrays']['predicted_state'].values['position'][-1]
    planned = run['problem'].Phi(last)
    assert np.allclose(planned, HOIST, atol=1e-3), (planned, run['logs']['feedforward'])
    y = run['arrays']['outputs'].values['position'][-1]
    tr = tracking(run['problem'], run['arrays'], reference='interpolated')
    recv, err = tr['received'], tr['err']
    late = recv >= t['drop']
    print(f'drop refused; tracking from then on: max {1e3 * err[late].max():.1f} mm, the '
          f'payload ends at {np.round(y, 4).tolist()}')
    worst = np.flatnonzero(late)[np.argsort(err[late])[-3:]]
    assert err[late].max() < 0.05, ([  # (once 1000 mm exactly, not reproduced: show where)
        (f'stamp {tr["t"][k]:.3f} received {recv[k]:.3f}', tr['y'][k].round(4).tolist(),
         tr['y_d'][k].round(4).tolist()) for k in worst], plant2_report(run))
    assert np.allclose(y, HOIST, atol=0.02), plant2_report(run)


def test_the_recorder_took_the_flood_too(run):
    """The goal commands' latched goals came first; the flood's volatile sender did not
    match the recorder's first subscription, so it subscribed again (nodes/recorder.py)."""
    got = run['bag'].counts.get('/desired_outputs', 0)
    # what reached the feedforward, another reader of the same flood in the same run: DDS
    # keep-last drops alike for both when the machine is busy (on this 2-core machine
    # 8214 of 10003 reached the recorder in a clean run, 6414 of 9966 under load)
    reached = int(run['status'][-1].values['goals_received'])
    print(f'recorder: {got} desired_outputs of {run["flood"]["total"] + 3} sent; '
          f'{reached} reached the feedforward')
    assert got >= 0.8 * reached
