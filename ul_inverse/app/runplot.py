"""The four-panel plot of a loop run read back from its bag (``plot_run``): outputs desired
(Phi of the planned states) vs actual, the tracking error ``ul_inverse.loop.tracking``,
inputs feedforward vs applied, and the coordinates planned vs the plant's.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..loop.tracking import tracking


def plot_run(path: str | Path, model, problem, run: dict[str, Any], title: str,
             tracked: Sequence[int] | None = None) -> str:
    """Four panels: outputs desired vs actual, the tracking error (of the ``tracked``
    outputs, None: all), inputs feedforward vs applied, states; ``run``: the arrays of
    ``LoopBag.arrays``."""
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
