"""``ul-inverse plot BAG [-o PNG]``: a recorded run on three panels.

1. outputs: desired (``desired_outputs`` points; without them, the ``plan`` entries named
   like outputs) vs actual (``outputs``);
2. inputs: feedforward (``control``) vs applied (``applied_control``), efforts;
3. states: measured ``joint_states`` positions (and ``predicted_state``, dashed).

Messages are decoded with rosbags from the bag's own schemas (the ROS 2 Jazzy types when a
schema cannot be parsed), so no ROS is needed; a message that does not decode is skipped
with a warning, never the plot. Time of a message: its header stamp, or when that is zero
its receive time (on the simulated clock when the bag has ``/clock``); the axis starts at
the earliest time plotted. Desired outputs: the goals the feedforward accepted (its
``feedforward/status`` names them), with the model's output names only.
"""
from __future__ import annotations

import bisect
import os
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from ..bag.errors import BagError
from ..bag.reader import BagReader
from ..loop.goals import goal_digest

PLOTTED = ('desired_outputs', 'plan', 'outputs', 'control', 'applied_control', 'joint_states',
           'predicted_state')
CLOCK = '/clock'
STATUS = 'feedforward/status'
_NS = 1e-9


@dataclass
class Series:
    """Samples of named channels: name -> (times [ns], values)."""
    data: dict[str, tuple[list[int], list[float]]] = field(
        default_factory=lambda: defaultdict(lambda: ([], [])))

    def add(self, name: str, t: int, value: float) -> None:
        times, values = self.data[name]
        times.append(t)
        values.append(value)

    def __bool__(self) -> bool:
        return any(times for times, _ in self.data.values())


class SimClock:
    """Receive time (wall) -> simulated time, from the bag's /clock messages."""

    def __init__(self, samples: list[tuple[int, int]]) -> None:
        samples.sort()
        self.log = [a for a, _ in samples]
        self.sim = [b for _, b in samples]

    def __call__(self, log_time: int) -> int:
        if not self.log:
            return log_time
        i = bisect.bisect_right(self.log, log_time) - 1
        return self.sim[max(i, 0)]


