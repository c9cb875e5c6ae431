"""The parts a machine is drawn with: :class:`Part` (a sphere, box, cylinder, line strip
or point list in the world frame, with its size and colour), their constructors, the
colours, and the rotations the sketches need (about z, the aircraft's body -> NED, NED ->
the world's ENU, a rotation as a quaternion for the markers). numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

RGBA = tuple[float, float, float, float]
KINDS = ('sphere', 'box', 'cylinder', 'line', 'points')

# colours (r, g, b, a in 0..1)
STEEL = (0.50, 0.54, 0.60, 1.0)      # fixed structure
YELLOW = (0.95, 0.72, 0.10, 1.0)     # moving structure (girder, jib)
ORANGE = (0.90, 0.40, 0.10, 1.0)     # trolleys, motors
ROPE = (0.10, 0.10, 0.10, 1.0)
PAYLOAD = (0.15, 0.35, 0.80, 1.0)
OUTPUT = (0.85, 0.10, 0.10, 1.0)     # the output point (ship P)
PATH = (0.10, 0.65, 0.25, 0.9)       # the desired path
LINK = (0.25, 0.45, 0.75, 1.0)
HULL = (0.20, 0.25, 0.35, 1.0)
WHITE = (0.92, 0.92, 0.92, 1.0)

NED_TO_WORLD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True, eq=False)
class Part:
    """One thing drawn, in the world frame.

    ``center`` (3,) and ``rotation`` (3, 3, columns: the part's own axes in the world) place
    solids; ``size`` (3,) is the full extent along the part's axes (a sphere's diameter
    three times; a cylinder's diameter, diameter, length along its own z). ``points`` (k, 3):
    a line strip's vertices, a point list's points, a cylinder's axis ends, else the centre.
    For 'line' ``size[0]`` is the line width, for 'points' the points' diameter.
    """
    name: str
    kind: str
    center: np.ndarray
    rotation: np.ndarray
    size: np.ndarray
    points: np.ndarray
    color: RGBA

    def outline(self) -> np.ndarray:
        """Points (k, 3) whose convex hull is the part (a sphere: its 6 extreme points)."""
        if self.kind in ('line', 'points'):
            return self.points
        half = self.size / 2
        if self.kind == 'sphere':
            offsets = np.vstack([np.diag(half), -np.diag(half)])
        elif self.kind == 'box':
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            offsets = signs * half
        else:   # cylinder: two circles of 16 points
            a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
            ring = np.column_stack([half[0] * np.cos(a), half[1] * np.sin(a)])
            offsets = np.vstack([np.column_stack([ring, np.full(16, -half[2])]),
                                 np.column_stack([ring, np.full(16, half[2])])])
        return self.center + offsets @ self.rotation.T


# --- part constructors ---------------------------------------------------------------------

def _v(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(3)


def sphere(name: str, center: Any, diameter: float, color: RGBA) -> Part:
    c = _v(center)
    return Part(name, 'sphere', c, np.eye(3), np.full(3, float(diameter)), c[None], color)


def box(name: str, center: Any, size: Sequence[float], color: RGBA,
        rotation: Any = None) -> Part:
    c = _v(center)
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return Part(name, 'box', c, R, np.asarray(size, dtype=float), c[None], color)


def cylinder(name: str, p0: Any, p1: Any, diameter: float, color: RGBA) -> Part:
    """A cylinder whose axis runs from ``p0`` to ``p1``."""
    a, b = _v(p0), _v(p1)
    axis = b - a
    length = float(np.linalg.norm(axis))
    R = frame_along(axis / length if length > 0 else np.array([0.0, 0.0, 1.0]))
    return Part(name, 'cylinder', (a + b) / 2, R, np.array([diameter, diameter, length]),
                np.vstack([a, b]), color)


def line(name: str, points: Any, width: float, color: RGBA) -> Part:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    return Part(name, 'line', np.zeros(3), np.eye(3), np.array([float(width), 0.0, 0.0]),
                pts, color)


def frame_along(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = (s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x, y, z = ((R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s,
                      (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x, y, z = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4,
                      (R[1, 2] + R[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x, y, z = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s,
                      (R[1, 2] + R[2, 1]) / s, s / 4)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (x / n, y / n, z / n, w / n)


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def ned_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi): body (forward-right-down) -> NED (aircraft model)."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                     [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                     [-st, sf * ct, cf * ct]])


def ned_to_world(p: Any) -> np.ndarray:
    """NED coordinates (..., 3) -> world (ENU)."""
    return np.asarray(p, dtype=float) @ NED_TO_WORLD.T
