"""How each system is drawn: its parts at q, the world points of its outputs, its view
and size (:class:`Sketch`, one per built-in system in ``SKETCHES``; a model file's system
gets ``generic_sketch``).

Where the model places something, the part is exactly there: the outputs (payload, output
point P, CG, link angles) are the model's own Phi(q) (``Context.phi``: the CasADi
expression of ``ul_inverse.core.models``, not written again here); the points the model
has no output for (trolley, jib, link ends: the suspension point and the joints) follow
doc/models.md's geometry. Everything else (rails, mast, hull outline, airframe) is a
sketch with sizes picked here (module constants), scaled by the parameters where the model
has a size (link lengths, ship L and B, span and chord).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from .parts import (HULL, LINK, NED_TO_WORLD, ORANGE, OUTPUT, PAYLOAD, ROPE, STEEL, WHITE,
                    YELLOW, Part, box, cylinder, line, ned_rotation, ned_to_world, rot_z, sphere)

G = 9.81                    # m/s^2 (doc/models.md)

# overhead crane sketch [m]: rails along x beyond the motion, girder along y between them
CRANE_MARGIN = 0.8          # structure beyond the motion's bounds
RAIL_SECTION = 0.12
GIRDER_SECTION = 0.2
TROLLEY_SIZE = (0.45, 0.35, 0.25)
PAYLOAD_DIAMETER = 0.35
ROPE_WIDTH = 0.03
COLUMN_DIAMETER = 0.15
# rotary crane sketch [m]
MAST_DIAMETER = 0.35
MAST_TOP = 1.0              # mast above the jib (height 0)
JIB_SECTION = 0.25
COUNTER_JIB = 1.5
# elastic arm sketch, as shares of the longest link
LINK_DIAMETER = 0.06
MOTOR_DIAMETER = 0.16
MOTOR_LENGTH = 0.12
POINTER_LENGTH = 0.2        # the rotor's pointer: shows theta_i beside the link's q_i
# two_mass sketch [m]
MASS_SIZE = 0.16
SPRING_COILS = 8
SPRING_AMPLITUDE = 0.04
# ship sketch, shares of L (x, forward) and B (y, starboard): one side, stern to bow
HULL_SIDE = ((-0.50, 0.40), (-0.42, 0.50), (0.15, 0.50), (0.32, 0.42), (0.44, 0.24),
             (0.50, 0.0))
BRIDGE = (-0.30, 0.12, 0.70, 0.25)   # x centre, length /L, width /B, height /L
# airframe sketch (body axes forward-right-down), shares of the span b and chord c
FUSELAGE_LENGTH = 0.8       # /b
FUSELAGE_DIAMETER = 0.11    # /b
NOSE = 0.42                 # nose ahead of the CG /fuselage length (tail at NOSE - 1)
TAIL_SPAN = 0.34            # /b
FIN_HEIGHT = 0.16           # /b


@dataclass(frozen=True)
class Sketch:
    """How one system is drawn: its parts, the world point of its outputs, the 2-D view."""
    parts: Callable[['Context', np.ndarray], list[Part]]
    outputs: Callable[['Context', np.ndarray], np.ndarray]   # y (N, m) -> world (N, 3)
    view: str                                               # '3d', 'xz' or 'xy'
    size: Callable[[Mapping[str, Any]], float]              # a typical size [m]


@dataclass(frozen=True)
class Context:
    """What a sketch gets besides q: parameter values, the motion's bounds, the scale, and
    the model's outputs Phi(q) (n,) -> (m,)."""
    p: Mapping[str, Any]
    bounds: np.ndarray          # (2, 3): min and max corner of the motion in the world
    scale: float
    phi: Callable[[np.ndarray], np.ndarray]


