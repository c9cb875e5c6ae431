"""The model contract: what a system must provide for the servo-constraint solver.

A model is data plus one function. The data: the names of the coordinates q (n), the
velocities v (n), the inputs u (m) and the outputs (m), and the parameters with defaults and
units. The function, ``equations(s)``, receives CasADi symbols and returns, as CasADi SX
expressions (Blajer & Kolodziejczyk 2008, eqs. 3.1-3.2, with the input sign of doc/models.md):

    ======  =============  =======================================================
    name    shape          meaning
    ======  =============  =======================================================
    M       (n, n)         generalized mass matrix M(q), need not be symmetric
    Q       (n, 1)         all generalized forces Q(q, v, u), inputs included
    Phi     (m, 1)         servo-constraint outputs Phi(q); the motion is Phi = gamma(t)
    A       (n, n) | None  kinematics q' = A(q) v; None means A = I
    margins tuple          feasibility: Margin(name, expr >= 0 required, meaning)
    ======  =============  =======================================================

The margins may use ``s.a`` (the accelerations v' = M^-1 Q consistent with u) besides q, v, u.
Everything the solver needs (C = Phi_q A, xi, B = dQ/du, exact Jacobians, compiled code)
is derived from these expressions by ``ul_inverse.core.symbolic``: nothing is derived by
hand and nothing in the solver is specific to one system.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import casadi as ca
import numpy as np


class ModelError(ValueError):
    """A model or its parameters are not usable (unknown name, bad value, bad shape)."""


@dataclass(frozen=True)
class Parameter:
    """One model parameter: ``default`` is a float, or a tuple for a list parameter;
    ``positive``: only values > 0 make physical sense (a mass, a length, a stiffness)."""
    name: str
    default: float | tuple[float, ...] | None
    unit: str = ''
    doc: str = ''
    positive: bool = False

    @property
    def size(self) -> int:
        return len(self.default) if isinstance(self.default, tuple) else 1


@dataclass(frozen=True)
class Margin:
    """A feasibility condition ``expr >= 0``; ``meaning`` says what a violation means."""
    name: str
    expr: Any
    meaning: str


@dataclass(frozen=True)
class MotionMargin:
    """A condition on the desired motion alone: ``value(y, y', y'', p) > 0`` at every time
    (arrays of N rows in the output order; ``p`` the parameter values by name; returns
    (N,)). The solver checks it on the motion's grid before it solves: where it fails no
    solution exists, whatever the solver meets on the way there (Newton's failure as a
    crane's rope turns horizontal). ``meaning`` says what a violation means;
    ``uses_velocity``: whether ``value`` reads y' (else it gets None: not evaluated)."""
    name: str
    value: Callable[..., np.ndarray]
    meaning: str
    uses_velocity: bool = False


@dataclass(frozen=True)
class Symbols:
    """The CasADi symbols handed to ``Model.equations``."""
    q: Any
    v: Any
    u: Any
    a: Any
    p: Mapping[str, Any]


@dataclass(frozen=True)
class Equations:
    M: Any
    Q: Any
    Phi: Any
    A: Any = None
    margins: tuple[Margin, ...] = ()


@dataclass(frozen=True)
class Model:
    """A system: names, parameters and the function that writes its equations.

    ``nominal(p, y0, yd)``: a guess of q (n,) for outputs y0 moving at yd (None: at rest;
    the ship and the aircraft head along it), used only to start the consistent-start
    solve. ``derive(p)``: fills in parameters whose default
    depends on others (the ship's output point) and returns the completed dict.
    ``structural``: parameters that select a variant and are not in the parameter vector
    (the elastic arm's ``links``). ``rest_outputs``: outputs of a typical rest position.
    ``steady_motion``: (outputs, output velocities) of a typical steady straight motion,
    for vehicles (where the loop's nodes start by default: the ship under way, the aircraft,
    which cannot rest). ``plant_params``: parameter values the plant simulator uses unless
    told otherwise, where it differs from the inverse model (the aircraft's
    ``control_forces``). ``motion_margins``: conditions on the desired outputs alone
    (``MotionMargin``), checked before solving.
    A parameter whose default is a bool is a switch (true/false or 1/0; 1.0/0.0 in the
    parameter vector).
    """
    name: str
    q_names: tuple[str, ...]
    v_names: tuple[str, ...]
    u_names: tuple[str, ...]
    output_names: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    equations: Callable[[Symbols], Equations]
    nominal: Callable[[Mapping[str, Any], Any, Any], np.ndarray] | None = None
    derive: Callable[[dict[str, Any]], dict[str, Any]] | None = None
    structural: Mapping[str, Any] = field(default_factory=dict)
    description: str = ''
    rest_outputs: tuple[float, ...] | None = None   # outputs of a typical rest (analyze, nodes)
    steady_motion: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # (y, y')
    plant_params: Mapping[str, Any] = field(default_factory=dict)   # the plant's defaults
    motion_margins: tuple[MotionMargin, ...] = ()   # conditions on the motion alone

    @property
    def n(self) -> int:
        return len(self.q_names)

    @property
    def m(self) -> int:
        return len(self.u_names)

    def parameter_values(self, overrides: Mapping[str, Any] | None = None, *,
                         where: str = 'parameters') -> dict[str, Any]:
        """Defaults updated with ``overrides``; unknown names and bad values raise ModelError."""
        known = {p.name: p for p in self.parameters}
        values: dict[str, Any] = {p.name: p.default for p in self.parameters}
        for key, value in (overrides or {}).items():
            if key in self.structural:
                if value != self.structural[key]:
                    raise ModelError(f'{where}: {key}={value!r} selects another model variant '
                                     f'than the one built ({key}={self.structural[key]!r})')
                continue
            if key not in known:
                raise ModelError(f'{where}: unknown parameter {key!r} for {self.name} '
                                 f'(known: {", ".join(sorted(known) + sorted(self.structural))})')
            values[key] = _check_value(known[key], value, where)
        if self.derive is not None:
            values = self.derive(values)
        for p in self.parameters:
            if values[p.name] is None:
                raise ModelError(f'{where}: parameter {p.name!r} of {self.name} has no value')
        return values

    def parameter_vector(self, values: Mapping[str, Any]) -> np.ndarray:
        flat: list[float] = []
        for p in self.parameters:
            val = values[p.name]
            flat.extend(val if isinstance(val, (tuple, list)) else [val])
        return np.asarray(flat, dtype=float)

    def symbols(self) -> tuple[Symbols, Any]:
        """The symbols and the flat parameter symbol vector, in ``parameters`` order."""
        q = ca.SX.sym('q', self.n)
        v = ca.SX.sym('v', self.n)
        u = ca.SX.sym('u', self.m)
        a = ca.SX.sym('a', self.n)
        pieces, named = [], {}
        for p in self.parameters:
            sym = ca.SX.sym(p.name, p.size)
            pieces.append(sym)
            named[p.name] = sym if p.size > 1 else sym[0]
        pvec = ca.vertcat(*pieces) if pieces else ca.SX(0, 1)
        return Symbols(q=q, v=v, u=u, a=a, p=named), pvec


def _check_value(param: Parameter, value: Any, where: str) -> Any:
    if param.size > 1 or isinstance(param.default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != param.size:
            raise ModelError(f'{where}: parameter {param.name!r} must be a list of '
                             f'{param.size} numbers, got {value!r}')
        return tuple(_positive(param, _finite(param.name, x, where), where) for x in value)
    if value is None and param.default is None:
        return None
    if isinstance(param.default, bool):     # a switch: true/false or 1/0, stored as 1.0/0.0
        if isinstance(value, (bool, int, float)) and value in (0, 1):
            return float(value)
        raise ModelError(f'{where}: parameter {param.name!r} must be true or false (or 1 '
                         f'or 0), got {value!r}')
    return _positive(param, _finite(param.name, value, where), where)


def _positive(param: Parameter, value: float, where: str) -> float:
    if param.positive and not value > 0:
        what = f' ({param.doc}, {param.unit})' if param.doc and param.unit else ''
        raise ModelError(f'{where}: parameter {param.name!r}{what} must be > 0, got {value:g}')
    return value


# the largest |value| of a model parameter taken: the models' values are up to ~1e12 (a
# large ship's yaw inertia, kg m^2); far beyond, the products in the equations lose the
# answer to rounding (two_mass with k = 1e50 N/m: F = 1.1e9 N where it is 1.6 N, reported
# as a success, after scipy's overflow warnings; k <= 1e20 exact)
PARAM_MAX = 1e15


def _finite(name: str, value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f'{where}: parameter {name!r} must be a number, got {value!r}')
    if not math.isfinite(float(value)):
        raise ModelError(f'{where}: parameter {name!r} must be finite, got {value!r}')
    if abs(float(value)) > PARAM_MAX:
        raise ModelError(f'{where}: parameter {name!r} is {float(value):g}, beyond +-'
                         f'{PARAM_MAX:g} (double precision cannot hold the equations there)')
    return float(value)


def lagrange(q: Any, v: Any, T: Any, V: Any, forces: Any, rayleigh: Any = 0) -> tuple[Any, Any]:
    """M and Q of d/dt dT/dq' - dT/dq + dV/dq + dR/dq' = forces (A = I, v = q').

    M = d2T/dv2;  Q = dT/dq - (d2T/dv dq) v - dV/dq - dR/dv + forces.
    """
    dT_dv = ca.gradient(T, v)
    M = ca.jacobian(dT_dv, v)
    Q = (ca.gradient(T, q) - ca.mtimes(ca.jacobian(dT_dv, q), v) - ca.gradient(V, q)
         - ca.gradient(rayleigh, v) + forces)
    return M, Q


def names(*items: str) -> tuple[str, ...]:
    return tuple(items)


def vec(items: Sequence[Any]) -> Any:
    return ca.vertcat(*items)
