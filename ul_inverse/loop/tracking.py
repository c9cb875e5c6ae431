"""The tracking error of a recorded run: the measured outputs y against Phi(q_d), q_d the
planned states, e(t) = |y(t) - Phi(q_d(t))| over the chosen outputs (output units).

Where q_d comes from (``reference``):

- ``'stamps'``: the ``predicted_state`` of the same stamp (to 1 us): the lockstep loop,
  where the feedforward answers every tick of the plant's clock;
- ``'interpolated'``: ``predicted_state`` interpolated linearly at the outputs' stamps (its
  first sample of equal stamps; outputs outside its span left out): the wall clock, where
  the stamps of the two seldom meet;
- ``'plans'``: the latest ``plan`` that started at or before the stamp, by cubic Hermite as
  the plant interpolates it (outputs no plan covers left out).

``run``: the arrays of ``ul_inverse.bag.loopbag.LoopBag.arrays`` (Series with ``t``,
``received``, ``values``; plans with ``stamp`` [ns], ``t`` [s from it], ``values``).
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

REFERENCES = ('stamps', 'interpolated', 'plans')


def tracking(problem, run: dict[str, Any], t_from: float = -math.inf,
             outputs: Sequence[int] | None = None, reference: str = 'stamps'
             ) -> dict[str, Any]:
    """e(t) from ``t_from`` on (s, the stamps' clock), ``outputs``: the indices of the
    outputs in the norm (None: all; e.g. the aircraft's CG only).

    Returns 'rms' = sqrt(mean(e^2)), 'max', 'samples' (from t_from on; NaN, NaN, 0 when
    there are none), 'final' (e at the last sample), and at every sample compared: 't'
    (stamps, s), 'received' (receive times, s), 'err', 'y', 'y_d' (Phi(q_d), all outputs)."""
    if reference not in REFERENCES:
        raise ValueError(f'reference: one of {", ".join(REFERENCES)}, not {reference!r}')
    outs = run['outputs']
    if reference == 'stamps':
        pred = run['predicted_state']
        t, i_p, i_o = np.intersect1d(np.round(pred.t, 6), np.round(outs.t, 6),
                                     return_indices=True)
        if not len(t):
            raise ValueError('no common stamps between predicted_state and outputs')
        q_d = pred.values['position'][i_p]
        y, received = outs.values['position'][i_o], outs.received[i_o]
    elif reference == 'interpolated':
        pred = run['predicted_state']
        tp, first = np.unique(pred.t, return_index=True)
        keep = (outs.t >= tp[0]) & (outs.t <= tp[-1])
        t, y, received = outs.t[keep], outs.values['position'][keep], outs.received[keep]
        q = pred.values['position'][first]
        q_d = np.column_stack([np.interp(t, tp, q[:, j]) for j in range(q.shape[1])])
    else:
        t, q_d, keep = _from_plans(run['plan'], outs.t)
        y, received = outs.values['position'][keep], outs.received[keep]
    y_d = problem.Phi_rows(q_d)
    cols = slice(None) if outputs is None else list(outputs)
    err = np.linalg.norm((y - y_d)[:, cols], axis=1)
    sel = t >= t_from
    return {'rms': float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else math.nan,
            'max': float(err[sel].max()) if sel.any() else math.nan,
            'final': float(err[-1]) if len(err) else math.nan, 'samples': int(sel.sum()),
            't': t, 'received': received, 'err': err, 'y': y, 'y_d': y_d}


def _from_plans(plans, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the stamps covered, q_d there, which of ``t``): q_d from the latest plan started at
    or before each stamp; times from the first plan's whole second (wall-clock stamps keep
    their digits)."""
    from .simulation import PlanTable
    origin = min(p.stamp for p in plans) // 10**9 * 10**9 if plans else 0     # ns
    tables = []
    for plan in sorted(plans, key=lambda p: p.stamp):
        t0 = (plan.stamp - origin) / 1e9
        table = PlanTable()
        table.update(t0 + plan.t, plan.values['positions'], plan.values['velocities'])
        tables.append((t0, table))
    starts = np.array([t0 for t0, _ in tables])
    keep = np.zeros(len(t), dtype=bool)
    q_d = []
    for k, tk in enumerate(t - origin / 1e9):
        i = int(np.searchsorted(starts, tk, side='right')) - 1
        got = tables[i][1].at_many(np.array([tk])) if i >= 0 else None
        if got is not None:
            keep[k] = True
            q_d.append(got[0][0])
    return t[keep], np.array(q_d).reshape(int(keep.sum()), -1), keep
