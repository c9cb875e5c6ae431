"""Models from a URDF: the machine's kinematic tree is the model.

A model file (YAML, README "Your own system") that says ``urdf: PATH`` instead of energies::

    urdf: arm.urdf                         # relative to this file; plain URDF (xacro is not run)
    joints: [j1, j2, j3, p1, p2]           # optional: the order of q (default: the URDF's)
    actuated: {j1: tau1, j2: tau2, j3: tau3}   # an effort input per joint (force | torque)
    outputs:
      x: {link: payload, axis: x, point: [0, 0, 0]}   # a point fixed in a link, its
      z: {link: payload, axis: z}                     #   coordinate in the root frame
      w: {joint: j4}                                  # or a joint's position
    # optional:
    parameters: {J_w: 0.1, rho: 0.1}       # as in model files; usable in the values below
    reflected_inertia: {l: "J_w/rho**2"}   # a drum or motor rotor seen at the joint
    springs: {j1: [stiffness, rest],       # 1/2 k (q_j1 - rest)^2, or between two joints:
              q1: {to: theta1, stiffness: 100, rest: 0}}   # 1/2 k (q_theta1 - q_q1 - rest)^2
    damping: {j1: 0.5}                     # viscous, per joint (default: the URDF's
                                           #   <dynamics damping>); Coulomb friction is not modelled
    input_scale: {Mw: "-1/rho"}            # the generalized force of an input is factor * u
    gravity: 9.81                          # along -z of the root frame, or [gx, gy, gz]
    margins, nominal, start, name, description: as in model files (a nominal expression may
                                           #   use the coordinates given before it, too)

Every non-fixed joint that is not actuated is passive. q and v are the joint positions and
rates (revolute and continuous: angle; prismatic: displacement), u in ``actuated`` order.
Parameters: those of the file, ``g`` (the magnitude of gravity) and ``mass_<link>`` for
every moving link with mass (its inertia tensor scales with it), so a plant can carry
another payload (``mass_payload:=110``). Margin expressions may use the coordinates,
``<joint>_dot``, ``<joint>_ddot``, the inputs, the parameters and the outputs with their
``_dot`` and ``_ddot``.

The dynamics: our own symbolic forward kinematics (CasADi SX) over the tree, T = sum over
links 1/2 m v_c.v_c + 1/2 w.I w (w and I in the link frame: the angular velocity by the
joint recursion, I the URDF's tensor turned from its inertial frame) with the URDF's joint
origins and axes, plus 1/2 J q'^2 for reflected inertia; V = -sum m g.r_c + springs;
R = 1/2 d q'^2; fed to ``model.lagrange`` as the model files are, so M, Q, C, the exact
Jacobians, the compiled kernel, analyze, the nodes and the bags are those of any model.
Why not a rigid-body library's dynamics (Pinocchio via casadi-kin-dyn, or a symbolic
recursive Newton-Euler): the existing Lagrange path already turns T and V into M and Q with
exact derivatives, so forward kinematics is all that is new (about 100 lines), with no
compiled dependency; the expressions are as small as hand-written ones (the URDF crane's
kernel runs at the built-in's speed).

The parsing: ``urdfdom_py`` (module ``urdf_parser_py``), the URDF parser of ROS itself
(ros/urdf_parser_py, its ROS 2 release line 1.2, on PyPI needing only lxml and PyYAML):
it reads the URDF XML spec as a ROS user's tools do, imports in ~60 ms and pulls nothing
heavy (yourdfpy needs trimesh[easy]: ~30 packages, 375 MB, 1.2 s to import; the PyPI
package named ``urdf-parser-py`` is a 0.0.4 release of 2021). The XML is read
first by lxml with entities, DTDs, network and processing instructions off; a DOCTYPE or
xacro markup is refused; meshes and other referenced files are never opened.

Bad files fail at load with one line (ModelError) naming the file, the line and what is
wrong: a missing link, a cycle or a second root, a moving link that carries nothing (zero
mass, no inertia, no reflected inertia: M would be singular), negative mass, an
``actuated`` joint or an output link that does not exist, floating/planar/mimic joints, and
structures outside the method's class (m >= n, or rank [C; B] < n at generic states).

Built models are cached in the process by the contents of the model file and the URDF (a
second load returns the same Model, so its symbolic derivation and kernel are reused too).
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import yaml

from .files import InputError
from .model import Equations, Margin, Model, ModelError, Parameter, Symbols, lagrange
from .modelfile import (CONSTANTS, FUNCTIONS, ExpressionParser, Text, _fail, _parameters,
                        check_counts, read_mapping)

KEYS = {'name', 'description', 'urdf', 'joints', 'actuated', 'outputs', 'parameters',
        'reflected_inertia', 'springs', 'damping', 'input_scale', 'gravity', 'margins',
        'nominal', 'start'}
MOVING = ('revolute', 'continuous', 'prismatic')
SUPPORTED = MOVING + ('fixed',)
AXES = {'x': 0, 'y': 1, 'z': 2}
G_DEFAULT = 9.81
MAX_URDF_BYTES = 16 * 1024 * 1024
CLEAN = 1e-15          # |constant| below this (cos(pi/2) of an rpy) is exactly 0
GENERIC_SEED = 20240611
GENERIC_STATES = 4
RANK_RTOL = 1e-9

_LOCK = threading.Lock()
_MODELS: dict[tuple[str, str, str], Model] = {}
STATS = {'builds': 0, 'hits': 0, 'last_build_s': 0.0}
_MECHANICS: dict[int, Any] = {}
_URDF_OF: dict[tuple[str, str], tuple[str, int]] = {}   # model file -> (URDF, line)


# --- entry points --------------------------------------------------------------------------

def is_urdf_model(path: str) -> bool:
    """Whether ``path`` is a model file with a top-level ``urdf:`` key (or a URDF itself,
    which load_urdf_model refuses with a hint). False for anything unreadable: the ordinary
    model-file loader then reports it."""
    if str(path).lower().endswith(('.urdf', '.xacro')):
        return True
    try:
        with open(path, 'rb') as f:
            raw = f.read(4 * 1024 * 1024)
        if (os.path.realpath(path), hashlib.sha256(raw).hexdigest()) in _URDF_OF:
            return True
        node = yaml.compose(raw.decode('utf-8'), Loader=yaml.SafeLoader)
    except Exception:
        return False
    return isinstance(node, yaml.MappingNode) and any(
        isinstance(k, yaml.ScalarNode) and k.value == 'urdf' for k, _ in node.value)


def load_urdf_model(path: str) -> Model:
    """The Model of the model file at ``path`` (which names a URDF); cached by contents.
    Any problem: ModelError (InputError for an unreadable model file), one line."""
    try:
        return _load(str(path))
    except (ModelError, InputError) as exc:
        message = ' '.join(str(exc).split())
        if message == str(exc):
            raise
        raise type(exc)(message) from None


def _load(path: str) -> Model:
    if path.lower().endswith(('.urdf', '.xacro')):
        raise ModelError(f'{path}: a URDF alone is not a model: write a model file (YAML) with '
                         '`urdf: PATH`, `actuated:` and `outputs:` (README, "Your own system")')
    raw = _read(path, 'model file', InputError)
    file_key = (os.path.realpath(path), hashlib.sha256(raw).hexdigest())
    doc = lines = None
    if file_key in _URDF_OF:             # this model file was read before: no YAML parse
        urdf_path, urdf_line = _URDF_OF[file_key]
    else:
        doc, lines = _yaml(path, raw)
        if 'urdf' not in doc:
            raise ModelError(f'{path}: missing key \'urdf\'')
        urdf_text = doc['urdf']
        if not isinstance(urdf_text, Text) or not isinstance(urdf_text.value, str) or not urdf_text.value:
            raise _fail(path, lines['urdf'], "'urdf' must be the path of a URDF file")
        urdf_path = os.path.join(os.path.dirname(os.path.abspath(path)), urdf_text.value)
        urdf_line = urdf_text.line
        if urdf_text.value.lower().endswith('.xacro'):
            raise _fail(path, urdf_line, f'urdf: {urdf_text.value} is a xacro file: xacro is '
                        'not run here; expand it first (xacro FILE.xacro > FILE.urdf)')
    try:
        urdf_raw = _read(urdf_path, 'URDF', ModelError)
    except ModelError as exc:
        raise _fail(path, urdf_line, f'urdf: {exc}') from None
    key = file_key + (hashlib.sha256(urdf_raw).hexdigest(),)
    with _LOCK:
        if key in _MODELS:
            STATS['hits'] += 1
            return _MODELS[key]
    if doc is None:
        doc, lines = _yaml(path, raw)
    t0 = time.perf_counter()
    model = _build(path, doc, lines, urdf_path, urdf_raw)
    with _LOCK:
        _URDF_OF[file_key] = (urdf_path, urdf_line)
        _MODELS[key] = model
        STATS['builds'] += 1
        STATS['last_build_s'] = time.perf_counter() - t0
    return model


# --- reading -------------------------------------------------------------------------------

def _read(path: str, what: str, error: type) -> bytes:
    try:
        size = os.path.getsize(path)
        if size > MAX_URDF_BYTES:
            raise error(f'{path}: {what} too large ({size} bytes)')
        with open(path, 'rb') as f:
            return f.read()
    except OSError as exc:
        raise error(f'{path}: cannot read {what} ({exc.strerror or exc})') from None


def _yaml(path: str, raw: bytes) -> tuple[dict, dict]:
    doc, lines = read_mapping(path, raw, 'urdf, actuated, outputs')
    for k in doc:
        if k not in KEYS:
            raise _fail(path, lines.get(k, 1), f'unknown key {k!r} for a URDF model file '
                        f'(known: {", ".join(sorted(KEYS))})')
    return doc, lines


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    R: np.ndarray               # origin rotation (rpy), parent link frame -> joint frame
    axis: np.ndarray            # unit, in the joint frame
    damping: float
    line: int


@dataclass
class Link:
    name: str
    mass: float
    com: np.ndarray             # in the link frame
    inertia: np.ndarray         # about the com, in the link frame
    line: int
    children: list[str] = field(default_factory=list)   # joint names


@dataclass
class Tree:
    path: str
    name: str
    root: str
    links: dict[str, Link]
    joints: dict[str, Joint]    # URDF order
    parent_joint: dict[str, str]


def rpy_matrix(rpy) -> np.ndarray:
    """URDF origin rotation: R = Rz(yaw) Ry(pitch) Rx(roll) (fixed axes x, y, z)."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    R = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                  [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                  [-sp, cp * sr, cp * cr]])
    return _clean(R)


