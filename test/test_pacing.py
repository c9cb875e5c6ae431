"""The wall-clock plant's pacing (ul_inverse/loop/pacing.py), on a clock driven by the test:
held up, it catches up in pieces of CATCH_UP_S, says when it is behind, and reports a
hold-up of HELD_UP_S or more once, with its most lag and how long catching up took."""
from ul_inverse.loop.pacing import CATCH_UP_S, HELD_UP_S, Pacing

PERIOD = 5_000_000      # ns, the plant's default tick
MS = 1_000_000


class Clock:
    def __init__(self):
        self.s = 100.0

    def __call__(self) -> float:
        return self.s


def catch_up(pacing: Pacing, t: int, now: int, clock: Clock, cost_s: float = 0.0):
    """The plant's timer and its re-calls: (pieces, t) once no longer behind."""
    pieces = 0
    while True:
        until = pacing.until(now, t)
        assert until - t <= max(int(CATCH_UP_S * 1e9), PERIOD)
        while t + PERIOD <= until:
            t += PERIOD
            clock.s += cost_s
        pieces += 1
        if not pacing.behind(now, t):
            return pieces, t


def test_a_hold_up_is_caught_up_in_pieces_and_reported_once():
    clock = Clock()
    pacing = Pacing(PERIOD, monotonic=clock)
    t = 0
    now = t + PERIOD + 1500 * MS            # 1.5 s behind (less the period)
    pieces, t = catch_up(pacing, t, now, clock, cost_s=0.001)
    assert pieces == 31                      # 1.5 s in 50 ms pieces, then the tick due
    assert t + PERIOD > now >= t             # caught up: the next tick not yet due
    assert pacing.lag_ns_max == 1500 * MS
    assert pacing.caught_up() == ('caught up with the wall clock: held up 1.50 s, caught '
                                  'up in 0.30 s')          # 301 ticks of 1 ms each
    assert pacing.caught_up() is None


def test_the_report_gives_the_most_lag_of_the_hold_up():
    clock = Clock()
    pacing = Pacing(PERIOD, monotonic=clock)
    assert pacing.until(PERIOD + 600 * MS, 0) == 50 * MS
    assert pacing.until(PERIOD + 900 * MS, 50 * MS) == 100 * MS     # fell further behind
    assert pacing.behind(PERIOD + 900 * MS, 100 * MS)
    assert pacing.lag_ns_max == 850 * MS
    assert 'held up 0.85 s' in pacing.caught_up()


def test_keeping_up_advances_to_the_clock_and_reports_nothing():
    clock = Clock()
    pacing = Pacing(PERIOD, monotonic=clock)
    t = 0
    for k in range(1, 200):
        now = k * PERIOD + 300_000           # each tick 0.3 ms late
        until = pacing.until(now, t)
        assert until == now
        t += PERIOD
        assert not pacing.behind(now, t)
    assert pacing.caught_up() is None
    # and a lag below HELD_UP_S is counted, not reported
    assert pacing.until(t + PERIOD + int(0.9 * HELD_UP_S * 1e9), t) == t + 50 * MS
    assert pacing.caught_up() is None
    assert pacing.lag_ns_max == int(0.9 * HELD_UP_S * 1e9)


def test_a_piece_is_at_least_one_period():
    pacing = Pacing(PERIOD, catch_up_s=0.001)
    assert pacing.until(10 * PERIOD, 0) == PERIOD
