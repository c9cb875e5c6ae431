"""A URDF model file's keys read against its tree and checked: the coordinates, the
inputs and the joints they drive, the outputs, the parameters (the file's, ``g``, the link
masses), reflected inertia, damping, input scales and springs, the nominal expressions and
the start.

Every problem is a ModelError with the model file's line (the URDF's line where the URDF is
at fault, e.g. a moving link that carries nothing), raised in the order the keys are read.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model import ModelError, Parameter
from ..modelfile import CONSTANTS, FUNCTIONS, ExpressionParser, Text, _fail, _parameters, check_counts
from .tree import MOVING, Joint, Tree, subtree

AXES = {'x': 0, 'y': 1, 'z': 2}
G_DEFAULT = 9.81
SPRING_FORM = 'springs.{}: [stiffness, rest] or {{to: JOINT, stiffness: k, rest: r}}'


@dataclass
class Spec:
    """What the energies and the engines need of a URDF model file, checked."""
    path: str                       # the model file
    urdf_path: str
    tree: Tree
    movable: list[Joint]            # the moving joints, URDF order
    coords: list[str]               # q order
    idents: list[str]               # the coordinates as they stand in expressions
    index: dict[str, int]           # joint -> place in q
    inputs: list[str]
    input_joint: dict[str, str]     # input -> the joint it drives
    outputs: list[str]
    out_defs: list[tuple]           # ('joint', name) or ('point', link, axis index, point)
    params: list[Parameter]
    g_dir: tuple[float, float, float]
    moving_links: set[str]
    mass_param: dict[str, str]      # link -> its mass parameter
    refl: dict[str, Text]           # joint -> reflected inertia (expression)
    damp: dict[str, Text]           # joint -> damping (expression)
    scale: dict[str, Text]          # input -> factor (expression)
    springs: list[tuple]            # (joint, other joint or None, stiffness, rest)
    inertial: dict[str, bool]       # link -> has mass or inertia
    name: str
    description: str
    nominal: dict[str, Text]        # coordinate -> expression, in the file's order
    margins: Any                    # the file's margins (read when the equations are formed)
    margins_line: int | None


@dataclass
class _File:
    path: str
    doc: dict
    lines: dict
    tree: Tree
    uname: str                      # the URDF's file name, for messages

    def mapping(self, key: str, required: bool = False) -> dict:
        if key not in self.doc:
            if required:
                raise ModelError(f'{self.path}: missing key {key!r}')
            return {}
        val = self.doc[key]
        if not isinstance(val, dict) or (required and not val):
            raise _fail(self.path, self.lines[key],
                        f'{key!r} must be a {"non-empty " if required else ""}mapping')
        return val

    def moving(self, jn: Any) -> bool:
        return jn in self.tree.joints and self.tree.joints[jn].type in MOVING


def ident(name: str) -> str:
    """A name as it may stand in an expression (non-word characters become '_')."""
    out = re.sub(r'\W', '_', name)
    return '_' + out if out[:1].isdigit() or not out else out


def _line(x: Any, default: int) -> int:
    return x.line if isinstance(x, Text) else default


def read_spec(path: str, doc: dict, lines: dict, tree: Tree, urdf_path: str) -> Spec:
    """The model file ``doc`` (its keys' ``lines``) read against the URDF's ``tree``."""
    f = _File(path, doc, lines, tree, os.path.basename(urdf_path))
    movable = [j for j in tree.joints.values() if j.type in MOVING]
    if not movable:
        raise ModelError(f'{urdf_path}: no revolute, continuous or prismatic joint: nothing moves')
    coords = _coordinates(f, movable)
    idents = [ident(c) for c in coords]
    if len(set(idents)) != len(idents):
        dup = next(i for i in idents if idents.count(i) > 1)
        raise ModelError(f'{path}: two joints of {f.uname} are both written {dup!r} in expressions')
    inputs, input_joint = _inputs(f, coords)
    outputs, out_defs = _outputs(f, coords, inputs)
    params, g_dir, moving_links, mass_param = _parameters_of(f, movable)
    _check_names(path, idents, inputs, params, outputs, out_defs)
    refl, damp, scale, springs = _joint_values(f, inputs, input_joint, params)
    inertial = _check_carried(tree, movable, refl, urdf_path)
    name = str(getattr(doc.get('name'), 'value', None) or os.path.splitext(os.path.basename(path))[0])
    description = str(getattr(doc.get('description'), 'value', '') or
                      f'{tree.name or f.uname} from {f.uname}')
    nominal = _nominal(f, coords, outputs, params)
    return Spec(path=path, urdf_path=urdf_path, tree=tree, movable=movable, coords=coords,
                idents=idents, index={c: i for i, c in enumerate(coords)}, inputs=inputs,
                input_joint=input_joint, outputs=outputs, out_defs=out_defs, params=params,
                g_dir=g_dir, moving_links=moving_links, mass_param=mass_param, refl=refl,
                damp=damp, scale=scale, springs=springs, inertial=inertial, name=name,
                description=description, nominal=nominal, margins=doc.get('margins'),
                margins_line=lines.get('margins'))


# --- coordinates, inputs, outputs ------------------------------------------------------------

def _coordinates(f: _File, movable: list[Joint]) -> list[str]:
    """The ``joints`` order (every moving joint once), else the URDF's."""
    if 'joints' not in f.doc:
        return [j.name for j in movable]
    path, items = f.path, f.doc['joints']
    if not isinstance(items, list) or not items:
        raise _fail(path, f.lines['joints'], "'joints' must be a list of the URDF's moving joints")
    order = []
    for it in items:
        nm = getattr(it, 'value', it)
        ln = _line(it, f.lines['joints'])
        if not isinstance(nm, str) or nm not in f.tree.joints:
            raise _fail(path, ln, f'joints: {nm!r} does not exist in {f.uname}')
        if f.tree.joints[nm].type not in MOVING:
            raise _fail(path, ln, f'joints: {nm!r} is a fixed joint (no coordinate)')
        if nm in order:
            raise _fail(path, ln, f'joints: {nm!r} listed twice')
        order.append(nm)
    missing = [j.name for j in movable if j.name not in order]
    if missing:
        raise _fail(path, f.lines['joints'], f'joints: the moving joints {", ".join(map(repr, missing))} '
                    f'of {f.uname} are not listed (list all {len(movable)})')
    return order


def _inputs(f: _File, coords: list[str]) -> tuple[list[str], dict[str, str]]:
    """The inputs in ``actuated`` order and the joint each drives."""
    inputs, input_joint = [], {}
    for jn, uname_t in f.mapping('actuated', required=True).items():
        ln = _line(uname_t, f.lines['actuated'])
        if jn not in f.tree.joints:
            raise _fail(f.path, ln, f'actuated: joint {jn!r} does not exist in {f.uname} '
                        f'(moving joints: {", ".join(coords)})')
        if f.tree.joints[jn].type not in MOVING:
            raise _fail(f.path, ln, f'actuated: joint {jn!r} is fixed: it cannot carry an input')
        u = getattr(uname_t, 'value', uname_t)
        if not isinstance(u, str) or not u.isidentifier() or u in FUNCTIONS or u in CONSTANTS:
            raise _fail(f.path, ln, f'actuated: {u!r} is not a usable input name')
        if u in input_joint:
            raise _fail(f.path, ln, f'actuated: input {u!r} named twice')
        inputs.append(u)
        input_joint[u] = jn
    return inputs, input_joint


def _outputs(f: _File, coords: list[str], inputs: list[str]) -> tuple[list[str], list[tuple]]:
    """The outputs' names and definitions (a joint, or a point's axis in a link)."""
    outputs_spec = f.mapping('outputs', required=True)
    outputs = list(outputs_spec)
    for o in outputs:
        if not isinstance(o, str) or not o.isidentifier():
            raise _fail(f.path, f.lines['outputs'], f'outputs: {o!r} is not a usable output name')
    check_counts(f.path, f.lines['outputs'], f.lines['actuated'], len(outputs), len(inputs),
                 f'{len(coords)} moving joints', len(coords), ': leave some joints passive')
    return outputs, [_output(f, o, outputs_spec[o]) for o in outputs]


def _output(f: _File, o: str, spec: Any) -> tuple:
    path, uname = f.path, f.uname
    ln = _line(spec, f.lines['outputs'])
    if isinstance(spec, dict):
        ln = min((_line(v, ln) for v in spec.values() if isinstance(v, Text)), default=ln)
    if not isinstance(spec, dict) or not (('joint' in spec) ^ ('link' in spec)):
        raise _fail(path, ln, f'outputs.{o}: give {{link: LINK, axis: x|y|z, point: [x, y, z]}} '
                    'or {joint: JOINT}')
    if 'joint' in spec:
        extra = set(spec) - {'joint'}
        jn = getattr(spec['joint'], 'value', None)
        if extra:
            raise _fail(path, ln, f'outputs.{o}: unknown key {sorted(extra)[0]!r} for a joint output')
        if jn not in f.tree.joints:
            raise _fail(path, ln, f'outputs.{o}: joint {jn!r} does not exist in {uname}')
        if f.tree.joints[jn].type not in MOVING:
            raise _fail(path, ln, f'outputs.{o}: joint {jn!r} is fixed')
        return ('joint', jn)
    extra = set(spec) - {'link', 'axis', 'point'}
    if extra:
        raise _fail(path, ln, f'outputs.{o}: unknown key {sorted(extra)[0]!r} (link, axis, point)')
    lk = getattr(spec['link'], 'value', None)
    if lk not in f.tree.links:
        raise _fail(path, ln, f'outputs.{o}: link {lk!r} does not exist in {uname} '
                    f'(links: {", ".join(f.tree.links)})')
    ax = getattr(spec.get('axis'), 'value', None)
    if ax not in AXES:
        raise _fail(path, ln, f'outputs.{o}: axis must be x, y or z, got {ax!r}')
    pt = spec.get('point', [Text(0.0, ln)] * 3)
    vals = [getattr(x, 'value', x) for x in pt] if isinstance(pt, list) else None
    if vals is None or len(vals) != 3 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                             or not math.isfinite(x) for x in vals):
        raise _fail(path, ln, f'outputs.{o}: point must be three finite numbers (in the frame '
                    f'of link {lk!r})')
    return ('point', lk, AXES[ax], np.array(vals, float))


