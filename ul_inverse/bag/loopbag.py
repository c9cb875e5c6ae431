"""A loop bag read back: the one reader of the loop's topics, decoded (rosbags, no ROS).

``read_loop_bag(bag)`` decodes the loop's topics once into :class:`Record` lists (by short
name: ``control``, ``outputs``, ``plan``, ``feedforward/status`` ...); a :class:`LoopBag`
gives them as arrays:

- ``series(topic, names, fields)``: a JointState topic in the given name order, by stamp
  (:class:`Series`); ``arrays(model)``: the loop's JointState topics so, with the plans,
  the statuses and the goals (what the demo, ``ul_inverse.loop.tracking`` and the tests
  read);
- ``plans(topic, names)``: each JointTrajectory as arrays (:class:`Plan`);
- ``statuses(topic)``: each DiagnosticArray's first status (:class:`Status`);
- ``records[topic]``: the decoded messages themselves (``ul-inverse plot`` and the animation
  take their per-name channels from them).

Topics: ``/short``, else the first ``/<ns>/short`` (a namespaced loop). Messages are decoded
from the bag's own schemas (the ROS 2 Jazzy types when a schema cannot be parsed); a message
that does not decode is skipped with one warning a topic. Times: ``stamp``, the header stamp
[ns] (0 without one); ``received``, the recorder's log time [ns]; ``time``, the stamp or,
where it is zero, the receive time on the simulated clock (the ``/clock`` value last
received before it, else the first; a bag without ``/clock``: the receive time itself).
In seconds, a time in ns is ``sec + nanosec * 1e-9``, the float a header stamp gives.
"""
from __future__ import annotations

import bisect
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .reader import BagReader

LOOP_TOPICS = ('control', 'applied_control', 'predicted_state', 'joint_states', 'outputs',
               'plan', 'control_plan', 'desired_outputs', 'feedforward/status',
               'plant/status')
CLOCK = '/clock'
STATES = {'control': ('u', 'effort'), 'applied_control': ('u', 'effort'),
          'predicted_state': ('q', 'position', 'velocity'),
          'joint_states': ('q', 'position', 'velocity'), 'outputs': ('y', 'position')}


