"""How a plant on the wall clock keeps up with it (the ROS-free half of the plant's timer).

Every call the plant advances to its clock, but at most ``CATCH_UP_S`` of its time: held up
(a busy core, a stopped process), it catches up in pieces and is called again at once, so
that the plans that came meanwhile are taken between the pieces. Caught up in one go, it
ran on the plan it held to near that plan's end before it took the plan made for the times
it was catching up on (measured: stopped 1.9 s, it then ran 33 steps without a plan, the
newest plan starting 39 ms after its time; test/test_loop_hold_up.py has the figures).
"""
from __future__ import annotations

import time

CATCH_UP_S = 0.05   # s of the plant's time per call at most
HELD_UP_S = 0.5     # s behind the clock from which the hold-up is reported once caught up


class Pacing:
    """``until(now, t)`` is the time to advance to from t; ``behind(now, t)`` after it says
    whether to call again at once; ``caught_up()`` then reports a hold-up of ``HELD_UP_S``
    or more, once. ``lag_ns_max``: the most the plant's time was behind, less a period."""

    def __init__(self, period_ns: int, catch_up_s: float = CATCH_UP_S,
                 held_up_s: float = HELD_UP_S, monotonic=time.monotonic):
        self.period_ns = period_ns
        self.chunk_ns = max(int(catch_up_s * 1e9), period_ns)
        self.held_up_ns = int(held_up_s * 1e9)
        self.monotonic = monotonic
        self.lag_ns_max = 0
        self._held_up: list | None = None      # [since (monotonic), most lag ns]

    def until(self, now_ns: int, t_ns: int) -> int:
        lag = now_ns - t_ns - self.period_ns
        self.lag_ns_max = max(self.lag_ns_max, lag)
        if self._held_up is not None:
            self._held_up[1] = max(self._held_up[1], lag)
        elif lag >= self.held_up_ns:
            self._held_up = [self.monotonic(), lag]
        return min(now_ns, t_ns + self.chunk_ns)

    def behind(self, now_ns: int, t_ns: int) -> bool:
        return t_ns + self.period_ns <= now_ns

    def caught_up(self) -> str | None:
        """The report of the hold-up that just ended, else None."""
        if self._held_up is None:
            return None
        since, lag = self._held_up
        self._held_up = None
        return (f'caught up with the wall clock: held up {lag / 1e9:.2f} s, caught up in '
                f'{self.monotonic() - since:.2f} s')
