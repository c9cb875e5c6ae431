"""The equations of a URDF model: its energies turned into M and Q, its outputs and margins.

T = sum over links 1/2 m v_c.v_c + 1/2 w.I w (w and I in the link frame) + 1/2 J q'^2 for
reflected inertia; V = -sum m g.r_c + springs; R = 1/2 d q'^2; the generalized forces
factor * u on the actuated joints; then ``model.lagrange`` as for any model file. The
order of the terms is that of the tree's links, so the expressions (and the compiled
kernel) are the same on every build.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..model import Equations, Margin, Symbols, lagrange
from ..modelfile import ExpressionParser, Text, _fail
from .kinematics import Frame, kinematics, sx
from .spec import Spec


def equations(spec: Spec, s: Symbols) -> Equations:
    """M, Q, Phi and the margins of ``spec`` in the symbols ``s``."""
    q, v = s.q, s.v
    parser = ExpressionParser(spec.path, dict(s.p))
    frames = kinematics(spec.tree, spec.index, q, v)
    T, V = _bodies(spec, s, frames)
    T = _reflected(spec, parser, v, T)
    V = _springs(spec, parser, q, V)
    Rf = _dissipation(spec, parser, v)
    M, Q = lagrange(q, v, ca.cse(T), V, _forces(spec, parser, s), Rf)
    M, Q = ca.cse([M, Q])                # shared subexpressions once (a smaller kernel)
    Phi = ca.vertcat(*[q[spec.index[d[1]]] if d[0] == 'joint' else frames[d[1]].point(d[3])[d[2]]
                       for d in spec.out_defs])
    return Equations(M=M, Q=Q, Phi=Phi, margins=_margins(spec, s, Phi))


def _bodies(spec: Spec, s: Symbols, frames: dict[str, Frame]) -> tuple[Any, Any]:
    """The links' kinetic energy and their potential energy in gravity."""
    tree, q, v = spec.tree, s.q, s.v
    T, V = ca.SX(0), ca.SX(0)
    gvec = [spec.g_dir[i] * s.p['g'] for i in range(3)]
    bodies = [ln for ln, lk in tree.links.items() if ln in spec.moving_links and spec.inertial[ln]]
    coms = {ln: frames[ln].point(tree.links[ln].com) for ln in bodies}
    massive = [ln for ln in bodies if tree.links[ln].mass > 0]
    # the velocities of all centres of mass in one forward sweep (shared chain prefixes)
    vcs = ca.jtimes(ca.vertcat(*[coms[ln] for ln in massive]), q, v) if massive else None
    for ln_name in bodies:
        lk, fr, pc = tree.links[ln_name], frames[ln_name], coms[ln_name]
        t = ca.SX(0)
        if lk.mass > 0:
            k = 3 * massive.index(ln_name)
            vc = vcs[k:k + 3]
            t = 0.5 * ca.dot(vc, vc)
        if np.any(lk.inertia) and fr.w.nnz():
            wb = fr.w                           # the angular velocity in the link frame
            t = t + 0.5 * ca.dot(wb, ca.mtimes(sx(lk.inertia / (lk.mass or 1.0)), wb))
        if lk.mass > 0:
            mass = s.p[spec.mass_param[ln_name]]
            T = T + mass * t
            V = V - mass * sum(gvec[i] * pc[i] for i in range(3) if spec.g_dir[i] != 0)
        else:                                   # inertia without mass: rotation only
            T = T + t
    return T, V


def _reflected(spec: Spec, parser: ExpressionParser, v: Any, T: Any) -> Any:
    """T with the reflected inertias' 1/2 J q'^2 added."""
    for jn, t in spec.refl.items():
        T = T + 0.5 * parser.parse(t, f'reflected_inertia.{jn}') * v[spec.index[jn]] ** 2
    return T


def _springs(spec: Spec, parser: ExpressionParser, q: Any, V: Any) -> Any:
    """V with the springs' 1/2 k d^2 added."""
    for jn, other, k, rest in spec.springs:
        kk = parser.parse(k, f'springs.{jn}.stiffness')
        r0 = parser.parse(rest, f'springs.{jn}.rest')
        d = (q[spec.index[other]] - q[spec.index[jn]] - r0) if other else (q[spec.index[jn]] - r0)
        V = V + 0.5 * kk * d ** 2
    return V


def _dissipation(spec: Spec, parser: ExpressionParser, v: Any) -> Any:
    """Rayleigh's function: the file's damping per joint, else the URDF's."""
    Rf = ca.SX(0)
    for j in spec.movable:
        if j.name in spec.damp:
            c = parser.parse(spec.damp[j.name], f'damping.{j.name}')
        elif j.damping:
            c = ca.SX(j.damping)
        else:
            continue
        Rf = Rf + 0.5 * c * v[spec.index[j.name]] ** 2
    return Rf


def _forces(spec: Spec, parser: ExpressionParser, s: Symbols) -> Any:
    """The generalized forces of the inputs: factor * u on each input's joint."""
    F = [ca.SX(0) for _ in spec.coords]
    for k_u, u_name in enumerate(spec.inputs):
        factor = parser.parse(spec.scale[u_name], f'input_scale.{u_name}') if u_name in spec.scale else 1
        i = spec.index[spec.input_joint[u_name]]
        F[i] = F[i] + factor * s.u[k_u]
    return ca.vertcat(*F)


def _margins(spec: Spec, s: Symbols, Phi: Any) -> tuple[Margin, ...]:
    """The file's margins, in the coordinates, their rates and accelerations, the inputs,
    the parameters and the outputs with their rates and accelerations."""
    if not spec.margins:
        return ()
    q, v = s.q, s.v
    mt = dict(s.p)
    for i, c in enumerate(spec.idents):
        mt[c], mt[c + '_dot'], mt[c + '_ddot'] = q[i], v[i], s.a[i]
    mt.update({u: s.u[k_u] for k_u, u in enumerate(spec.inputs)})
    Phid = ca.jtimes(Phi, q, v)
    Phidd = ca.jtimes(Phid, q, v) + ca.jtimes(Phi, q, s.a)
    for i, o in enumerate(spec.outputs):
        mt.setdefault(o, Phi[i])
        mt.setdefault(o + '_dot', Phid[i])
        mt.setdefault(o + '_ddot', Phidd[i])
    mparser = ExpressionParser(spec.path, mt)
    if not isinstance(spec.margins, list):
        raise _fail(spec.path, spec.margins_line, "'margins' must be a list of {name, expr, meaning}")
    return tuple(
        Margin(str(getattr(mg.get('name'), 'value', f'margin{i}')),
               mparser.parse(mg.get('expr', Text(None, spec.margins_line)), f'margins[{i}].expr'),
               str(getattr(mg.get('meaning'), 'value', 'feasibility margin violated')))
        for i, mg in enumerate(spec.margins))
