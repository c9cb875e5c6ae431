"""The intake under a flood (ul_inverse.loop.goalqueue): checked goals waiting for their
solve, superseded, paced and limited. No ROS: these run where ROS's message packages are
not installed (they were in test_reliability_goals.py, whose module-level importorskip of
trajectory_msgs skipped them too)."""
import pytest

from ul_inverse.loop.goalqueue import GoalQueue, QueueFull, Waiting, supersedes


def waiting(start, tag):
    return Waiting(goal=type('G', (), {'start': start})(), tag=tag)


def test_a_goal_for_now_supersedes_every_waiting_goal():
    q = GoalQueue(min_interval=1.0)
    for i, start in enumerate([None, 2.0, 5.0]):
        q.push(waiting(start, i))
    gone = q.push(waiting(None, 'now'))
    assert [w.tag for w in gone] == [0, 1, 2]
    assert [w.tag for w in q.waiting] == ['now']
    assert q.counts() == {'goals_received': 4, 'goals_refused_on_arrival': 0,
                          'goals_superseded': 3, 'goals_waiting': 1}


def test_a_stamped_goal_supersedes_only_the_goals_it_splices_before():
    q = GoalQueue()
    for tag, start in (('now', None), ('early', 1.0), ('same', 2.0), ('late', 3.0)):
        q.push(waiting(start, tag))
    gone = q.push(waiting(2.0, 'new'))
    assert {w.tag for w in gone} == {'late', 'same'}
    assert [w.tag for w in q.waiting] == ['now', 'early', 'new']
    assert supersedes(None, None) and not supersedes(2.0, None)


def test_goals_are_solved_at_most_once_per_interval_after_the_last_solve_ended():
    q = GoalQueue(min_interval=0.1)
    q.push(waiting(None, 'a'))
    assert q.pop(10.0).tag == 'a'             # a quiet time: at once
    q.finished(10.5)                          # that solve took 0.5 s
    q.push(waiting(None, 'b'))
    assert not q.due(10.55) and q.pop(10.55) is None
    assert q.wait_time(10.55, 0.2) == pytest.approx(0.05)
    assert q.due(10.61) and q.pop(10.61).tag == 'b'
    assert q.wait_time(11.0, 0.2) == 0.2      # nothing waiting


def test_too_many_stamped_goals_waiting_are_refused():
    q = GoalQueue(limit=3)
    for k in range(3):
        q.push(waiting(float(k), k))
    with pytest.raises(QueueFull, match='3 stamped goals are waiting to be solved'):
        q.push(waiting(10.0, 'more'))
    assert q.counts()['goals_received'] == 3
    q.push(waiting(None, 'now'))              # supersedes them all: taken
    assert [w.tag for w in q.waiting] == ['now']