def _clean(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a[np.abs(a) < CLEAN] = 0.0
    for one in (1.0, -1.0):
        a[np.abs(a - one) < CLEAN] = one
    return a


def _xml(path: str, raw: bytes):
    from lxml import etree
    if re.search(rb'<!DOCTYPE', raw[:65536], re.IGNORECASE) or b'<!ENTITY' in raw:
        raise ModelError(f'{path}: a DOCTYPE or entity declaration: not read (a URDF is plain XML)')
    found = re.search(rb'<xacro:|xmlns:xacro|\$\{', raw)
    if found:
        line = raw[:found.start()].count(b'\n') + 1
        raise ModelError(f'{path}: line {line}: xacro markup: xacro is not run here; expand it '
                         'first (xacro FILE.xacro > FILE.urdf)')
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             dtd_validation=False, huge_tree=False, remove_comments=True,
                             remove_pis=True)
    try:
        root = etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as exc:
        line = exc.position[0] if getattr(exc, 'position', None) else None
        where = f'line {line}: ' if line else ''
        msg = ' '.join(str(exc.msg if hasattr(exc, 'msg') else exc).split())
        msg = msg.split(', line ')[0].split(' (line')[0][:120]
        raise ModelError(f'{path}: {where}not valid XML ({msg})') from None
    if root.tag != 'robot':
        raise ModelError(f'{path}: line {root.sourceline}: the root element is <{root.tag}>, '
                         'a URDF has <robot>')
    _numbers(path, root)
    return root


