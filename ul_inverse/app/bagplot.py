"""``ul-inverse plot BAG [-o PNG]``: a recorded run on three panels.

1. outputs: desired (``desired_outputs`` points; without them, the ``plan`` entries named
   like outputs) vs actual (``outputs``);
2. inputs: feedforward (``control``) vs applied (``applied_control``), efforts;
3. states: measured ``joint_states`` positions (and ``predicted_state``, dashed).

The bag is read by ``ul_inverse.bag.loopbag``: messages decoded with rosbags from the bag's
own schemas (the ROS 2 Jazzy types when a schema cannot be parsed), so no ROS is needed; a
message that does not decode is skipped with a warning, never the plot. Time of a message:
its header stamp, or when that is zero its receive time (on the simulated clock when the
bag has ``/clock``); the axis starts at the earliest time plotted. Desired outputs: the
goals the feedforward accepted (its ``feedforward/status`` names them), with the model's
output names only.
"""
from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from ..bag.errors import BagError
from ..bag.loopbag import LoopBag, read_loop_bag
from ..loop.goals import goal_digest

PLOTTED = ('desired_outputs', 'plan', 'outputs', 'control', 'applied_control', 'joint_states',
           'predicted_state')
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


def accepted_goals(bag: LoopBag) -> set[str] | None:
    """Digests of the goals the feedforward's status reports as accepted; None if the bag
    has no such status."""
    if 'feedforward/status' not in bag.records:
        return None
    found: set[str] = set()
    for r in bag.records['feedforward/status']:
        for status in r.msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if values.get('goal_status') == 'accepted' and values.get('goal'):
                found.add(values['goal'])
    return found or None


def collect(bag: LoopBag) -> dict[str, Series]:
    """Per panel entry ('desired', 'actual', 'feedforward', 'applied', 'state',
    'predicted', 'plan'), the samples of the bag's loop topics (times: ``Record.time``)."""
    accepted = accepted_goals(bag)
    outputs: set[str] = set()
    series = {k: Series() for k in ('desired', 'plan', 'actual', 'feedforward', 'applied',
                                    'state', 'predicted')}
    panels = {'outputs': ('actual', 'position'), 'control': ('feedforward', 'effort'),
              'applied_control': ('applied', 'effort'), 'joint_states': ('state', 'position'),
              'predicted_state': ('predicted', 'position')}
    for short in PLOTTED:
        for r in bag.records.get(short, ()):
            msg, t = r.msg, r.time
            if short == 'desired_outputs':
                if accepted is None or goal_digest(msg) in accepted:
                    _add_trajectory(series['desired'], msg, t)
            elif short == 'plan':
                _add_trajectory(series['plan'], msg, t)
            else:
                key, field_name = panels[short]
                if short == 'outputs':
                    outputs.update(msg.name)
                _add_joint_state(series[key], msg, t, field_name)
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
    series = collect(read_loop_bag(bag, (*PLOTTED, 'feedforward/status'), warn_as='plot'))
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
