"""The feedforward's goal intake under a flood: checked goals waiting to be solved (no ROS).

A goal message is cheap to check (names, shapes, finite values, times: ``check_goal``) and
costly to take (the solve through the goal, tens of ms). So the node checks every goal as
it arrives, refuses the bad ones at once, and puts the good ones here; it solves one when
the last solve ended at least ``min_interval`` before (a goal arriving at a quiet time is
solved at once). A goal replaces the plan from its splice time on, so a waiting goal that
would be spliced at or after a newer goal's splice time can never show in the plan: it is
dropped as *superseded* (a goal for "now" supersedes every waiting goal). Under a flood the
node thus solves at most one goal per ``min_interval``, always the newest, and its intake
keeps up with the messages instead of falling behind by seconds.

Counts (``received = accepted + refused + superseded + waiting``, the refused ones on
arrival and by the solver) go to the node's status.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any

MIN_INTERVAL = 0.1      # s (wall), default shortest time between two goal solves
MAX_WAITING = 100       # goals; beyond this a new stamped goal is refused


class QueueFull(Exception):
    """Too many stamped goals waiting (each would need its own solve)."""


@dataclass
class Waiting:
    """A checked goal and what the node needs to report on it."""
    goal: Any               # online.Goal (its ``start``: None for "now")
    tag: Any = None         # e.g. (digest, receive time)


@dataclass
class GoalQueue:
    """Checked goals in arrival order; thread-safe (the node's executor pushes, its
    planner thread pops)."""
    min_interval: float = MIN_INTERVAL
    limit: int = MAX_WAITING
    waiting: list[Waiting] = field(default_factory=list)
    received: int = 0
    superseded: int = 0
    refused: int = 0        # refused on arrival (unusable), never queued
    last_solve: float = -math.inf
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def push(self, item: Waiting) -> list[Waiting]:
        """Add ``item``; returns the waiting goals it supersedes (dropped). QueueFull if
        ``limit`` goals are waiting and none of them is superseded."""
        with self._lock:
            self.received += 1
            start = item.goal.start
            gone = [w for w in self.waiting if supersedes(start, w.goal.start)]
            kept = [w for w in self.waiting if w not in gone]
            if len(kept) >= self.limit:
                self.received -= 1
                raise QueueFull(f'{len(kept)} stamped goals are waiting to be solved')
            self.waiting = kept + [item]
            self.superseded += len(gone)
            return gone

    def reject(self) -> None:
        """Count a goal refused on arrival."""
        with self._lock:
            self.refused += 1

    def due(self, now: float) -> bool:
        """A goal waits and the last solve was ``min_interval`` or more before ``now``."""
        with self._lock:
            return bool(self.waiting) and now - self.last_solve >= self.min_interval

    def pop(self, now: float) -> Waiting | None:
        """The oldest waiting goal if one is due (its solve counts as starting ``now``)."""
        with self._lock:
            if not self.waiting or now - self.last_solve < self.min_interval:
                return None
            self.last_solve = now
            return self.waiting.pop(0)

    def wait_time(self, now: float, longest: float) -> float:
        """How long to sleep before a waiting goal is due (``longest`` if none waits)."""
        with self._lock:
            if not self.waiting:
                return longest
            return min(longest, max(self.last_solve + self.min_interval - now, 0.0))

    def finished(self, now: float) -> None:
        """The solve of the goal popped last ended at ``now``: the next one waits
        ``min_interval`` from here, so the intake always gets that much time."""
        with self._lock:
            self.last_solve = max(self.last_solve, now)

    def counts(self) -> dict[str, int]:
        with self._lock:
            return {'goals_received': self.received + self.refused,
                    'goals_refused_on_arrival': self.refused,
                    'goals_superseded': self.superseded, 'goals_waiting': len(self.waiting)}


def supersedes(new_start: float | None, old_start: float | None) -> bool:
    """Whether a goal starting at ``new_start`` (None: now) replaces all of one waiting
    to start at ``old_start``: its splice comes no later (a "now" goal's comes first)."""
    if new_start is None:
        return True
    return old_start is not None and old_start >= new_start
