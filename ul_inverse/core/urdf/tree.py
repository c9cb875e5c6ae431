"""A URDF read into a checked kinematic tree: links (mass, centre of mass, inertia), joints
(type, origin, axis, damping) and the tree's root, each with its line in the file.

The XML is read first by lxml with entities, DTDs, network and processing instructions off;
a DOCTYPE or xacro markup is refused; then ``urdfdom_py`` (``urdf_parser_py``) reads the
URDF spec. Any problem: ModelError with the file and the line.
"""
from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass, field

import numpy as np

from ..model import ModelError

MOVING = ('revolute', 'continuous', 'prismatic')
SUPPORTED = MOVING + ('fixed',)
CLEAN = 1e-15          # |constant| below this (cos(pi/2) of an rpy) is exactly 0
NUMERIC = {'xyz': 3, 'rpy': 3, 'value': 1, 'ixx': 1, 'ixy': 1, 'ixz': 1, 'iyy': 1, 'iyz': 1,
           'izz': 1, 'lower': 1, 'upper': 1, 'effort': 1, 'velocity': 1, 'damping': 1,
           'friction': 1}
NUMERIC_IN = {'origin', 'axis', 'mass', 'inertia', 'limit', 'dynamics'}

_PARSER_LOCK = threading.Lock()    # the parser reports unknown tags through a module-level hook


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


def subtree(link: str, links: dict[str, Link], joints: dict[str, Joint]) -> list[str]:
    """``link`` and every link below it, depth first in the URDF's order."""
    out, stack = [], [link]
    while stack:
        ln = stack.pop()
        out.append(ln)
        stack.extend(joints[j].child for j in reversed(links[ln].children))
    return out


def parse_urdf(path: str, raw: bytes) -> Tree:
    """The URDF at ``path`` as a checked tree (ModelError with the line on any problem)."""
    root = _xml(path, raw)
    line_of = _declared(path, root)
    robot = _robot(path, root)
    links = _links(path, robot, line_of)
    joints, parent_joint = _joints(path, robot, line_of, links)
    return Tree(path=path, name=robot.name or '', root=_root(path, links, joints, parent_joint),
                links=links, joints=joints, parent_joint=parent_joint)


# --- the XML -------------------------------------------------------------------------------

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


def _declared(path: str, root) -> dict[tuple[str, str], int]:
    """The line of each <link> and <joint> by (tag, name); each named, and named once."""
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
    return line_of


def _robot(path: str, root):
    """urdf_parser_py's robot of the checked XML; its errors as ModelError with a line."""
    from lxml import etree
    import urdf_parser_py.xml_reflection as xmlr
    import urdf_parser_py.xml_reflection.core as xmlr_core
    from urdf_parser_py.urdf import URDF

    warnings: list[str] = []
    with _PARSER_LOCK:
        saved = xmlr_core.on_error, getattr(xmlr, 'on_error', None)
        xmlr_core.on_error = xmlr.on_error = warnings.append
        try:
            return URDF.from_xml(root, xmlr.Path('robot', tree=etree.ElementTree(root)))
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


# --- links and joints ------------------------------------------------------------------------

def _links(path: str, robot, line_of: dict) -> dict[str, Link]:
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
    return links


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


def _joints(path: str, robot, line_of: dict,
            links: dict[str, Link]) -> tuple[dict[str, Joint], dict[str, str]]:
    """The joints by name and the parent joint of each child link; each joint's link gets
    it as a child."""
    joints: dict[str, Joint] = {}
    parent_joint: dict[str, str] = {}
    for jt in robot.joints:
        line = line_of.get(('joint', jt.name), 0)
        _check_joint(path, jt, line, links, parent_joint)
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
    return joints, parent_joint


def _check_joint(path: str, jt, line: int, links: dict[str, Link],
                 parent_joint: dict[str, str]) -> None:
    """A joint of a supported type between two existing links, keeping the links a tree."""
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


def _root(path: str, links: dict[str, Link], joints: dict[str, Joint],
          parent_joint: dict[str, str]) -> str:
    """The one link without a parent joint, from which every link is reached."""
    if not links:
        raise ModelError(f'{path}: no links')
    roots = [n for n in links if n not in parent_joint]
    if not roots:
        raise ModelError(f'{path}: every link is the child of a joint: the joints form a cycle')
    reach = subtree(roots[0], links, joints)
    if len(roots) > 1:
        other = roots[1]
        raise ModelError(f'{path}: line {links[other].line}: two root links ({roots[0]!r} and '
                         f'{other!r}): the URDF is not one tree (link {other!r} has no parent joint)')
    if len(reach) != len(links):
        stray = [n for n in links if n not in reach]
        raise ModelError(f'{path}: line {links[stray[0]].line}: links {", ".join(map(repr, stray))} '
                         f'form a cycle not attached to the root {roots[0]!r}')
    return roots[0]
