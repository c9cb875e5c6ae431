"""The machine's parts as matplotlib artists: on a 3-D axes, or projected on a plane of the
world (side view 'xz', top view 'xy') as circles and convex polygons.
"""
from __future__ import annotations

from typing import Any

import numpy as np

PLANE = {'xz': (0, 2), 'xy': (0, 1)}


def _darker(color: tuple) -> tuple:
    r, g, b, a = color
    return (0.6 * r, 0.6 * g, 0.6 * b, a)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of 2-D points, counter-clockwise."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


class Painter:
    """Draws parts on a 2-D axes (a plane of the world) or a 3-D axes."""

    def __init__(self, ax: Any, view: str, points_per_unit: float) -> None:
        self.ax, self.view, self.ppu = ax, view, points_per_unit

    def lw(self, width: float) -> float:
        return float(np.clip(width * self.ppu, 0.8, 6.0))

    def draw(self, part: Any, z: int) -> list:
        return self._draw3d(part) if self.view == '3d' else self._draw2d(part, z)

    def _draw2d(self, part: Any, z: int) -> list:
        from matplotlib.patches import Circle, Polygon
        i, j = PLANE[self.view]
        ax = self.ax
        if part.kind == 'line':
            return ax.plot(part.points[:, i], part.points[:, j], '-', color=part.color,
                           lw=self.lw(part.size[0]), zorder=z, solid_capstyle='round')
        if part.kind == 'points':
            return [ax.scatter(part.points[:, i], part.points[:, j], color=part.color,
                               s=max(4.0, (part.size[0] * self.ppu) ** 2), zorder=z)]
        if part.kind == 'sphere':
            patch = Circle((part.center[i], part.center[j]), part.size[0] / 2, fc=part.color,
                           ec=_darker(part.color), lw=0.8, zorder=z)
        else:
            hull = _hull(part.outline()[:, [i, j]])
            if len(hull) < 3:
                return ax.plot(hull[:, 0], hull[:, 1], color=part.color, zorder=z)
            patch = Polygon(hull, closed=True, fc=part.color, ec=_darker(part.color), lw=0.8,
                            zorder=z)
        ax.add_patch(patch)
        return [patch]

    def _draw3d(self, part: Any) -> list:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        ax = self.ax
        if part.kind == 'line':
            p = part.points
            return ax.plot(p[:, 0], p[:, 1], p[:, 2], '-', color=part.color,
                           lw=self.lw(part.size[0]))
        if part.kind in ('sphere', 'points'):
            p = part.points
            return ax.plot(p[:, 0], p[:, 1], p[:, 2], 'o', color=part.color,
                           mec=_darker(part.color), ms=max(3.0, part.size[0] * self.ppu))
        o = part.outline()
        if part.kind == 'box':    # corners ordered by (sx, sy, sz) in {-1, 1}^3
            faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4],
                     [1, 3, 7, 5]]
        else:                     # cylinder: rings 0..15 and 16..31
            faces = [[k, (k + 1) % 16, 16 + (k + 1) % 16, 16 + k] for k in range(16)]
            faces += [list(range(16)), list(range(16, 32))]
        coll = Poly3DCollection([o[f] for f in faces], facecolor=part.color,
                                edgecolor=_darker(part.color), linewidth=0.3)
        ax.add_collection3d(coll)
        return [coll]