def seconds(ns: int) -> float:
    """ns -> s as ``sec + nanosec * 1e-9`` (the float a header stamp gives)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return sec + nanosec * 1e-9


def _ns(t: Any) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


@dataclass(frozen=True)
class Record:
    """One decoded message; times in ns (see the module's docstring)."""
    received: int
    stamp: int
    time: int
    msg: Any


@dataclass
class Series:
    """A JointState topic in a name order, sorted by stamp (equal stamps in bag order)."""
    t: np.ndarray                       # (N,) s, header stamps
    values: dict[str, np.ndarray]       # field -> (N, k)
    received: np.ndarray                # (N,) s, receive times


@dataclass(frozen=True)
class Plan:
    """One JointTrajectory as arrays in a name order."""
    stamp: int                          # ns, the header's
    t: np.ndarray                       # (P,) s from the stamp (time_from_start)
    values: dict[str, np.ndarray]       # 'positions', 'velocities', 'effort' -> (P, k)


@dataclass(frozen=True)
class Status:
    """The first status of a DiagnosticArray."""
    received: float                     # s
    stamp: float                        # s
    values: dict[str, str]
    message: str


def decoders(reader: BagReader, warn_as: str = '') -> dict[str, 'Decoder']:
    """Per CDR topic of ``reader``: CDR bytes -> message (rosbags; the bag's own schema,
    else the ROS 2 Jazzy type), None for a message that does not decode."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    who = warn_as or Path(reader.path).name
    own = get_typestore(Stores.EMPTY)
    for msgtype, definition in sorted(reader.definitions.items()):
        if definition.encoding != 'ros2msg':
            continue
        try:
            types = get_types_from_msg(definition.text, msgtype)
            own.register({k: v for k, v in types.items() if k not in own.types})
        except Exception as exc:    # a schema rosbags cannot parse: the built-in types
            print(f'{who}: {msgtype}: schema not parsed ({exc}); using the Jazzy type',
                  file=sys.stderr)
    stores = (own, get_typestore(Stores.ROS2_JAZZY))
    out = {}
    for name, topic in reader.topics.items():
        if topic.serialization_format != 'cdr':
            continue
        store = next((st for st in stores if topic.type in st.types), None)
        if store is not None:
            out[name] = Decoder(who, name, topic.type, store)
    return out


class Decoder:
    """CDR bytes -> message of one topic; None (warned the first time) if it fails."""

    def __init__(self, who: str, topic: str, msgtype: str, store: Any) -> None:
        self.who, self.topic, self.msgtype, self.store, self.failed = \
            who, topic, msgtype, store, 0

    def __call__(self, data: bytes) -> Any:
        try:
            return self.store.deserialize_cdr(data, self.msgtype)
        except Exception as exc:
            self.failed += 1
            if self.failed == 1:
                print(f'{self.who}: {self.topic}: a message does not decode as '
                      f'{self.msgtype} ({type(exc).__name__}: {exc}); skipping such messages',
                      file=sys.stderr)
            return None


def match(topics: Iterable[str], short: str) -> str | None:
    """The bag's topic for a loop topic name: ``/short`` or the first ``/<ns>/short``."""
    topics = set(topics)
    if '/' + short in topics:
        return '/' + short
    candidates = sorted(n for n in topics if n.endswith('/' + short))
    return candidates[0] if candidates else None


class _SimClock:
    """Receive time (ns) -> simulated time (ns), from (receive, clock) samples."""

    def __init__(self, samples: list[tuple[int, int]]) -> None:
        samples.sort()
        self.log = [a for a, _ in samples]
        self.sim = [b for _, b in samples]

    def __call__(self, log_time: int) -> int:
        if not self.log:
            return log_time
        i = bisect.bisect_right(self.log, log_time) - 1
        return self.sim[max(i, 0)]


@dataclass
class LoopBag:
    """The loop's topics of one bag, decoded (see the module's docstring)."""
    path: str
    records: dict[str, list[Record]]    # short name -> records in log-time order
    topics: dict[str, str]              # short name -> the bag's topic
    counts: dict[str, int]              # the bag's topic -> messages (the summary's)
    custom: dict[str, str]              # rosbag2 metadata custom_data

    def _naming(self, topic: str, attr: str, names: Sequence[str]):
        """(record, the indices of ``names`` in its ``attr``) of the messages of ``topic``
        that have all ``names``."""
        for r in self.records.get(topic, ()):
            have = list(getattr(r.msg, attr))
            if set(names) <= set(have):
                yield r, [have.index(n) for n in names]

    def series(self, topic: str, names: Sequence[str], fields: Sequence[str]) -> Series:
        """A JointState topic's ``fields`` in the order of ``names``, by stamp; messages
        that lack one of the names are left out (another loop heard on the same domain)."""
        names = list(names)
        rows = []
        for r, idx in self._naming(topic, 'name', names):
            rows.append((seconds(r.stamp), seconds(r.received),
                         [np.asarray(getattr(r.msg, f))[idx] for f in fields]))
        rows.sort(key=lambda row: row[0])
        return Series(np.array([row[0] for row in rows]),
                      {f: np.array([row[2][i] for row in rows], dtype=float).reshape(
                          len(rows), len(names)) for i, f in enumerate(fields)},
                      np.array([row[1] for row in rows]))

    def plans(self, topic: str, names: Sequence[str],
              fields: Sequence[str] = ('positions', 'velocities')) -> list[Plan]:
        """Each JointTrajectory of ``topic`` naming all ``names``, in log-time order."""
        out = []
        for r, idx in self._naming(topic, 'joint_names', names):
            t = np.array([_ns(p.time_from_start) for p in r.msg.points]) / 1e9
            out.append(Plan(r.stamp, t, {f: np.array([np.asarray(getattr(p, f))[idx]
                                                      for p in r.msg.points], dtype=float)
                                         for f in fields}))
        return out

    def statuses(self, topic: str) -> list[Status]:
        """The first status of each message of a DiagnosticArray topic (none: left out)."""
        return [Status(seconds(r.received), seconds(r.stamp),
                       {kv.key: kv.value for kv in r.msg.status[0].values},
                       r.msg.status[0].message)
                for r in self.records.get(topic, ()) if r.msg.status]

    def arrays(self, model) -> dict[str, Any]:
        """The loop's JointState topics as :class:`Series` in the model's name order
        (``control``, ``applied_control``: effort; ``predicted_state``, ``joint_states``:
        position, velocity; ``outputs``: position), ``plan`` (:class:`Plan` of q:
        positions, velocities), ``status`` and ``plant_status`` (values of
        ``feedforward/status``, ``plant/status``; the latter with ``_stamp``, the plant's
        time of the report [s], as repr) and ``goals`` (the ``desired_outputs`` messages)."""
        names = {'u': model.u_names, 'q': model.q_names, 'y': model.output_names}
        out: dict[str, Any] = {topic: self.series(topic, names[kind], fields)
                               for topic, (kind, *fields) in STATES.items()}
        out['plan'] = self.plans('plan', model.q_names)
        out['status'] = [s.values for s in self.statuses('feedforward/status')]
        out['plant_status'] = [{'_stamp': repr(s.stamp), **s.values}
                               for s in self.statuses('plant/status')]
        out['goals'] = [r.msg for r in self.records.get('desired_outputs', ())]
        return out


def read_loop_bag(bag: str | os.PathLike, topics: Sequence[str] = LOOP_TOPICS,
                  warn_as: str = '') -> LoopBag:
    """The loop's ``topics`` (short names) of ``bag``, decoded, with the bag's ``/clock``
    for the times of unstamped messages; ``warn_as``: the prefix of a decoding warning
    (default: the bag's file name)."""
    with BagReader(bag) as reader:
        decode = decoders(reader, warn_as)
        found = {short: match(reader.topics, short) for short in topics}
        found = {short: name for short, name in found.items() if name in decode}
        short_of = {name: short for short, name in found.items()}
        wanted = list(short_of) + ([CLOCK] if CLOCK in decode and CLOCK not in short_of
                                   else [])
        raw: dict[str, list[tuple[int, int, Any]]] = {short: [] for short in found}
        clock: list[tuple[int, int]] = []
        for m in (reader.messages(wanted) if wanted else ()):
            msg = decode[m.topic](m.data)
            if msg is None:
                continue
            if m.topic == CLOCK:
                clock.append((m.log_time, _ns(msg.clock)))
            if m.topic in short_of:
                header = getattr(msg, 'header', None)
                raw[short_of[m.topic]].append(
                    (m.log_time, _ns(header.stamp) if header is not None else 0, msg))
        counts = dict(reader.topic_counts)
        custom = (reader.rosbag2_metadata() or {}).get('custom_data') or {}
    sim = _SimClock(clock)
    records = {short: [Record(lt, st, st or sim(lt), msg) for lt, st, msg in rows]
               for short, rows in raw.items()}
    return LoopBag(str(bag), records, found, counts, custom)
