"""Observed latency of the messages a node gets from the other side of the loop.

What can be measured honestly, and what each figure means:

- **One-way latency** (``<name>_latency_ms_*``): DDS stamps every sample with the writer's
  wall clock when it is written (``source_timestamp``); the node reads its own wall clock
  when the callback runs. The difference is what the message went through: serialization,
  the network, the reader's queue and the executor. Both are system-clock (CLOCK_REALTIME)
  times, so this holds under simulated ROS time too. Across two machines it also contains
  the offset between their clocks (zero for processes on one machine, network namespaces
  included; ~1 ms with NTP, microseconds with PTP): it is only as good as the clock sync.
  ``<name>_transport_ms_mean`` is the part up to the middleware (its own
  ``received_timestamp``), without the executor's queue.
- **Round trip** (``lockstep_rtt_ms_*``, the plant under ``sim_time``): from the wall time
  a /clock tick is first sent to the arrival of the control answering it, both on the
  plant's monotonic clock: needs no clock sync at all, and includes the feedforward's work.
- **Stamp age** (``control_stamp_age_ms_*``, wall clock only): the node's ROS time on
  arrival minus the message's header stamp (the time it was planned for). Under simulated
  time the stamps are simulated and this says nothing about the network, so it is left
  out there.

No ROS import here: the nodes pass rclpy's MessageInfo (a dict with ``source_timestamp``
and ``received_timestamp`` in ns) to :meth:`LatencyStats.add_info`.
"""
from __future__ import annotations

import time
from collections import deque
from typing import Any, Mapping

WINDOW = 500            # recent samples the percentiles are taken over


class LatencyStats:
    """Latencies in ms: a count since start, and mean/p50/p95/max over the last ``window``."""

    def __init__(self, window: int = WINDOW):
        self.recent: deque[float] = deque(maxlen=window)
        self.n = 0
        self.last: float | None = None

    def add_ms(self, ms: float) -> None:
        self.recent.append(float(ms))
        self.n += 1
        self.last = float(ms)

    def summary(self, prefix: str) -> dict[str, float | int]:
        """``{prefix_n, prefix_ms_mean, _p50, _p95, _max, _last}`` (only ``_n`` if empty)."""
        out: dict[str, float | int] = {f'{prefix}_n': self.n}
        if not self.recent:
            return out
        xs = sorted(self.recent)
        out.update({f'{prefix}_ms_mean': sum(xs) / len(xs),
                    f'{prefix}_ms_p50': _quantile(xs, 0.5),
                    f'{prefix}_ms_p95': _quantile(xs, 0.95),
                    f'{prefix}_ms_max': xs[-1], f'{prefix}_ms_last': self.last})
        return out


class MessageLatency:
    """One topic's one-way latency (handled - sent) and transport part (received - sent)."""

    def __init__(self, window: int = WINDOW):
        self.latency = LatencyStats(window)
        self.transport = LatencyStats(window)

    def add_info(self, info: Any, now_wall_ns: int | None = None) -> float | None:
        """Record one sample from rclpy's MessageInfo; the latency in ms (None: no stamps)."""
        if not isinstance(info, Mapping):
            return None
        sent = int(info.get('source_timestamp', 0) or 0)
        received = int(info.get('received_timestamp', 0) or 0)
        if sent <= 0:
            return None
        now = time.time_ns() if now_wall_ns is None else int(now_wall_ns)
        ms = (now - sent) / 1e6
        self.latency.add_ms(ms)
        if received > 0:
            self.transport.add_ms((received - sent) / 1e6)
        return ms

    def summary(self, name: str) -> dict[str, float | int]:
        out = self.latency.summary(f'{name}_latency')
        t = self.transport.summary(f'{name}_transport')
        if f'{name}_transport_ms_mean' in t:
            out[f'{name}_transport_ms_mean'] = t[f'{name}_transport_ms_mean']
        return out


def _quantile(xs: list[float], q: float) -> float:
    """Linear-interpolated quantile of sorted ``xs``."""
    if len(xs) == 1:
        return xs[0]
    pos = q * (len(xs) - 1)
    i = int(pos)
    j = min(i + 1, len(xs) - 1)
    return xs[i] + (xs[j] - xs[i]) * (pos - i)