# --- parameters --------------------------------------------------------------------------------

def _parameters_of(f: _File, movable: list[Joint]):
    """(parameters, gravity direction, moving links, link -> mass parameter): the file's
    parameters, then mass_<link> for each moving link with mass, then g."""
    params = _parameters(f.doc, f.path)
    g_dir, g_mag = _gravity(f)
    moving_links = set()
    for j in movable:
        moving_links.update(subtree(j.child, f.tree.links, f.tree.joints))
    mass_param = {}
    for ln_name, lk in f.tree.links.items():
        if ln_name in moving_links and lk.mass > 0:
            mass_param[ln_name] = 'mass_' + ident(ln_name)
            params.append(Parameter(mass_param[ln_name], lk.mass, 'kg',
                                    f'mass of link {ln_name} ({f.uname}); its inertia tensor scales with it'))
    params.append(Parameter('g', g_mag, 'm/s^2', 'gravity (magnitude; direction from the model file)'))
    return params, g_dir, moving_links, mass_param


def _gravity(f: _File) -> tuple[tuple[float, float, float], float]:
    if 'gravity' not in f.doc:
        return (0.0, 0.0, -1.0), G_DEFAULT
    g = f.doc['gravity']
    ln = _line(g, f.lines['gravity'])
    if isinstance(g, Text) and isinstance(g.value, (int, float)) and not isinstance(g.value, bool) \
            and math.isfinite(g.value) and g.value >= 0:
        return (0.0, 0.0, -1.0), float(g.value)
    if isinstance(g, list) and len(g) == 3:
        vals = [getattr(x, 'value', None) for x in g]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in vals):
            mag = math.sqrt(sum(x * x for x in vals))
            if mag == 0:
                return (0.0, 0.0, -1.0), 0.0
            return tuple(float(x) / mag for x in vals), mag
    raise _fail(f.path, ln, 'gravity: a number (m/s^2 along -z of the root frame) or [gx, gy, gz]')


