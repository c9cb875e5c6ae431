"""The Model of a URDF model file: the tree parsed, the file's keys read, the equations,
the nominal configuration, the structure check (the method's class), and what a physics
engine needs to simulate the same machine (``mechanics``).
"""
from __future__ import annotations

import functools
import os
from typing import Any, Callable

import casadi as ca
import numpy as np

from ..model import Model, ModelError
from ..modelfile import ExpressionParser
from .energies import equations
from .spec import Spec, ident, read_spec, read_start
from .tree import parse_urdf

GENERIC_SEED = 20240611
GENERIC_STATES = 4
RANK_RTOL = 1e-9


def build(path: str, doc: dict, lines: dict, urdf_path: str,
          urdf_raw: bytes) -> tuple[Model, Callable[[dict[str, Any]], dict[str, Any]]]:
    """The checked Model of the model file at ``path`` (its YAML ``doc`` and the keys'
    ``lines``) whose URDF is ``urdf_raw``, and its mechanics at given parameter values."""
    spec = read_spec(path, doc, lines, parse_urdf(urdf_path, urdf_raw), urdf_path)
    nominal = _nominal(spec)
    rest = read_start(path, doc, lines, spec.outputs)
    model = Model(name=spec.name, q_names=tuple(spec.coords), v_names=tuple(spec.coords),
                  u_names=tuple(spec.inputs), output_names=tuple(spec.outputs),
                  parameters=tuple(spec.params), equations=functools.partial(equations, spec),
                  nominal=nominal, description=spec.description, rest_outputs=rest)
    check_structure(model, path, urdf_path)
    return model, functools.partial(mechanics_of, spec)


def _nominal(spec: Spec) -> Callable:
    """nominal(p, y0, yd) -> q: the file's nominal expressions (of the parameters, the
    outputs and the coordinates given before), 0 for the coordinates it does not give."""
    outputs, params = spec.outputs, spec.params
    ysym = ca.SX.sym('y', len(outputs))
    psym = {p.name: ca.SX.sym(p.name) for p in params}
    ntable = {**psym, **{o: ysym[i] for i, o in enumerate(outputs)}}
    nom = {}
    for c, t in spec.nominal.items():     # in the file's order: earlier coordinates are names
        nom[c] = ExpressionParser(spec.path, ntable).parse(t, f'nominal.{c}')
        ntable.setdefault(ident(c), nom[c])
    nom_exprs = [nom.get(c, ca.SX(0)) for c in spec.coords]
    f_nom = ca.Function('nominal', [ysym, ca.vertcat(*psym.values())], [ca.vertcat(*nom_exprs)])

    def nominal(p, y0=None, yd=None):
        y = np.zeros(len(outputs)) if y0 is None else np.asarray(y0, float).ravel()[:len(outputs)]
        pv = [float(p[k]) for k in psym]
        return np.asarray(f_nom(y, pv), dtype=float).ravel()
    return nominal


def mechanics_of(spec: Spec, values: dict[str, Any]) -> dict[str, Any]:
    """``urdf.mechanics`` of the model of ``spec`` at the parameter ``values``."""
    table = {k: ca.SX(float(v)) for k, v in values.items() if not isinstance(v, (tuple, list))}
    parser = ExpressionParser(spec.path, table)

    def num(t: Any, what: str) -> float:
        return float(ca.evalf(parser.parse(t, what)))
    damping = {j.name: j.damping for j in spec.movable if j.damping}
    damping.update({jn: num(t, f'damping.{jn}') for jn, t in spec.damp.items()})
    scale = spec.scale
    return {
        'urdf': os.path.abspath(spec.urdf_path), 'root': spec.tree.root, 'joints': list(spec.coords),
        'inputs': {u: {'joint': spec.input_joint[u],
                       'scale': num(scale[u], f'input_scale.{u}') if u in scale else 1.0}
                   for u in spec.inputs},
        'reflected_inertia': {jn: num(t, f'reflected_inertia.{jn}') for jn, t in spec.refl.items()},
        'damping': damping,
        'springs': [{'joint': jn, 'to': other, 'stiffness': num(k, f'springs.{jn}.stiffness'),
                     'rest': num(r, f'springs.{jn}.rest')} for jn, other, k, r in spec.springs],
        'gravity': [float(values['g']) * c for c in spec.g_dir],
        'masses': {ln: float(values[pn]) for ln, pn in spec.mass_param.items()},
    }


def check_structure(model: Model, path: str, urdf_path: str) -> None:
    """M regular and rank [C; B] = n at generic states (the method's class, condition 3.3)."""
    from ..analysis import rank
    from ..symbolic import symbolic
    try:
        sym = symbolic(model)
    except ModelError as exc:
        raise ModelError(f'{path}: {exc}') from None
    p = model.parameter_vector(model.parameter_values())
    rng = np.random.default_rng(GENERIC_SEED)
    n, m = model.n, model.m
    q_ref = model.nominal(model.parameter_values(),
                          np.asarray(model.rest_outputs) if model.rest_outputs else None, None)
    best_M, best_CB, null = 0, 0, None
    for _ in range(GENERIC_STATES):
        q = q_ref + (1.0 + np.abs(q_ref)) * rng.uniform(-1, 1, n)
        vv, u = rng.uniform(-1, 1, n), rng.uniform(-1, 1, m)
        M = np.array(sym.f_M(q, p), dtype=float)
        C = np.array(sym.f_C(q, p), dtype=float)
        Bt = np.array(sym.f_Bt(q, vv, u, p), dtype=float)
        if not (np.all(np.isfinite(M)) and np.all(np.isfinite(C)) and np.all(np.isfinite(Bt))):
            continue
        rM = rank(M, RANK_RTOL)
        if rM < n and best_M < n:
            null = np.linalg.svd(M)[2][-1]
        best_M = max(best_M, rM)
        best_CB = max(best_CB, rank(np.vstack([C, Bt.T]), RANK_RTOL))
    if best_M < n:
        joints = [model.q_names[i] for i in np.flatnonzero(np.abs(null) > 1e-6)]
        raise ModelError(f'{path}: the mass matrix from {os.path.basename(urdf_path)} is singular '
                         f'(rank {best_M} < n = {n}): a motion of {", ".join(map(repr, joints))} '
                         'moves no mass or inertia (a point mass on its own axis?)')
    if best_CB < n:
        raise ModelError(f'{path}: outside the method\'s class: rank [C; B] = {best_CB} < n = {n} at '
                         'generic states: condition (3.3) fails, the outputs and inputs do not span '
                         'the configuration space; choose other outputs (or inputs)')