NUMERIC = {'xyz': 3, 'rpy': 3, 'value': 1, 'ixx': 1, 'ixy': 1, 'ixz': 1, 'iyy': 1, 'iyz': 1,
           'izz': 1, 'lower': 1, 'upper': 1, 'effort': 1, 'velocity': 1, 'damping': 1,
           'friction': 1}
NUMERIC_IN = {'origin', 'axis', 'mass', 'inertia', 'limit', 'dynamics'}


def _numbers(path: str, root) -> None:
    """The numeric attributes of the elements the dynamics reads, checked with their line
    (the parser itself reports some of these without one)."""
    for el in root.iter():
        if not isinstance(el.tag, str) or el.tag not in NUMERIC_IN:
            continue
        parent = el.getparent()
        if parent is None or parent.tag not in ('joint', 'inertial', 'link'):
            continue
        for attr, count in NUMERIC.items():
            text = el.get(attr)
            if text is None:
                continue
            parts = text.split()
            try:
                vals = [float(x) for x in parts]
            except ValueError:
                vals = None
            if vals is None or len(vals) != count or not all(math.isfinite(x) for x in vals):
                what = f'{count} numbers' if count > 1 else 'a number'
                raise ModelError(f'{path}: line {el.sourceline}: <{el.tag} {attr}="{text}"> in '
                                 f'{parent.tag} {parent.get("name") or parent.getparent().get("name")!r}: '
                                 f'expected {what}')


