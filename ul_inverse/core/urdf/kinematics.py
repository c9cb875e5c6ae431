"""Forward kinematics of a URDF tree in CasADi SX: each link's frame (origin, rotation,
angular velocity in its own frame) from the joint positions q and rates v.

The rotations are kept factored while joints turn about one axis with no rotation between
them, so that the expressions are the ones a hand-written model has (sin(q2 + q3), not a
product of matrices), and numeric zeros stay structural.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .tree import Tree


def sx(a: Any) -> Any:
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
    return c * ca.SX.eye(3) + s * sx(K) + (1 - c) * sx(np.outer(a, a))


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
        return self.p + ca.mtimes(self.R, sx(x)) if np.any(x) else self.p


def kinematics(tree: Tree, index: dict[str, int], q: Any, v: Any) -> dict[str, Frame]:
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
            w = fp.w if plain else ca.mtimes(sx(j.R.T), fp.w)
            if j.type in ('revolute', 'continuous'):
                i = index[jn]
                w = ca.mtimes(axis_rotation(j.axis, q[i]).T, w) + sx(j.axis) * v[i]
                if plain and fp.axis is not None and np.array_equal(fp.axis, j.axis):
                    child = Frame(fp.base, fp.axis, fp.angle + q[i], po, w)
                elif plain and fp.axis is None:
                    child = Frame(fp.base, j.axis, q[i], po, w)
                else:
                    base = fp.R if plain else ca.mtimes(fp.R, sx(j.R))
                    child = Frame(base, j.axis, q[i], po, w)
            else:
                if j.type == 'prismatic':
                    Ro = fp.R if plain else ca.mtimes(fp.R, sx(j.R))
                    po = po + ca.mtimes(Ro, sx(j.axis)) * q[index[jn]]
                if plain:
                    child = Frame(fp.base, fp.axis, fp.angle, po, w)
                    child._R = fp._R
                else:
                    child = Frame(ca.mtimes(fp.R, sx(j.R)), None, None, po, w)
            frames[j.child] = child
            stack.append(j.child)
    return frames
