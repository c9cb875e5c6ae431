"""``ul-inverse plot`` on a real loop bag (``ul-inverse demo two_mass``): every topic the
recorder wrote decodes (``/clock``, ``/plan``, ``/desired_outputs``, ``feedforward/status``
included), and the PNG shows the run."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ul_inverse.app.bagplot import accepted_goals, collect, goal_digest
from ul_inverse.bag.loopbag import decoders, read_loop_bag
from ul_inverse.bag.reader import BagReader

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def demo_bag(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('demo')
    done = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', 'demo', 'two_mass',
                           '--out', str(out)], capture_output=True, text=True, timeout=180,
                          env=dict(os.environ))
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    (bag,) = out.glob('two_mass-*.mcap')
    return bag


def test_every_recorded_topic_of_a_loop_bag_decodes(demo_bag):
    with BagReader(demo_bag) as reader:
        decode = decoders(reader)
        assert set(decode) == set(reader.topics)
        for topic in ('/clock', '/plan', '/desired_outputs', '/feedforward/status'):
            assert topic in reader.topics
        for topic in reader.topics:
            for m in reader.messages([topic]):
                assert decode[topic](m.data) is not None, topic
        assert all(d.failed == 0 for d in decode.values())


def test_the_goal_the_feedforward_accepted_is_the_desired_one(demo_bag):
    bag = read_loop_bag(demo_bag)
    accepted = accepted_goals(bag)
    goals = [r.msg for r in bag.records['desired_outputs']]
    series = collect(bag)
    assert accepted and {goal_digest(g) for g in goals} <= accepted
    assert set(series['desired'].data) == {'s'}
    for key in ('actual', 'feedforward', 'applied', 'state', 'predicted'):
        assert series[key], key


def test_plot_writes_the_png_of_a_loop_bag(demo_bag, tmp_path):
    png = tmp_path / 'run.png'
    done = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', 'plot', str(demo_bag),
                           '-o', str(png)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(png) and 'does not decode' not in done.stderr
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 20_000


def test_the_digest_is_the_feedforwards_own():
    import numpy as np
    from ul_inverse.ros.messages import goal_digest as node_digest, goal_msg
    msg = goal_msg(['x', 'y'], [0.5, 1.25], np.array([[1.0, -2.0], [3.5, 4.0]]),
                   np.zeros((2, 2)), np.zeros((2, 2)), stamp_ns_=1_500_000_001)
    assert goal_digest(msg) == node_digest(msg)


def test_the_recorder_got_the_machines_markers_first_clearing_at_most_25_a_second(demo_bag):
    """The plant builds its markers only for a subscriber (ros/markers.py): the recorder
    is one, so the bag has them, the first array clearing, at most 25 per second."""
    with BagReader(demo_bag) as reader:
        assert '/visualization' in reader.topics
        decode = decoders(reader)['/visualization']
        arrays = [decode(m.data) for m in reader.messages(['/visualization'])]
    assert len(arrays) > 10
    first = arrays[0].markers
    assert first[0].action == 3 and all(m.action == 0 for m in first[1:])   # DELETEALL, ADDs
    assert all(m.action == 0 for a in arrays[1:] for m in a.markers)
    stamps = np.array([a.markers[-1].header.stamp.sec + 1e-9 * a.markers[-1].header.stamp.nanosec
                       for a in arrays])
    assert np.all(np.diff(stamps) >= 0.04 - 1e-9)          # PUBLISH_PERIOD_S
    assert {m.ns for a in arrays for m in a.markers} == {'two_mass'}