def _parse_urdf(path: str, raw: bytes) -> Tree:
    """The URDF at ``path`` as a checked tree (ModelError with the line on any problem)."""
    from lxml import etree
    import urdf_parser_py.xml_reflection as xmlr
    import urdf_parser_py.xml_reflection.core as xmlr_core
    from urdf_parser_py.urdf import URDF

    root = _xml(path, raw)
    line_of = {}
    for el in root:
        if isinstance(el.tag, str) and el.tag in ('link', 'joint'):
            name = el.get('name')
            if name is None:
                raise ModelError(f'{path}: line {el.sourceline}: <{el.tag}> without a name')
            if (el.tag, name) in line_of:
                raise ModelError(f'{path}: line {el.sourceline}: {el.tag} {name!r} declared twice '
                                 f'(first on line {line_of[(el.tag, name)]})')
            line_of[(el.tag, name)] = el.sourceline
    warnings: list[str] = []
    with _LOCK:     # the parser reports unknown tags through a module-level hook
        saved = xmlr_core.on_error, getattr(xmlr, 'on_error', None)
        xmlr_core.on_error = xmlr.on_error = warnings.append
        try:
            robot = URDF.from_xml(root, xmlr.Path('robot', tree=etree.ElementTree(root)))
        except xmlr_core.ParseError as exc:
            where = ''
            try:
                found = etree.ElementTree(root).xpath(str(exc.path))
                if found and hasattr(found[0], 'sourceline'):
                    where = f'line {found[0].sourceline}: '
            except Exception:
                pass
            what = ' '.join(str(exc.e).split())
            raise ModelError(f'{path}: {where}{exc.path}: {what}') from None
        except Exception as exc:     # the parser's own asserts and ValueErrors
            raise ModelError(f'{path}: not a usable URDF ({" ".join(str(exc).split())})') from None
        finally:
            xmlr_core.on_error, xmlr.on_error = saved
    links: dict[str, Link] = {}
    for lk in robot.links:
        line = line_of.get(('link', lk.name), 0)
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        if lk.inertial is not None:
            mass = float(lk.inertial.mass if lk.inertial.mass is not None else 0.0)
            if not math.isfinite(mass):
                raise ModelError(f'{path}: line {line}: link {lk.name!r}: mass {mass} is not finite')
            if mass < 0:
                raise ModelError(f'{path}: line {line}: link {lk.name!r} has negative mass ({mass:g} kg)')
            o = lk.inertial.origin
            R_i = rpy_matrix(o.rpy) if o is not None and o.rpy is not None else np.eye(3)
            com = np.array(o.xyz if o is not None and o.xyz is not None else [0, 0, 0], float)
            if lk.inertial.inertia is not None:
                I = np.array(lk.inertial.inertia.to_matrix(), dtype=float)
                if not np.all(np.isfinite(I)):
                    raise ModelError(f'{path}: line {line}: link {lk.name!r}: inertia not finite')
                inertia = _clean(R_i @ I @ R_i.T) if np.any(I) else np.zeros((3, 3))
                _check_inertia(path, line, lk.name, inertia)
        links[lk.name] = Link(lk.name, mass, com, inertia, line)
    joints: dict[str, Joint] = {}
    parent_joint: dict[str, str] = {}
    for jt in robot.joints:
        line = line_of.get(('joint', jt.name), 0)
        if jt.type not in SUPPORTED:
            raise ModelError(f'{path}: line {line}: joint {jt.name!r} is {jt.type}: not supported '
                             f'(joints are {", ".join(SUPPORTED)}; a free-floating or planar base '
                             'is outside what a URDF model file describes here)')
        if jt.mimic is not None:
            raise ModelError(f'{path}: line {line}: joint {jt.name!r} is a mimic joint: a '
                             'coupling constraint, not supported (model the coupling explicitly)')
        for role, lname in (('parent', jt.parent), ('child', jt.child)):
            if lname not in links:
                raise ModelError(f'{path}: line {line}: joint {jt.name!r}: {role} link {lname!r} '
                                 'does not exist (no <link> of that name)')
        if jt.parent == jt.child:
            raise ModelError(f'{path}: line {line}: joint {jt.name!r} connects link {jt.child!r} '
                             'to itself: a cycle')
        if jt.child in parent_joint:
            raise ModelError(f'{path}: line {line}: link {jt.child!r} is the child of two joints '
                             f'({parent_joint[jt.child]!r} and {jt.name!r}): a closed chain, '
                             'not a tree')
        o = jt.origin
        xyz = np.array(o.xyz if o is not None and o.xyz is not None else [0, 0, 0], float)
        R = rpy_matrix(o.rpy) if o is not None and o.rpy is not None else np.eye(3)
        axis = np.array(jt.axis if jt.axis is not None else [1, 0, 0], float)
        if jt.type in MOVING:
            norm = float(np.linalg.norm(axis))
            if not math.isfinite(norm) or norm < 1e-12:
                raise ModelError(f'{path}: line {line}: joint {jt.name!r}: the axis {list(axis)} '
                                 'has no direction')
            axis = _clean(axis / norm)
        damping = 0.0
        if jt.dynamics is not None and getattr(jt.dynamics, 'damping', None):
            damping = float(jt.dynamics.damping)
        if not np.all(np.isfinite(xyz)) or not np.all(np.isfinite(R)):
            raise ModelError(f'{path}: line {line}: joint {jt.name!r}: origin not finite')
        joints[jt.name] = Joint(jt.name, jt.type, jt.parent, jt.child, xyz, R, axis, damping, line)
        parent_joint[jt.child] = jt.name
        links[jt.parent].children.append(jt.name)
    if not links:
        raise ModelError(f'{path}: no links')
    roots = [n for n in links if n not in parent_joint]
    if not roots:
        raise ModelError(f'{path}: every link is the child of a joint: the joints form a cycle')
    reach = _subtree(roots[0], links, joints)
    if len(roots) > 1:
        other = roots[1]
        raise ModelError(f'{path}: line {links[other].line}: two root links ({roots[0]!r} and '
                         f'{other!r}): the URDF is not one tree (link {other!r} has no parent joint)')
    if len(reach) != len(links):
        stray = [n for n in links if n not in reach]
        raise ModelError(f'{path}: line {links[stray[0]].line}: links {", ".join(map(repr, stray))} '
                         f'form a cycle not attached to the root {roots[0]!r}')
    return Tree(path=path, name=robot.name or '', root=roots[0], links=links, joints=joints,
                parent_joint=parent_joint)


def _check_inertia(path: str, line: int, name: str, I: np.ndarray) -> None:
    if np.max(np.abs(I - I.T)) > 1e-12 * (1 + np.max(np.abs(I))):
        raise ModelError(f'{path}: line {line}: link {name!r}: inertia tensor not symmetric')
    lam = np.linalg.eigvalsh(I)
    tol = 1e-9 * max(1e-12, float(np.sum(np.abs(lam))))
    if lam[0] < -tol:
        raise ModelError(f'{path}: line {line}: link {name!r}: the inertia tensor is not positive '
                         f'semi-definite (principal moment {lam[0]:g})')
    if lam[2] > lam[0] + lam[1] + tol:
        raise ModelError(f'{path}: line {line}: link {name!r}: the inertia tensor is not physical '
                         f'(principal moments {lam[0]:g} + {lam[1]:g} < {lam[2]:g})')


def _subtree(link: str, links: dict[str, Link], joints: dict[str, Joint]) -> list[str]:
    out, stack = [], [link]
    while stack:
        ln = stack.pop()
        out.append(ln)
        stack.extend(joints[j].child for j in reversed(links[ln].children))
    return out


# --- the model -----------------------------------------------------------------------------

def ident(name: str) -> str:
    """A name as it may stand in an expression (non-word characters become '_')."""
    out = re.sub(r'\W', '_', name)
    return '_' + out if out[:1].isdigit() or not out else out


def _mapping(doc: dict, key: str, path: str, lines: dict, required: bool = False) -> dict:
    if key not in doc:
        if required:
            raise ModelError(f'{path}: missing key {key!r}')
        return {}
    val = doc[key]
    if not isinstance(val, dict) or (required and not val):
        raise _fail(path, lines[key], f'{key!r} must be a {"non-empty " if required else ""}mapping')
    return val


def _line(x: Any, default: int) -> int:
    return x.line if isinstance(x, Text) else default