def _check_names(path: str, idents: list[str], inputs: list[str], params: list[Parameter],
                 outputs: list[str], out_defs: list[tuple]) -> None:
    """Each name once among coordinates (and their rates), inputs and parameters; an output
    named like one of them only where it is that joint."""
    pnames = [p.name for p in params]
    if len(set(pnames)) != len(pnames):
        dup = next(n for n in pnames if pnames.count(n) > 1)
        raise ModelError(f'{path}: parameter {dup!r} is declared twice (g and mass_<link> are '
                         'made from the URDF: rename the file\'s parameter)')
    names_used = idents + [i + '_dot' for i in idents] + [i + '_ddot' for i in idents] + inputs + pnames
    if len(set(names_used)) != len(names_used):
        dup = next(n for n in names_used if names_used.count(n) > 1)
        raise ModelError(f'{path}: the name {dup!r} is declared twice')
    for o, d in zip(outputs, out_defs):
        if o in names_used and not (d[0] == 'joint' and ident(d[1]) == o):
            raise ModelError(f'{path}: the output name {o!r} is already a coordinate, input or parameter')


# --- per joint: reflected inertia, damping, input scale, springs -------------------------------

def _joint_values(f: _File, inputs: list[str], input_joint: dict[str, str],
                  params: list[Parameter]) -> tuple[dict, dict, dict, list]:
    """reflected_inertia, damping, input_scale (each a mapping to expressions) and the
    springs, each value checked at the default parameters."""
    defaults = {p.name: ca.SX(p.default) for p in params}

    def number(text: Any, what: str, ln: int, nonneg: bool) -> None:
        if not isinstance(text, Text):
            raise _fail(f.path, ln, f'{what}: expected a number or an expression of the parameters')
        val = float(ca.evalf(ExpressionParser(f.path, defaults).parse(text, what)))
        if not math.isfinite(val) or (nonneg and val < 0):
            raise _fail(f.path, text.line, f'{what}: {val:g} at the default parameters (must be '
                        f'{"finite and >= 0" if nonneg else "finite"})')

    refl = _per_joint(f, 'reflected_inertia', inputs, input_joint)
    damp = _per_joint(f, 'damping', inputs, input_joint)
    scale = _per_joint(f, 'input_scale', inputs, input_joint)
    for jn, t in refl.items():
        number(t, f'reflected_inertia.{jn}', f.lines['reflected_inertia'], True)
    for jn, t in damp.items():
        number(t, f'damping.{jn}', f.lines['damping'], True)
    for un, t in scale.items():
        number(t, f'input_scale.{un}', f.lines['input_scale'], False)
    springs = []
    for jn, spec in _per_joint(f, 'springs', inputs, input_joint).items():
        ln = _line(spec, f.lines['springs'])
        k, rest, other = _spring(f, jn, spec, ln)
        number(k, f'springs.{jn}.stiffness', ln, True)
        number(rest, f'springs.{jn}.rest', ln, False)
        springs.append((jn, other, k, rest))
    return refl, damp, scale, springs


