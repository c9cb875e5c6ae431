"""A recorded run read back from its bag for the animation: the states, the actual and
desired outputs, the goal's points and the inputs as arrays, in s from the first state; the
system told from the bag (``detect_system``) and its model with the parameter file's values.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

_NS = 1e-9


class AnimateError(Exception):
    """What the user must fix: one line."""


@dataclass(frozen=True)
class Run:
    """A recorded run as arrays; times in s from the first state."""
    system: str
    model: Any
    params: dict                # parameter values (the drawing's)
    t: np.ndarray               # (N,) states
    q: np.ndarray               # (N, n)
    state_topic: str
    y_t: np.ndarray             # (K,) actual outputs
    y: np.ndarray               # (K, m)
    yd_t: np.ndarray            # (L,) desired outputs (path); L may be 0
    yd: np.ndarray              # (L, m)
    desired_source: str
    targets: np.ndarray         # (P, m) the desired_outputs points
    u_t: np.ndarray
    u: np.ndarray               # (J, m_u); J may be 0
    input_topic: str


def _table(series: Any, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """(times [ns], values (N, k)) of the named channels, on the first one's times."""
    data = series.data
    if not names or any(n not in data or not data[n][0] for n in names):
        return None
    t_ref = np.asarray(data[names[0]][0], dtype=np.int64)
    order = np.argsort(t_ref, kind='stable')
    t_ref = t_ref[order]
    cols = []
    for n in names:
        t, v = np.asarray(data[n][0], dtype=np.int64), np.asarray(data[n][1], dtype=float)
        if len(t) == len(t_ref) and np.array_equal(np.sort(t), t_ref):
            cols.append(v[np.argsort(t, kind='stable')])
        else:
            k = np.argsort(t, kind='stable')
            cols.append(np.interp(t_ref.astype(float), t[k].astype(float), v[k]))
    return t_ref, np.column_stack(cols)


def _unique(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the last sample of each time (increasing times for interpolation)."""
    if not len(t):
        return t, values
    keep = np.append(np.diff(t) > 0, True)
    return t[keep], values[keep]


def detect_system(names: Sequence[str], custom: dict[str, str] | None) -> tuple[str, int | None]:
    """(system, links) from a solve bag's custom data or the joint names of the states."""
    from ...core.models import SYSTEMS, get_model
    from ...core.model import ModelError
    custom = custom or {}
    candidates: list[tuple[str, int | None]] = []
    for system in SYSTEMS:
        for links in ((1, 2) if system == 'elastic_arm' else (None,)):
            try:
                model = get_model(system, {'links': links} if links else {})
            except ModelError:
                continue
            candidates.append((system, links))
            if custom.get('ul_inverse.model') == system and \
                    custom.get('ul_inverse.q_names', '').split(',') == list(model.q_names):
                return system, links
    wanted = set(names)
    for system, links in candidates:
        model = get_model(system, {'links': links} if links else {})
        if set(model.q_names) == wanted:
            return system, links
    raise AnimateError(f'cannot tell the system from the bag: the joint names '
                       f'{sorted(wanted)} are no model\'s coordinates; pass --system')


def load_run(bag: str | Path, *, system: str | None = None, params: str | None = None,
             links: int | None = None) -> Run:
    """The run recorded in ``bag`` (what is taken from where: the docstring of
    ``ul_inverse.app.animate``)."""
    from ..bagplot import PLOTTED, collect
    from ...bag.loopbag import read_loop_bag
    from ...loop.drawing import Machine
    loop_bag = read_loop_bag(bag, (*PLOTTED, 'feedforward/status'), warn_as='plot')
    series, custom = collect(loop_bag), loop_bag.custom
    state_key = 'state' if series['state'] else 'predicted'
    state_topic = 'joint_states' if state_key == 'state' else 'predicted_state'
    if not series[state_key]:
        raise AnimateError(f'{bag}: nothing to animate: neither joint_states nor '
                           'predicted_state has messages')
    names = sorted(series[state_key].data)
    if system is None:
        system, links = detect_system(names, custom)
    model, values = _model(system, params, links)
    machine = Machine(model, values)
    state = _table(series[state_key], model.q_names)
    if state is None:
        raise AnimateError(f'{bag}: {state_topic} lacks coordinates of {model.name} '
                           f'(has {", ".join(names)}; needs {", ".join(model.q_names)})')
    t_ns, q = _unique(*state)
    t0 = int(t_ns[0])
    sec = lambda ns: (np.asarray(ns, dtype=np.int64) - t0) * _NS   # noqa: E731
    y_tab = _table(series['actual'], model.output_names)
    if y_tab is not None:
        y_t, y = _unique(*y_tab)
    else:
        y_t, y = t_ns, np.array([machine.outputs(row) for row in q])
    yd_t, yd, source = _desired(series, machine)
    targets = _table(series['desired'], model.output_names)
    u_tab = _table(series['applied'], model.u_names)
    input_topic = 'applied_control'
    if u_tab is None:
        u_tab, input_topic = _table(series['feedforward'], model.u_names), 'control'
    if u_tab is None:
        u_tab, input_topic = (np.zeros(0, np.int64), np.zeros((0, model.m))), ''
    u_t, u = _unique(*u_tab)
    return Run(system=model.name, model=model, params=machine.params, t=sec(t_ns), q=q,
               state_topic=state_topic, y_t=sec(y_t), y=y, yd_t=sec(yd_t), yd=yd,
               desired_source=source,
               targets=targets[1] if targets is not None else np.zeros((0, model.m)),
               u_t=sec(u_t), u=u, input_topic=input_topic)


def _desired(series: dict[str, Any], machine: Any) -> tuple[np.ndarray, np.ndarray, str]:
    model = machine.model
    plan = _table(series['plan'], model.q_names)
    if plan is not None and len(plan[0]) >= 2:
        t, q = _unique(*plan)
        return t, np.array([machine.outputs(row) for row in q]), 'plan'
    goal = _table(series['desired'], model.output_names)
    if goal is not None and len(goal[0]) >= 2:
        return (*_unique(*goal), 'desired_outputs')
    pred = _table(series['predicted'], model.q_names)
    if pred is not None:
        t, q = _unique(*pred)
        return t, np.array([machine.outputs(row) for row in q]), 'predicted_state'
    return np.zeros(0, np.int64), np.zeros((0, model.m)), ''


def _model(system: str, params: str | None, links: int | None) -> tuple[Any, dict]:
    """The model and the parameter overrides of the file (names it does not know, such
    as node settings, are left out)."""
    from ...core.files import read_params
    from ...core.models import get_model
    overrides = dict(read_params(params)) if params else {}
    structural = {'links': links} if links else {}
    structural.update({k: overrides[k] for k in ('links',) if k in overrides})
    model = get_model(system, structural)
    known = {p.name for p in model.parameters} | set(model.structural)
    return model, {k: v for k, v in overrides.items() if k in known}