def _build(path: str, doc: dict, lines: dict, urdf_path: str, urdf_raw: bytes) -> Model:
    tree = _parse_urdf(urdf_path, urdf_raw)
    uname = os.path.basename(urdf_path)
    movable = [j for j in tree.joints.values() if j.type in MOVING]
    if not movable:
        raise ModelError(f'{urdf_path}: no revolute, continuous or prismatic joint: nothing moves')

    # coordinates
    if 'joints' in doc:
        items = doc['joints']
        if not isinstance(items, list) or not items:
            raise _fail(path, lines['joints'], "'joints' must be a list of the URDF's moving joints")
        order = []
        for it in items:
            nm = getattr(it, 'value', it)
            ln = _line(it, lines['joints'])
            if not isinstance(nm, str) or nm not in tree.joints:
                raise _fail(path, ln, f'joints: {nm!r} does not exist in {uname}')
            if tree.joints[nm].type not in MOVING:
                raise _fail(path, ln, f'joints: {nm!r} is a fixed joint (no coordinate)')
            if nm in order:
                raise _fail(path, ln, f'joints: {nm!r} listed twice')
            order.append(nm)
        missing = [j.name for j in movable if j.name not in order]
        if missing:
            raise _fail(path, lines['joints'], f'joints: the moving joints {", ".join(map(repr, missing))} '
                        f'of {uname} are not listed (list all {len(movable)})')
    else:
        order = [j.name for j in movable]
    coords = order
    idents = [ident(c) for c in coords]
    if len(set(idents)) != len(idents):
        dup = next(i for i in idents if idents.count(i) > 1)
        raise ModelError(f'{path}: two joints of {uname} are both written {dup!r} in expressions')
    index = {c: i for i, c in enumerate(coords)}

    # inputs
    actuated = _mapping(doc, 'actuated', path, lines, required=True)
    inputs, input_joint = [], {}
    for jn, uname_t in actuated.items():
        ln = _line(uname_t, lines['actuated'])
        if jn not in tree.joints:
            raise _fail(path, ln, f'actuated: joint {jn!r} does not exist in {uname} '
                        f'(moving joints: {", ".join(coords)})')
        if tree.joints[jn].type not in MOVING:
            raise _fail(path, ln, f'actuated: joint {jn!r} is fixed: it cannot carry an input')
        u = getattr(uname_t, 'value', uname_t)
        if not isinstance(u, str) or not u.isidentifier() or u in FUNCTIONS or u in CONSTANTS:
            raise _fail(path, ln, f'actuated: {u!r} is not a usable input name')
        if u in input_joint:
            raise _fail(path, ln, f'actuated: input {u!r} named twice')
        inputs.append(u)
        input_joint[u] = jn

    # outputs
    outputs_spec = _mapping(doc, 'outputs', path, lines, required=True)
    outputs = list(outputs_spec)
    for o in outputs:
        if not isinstance(o, str) or not o.isidentifier():
            raise _fail(path, lines['outputs'], f'outputs: {o!r} is not a usable output name')
    check_counts(path, lines['outputs'], lines['actuated'], len(outputs), len(inputs),
                 f'{len(coords)} moving joints', len(coords), ': leave some joints passive')
    out_defs = []
    for o in outputs:
        spec = outputs_spec[o]
        ln = _line(spec, lines['outputs'])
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
            if jn not in tree.joints:
                raise _fail(path, ln, f'outputs.{o}: joint {jn!r} does not exist in {uname}')
            if tree.joints[jn].type not in MOVING:
                raise _fail(path, ln, f'outputs.{o}: joint {jn!r} is fixed')
            out_defs.append(('joint', jn))
            continue
        extra = set(spec) - {'link', 'axis', 'point'}
        if extra:
            raise _fail(path, ln, f'outputs.{o}: unknown key {sorted(extra)[0]!r} (link, axis, point)')
        lk = getattr(spec['link'], 'value', None)
        if lk not in tree.links:
            raise _fail(path, ln, f'outputs.{o}: link {lk!r} does not exist in {uname} '
                        f'(links: {", ".join(tree.links)})')
        ax = getattr(spec.get('axis'), 'value', None)
        if ax not in AXES:
            raise _fail(path, ln, f'outputs.{o}: axis must be x, y or z, got {ax!r}')
        pt = spec.get('point', [Text(0.0, ln)] * 3)
        vals = [getattr(x, 'value', x) for x in pt] if isinstance(pt, list) else None
        if vals is None or len(vals) != 3 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                 or not math.isfinite(x) for x in vals):
            raise _fail(path, ln, f'outputs.{o}: point must be three finite numbers (in the frame '
                        f'of link {lk!r})')
        out_defs.append(('point', lk, AXES[ax], np.array(vals, float)))

    # parameters: the file's, g, the link masses
    params = _parameters(doc, path)
    g_dir, g_mag = _gravity(doc, path, lines)
    moving_links = set()
    for j in movable:
        moving_links.update(_subtree(j.child, tree.links, tree.joints))
    mass_param = {}
    for ln_name, lk in tree.links.items():
        if ln_name in moving_links and lk.mass > 0:
            mass_param[ln_name] = 'mass_' + ident(ln_name)
            params.append(Parameter(mass_param[ln_name], lk.mass, 'kg',
                                    f'mass of link {ln_name} ({uname}); its inertia tensor scales with it'))
    params.append(Parameter('g', g_mag, 'm/s^2', 'gravity (magnitude; direction from the model file)'))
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
    defaults = {p.name: ca.SX(p.default) for p in params}

    def values(key: str, what: str) -> dict[str, Text]:
        spec = _mapping(doc, key, path, lines)
        for jn, val in spec.items():
            ln = _line(val, lines[key])
            if key == 'input_scale':
                if jn not in input_joint:
                    raise _fail(path, ln, f'{key}: {jn!r} is not an input (inputs: {", ".join(inputs)})')
            elif jn not in tree.joints:
                raise _fail(path, ln, f'{key}: joint {jn!r} does not exist in {uname}')
            elif tree.joints[jn].type not in MOVING:
                raise _fail(path, ln, f'{key}: joint {jn!r} is fixed')
        return spec

    def number(text: Any, what: str, ln: int, nonneg: bool) -> None:
        if not isinstance(text, Text):
            raise _fail(path, ln, f'{what}: expected a number or an expression of the parameters')
        val = float(ca.evalf(ExpressionParser(path, defaults).parse(text, what)))
        if not math.isfinite(val) or (nonneg and val < 0):
            raise _fail(path, text.line, f'{what}: {val:g} at the default parameters (must be '
                        f'{"finite and >= 0" if nonneg else "finite"})')

    refl = values('reflected_inertia', 'reflected inertia')
    damp = values('damping', 'damping')
    scale = values('input_scale', 'input scale')
    for jn, t in refl.items():
        number(t, f'reflected_inertia.{jn}', lines['reflected_inertia'], True)
    for jn, t in damp.items():
        number(t, f'damping.{jn}', lines['damping'], True)
    for un, t in scale.items():
        number(t, f'input_scale.{un}', lines['input_scale'], False)
    springs = []
    for jn, spec in values('springs', 'spring').items():
        ln = _line(spec, lines['springs'])
        if isinstance(spec, list):
            if len(spec) != 2:
                raise _fail(path, ln, f'springs.{jn}: [stiffness, rest] or {{to: JOINT, stiffness: k, rest: r}}')
            k, rest, other = spec[0], spec[1], None
        elif isinstance(spec, dict):
            extra = set(spec) - {'to', 'stiffness', 'rest'}
            if extra or 'stiffness' not in spec:
                raise _fail(path, ln, f'springs.{jn}: [stiffness, rest] or {{to: JOINT, stiffness: k, rest: r}}')
            k, rest = spec['stiffness'], spec.get('rest', Text(0.0, ln))
            other = getattr(spec.get('to'), 'value', None) if 'to' in spec else None
            if 'to' in spec and (other not in tree.joints or tree.joints[other].type not in MOVING):
                raise _fail(path, _line(spec['to'], ln), f'springs.{jn}: to: {other!r} is not a moving joint of {uname}')
            if other == jn:
                raise _fail(path, ln, f'springs.{jn}: a spring from a joint to itself')
        else:
            raise _fail(path, ln, f'springs.{jn}: [stiffness, rest] or {{to: JOINT, stiffness: k, rest: r}}')
        number(k, f'springs.{jn}.stiffness', ln, True)
        number(rest, f'springs.{jn}.rest', ln, False)
        springs.append((jn, other, k, rest))

    # the structure: each moving joint must move some inertia
    inertial = {n: lk.mass > 0 or bool(np.any(lk.inertia)) for n, lk in tree.links.items()}
    for j in movable:
        if j.name in refl:
            continue
        carried = _subtree(j.child, tree.links, tree.joints)
        if not any(inertial[n] for n in carried):
            lk = tree.links[carried[-1]]
            what = (f'link {lk.name!r} moves (joint {j.name!r}) but has zero mass and carries '
                    'nothing' if len(carried) == 1 else
                    f'joint {j.name!r} moves links {", ".join(map(repr, carried))}, none of them '
                    f'with mass or inertia (link {lk.name!r} has zero mass and carries nothing)')
            raise ModelError(f'{urdf_path}: line {lk.line}: {what}: the mass matrix would be '
                             f'singular (give it a mass or inertia, or a reflected_inertia for {j.name!r})')

    name = str(getattr(doc.get('name'), 'value', None) or os.path.splitext(os.path.basename(path))[0])
    description = str(getattr(doc.get('description'), 'value', '') or
                      f'{tree.name or uname} from {uname}')

    def equations(s: Symbols) -> Equations:
        q, v = s.q, s.v
        table = dict(s.p)
        parser = ExpressionParser(path, table)
        frames = _kinematics(tree, index, q, v)
        T, V = ca.SX(0), ca.SX(0)
        gvec = [g_dir[i] * s.p['g'] for i in range(3)]
        bodies = [ln for ln, lk in tree.links.items() if ln in moving_links and inertial[ln]]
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
                t = t + 0.5 * ca.dot(wb, ca.mtimes(_sx(lk.inertia / (lk.mass or 1.0)), wb))
            if lk.mass > 0:
                mass = s.p[mass_param[ln_name]]
                T = T + mass * t
                V = V - mass * sum(gvec[i] * pc[i] for i in range(3) if g_dir[i] != 0)
            else:                                   # inertia without mass: rotation only
                T = T + t
        for jn, t in refl.items():
            T = T + 0.5 * parser.parse(t, f'reflected_inertia.{jn}') * v[index[jn]] ** 2
        for jn, other, k, rest in springs:
            kk = parser.parse(k, f'springs.{jn}.stiffness')
            r0 = parser.parse(rest, f'springs.{jn}.rest')
            d = (q[index[other]] - q[index[jn]] - r0) if other else (q[index[jn]] - r0)
            V = V + 0.5 * kk * d ** 2
        Rf = ca.SX(0)
        for j in movable:
            if j.name in damp:
                c = parser.parse(damp[j.name], f'damping.{j.name}')
            elif j.damping:
                c = ca.SX(j.damping)
            else:
                continue
            Rf = Rf + 0.5 * c * v[index[j.name]] ** 2
        F = [ca.SX(0) for _ in coords]
        for k_u, u_name in enumerate(inputs):
            factor = parser.parse(scale[u_name], f'input_scale.{u_name}') if u_name in scale else 1
            F[index[input_joint[u_name]]] = F[index[input_joint[u_name]]] + factor * s.u[k_u]
        M, Q = lagrange(q, v, ca.cse(T), V, ca.vertcat(*F), Rf)
        M, Q = ca.cse([M, Q])                # shared subexpressions once (a smaller kernel)
        Phi = []
        for d in out_defs:
            if d[0] == 'joint':
                Phi.append(q[index[d[1]]])
            else:
                Phi.append(frames[d[1]].point(d[3])[d[2]])
        Phi = ca.vertcat(*Phi)
        margins = ()
        if doc.get('margins'):
            mt = dict(table)
            for i, c in enumerate(idents):
                mt[c], mt[c + '_dot'], mt[c + '_ddot'] = q[i], v[i], s.a[i]
            mt.update({u: s.u[k_u] for k_u, u in enumerate(inputs)})
            Phid = ca.jtimes(Phi, q, v)
            Phidd = ca.jtimes(Phid, q, v) + ca.jtimes(Phi, q, s.a)
            for i, o in enumerate(outputs):
                mt.setdefault(o, Phi[i])
                mt.setdefault(o + '_dot', Phid[i])
                mt.setdefault(o + '_ddot', Phidd[i])
            mparser = ExpressionParser(path, mt)
            if not isinstance(doc['margins'], list):
                raise _fail(path, lines['margins'], "'margins' must be a list of {name, expr, meaning}")
            margins = tuple(
                Margin(str(getattr(mg.get('name'), 'value', f'margin{i}')),
                       mparser.parse(mg.get('expr', Text(None, lines['margins'])), f'margins[{i}].expr'),
                       str(getattr(mg.get('meaning'), 'value', 'feasibility margin violated')))
                for i, mg in enumerate(doc['margins']))
        return Equations(M=M, Q=Q, Phi=Phi, margins=margins)

    nominal_spec = _mapping(doc, 'nominal', path, lines)
    for c, t in nominal_spec.items():
        if c not in index:
            raise _fail(path, _line(t, lines['nominal']), f'nominal: {c!r} is not a moving joint of {uname}')
    clash = set(outputs) & set(pnames)
    if clash and nominal_spec:
        raise ModelError(f'{path}: the output {sorted(clash)[0]!r} is also a parameter')
    ysym = ca.SX.sym('y', len(outputs))
    psym = {p.name: ca.SX.sym(p.name) for p in params}
    ntable = {**psym, **{o: ysym[i] for i, o in enumerate(outputs)}}
    nom = {}
    for c, t in nominal_spec.items():     # in the file's order: earlier coordinates are names
        nom[c] = ExpressionParser(path, ntable).parse(t, f'nominal.{c}')
        ntable.setdefault(ident(c), nom[c])
    nom_exprs = [nom.get(c, ca.SX(0)) for c in coords]
    f_nom = ca.Function('nominal', [ysym, ca.vertcat(*psym.values())], [ca.vertcat(*nom_exprs)])

    def nominal(p, y0=None, yd=None):
        y = np.zeros(len(outputs)) if y0 is None else np.asarray(y0, float).ravel()[:len(outputs)]
        pv = [float(p[k]) for k in psym]
        return np.asarray(f_nom(y, pv), dtype=float).ravel()

    rest = None
    if 'start' in doc:
        start = doc['start']
        if not isinstance(start, dict) or set(start) != set(outputs):
            raise _fail(path, lines['start'], f"'start' must give a number for each output ({', '.join(outputs)})")
        rest = []
        for o in outputs:
            val = start[o].value if isinstance(start[o], Text) else None
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise _fail(path, _line(start[o], lines['start']), f'start.{o}: expected a finite number, got {val!r}')
            rest.append(float(val))
        rest = tuple(rest)

    model = Model(name=name, q_names=tuple(coords), v_names=tuple(coords), u_names=tuple(inputs),
                  output_names=tuple(outputs), parameters=tuple(params), equations=equations,
                  nominal=nominal, description=description, rest_outputs=rest)
    _check_structure(model, path, urdf_path)

    def mechanics_of(values: dict[str, Any]) -> dict[str, Any]:
        table = {k: ca.SX(float(v)) for k, v in values.items() if not isinstance(v, (tuple, list))}
        parser = ExpressionParser(path, table)

        def num(t: Any, what: str) -> float:
            return float(ca.evalf(parser.parse(t, what)))
        damping = {j.name: j.damping for j in movable if j.damping}
        damping.update({jn: num(t, f'damping.{jn}') for jn, t in damp.items()})
        return {
            'urdf': os.path.abspath(urdf_path), 'root': tree.root, 'joints': list(coords),
            'inputs': {u: {'joint': input_joint[u],
                           'scale': num(scale[u], f'input_scale.{u}') if u in scale else 1.0}
                       for u in inputs},
            'reflected_inertia': {jn: num(t, f'reflected_inertia.{jn}') for jn, t in refl.items()},
            'damping': damping,
            'springs': [{'joint': jn, 'to': other, 'stiffness': num(k, f'springs.{jn}.stiffness'),
                         'rest': num(r, f'springs.{jn}.rest')} for jn, other, k, r in springs],
            'gravity': [float(values['g']) * c for c in g_dir],
            'masses': {ln: float(values[pn]) for ln, pn in mass_param.items()},
        }
    _MECHANICS[id(model)] = mechanics_of
    return model