def _per_joint(f: _File, key: str, inputs: list[str], input_joint: dict[str, str]) -> dict[str, Any]:
    """The mapping ``key``, its keys checked: moving joints (input_scale: inputs)."""
    spec = f.mapping(key)
    for jn, val in spec.items():
        ln = _line(val, f.lines[key])
        if key == 'input_scale':
            if jn not in input_joint:
                raise _fail(f.path, ln, f'{key}: {jn!r} is not an input (inputs: {", ".join(inputs)})')
        elif jn not in f.tree.joints:
            raise _fail(f.path, ln, f'{key}: joint {jn!r} does not exist in {f.uname}')
        elif f.tree.joints[jn].type not in MOVING:
            raise _fail(f.path, ln, f'{key}: joint {jn!r} is fixed')
    return spec


def _spring(f: _File, jn: str, spec: Any, ln: int) -> tuple[Any, Any, str | None]:
    """(stiffness, rest, the other joint or None) of ``springs.<jn>``."""
    if isinstance(spec, list):
        if len(spec) != 2:
            raise _fail(f.path, ln, SPRING_FORM.format(jn))
        return spec[0], spec[1], None
    if not isinstance(spec, dict):
        raise _fail(f.path, ln, SPRING_FORM.format(jn))
    extra = set(spec) - {'to', 'stiffness', 'rest'}
    if extra or 'stiffness' not in spec:
        raise _fail(f.path, ln, SPRING_FORM.format(jn))
    k, rest = spec['stiffness'], spec.get('rest', Text(0.0, ln))
    other = getattr(spec.get('to'), 'value', None) if 'to' in spec else None
    if 'to' in spec and not f.moving(other):
        raise _fail(f.path, _line(spec['to'], ln), f'springs.{jn}: to: {other!r} is not a moving joint of {f.uname}')
    if other == jn:
        raise _fail(f.path, ln, f'springs.{jn}: a spring from a joint to itself')
    return k, rest, other