def _stamp(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _typestores(reader: BagReader):
    """(the bag's own types, rosbags' ROS 2 Jazzy types): rosbags typestores."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    own = get_typestore(Stores.EMPTY)
    for msgtype, definition in sorted(reader.definitions.items()):
        if definition.encoding != 'ros2msg':
            continue
        try:
            types = get_types_from_msg(definition.text, msgtype)
            own.register({k: v for k, v in types.items() if k not in own.types})
        except Exception as exc:    # a schema rosbags cannot parse: the built-in types
            print(f'plot: {msgtype}: schema not parsed ({exc}); using the Jazzy type',
                  file=sys.stderr)
    return own, get_typestore(Stores.ROS2_JAZZY)


def _decoders(reader: BagReader):
    """Per topic: CDR bytes -> message (rosbags), or None for a message that does not
    decode (warned once per topic)."""
    stores = _typestores(reader)
    out = {}
    for name, topic in reader.topics.items():
        if topic.serialization_format != 'cdr':
            continue
        store = next((st for st in stores if topic.type in st.types), None)
        if store is not None:
            out[name] = _Decoder(name, topic.type, store)
    return out


class _Decoder:
    def __init__(self, topic: str, msgtype: str, store: Any) -> None:
        self.topic, self.msgtype, self.store, self.failed = topic, msgtype, store, 0

    def __call__(self, data: bytes) -> Any:
        try:
            return self.store.deserialize_cdr(data, self.msgtype)
        except Exception as exc:
            self.failed += 1
            if self.failed == 1:
                print(f'plot: {self.topic}: a message does not decode as {self.msgtype} '
                      f'({type(exc).__name__}: {exc}); skipping such messages',
                      file=sys.stderr)
            return None


def accepted_goals(reader: BagReader, decoders: dict) -> set[str] | None:
    """Digests of the goals the feedforward's status reports as accepted; None if the bag
    has no such status."""
    name = _match(reader, STATUS)
    if name is None or name not in decoders:
        return None
    found: set[str] = set()
    for m in reader.messages([name]):
        msg = decoders[name](m.data)
        for status in (msg.status if msg is not None else ()):
            values = {kv.key: kv.value for kv in status.values}
            if values.get('goal_status') == 'accepted' and values.get('goal'):
                found.add(values['goal'])
    return found or None


def _match(reader: BagReader, short: str) -> str | None:
    """The bag's topic for a loop topic name: ``/short`` or ``/<ns>/short``."""
    if '/' + short in reader.topics:
        return '/' + short
    candidates = sorted(n for n in reader.topics if n.endswith('/' + short))
    return candidates[0] if candidates else None


def collect(reader: BagReader) -> dict[str, Series]:
    """Per panel entry ('desired', 'actual', 'feedforward', 'applied', 'state',
    'predicted', 'plan'), the decoded samples."""
    decoders = _decoders(reader)
    topics = {short: _match(reader, short) for short in PLOTTED}
    clock_samples: list[tuple[int, int]] = []
    if CLOCK in decoders:
        for m in reader.messages([CLOCK]):
            msg = decoders[CLOCK](m.data)
            if msg is not None:
                c = msg.clock
                clock_samples.append((m.log_time,
                                      int(c.sec) * 1_000_000_000 + int(c.nanosec)))
    sim = SimClock(clock_samples)
    accepted = accepted_goals(reader, decoders)
    outputs: set[str] = set()
    series = {k: Series() for k in ('desired', 'plan', 'actual', 'feedforward', 'applied',
                                    'state', 'predicted')}
    wanted = {name: short for short, name in topics.items() if name and name in decoders}
    for m in reader.messages(list(wanted)):
        short = wanted[m.topic]
        msg = decoders[m.topic](m.data)
        if msg is None:
            continue
        t = _stamp(msg) or sim(m.log_time)
        if short == 'desired_outputs':
            if accepted is None or goal_digest(msg) in accepted:
                _add_trajectory(series['desired'], msg, t)
        elif short == 'plan':
            _add_trajectory(series['plan'], msg, t)
        elif short == 'outputs':
            outputs.update(msg.name)
            _add_joint_state(series['actual'], msg, t, 'position')
        elif short == 'control':
            _add_joint_state(series['feedforward'], msg, t, 'effort')
        elif short == 'applied_control':
            _add_joint_state(series['applied'], msg, t, 'effort')
        elif short == 'joint_states':
            _add_joint_state(series['state'], msg, t, 'position')
        elif short == 'predicted_state':
            _add_joint_state(series['predicted'], msg, t, 'position')
    if outputs:         # goals naming anything else were refused: not desired outputs
        series['desired'].data = defaultdict(lambda: ([], []), {
            k: v for k, v in series['desired'].data.items() if k in outputs})
    return series


def _add_joint_state(series: Series, msg: Any, t: int, field_name: str) -> None:
    values = getattr(msg, field_name)
    for name, value in zip(msg.name, values):
        series.add(name, t, float(value))


def _add_trajectory(series: Series, msg: Any, base: int) -> None:
    """A trajectory's points; a new one replaces what the older ones said from its start."""
    points = [(base + int(p.time_from_start.sec) * 1_000_000_000
               + int(p.time_from_start.nanosec), p.positions) for p in msg.points]
    if not points:
        return
    start = min(t for t, _ in points)
    for name in msg.joint_names:
        times, values = series.data[name]
        keep = [i for i, t in enumerate(times) if t < start]
        series.data[name] = ([times[i] for i in keep], [values[i] for i in keep])
    for tp, positions in points:
        for name, value in zip(msg.joint_names, positions):
            series.add(name, tp, float(value))


def _t0(series: Iterable[Series]) -> int:
    starts = [min(times) for s in series for times, _ in s.data.values() if times]
    return min(starts) if starts else 0


def plot_bag(bag: str | os.PathLike, out: str | os.PathLike | None = None) -> str:
    """Write the PNG for ``bag`` (default: <bag>.plot.png, beside the demo's own <bag>.png,
    never over an existing file unless ``out`` names it); returns its path."""
    with BagReader(bag) as reader:
        series = collect(reader)
    if not any(series[k] for k in ('actual', 'desired', 'feedforward', 'applied', 'state',
                                   'predicted')):
        raise BagError(f'{bag}: nothing to plot (none of the topics '
                       + ', '.join(PLOTTED) + ' has messages)')
    output_names = set(series['actual'].data) | set(series['desired'].data)
    if not series['desired'] and series['plan']:
        series['desired'] = Series({k: v for k, v in series['plan'].data.items()
                                    if k in output_names})
    target = Path(out) if out is not None else Path(bag).with_suffix('.plot.png')
    _draw(target, series, title=Path(bag).name)
    return str(target)


def _draw(target: Path, series: dict[str, Series], title: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t0 = _t0(series.values())
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    panels = [
        (axes[0], 'outputs', [('desired', '--', 'desired'), ('actual', '-', 'actual')]),
        (axes[1], 'inputs (effort)', [('feedforward', '--', 'feedforward'),
                                      ('applied', '-', 'applied')]),
        (axes[2], 'states (position)', [('predicted', '--', 'predicted'),
                                        ('state', '-', 'measured')]),
    ]
    for ax, ylabel, entries in panels:
        colors: dict[str, Any] = {}
        for key, style, label in entries:
            for name, (times, values) in sorted(series[key].data.items()):
                if not times:
                    continue
                order = sorted(range(len(times)), key=times.__getitem__)
                x = [(times[i] - t0) * _NS for i in order]
                y = [values[i] for i in order]
                kwargs = {'color': colors[name]} if name in colors else {}
                line, = ax.plot(x, y, style, label=f'{name} {label}', **kwargs)
                colors.setdefault(name, line.get_color())
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8, loc='best')
        else:
            ax.text(0.5, 0.5, 'no data', transform=ax.transAxes, ha='center', va='center')
    axes[2].set_xlabel('t [s]')
    fig.suptitle(title)
    fig.tight_layout()
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=90)
    plt.close(fig)
