"""A loop run read back from its bag: the loop's topics as arrays in the model's name order
(``read_run``), the tracking error of the measured outputs against Phi of the planned states
(``tracking``), and the run's four-panel plot (``plot_run``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np


@dataclass
class Series:
    t: np.ndarray                       # s (stamps)
    values: dict[str, np.ndarray]       # field -> (N, k)


def decoder():
    """CDR bytes -> message (rosbags' typestore: no ROS needed)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    return lambda data, msgtype: store.deserialize_cdr(data, msgtype)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def read_run(bag: str | Path, model) -> dict[str, Any]:
    """The loop's topics of a bag as arrays in the model's name order, by stamp."""
    from ..bag.reader import BagReader
    decode = decoder()
    wanted = {'/control': ('u', 'effort'), '/applied_control': ('u', 'effort'),
              '/predicted_state': ('q', 'position', 'velocity'),
              '/joint_states': ('q', 'position', 'velocity'), '/outputs': ('y', 'position')}
    names = {'u': list(model.u_names), 'q': list(model.q_names), 'y': list(model.output_names)}
    rows: dict[str, list] = {k: [] for k in wanted}
    status: list[dict[str, str]] = []
    plant_status: list[dict[str, str]] = []
    goals: list[Any] = []
    with BagReader(bag) as reader:
        for m in reader.messages():
            if m.topic in wanted:
                msg = decode(m.data, m.type)
                kind, *fields_ = wanted[m.topic]
                if not set(names[kind]) <= set(msg.name):
                    continue        # not this loop's (another run heard on the same domain)
                idx = [list(msg.name).index(n) for n in names[kind]]
                rows[m.topic].append([_stamp(msg)] + [np.asarray(getattr(msg, f))[idx]
                                                      for f in fields_])
            elif m.topic == '/feedforward/status':
                msg = decode(m.data, m.type)
                if msg.status:
                    status.append({kv.key: kv.value for kv in msg.status[0].values})
            elif m.topic == '/plant/status':
                msg = decode(m.data, m.type)
                if msg.status:      # '_stamp': the plant's time of the report [s]
                    plant_status.append({'_stamp': repr(_stamp(msg)),
                                         **{kv.key: kv.value for kv in msg.status[0].values}})
            elif m.topic == '/desired_outputs':
                goals.append(decode(m.data, m.type))
    out: dict[str, Any] = {'status': status, 'plant_status': plant_status, 'goals': goals}
    for topic, (kind, *fields_) in wanted.items():
        data = sorted(rows[topic], key=lambda r: r[0])
        t = np.array([r[0] for r in data])
        width = len(names[kind])
        vals = {f: np.array([r[1 + i] for r in data], dtype=float).reshape(len(data), width)
                for i, f in enumerate(fields_)}
        out[topic.strip('/')] = Series(t, vals)
    return out


def tracking(problem, run: dict[str, Any], t_from: float,
             outputs: Sequence[int] | None = None) -> dict[str, float]:
    """Measured outputs vs Phi(q_d) at the same stamps, from t_from on (``outputs``: the
    indices of the outputs in the error norm, None: all; e.g. the aircraft's CG only)."""
    pred, outs = run['predicted_state'], run['outputs']
    common, i_p, i_o = np.intersect1d(np.round(pred.t, 6), np.round(outs.t, 6),
                                      return_indices=True)
    if not len(common):
        raise ValueError('no common stamps between predicted_state and outputs')
    y_d = np.array([problem.Phi(q) for q in pred.values['position'][i_p]])
    y = outs.values['position'][i_o]
    cols = slice(None) if outputs is None else list(outputs)
    err = np.linalg.norm((y - y_d)[:, cols], axis=1)
    sel = common >= t_from
    return {'rms': float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else math.nan,
            'max': float(err[sel].max()) if sel.any() else math.nan,
            'final': float(err[-1]), 'samples': int(sel.sum()), 't': common, 'err': err,
            'y': y, 'y_d': y_d}


def plot_run(path: str | Path, model, problem, run: dict[str, Any], title: str,
             tracked: Sequence[int] | None = None) -> str:
    """Four panels: outputs desired vs actual, the tracking error (of the ``tracked``
    outputs, None: all), inputs feedforward vs applied, states."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    tr = tracking(problem, run, 0.0, tracked)
    fig, axes = plt.subplots(4, 1, figsize=(9, 12), sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for j, name in enumerate(model.output_names):
        c = colors[j % len(colors)]
        axes[0].plot(tr['t'], tr['y_d'][:, j], '--', color=c, label=f'{name} desired')
        axes[0].plot(tr['t'], tr['y'][:, j], '-', color=c, label=f'{name} actual')
    axes[0].set_ylabel('outputs')
    axes[1].semilogy(tr['t'], np.maximum(tr['err'], 1e-9), 'k-')
    axes[1].set_ylabel('|y - y_d|')
    ff, ap = run['control'], run['applied_control']
    # inputs of very different sizes (a rudder in rad, a thrust in N): each over its peak
    peaks = np.max(np.abs(ff.values['effort']), axis=0) if len(ff.t) else np.ones(model.m)
    peaks = np.where(peaks > 0, peaks, 1.0)
    scaled = peaks.max() > 100 * peaks.min()
    for j, name in enumerate(model.u_names):
        c = colors[j % len(colors)]
        k, unit = (1.0 / peaks[j], f' / {peaks[j]:.3g}') if scaled else (1.0, '')
        axes[2].plot(ff.t, k * ff.values['effort'][:, j], '--', color=c,
                     label=f'{name}{unit} feedforward')
        axes[2].plot(ap.t, k * ap.values['effort'][:, j], '-', color=c, alpha=0.7,
                     label=f'{name}{unit} applied')
    axes[2].set_ylabel('inputs' + (' (each over its peak)' if scaled else ''))
    pr, js = run['predicted_state'], run['joint_states']
    for j, name in enumerate(model.q_names):
        c = colors[j % len(colors)]
        axes[3].plot(pr.t, pr.values['position'][:, j], '--', color=c, label=f'{name} planned')
        axes[3].plot(js.t, js.values['position'][:, j], '-', color=c, alpha=0.7,
                     label=f'{name} plant')
    axes[3].set_ylabel('coordinates')
    axes[3].set_xlabel('t [s] (simulated)')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax is not axes[1]:
            ax.legend(fontsize=7, loc='best', ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return str(path)
