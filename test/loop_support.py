"""Shared by the test_loop_* files: one run of the loop over DDS, read back as arrays."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ul_inverse.core.models import get_model
from ul_inverse.core.problem import Problem
from ul_inverse.bag.loopbag import read_loop_bag
from ul_inverse.loop.tracking import tracking
from ul_inverse.app.loop_run import run_loop
from ul_inverse.app.scenarios import Scenario


def loop_run(sc: Scenario, folder: Path, name: str = 'run', **kw):
    """(result, arrays of the bag, model, nominal problem) of one run of ``sc``."""
    model = get_model(sc.system, {'links': sc.links} if sc.links else {})
    res = run_loop(sc, folder / f'{name}.mcap', log_dir=folder / f'{name}-logs', **kw)
    return res, read_loop_bag(res.bag).arrays(model), model, Problem(model)


def rms_after(problem, run, t_from: float) -> float:
    return tracking(problem, run, t_from)['rms']


def all_finite(run) -> bool:
    return all(np.all(np.isfinite(v)) for key in ('control', 'predicted_state')
               for v in run[key].values.values())


def _newton(system: str, t, q, v, u, params: dict | None = None):
    """(t, u, u from Newton's laws) at the interior samples of a uniform grid (see
    newton_control)."""
    h = np.diff(t)
    tick = float(np.median(h))
    ok = np.flatnonzero((np.abs(h[:-1] - tick) < 1e-6) & (np.abs(h[1:] - tick) < 1e-6)) + 1
    a = (v[ok + 1] - v[ok - 1]) / (2 * tick)
    q, v, u, t = q[ok], v[ok], u[ok], t[ok]
    if system == 'two_mass':
        p = {'m1': 1.0, 'm2': 1.0, **(params or {})}
        u_newton = (p['m1'] * a[:, 0] + p['m2'] * a[:, 1])[:, None]
    elif system == 'overhead_crane':
        from crane_energies import Crane
        crane = Crane('overhead_crane', params)
        rows = (np.einsum('nij,nj->ni', crane.mass_matrix(q), a)
                - crane.forces(q, v, np.zeros((len(q), 3))))
        u_newton = np.column_stack([rows[:, 0], rows[:, 1], -crane.p['rho'] * rows[:, 2]])
    else:
        raise ValueError(system)
    return t, u, u_newton


def newton_control(system: str, run, params: dict | None = None):
    """(t, published u, u from Newton's laws) along the feedforward's own plan: the planned
    states of ``/predicted_state`` (one per 5 ms tick, stamped as ``/control``), their
    accelerations by central differences of the planned velocities, and the inputs those
    need by equations that share no code with the model (the nominal parameters, as the
    feedforward has them). Only interior ticks (a difference needs both neighbours).

    - two_mass: the whole system's momentum, F = m1 x1'' + m2 x2'' (the spring is inside).
    - overhead_crane: Lagrange's equations from the energies of doc/models.md
      (test/crane_energies.py): B u = M(q) q'' - Q(q, v, 0), rows s1, s2 and l.
    So a feedforward that publishes anything but the inputs of its own plan (scaled,
    stale, of another time) is seen, whatever the feedback made of it in the plant."""
    t_c, iu = np.unique(np.round(run['control'].t, 9), return_index=True)
    t_s, iq = np.unique(np.round(run['predicted_state'].t, 9), return_index=True)
    common, ic, is_ = np.intersect1d(t_c, t_s, return_indices=True)
    return _newton(system, common, run['predicted_state'].values['position'][iq][is_],
                   run['predicted_state'].values['velocity'][iq][is_],
                   run['control'].values['effort'][iu][ic], params)


def newton_plans(system: str, bag: Path, model, params: dict | None = None):
    """(u, u from Newton's laws) over every plan of the run: each ``/control_plan`` (the
    inputs the plant applies) against the states of the ``/plan`` of the same stamp, as in
    newton_control; stacked."""
    bag = read_loop_bag(bag)
    plans = {p.stamp: p for p in bag.plans('plan', model.q_names)}
    controls = {p.stamp: p for p in bag.plans('control_plan', model.u_names, ('effort',))}
    us, uns = [], []
    for ns0 in sorted(set(plans) & set(controls)):
        plan, control = plans[ns0], controls[ns0]
        if len(plan.t) < 3 or not np.array_equal(plan.t, control.t):
            continue
        _, ui, un = _newton(system, plan.t, plan.values['positions'],
                            plan.values['velocities'], control.values['effort'], params)
        us.append(ui)
        uns.append(un)
    return np.vstack(us), np.vstack(uns), len(us)
