"""What to draw of each machine: parts in the world frame, from q and the parameters.

Geometry (numpy, and the model's Phi by CasADi; no ROS, no matplotlib): :class:`Machine` turns a coordinate
vector q into a fixed, ordered tuple of :class:`Part` (spheres, boxes, cylinders, line
strips, point lists) with sizes and colours. ``ul_inverse.ros.markers`` turns the parts
into a ``visualization_msgs/MarkerArray`` (RViz, Foxglove), ``ul_inverse.app.animate`` into
matplotlib frames. The same parts in the same order for every q of a system: a part's index
is its marker id.

The world frame (``world``, z up):

* cranes, two_mass, elastic_arm: the frame of doc/models.md as it is (x, y horizontal, z up).
  The elastic arm moves in the world x-z plane: its plane's x is world x, its plane's y
  (up, against gravity) is world z.
* ship and aircraft (NED earth axes x north, y east, z down in doc/models.md): ENU, as REP-103
  has it for world-fixed frames: world = (east, north, up) = (y, x, -z) of NED. A body's
  orientation in the world is ``NED_TO_WORLD @ R(phi, theta, psi)`` with ``R`` the
  3-2-1 rotation body (forward-right-down) -> NED of the aircraft model (``Rz(psi)`` for
  the ship); ``NED_TO_WORLD`` is a proper rotation (det +1).

The modules: ``parts`` (:class:`Part`, its constructors, colours and rotations),
``sketches`` (how each system is drawn: where the model places something, exactly there;
the rest a sketch with sizes chosen there); this one holds :class:`Machine`.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .parts import PATH, Part, line
from .sketches import DEFAULT_BOUNDS, SKETCHES, Context, generic_sketch, model_phi

PATH_WIDTH = 0.02           # line width of the desired path, as a share of the machine size


class Machine:
    """The drawing of one system: ``parts(q)`` in a fixed order, ``output_points(y)``.

    ``model``: a built-in model (``ul_inverse.core.models``); a model file's system gets
    a generic drawing (its first three outputs as a point). ``params``: parameter
    overrides or the complete values (``Problem.params``); missing ones take the defaults.
    ``bounds`` (2, 3): the world box the motion covers (rails, jib, ground are sized to
    cover it; default: a box of the usual demo moves). ``scale``: the ship and the aircraft
    are drawn this many times their size about their output point (for animations of
    paths that are long against the body); 1 for markers.
    """

    def __init__(self, model: Any, params: Mapping[str, Any] | None = None, *,
                 bounds: Any = None, scale: float = 1.0) -> None:
        if not (isinstance(scale, (int, float)) and scale > 0 and math.isfinite(scale)):
            raise ValueError(f'Machine: scale must be a positive number, got {scale!r}')
        self.model = model
        self.system = str(model.name)
        self.params = dict(model.parameter_values(dict(params or {}), where='viz'))
        self.sketch = SKETCHES.get(self.system) or generic_sketch()
        if bounds is None:
            bounds = DEFAULT_BOUNDS.get(self.system, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        b = np.asarray(bounds, dtype=float)
        if b.shape != (2, 3):
            raise ValueError(f'Machine: bounds must have shape (2, 3), got {b.shape}')
        self.context = Context(self.params, b, float(scale), model_phi(model, self.params))
        self._names: tuple[str, ...] | None = None

    @property
    def view(self) -> str:
        """'3d', or the world plane of a planar machine: 'xz' (side view), 'xy' (top view)."""
        return self.sketch.view

    @property
    def size(self) -> float:
        """A typical size of the machine [m] (link length, crane height, ship length)."""
        return float(self.sketch.size(self.params))

    def parts(self, q: Any, desired_path: Any = None) -> tuple[Part, ...]:
        """The parts at coordinates ``q`` (n,), then ``desired_path``: desired outputs
        (N, m), drawn as the line strip of their world points (no path, or one point:
        a strip of length zero at the current output point, so the set of parts stays)."""
        q = np.asarray(q, dtype=float).ravel()
        if q.shape != (self.model.n,):
            raise ValueError(f'Machine.parts: q must have {self.model.n} values '
                             f'({", ".join(self.model.q_names)}), got shape {q.shape}')
        parts = self.sketch.parts(self.context, q)
        parts.append(line('desired_path', self._path(q, desired_path),
                          PATH_WIDTH * self.size * self.context.scale / 2, PATH))
        names = tuple(p.name for p in parts)
        if self._names is None:
            self._names = names
        elif names != self._names:   # a sketch must not depend on q for its part list
            raise RuntimeError(f'viz: the parts of {self.system} changed: {names}')
        return tuple(parts)

    def output_points(self, y: Any) -> np.ndarray:
        """Outputs (N, m) (or (m,)) -> their world points (N, 3) (the payload, the arm's
        tip, P, the CG)."""
        y = np.atleast_2d(np.asarray(y, dtype=float))
        if y.shape[1] != len(self.model.output_names):
            raise ValueError(f'Machine.output_points: outputs must have '
                             f'{len(self.model.output_names)} columns '
                             f'({", ".join(self.model.output_names)}), got {y.shape}')
        return self.sketch.outputs(self.context, y)

    def outputs(self, q: Any) -> np.ndarray:
        """The outputs Phi(q) (m,): the model's own."""
        return self.context.phi(np.asarray(q, dtype=float).ravel())

    def outputs_of_rows(self, qs: Any) -> np.ndarray:
        """Phi of each row of ``qs`` (N, n) -> (N, m), in one call."""
        return self.context.phi(np.asarray(qs, dtype=float).reshape(-1, self.model.n))

    def _path(self, q: np.ndarray, desired_path: Any) -> np.ndarray:
        if desired_path is not None:
            pts = self.output_points(desired_path) if len(np.atleast_2d(desired_path)) else \
                np.zeros((0, 3))
            if len(pts) >= 2:
                return pts
        here = self.output_points(self.outputs(q))[0]
        return np.vstack([here, here])
