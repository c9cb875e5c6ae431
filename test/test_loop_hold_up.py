"""A plant held up on the wall clock (a busy core, here SIGSTOP for 1.5 s) catches up on the
plans made for the times it missed, not on the one it held before.

Caught up in one go (before ros/plant.py's CATCH_UP_S), the plant ran on the plan it held
to near its end before it took a newer one: after a 1.5 s hold-up its least plan lead was
121-479 ms (this test, six runs: 246, 411, 452 ms; by hand 121, 409, 479 ms), at 1.8 s it
ran 13-23 steps without a plan (three runs). Catching up 50 ms per call, the messages
taken in between: 1.50-1.87 s and no such step, caught up in 0.25-0.34 s (0.20-0.22 s in
one go); at 1.8 s none either (three runs). At 1.95 s, about as far as its plans reach,
11-13 steps: the plans made while it was stopped never reached it.
"""
from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest

from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.core.models import get_model
from ul_inverse.loop.processes import Loop, ros_args

pytestmark = pytest.mark.ros

HOLD_UP = 1.5           # s the plant is stopped (its plans reach ~1.9 s ahead)
AFTER = 2.0             # s run on after it has caught up
TICK = 0.005            # s, the plant's default tick (outputs published every tick)
# ms, least plan lead after the hold-up: measured 1499-1879 idle, 847 and 1537 beside two
# copies of the suite; caught up in one go (the old plant) 121-479 idle
LEAD_BOUND = 600.0


def caught_up(plant) -> int:
    """How many times the plant has logged that it caught up with the wall clock."""
    return sum('caught up with the wall clock' in line for line in plant.lines())


def test_a_plant_held_up_catches_up_on_the_plans_made_meanwhile(tmp_path):
    bag = tmp_path / 'run.mcap'
    origin = float(math.floor(time.time()))
    with Loop(tmp_path / 'logs') as loop:
        loop.start('recorder', ['record', '-o', str(bag)])
        loop.start('feedforward', ['feedforward', *ros_args({'system': 'overhead_crane',
                                                             'time_origin': origin})])
        loop.start('plant', ['plant', *ros_args({'system': 'overhead_crane'})])
        assert loop.wait_for_log('plant', 'first control plan from the feedforward', 90.0), \
            loop.tail('plant')
        time.sleep(1.0)             # a second of plans held (10 of them at 10 Hz)
        plant = loop.procs['plant']
        pid, caught_up_before = plant.pid, caught_up(plant)    # (start-up can lag too)
        t_stop = time.time()
        os.kill(pid, signal.SIGSTOP)
        time.sleep(HOLD_UP)
        os.kill(pid, signal.SIGCONT)
        # caught up (its log says so: a positive signal, however busy the machine), then
        # a while on the wall clock again
        deadline = time.monotonic() + 120.0
        while caught_up(plant) == caught_up_before and time.monotonic() < deadline:
            time.sleep(0.05)
        assert caught_up(plant) > caught_up_before, loop.tail('plant')
        t_caught_up = time.time()
        time.sleep(AFTER)
        assert loop.procs['plant'].running(), loop.tail('plant')
        for name in ('plant', 'feedforward'):
            loop.stop(name)
        loop.stop('recorder', grace=10.0)
    run = read_loop_bag(bag).arrays(get_model('overhead_crane'))
    status, t_out = run['plant_status'], run['outputs'].t
    before = [s for s in status if float(s['_stamp']) < t_stop]
    assert before and 'plan_lead_ms_min' in before[-1], status[:3]
    before, after = before[-1], status[-1]
    print(f'\nplant stopped {HOLD_UP:g} s: the most its time was behind the wall clock '
          f'{after["wall_lag_ms_max"]} ms; least plan lead {before["plan_lead_ms_min"]} ms '
          f'before, {after["plan_lead_ms_min"]} ms over the run; steps without a plan '
          f'{before["fallback_steps"]} before, {after["fallback_steps"]} at the end; '
          f'{[x for x in plant.lines() if "caught up" in x][-1].split("]: ")[-1]}')
    # the hold-up happened and the plant saw it (measured 1500.6-1505.6 ms)
    assert float(after['wall_lag_ms_max']) >= 0.95e3 * HOLD_UP
    # it simulated the times it missed, every period of them, and caught up with the wall
    # clock (its outputs are stamped with its own time)
    assert t_out[-1] >= t_caught_up, (t_out[-1], t_caught_up)
    held = (t_out > t_stop - 0.5) & (t_out < t_stop + HOLD_UP + 0.5)
    assert np.max(np.diff(t_out[held])) <= 1.5 * TICK, np.max(np.diff(t_out[held]))
    # no step without a plan after it, and the plans still reached well ahead
    assert int(after['fallback_steps']) == int(before['fallback_steps'])
    assert float(after['plan_lead_ms_min']) >= min(float(before['plan_lead_ms_min']),
                                                   LEAD_BOUND)