def _check_carried(tree: Tree, movable: list[Joint], refl: dict, urdf_path: str) -> dict[str, bool]:
    """Each moving joint moves some mass or inertia (or has a reflected inertia), else M is
    singular; returns which links have mass or inertia."""
    inertial = {n: lk.mass > 0 or bool(np.any(lk.inertia)) for n, lk in tree.links.items()}
    for j in movable:
        if j.name in refl:
            continue
        carried = subtree(j.child, tree.links, tree.joints)
        if not any(inertial[n] for n in carried):
            lk = tree.links[carried[-1]]
            what = (f'link {lk.name!r} moves (joint {j.name!r}) but has zero mass and carries '
                    'nothing' if len(carried) == 1 else
                    f'joint {j.name!r} moves links {", ".join(map(repr, carried))}, none of them '
                    f'with mass or inertia (link {lk.name!r} has zero mass and carries nothing)')
            raise ModelError(f'{urdf_path}: line {lk.line}: {what}: the mass matrix would be '
                             f'singular (give it a mass or inertia, or a reflected_inertia for {j.name!r})')
    return inertial


# --- nominal and start -------------------------------------------------------------------------

def _nominal(f: _File, coords: list[str], outputs: list[str], params: list[Parameter]) -> dict[str, Text]:
    nominal_spec = f.mapping('nominal')
    for c, t in nominal_spec.items():
        if c not in coords:
            raise _fail(f.path, _line(t, f.lines['nominal']),
                        f'nominal: {c!r} is not a moving joint of {f.uname}')
    clash = set(outputs) & {p.name for p in params}
    if clash and nominal_spec:
        raise ModelError(f'{f.path}: the output {sorted(clash)[0]!r} is also a parameter')
    return nominal_spec


def read_start(path: str, doc: dict, lines: dict, outputs: list[str]) -> tuple[float, ...] | None:
    """The file's ``start`` (a number per output), or None."""
    if 'start' not in doc:
        return None
    start = doc['start']
    if not isinstance(start, dict) or set(start) != set(outputs):
        raise _fail(path, lines['start'], f"'start' must give a number for each output ({', '.join(outputs)})")
    rest = []
    for o in outputs:
        val = start[o].value if isinstance(start[o], Text) else None
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise _fail(path, _line(start[o], lines['start']), f'start.{o}: expected a finite number, got {val!r}')
        rest.append(float(val))
    return tuple(rest)
