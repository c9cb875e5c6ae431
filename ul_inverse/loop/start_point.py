"""Where a planner or a plant starts: the model's default rest, or the outputs and the
velocity given (a vehicle under way: the model's ``steady_motion``).

Both the feedforward node's planner and the plant simulator start from the same point, so
that the loop starts consistent without the two agreeing over a topic.
"""
from __future__ import annotations

import numpy as np

from ..core.analysis import can_rest
from ..core.problem import Problem


def default_rest(problem: Problem) -> np.ndarray:
    """The outputs where a planner or a plant rests by default: those of the model's
    nominal configuration, or its ``rest_outputs`` where it cannot rest there (the rotary
    crane's nominal trolley is at the mast)."""
    y = problem.Phi(problem.nominal(np.zeros(problem.model.m)))
    rest = problem.model.rest_outputs
    if rest is not None and not can_rest(problem, y):
        return np.asarray(rest, dtype=float)
    return y


def start_motion(model, start_outputs, start_velocity, default_outputs
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(y0, y0') where a planner or a plant starts: the arguments where given, else the
    model's ``steady_motion`` (a vehicle under way), else ``default_outputs()`` at rest."""
    steady = model.steady_motion
    if start_outputs is not None and len(start_outputs):
        y0 = np.asarray(start_outputs, dtype=float).ravel()
    elif steady is not None:
        y0 = np.asarray(steady[0], dtype=float)
    else:
        y0 = np.asarray(default_outputs(), dtype=float)
    if start_velocity is not None and len(start_velocity):
        v0 = np.asarray(start_velocity, dtype=float).ravel()
    elif steady is not None:
        v0 = np.asarray(steady[1], dtype=float)
    else:
        v0 = np.zeros(model.m)
    for name, arr in (('start_outputs', y0), ('start_velocity', v0)):
        if arr.shape != (model.m,) or not np.all(np.isfinite(arr)):
            raise ValueError(f'{name} must be {model.m} finite numbers '
                             f'({", ".join(model.output_names)}), got {arr.tolist()}')
    return y0, v0