def mechanics(model: Model, values: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a physics engine needs to simulate the same machine from the same URDF, at the
    parameter ``values`` (default: the model's): the URDF's path and root, the joints in q
    order, each input's joint and factor (generalized force = scale * u), the reflected
    inertia per joint (MuJoCo: joint armature), the viscous damping per joint (URDF's,
    overridden by the file's), the springs (to: None, a spring on one joint to its rest;
    else between two joints, 1/2 k (q_to - q_joint - rest)^2: a MuJoCo fixed tendon), the
    gravity vector and the link masses (mass_<link>; scale the link's inertia with it)."""
    if id(model) not in _MECHANICS:
        raise ModelError(f'{model.name}: not a model built from a URDF')
    return _MECHANICS[id(model)](model.parameter_values(values))


def _gravity(doc: dict, path: str, lines: dict) -> tuple[tuple[float, float, float], float]:
    if 'gravity' not in doc:
        return (0.0, 0.0, -1.0), G_DEFAULT
    g = doc['gravity']
    ln = _line(g, lines['gravity'])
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
    raise _fail(path, ln, 'gravity: a number (m/s^2 along -z of the root frame) or [gx, gy, gz]')


# --- symbolic kinematics -----------------------------------------------------------------

def _sx(a: Any) -> Any:
    """A numeric constant as SX, its zeros structural (so products with them vanish; SX
    folds the other constants)."""
    if isinstance(a, np.ndarray):
        return ca.SX(ca.sparsify(ca.DM(a.reshape(3, 1) if a.ndim == 1 else a)))
    return a


def axis_rotation(axis: np.ndarray, angle: Any) -> Any:
    """The rotation by ``angle`` about the unit ``axis`` (SX 3x3): an elementary rotation
    when the axis is a coordinate axis (so the expressions are the hand-written ones),
    Rodrigues' formula otherwise."""
    c, s = ca.cos(angle), ca.sin(angle)
    if np.count_nonzero(axis) == 1:
        k = int(np.argmax(np.abs(axis)))
        sn = s if axis[k] > 0 else -s
        R = ca.SX(3, 3)
        i, j = (k + 1) % 3, (k + 2) % 3
        R[k, k] = 1
        R[i, i], R[j, j] = c, c
        R[i, j], R[j, i] = -sn, sn
        return R
    a = [float(x) for x in axis]
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return c * ca.SX.eye(3) + s * _sx(K) + (1 - c) * _sx(np.outer(a, a))


class Frame:
    """A link frame in the root frame: origin p (SX 3x1), angular velocity w in the link's
    own frame (SX 3x1), and the rotation R = base . Rot(axis, angle), kept factored while
    joints turn about the same axis with no rotation between them (an arm's parallel pitch
    joints, a pendulum hung from them): the angles add, sin(q2 + q3) instead of a product
    of matrices, as a hand-written model has it."""

    def __init__(self, base: Any, axis: np.ndarray | None, angle: Any, p: Any, w: Any):
        self.base, self.axis, self.angle, self.p, self.w = base, axis, angle, p, w
        self._R = None

    @property
    def R(self) -> Any:
        if self._R is None:
            self._R = self.base if self.axis is None else \
                ca.mtimes(self.base, axis_rotation(self.axis, self.angle))
        return self._R

    def point(self, x: np.ndarray) -> Any:
        """A point fixed in the link (link coordinates) in the root frame."""
        return self.p + ca.mtimes(self.R, _sx(x)) if np.any(x) else self.p


def _kinematics(tree: Tree, index: dict[str, int], q: Any, v: Any) -> dict[str, Frame]:
    """Every link's Frame. Joint j: the joint frame is the parent's frame moved by the
    origin (xyz, rpy); the child's frame is the joint frame turned about (revolute) or moved
    along (prismatic) the axis. Angular velocities by the recursion
    w_child = Rot(a, q)^T R_origin^T w_parent + a q' (revolute), R_origin^T w_parent (else)."""
    frames = {tree.root: Frame(ca.SX.eye(3), None, None, ca.SX(3, 1), ca.SX(3, 1))}
    stack = [tree.root]
    while stack:
        parent = stack.pop()
        fp = frames[parent]
        for jn in tree.links[parent].children:
            j = tree.joints[jn]
            plain = np.array_equal(j.R, np.eye(3))
            po = fp.point(j.xyz)
            w = fp.w if plain else ca.mtimes(_sx(j.R.T), fp.w)
            if j.type in ('revolute', 'continuous'):
                i = index[jn]
                w = ca.mtimes(axis_rotation(j.axis, q[i]).T, w) + _sx(j.axis) * v[i]
                if plain and fp.axis is not None and np.array_equal(fp.axis, j.axis):
                    child = Frame(fp.base, fp.axis, fp.angle + q[i], po, w)
                elif plain and fp.axis is None:
                    child = Frame(fp.base, j.axis, q[i], po, w)
                else:
                    base = fp.R if plain else ca.mtimes(fp.R, _sx(j.R))
                    child = Frame(base, j.axis, q[i], po, w)
            else:
                if j.type == 'prismatic':
                    Ro = fp.R if plain else ca.mtimes(fp.R, _sx(j.R))
                    po = po + ca.mtimes(Ro, _sx(j.axis)) * q[index[jn]]
                if plain:
                    child = Frame(fp.base, fp.axis, fp.angle, po, w)
                    child._R = fp._R
                else:
                    child = Frame(ca.mtimes(fp.R, _sx(j.R)), None, None, po, w)
            frames[j.child] = child
            stack.append(j.child)
    return frames


# --- structure checks ------------------------------------------------------------------------

def _check_structure(model: Model, path: str, urdf_path: str) -> None:
    """M regular and rank [C; B] = n at generic states (the method's class, condition 3.3)."""
    from .analysis import rank
    from .symbolic import symbolic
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