def model_phi(model: Any, params: Mapping[str, Any]) -> Callable[[np.ndarray], np.ndarray]:
    """The model's Phi(q) at these parameter values, as a numpy function (CasADi): q (n,)
    -> (m,), or rows (N, n) -> (N, m) in one call."""
    import casadi as ca

    from ...core.symbolic import numeric, numeric_rows
    sym, pvec = model.symbols()
    f = ca.Function('Phi', [sym.q, pvec], [model.equations(sym).Phi])
    pv = model.parameter_vector(params)

    def phi(q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return numeric(f, q, pv).ravel() if q.ndim < 2 else numeric_rows(f, q, pv)
    return phi


# overhead crane

def _overhead(c: Context, q: np.ndarray) -> list[Part]:
    s1, s2 = float(q[0]), float(q[1])
    lo, hi = c.bounds
    x0, x1 = min(lo[0], s1) - CRANE_MARGIN, max(hi[0], s1) + CRANE_MARGIN
    y0, y1 = min(lo[1], s2) - CRANE_MARGIN, max(hi[1], s2) + CRANE_MARGIN
    ground = min(lo[2], -1.0) - 0.5
    xm, ym = (x0 + x1) / 2, (y0 + y1) / 2
    parts = [box(f'rail_{k}', [xm, y, RAIL_SECTION / 2], [x1 - x0, RAIL_SECTION, RAIL_SECTION],
                 STEEL) for k, y in enumerate((y0, y1))]
    parts += [cylinder(f'column_{k}', [x, y, ground], [x, y, 0.0], COLUMN_DIAMETER, STEEL)
              for k, (x, y) in enumerate(((x0, y0), (x1, y0), (x0, y1), (x1, y1)))]
    parts.append(box('girder', [s1, ym, GIRDER_SECTION / 2 + RAIL_SECTION],
                     [GIRDER_SECTION, y1 - y0, GIRDER_SECTION], YELLOW))
    susp = np.array([s1, s2, 0.0])
    parts.append(box('trolley', susp + [0, 0, TROLLEY_SIZE[2] / 2], TROLLEY_SIZE, ORANGE))
    r = c.phi(q)                        # the payload
    parts.append(line('rope', [susp, r], ROPE_WIDTH, ROPE))
    parts.append(sphere('payload', r, PAYLOAD_DIAMETER, PAYLOAD))
    return parts


def _payload_outputs(c: Context, y: np.ndarray) -> np.ndarray:
    return np.asarray(y, dtype=float)[:, :3]


# rotary crane

def rotary_frame(phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.array([math.cos(phi), math.sin(phi), 0.0]),
            np.array([-math.sin(phi), math.cos(phi), 0.0]), np.array([0.0, 0.0, 1.0]))


def rotary_suspension(q: np.ndarray) -> np.ndarray:
    """The trolley on the jib: s e_r(phi), at height 0."""
    return float(q[1]) * rotary_frame(float(q[0]))[0]


def _rotary(c: Context, q: np.ndarray) -> list[Part]:
    phi, s = float(q[0]), float(q[1])
    lo, hi = c.bounds
    reach = max(np.hypot(lo[0], lo[1]), np.hypot(hi[0], hi[1]), np.hypot(lo[0], hi[1]),
                np.hypot(hi[0], lo[1]), s) + CRANE_MARGIN
    ground = min(lo[2], -1.0) - 0.5
    e_r, e_t, _ = rotary_frame(phi)
    R = np.column_stack([e_r, e_t, [0.0, 0.0, 1.0]])
    parts = [cylinder('mast', [0, 0, ground], [0, 0, MAST_TOP], MAST_DIAMETER, STEEL)]
    jib_lo = -COUNTER_JIB
    parts.append(box('jib', ((reach + jib_lo) / 2) * e_r + [0, 0, JIB_SECTION / 2],
                     [reach - jib_lo, JIB_SECTION, JIB_SECTION], YELLOW, R))
    parts.append(box('counterweight', (jib_lo + 0.3) * e_r + [0, 0, -0.1],
                     [0.6, 0.6, 0.6], STEEL, R))
    susp = rotary_suspension(q)
    parts.append(box('trolley', susp + [0, 0, TROLLEY_SIZE[2] / 2], TROLLEY_SIZE, ORANGE, R))
    r = c.phi(q)                        # the payload
    parts.append(line('rope', [susp, r], ROPE_WIDTH, ROPE))
    parts.append(sphere('payload', r, PAYLOAD_DIAMETER, PAYLOAD))
    return parts


# elastic arm: plane (x, y) -> world (x, 0, y)

def _plane(x: float, y: float) -> np.ndarray:
    return np.array([x, 0.0, y])


def one_link_length(p: Mapping[str, Any]) -> float:
    """The drawn length of the single link: the uniform rod with the model's I and MgL
    (I = m L^2 / 3, MgL = m g L / 2, so L = 3 I g / (2 MgL))."""
    return 3.0 * float(p["I"]) * G / (2.0 * float(p["MgL"]))


def arm_joints(q: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """Joint and tip positions (N + 1, 3) in the world from the link angles (the first N
    values of q, or the outputs); the last row is the arm's tip."""
    if 'l' not in p:    # links = 1: q1 = 0 hangs down
        L = one_link_length(p)
        return np.array([_plane(0, 0), _plane(L * math.sin(q[0]), -L * math.cos(q[0]))])
    l1, l2 = (float(x) for x in p['l'])
    a1, a12 = float(q[0]), float(q[0] + q[1])
    j1 = _plane(l1 * math.cos(a1), l1 * math.sin(a1))
    return np.array([_plane(0, 0), j1, j1 + _plane(l2 * math.cos(a12), l2 * math.sin(a12))])


def _pointer(angle: float, hanging: bool) -> np.ndarray:
    return _plane(math.sin(angle), -math.cos(angle)) if hanging else \
        _plane(math.cos(angle), math.sin(angle))


def _arm(c: Context, q: np.ndarray) -> list[Part]:
    p = c.p
    joints = arm_joints(q, p)
    links = len(joints) - 1
    hanging = links == 1
    size = _arm_size(p)
    parts = [box('base', [0, 0, -size * MOTOR_DIAMETER], [size * MOTOR_DIAMETER * 1.5,
             size * MOTOR_LENGTH * 1.5, size * MOTOR_DIAMETER * 0.6], STEEL)]
    side = np.array([0.0, size * MOTOR_LENGTH / 2, 0.0])
    for i in range(links):
        parts.append(cylinder(f'link_{i + 1}', joints[i], joints[i + 1], size * LINK_DIAMETER,
                              LINK))
    for i in range(links):
        # motor i sits at joint i; its rotor angle theta_i counts like q_i (relative to link
        # i - 1 for the second joint)
        base_angle = float(q[0]) if i == 1 else 0.0
        theta = float(q[links + i])
        parts.append(cylinder(f'motor_{i + 1}', joints[i] - side, joints[i] + side,
                              size * MOTOR_DIAMETER, ORANGE))
        tip = joints[i] - 1.05 * side + size * POINTER_LENGTH * _pointer(base_angle + theta,
                                                                         hanging)
        parts.append(line(f'rotor_{i + 1}', [joints[i] - 1.05 * side, tip],
                          size * LINK_DIAMETER / 3, WHITE))
    parts.append(sphere('tip', joints[-1], size * LINK_DIAMETER * 1.6, PAYLOAD))
    return parts


def _arm_size(p: Mapping[str, Any]) -> float:
    return max(float(x) for x in p['l']) if 'l' in p else one_link_length(p)


def _arm_outputs(c: Context, y: np.ndarray) -> np.ndarray:
    """Link angles (N, links) -> the tip (N, 3); the rotor angles do not matter here."""
    return np.array([arm_joints(row, c.p)[-1] for row in np.asarray(y, dtype=float)])


# two masses

def _two_mass(c: Context, q: np.ndarray) -> list[Part]:
    x1, x2 = float(q[0]), float(q[1])
    h = MASS_SIZE
    lo, hi = c.bounds
    g0, g1 = min(lo[0], x1, x2) - 2 * h, max(hi[0], x1, x2) + 2 * h
    parts = [line('ground', [[g0, 0, -h / 2], [g1, 0, -h / 2]], h / 8, STEEL)]
    a, b = x1 + h / 2, x2 - h / 2
    k = np.arange(2 * SPRING_COILS + 1)
    xs = np.concatenate([[a], a + (b - a) * (k + 0.5) / (2 * SPRING_COILS + 1), [b]])
    zs = np.concatenate([[0.0], SPRING_AMPLITUDE * (-1.0) ** k, [0.0]])
    parts.append(line('spring', np.column_stack([xs, np.zeros_like(xs), zs]), h / 10, ROPE))
    parts.append(box('mass_1', [x1, 0, 0], [h, h, h], ORANGE))
    parts.append(box('mass_2', [x2, 0, 0], [h, h, h], PAYLOAD))
    return parts


def _two_mass_outputs(c: Context, y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    return np.column_stack([y[:, 0], np.zeros(len(y)), np.zeros(len(y))])


# ship: body (x forward, y starboard) -> NED (rotation psi) -> world (ENU)

def _ship(c: Context, q: np.ndarray) -> list[Part]:
    p = c.p
    L, B = float(p['L']), float(p['B'])
    P = np.array([*c.phi(q)[:2], 0.0])  # the output point in NED (z = 0)
    R = rot_z(float(q[2]))
    s = c.scale

    # drawn s times its size about P (the point that follows the path)
    def world(xb: float, yb: float, zb: float = 0.0) -> np.ndarray:
        body = np.array([xb, yb, zb])
        return ned_to_world(P + s * (R @ (body - [p['x_P'], 0.0, 0.0])))
    side = [(fx * L, fy * B) for fx, fy in HULL_SIDE]
    outline = side + [(x, -y) for x, y in reversed(side[:-1])] + [side[0]]
    parts = [line('hull', [world(x, y) for x, y in outline], s * 0.01 * L, HULL)]
    parts.append(line('centre_line', [world(-0.5 * L, 0), world(0.5 * L, 0)], s * 0.004 * L,
                      STEEL))
    bx, bl, bw, bh = BRIDGE
    parts.append(box('bridge', world(bx * L, 0, -bh * L / 2), [s * bl * L, s * bw * B,
                     s * bh * L], STEEL, NED_TO_WORLD @ R))
    parts.append(sphere('cg', world(0, 0), s * 0.04 * L, WHITE))
    parts.append(sphere('output_point', ned_to_world(P), s * 0.06 * L, OUTPUT))
    return parts


def _ship_outputs(c: Context, y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    return ned_to_world(np.column_stack([y[:, 0], y[:, 1], np.zeros(len(y))]))


# aircraft: body (forward-right-down) -> NED -> world (ENU)

def _aircraft(c: Context, q: np.ndarray) -> list[Part]:
    p, s = c.p, c.scale
    b, ch = float(p['b']), float(p['c'])
    pos = np.array([float(v) for v in q[:3]])
    R = ned_rotation(float(q[3]), float(q[4]), float(q[5]))
    W = NED_TO_WORLD @ R

    def world(xb: float, yb: float, zb: float) -> np.ndarray:
        return ned_to_world(pos + s * (R @ np.array([xb, yb, zb])))
    Lf = FUSELAGE_LENGTH * b
    tail = (NOSE - 1.0) * Lf
    parts = [cylinder('fuselage', world(tail, 0, 0), world(NOSE * Lf, 0, 0),
                      s * FUSELAGE_DIAMETER * b, WHITE)]
    parts.append(box('wing', world(0.05 * Lf, 0, 0.2 * FUSELAGE_DIAMETER * b),
                     [s * ch, s * b, s * 0.12 * ch], LINK, W))
    parts.append(box('tailplane', world(tail + 0.35 * ch, 0, 0),
                     [s * 0.6 * ch, s * TAIL_SPAN * b, s * 0.08 * ch], LINK, W))
    parts.append(box('fin', world(tail + 0.4 * ch, 0, -FIN_HEIGHT * b / 2),
                     [s * 0.7 * ch, s * 0.06 * ch, s * FIN_HEIGHT * b], OUTPUT, W))
    parts.append(sphere('cg', ned_to_world(pos), s * 0.05 * b, PAYLOAD))
    return parts


def _aircraft_outputs(c: Context, y: np.ndarray) -> np.ndarray:
    return ned_to_world(np.asarray(y, dtype=float)[:, :3])


SKETCHES: dict[str, Sketch] = {
    'overhead_crane': Sketch(_overhead, _payload_outputs, '3d', lambda p: 4.0),
    'rotary_crane': Sketch(_rotary, _payload_outputs, '3d', lambda p: 4.0),
    'elastic_arm': Sketch(_arm, _arm_outputs, 'xz', _arm_size),
    'two_mass': Sketch(_two_mass, _two_mass_outputs, 'xz', lambda p: 1.0),
    'ship': Sketch(_ship, _ship_outputs, 'xy', lambda p: float(p['L'])),
    'aircraft': Sketch(_aircraft, _aircraft_outputs, '3d', lambda p: float(p['b'])),
}
# the motion's bounds when nobody gives them [m] (min corner, max corner)
DEFAULT_BOUNDS = {
    'overhead_crane': ((-1.0, -1.0, -5.0), (4.0, 3.0, 0.0)),
    'rotary_crane': ((-5.0, -5.0, -5.0), (5.0, 5.0, 0.0)),
    'two_mass': ((-0.5, 0.0, 0.0), (1.5, 0.0, 0.0)),
}


def generic_sketch() -> Sketch:
    """A model file's system: its outputs' first three values (zeros past m) as a point."""
    def outputs(c: Context, y: np.ndarray) -> np.ndarray:
        pts = np.zeros((len(y), 3))
        k = min(3, y.shape[1])
        pts[:, :k] = y[:, :k]
        return pts

    def parts(c: Context, q: np.ndarray) -> list[Part]:
        return [sphere('output', outputs(c, c.phi(q)[None])[0], 0.1, PAYLOAD)]

    return Sketch(parts, outputs, '3d', lambda p: 1.0)
