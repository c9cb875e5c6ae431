"""Plots: an offline inverse simulation (outputs, inputs, states), or a recorded bag."""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_result(path: str, problem, result, traj=None, title: str = '') -> str:
    """Three panels: outputs Phi(q) (and gamma), inputs u, coordinates q."""
    plt = _pyplot()
    model = problem.model
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    y = np.array([problem.Phi(q) for q in result.q])
    for j, name in enumerate(model.output_names):
        axes[0].plot(result.t, y[:, j], label=f'{name} (solution)')
        if traj is not None:
            axes[0].plot(result.t, traj.derivative(result.t, 0)[:, j], '--', label=f'{name} desired')
    axes[0].set_ylabel('outputs')
    for j, name in enumerate(model.u_names):
        axes[1].plot(result.t, result.u[:, j], label=name)
    axes[1].set_ylabel('inputs u_d')
    for j, name in enumerate(model.q_names):
        axes[2].plot(result.t, result.q[:, j], label=name)
    axes[2].set_ylabel('coordinates q_d')
    axes[2].set_xlabel('t [s]')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc='best')
    fig.suptitle(title or f'{model.name}: inverse simulation ({result.method}, dt={result.dt:g} s)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='ul-inverse plot', description='plot a recorded bag')
    parser.add_argument('bag')
    parser.add_argument('-o', '--out')
    args = parser.parse_args(argv)
    from .bag.plot import plot_bag
    out = plot_bag(args.bag, args.out)
    print(out)
    return 0
