"""What a machine can give: limits of its inputs, of their rates, and safety on its margins.

A ``Limits`` is data, the same whether it comes from a limits file (``config/limits/
<system>.yaml``, ``--limits FILE``), a mapping in a parameter or model file, or flat node
parameters (``limits.F1: [-250.0, 250.0]``):

    limits:      {INPUT: [min, max]}           # u_min <= u <= u_max
    rate_limits: {INPUT: max}                  # |du/dt| <= max
    margins:     {MARGIN: {min: X, fraction: F}}
                 # the model's feasibility margin g (g >= 0 required) must stay
                 # >= max(X, F * g_static), g_static its value in the quasi-static state at the
                 # same point of the path (at rest; for a vehicle in steady motion there): e.g.
                 # rope_tension: {fraction: 0.1} keeps the tension above 10 % of m g; a
                 # margin may also be named as a ROS parameter can be (``margin_key``:
                 # delta_max_delta for the ship's 'delta_max - |delta|')
    retime:      {rate_outputs: [OUTPUT, ...]} # outputs retimed through their velocity
                 # (vehicles: the speed along the track is kept; see retime.py)

Every problem with the data raises ``InputError`` with one line that names the file (or
``where``) and the problem. ``evaluate`` checks a solved ``Result`` against the limits (the
inputs on ``Result.u``, the rates by differences, the margins from the solution rows with the
accelerations ``Result.a``); ``clip_inputs`` and ``clip_rates`` are the saturation a plant
applies.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .files import InputError, load_yaml, read_text
from .model import Model

LIMITS_DIR = 'limits'    # config/limits/<system>.yaml: the shipped defaults
ACTIVE_SLACK = 0.03      # a limit whose slack is below this share of its scale is "active"
KEYS = ('system', 'limits', 'rate_limits', 'margins', 'retime')
MARGIN_KEYS = ('min', 'fraction', 'reason', 'source')


@dataclass(frozen=True)
class MarginLimit:
    """Safety on a model margin g: g >= max(minimum, fraction * g_static) is required."""
    name: str
    minimum: float = 0.0
    fraction: float = 0.0


@dataclass(frozen=True)
class Limits:
    """Input ranges, rate limits, margin safety and the retiming of vehicles' outputs."""
    system: str
    inputs: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    rates: Mapping[str, float] = field(default_factory=dict)
    margins: Mapping[str, MarginLimit] = field(default_factory=dict)
    rate_outputs: tuple[str, ...] = ()
    where: str = 'limits'

    @property
    def needs_static(self) -> bool:
        """Whether a bound depends on the quasi-static state along the path."""
        return any(mg.fraction > 0 for mg in self.margins.values())


@dataclass(frozen=True)
class Constraint:
    """One limit at its tightest along a solved motion. ``slack`` is in the limit's units
    (negative: violated), ``share`` the slack over the limit's scale."""
    kind: str          # 'input', 'rate', 'margin' or 'solver'
    name: str
    t: float
    value: float
    bound: float
    slack: float
    share: float

    def describe(self) -> str:
        """One phrase: which limit, its value, the bound and when."""
        if self.kind == 'solver':
            return f'{self.name} (t = {self.t:.4g} s)'
        at = f'at t = {self.t:.4g} s'
        if self.kind == 'input':
            return f'input {self.name} = {self.value:.5g} (limit {self.bound:.5g}) {at}'
        if self.kind == 'rate':
            return (f'rate of {self.name} = {self.value:.5g}/s (limit {self.bound:.5g}/s) '
                    f'{at}')
        return f'margin {self.name} = {self.value:.5g} (required >= {self.bound:.5g}) {at}'


@dataclass(frozen=True)
class Evaluation:
    """A solved motion against the limits: every constraint at its tightest, worst first."""
    feasible: bool
    constraints: tuple[Constraint, ...]
    message: str = ''

    @property
    def worst(self) -> Constraint | None:
        return self.constraints[0] if self.constraints else None

    def active(self, share: float = ACTIVE_SLACK) -> tuple[Constraint, ...]:
        """The limits within ``share`` of their scale (the worst one at least)."""
        near = tuple(c for c in self.constraints if c.share <= share)
        return near or self.constraints[:1]


# --- reading ---------------------------------------------------------------------------

def limits_path(system: str) -> str:
    """The shipped defaults of a built-in system: config/limits/<system>.yaml."""
    from ..paths import config_dir
    return os.path.join(str(config_dir()), LIMITS_DIR, f'{system}.yaml')


def default_limits(model: Model) -> Limits:
    """The shipped defaults for the model (elastic_arm_1link.yaml for the one-link arm; no
    limits for a model without a file)."""
    from ..paths import example_name
    path = limits_path(example_name(model))
    if not os.path.exists(path):
        return Limits(system=model.name, where='no limits file')
    return load_limits(path, model)


def load_limits(path: str, model: Model) -> Limits:
    """A limits file (or a parameter/model file holding the same keys, plain or under
    ``node: {ros__parameters: ...}``) for ``model``; InputError naming the file."""
    doc = load_yaml(path, read_text(path))
    return limits_from_mapping(_unwrap_ros(doc, path), model, path)


def _unwrap_ros(doc: Any, where: str) -> Mapping[str, Any]:
    if doc is None:
        return {}
    if not isinstance(doc, Mapping):
        raise InputError(f'{where}: expected a mapping (limits, rate_limits, margins)')
    if doc and all(isinstance(v, Mapping) and 'ros__parameters' in v for v in doc.values()):
        merged: dict[str, Any] = {}
        for v in doc.values():
            merged.update(v['ros__parameters'] or {})
        # a node's parameter file: the limits' keys only (the rest is the node's)
        return nest_dotted({k: v for k, v in merged.items() if str(k).split('.')[0] in KEYS})
    return doc


def nest_dotted(flat: Mapping[str, Any]) -> dict[str, Any]:
    """{'limits.F1': [..], 'margins.rope_tension.fraction': 0.1} -> nested mappings."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        parts = str(key).split('.')
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise InputError(f'parameters: {key!r} conflicts with a value of {p!r}')
        node[parts[-1]] = value
    return out


def limits_from_parameters(params: Mapping[str, Any], model: Model,
                           where: str = 'parameters') -> Limits:
    """From flat node parameters (``limits.F1``, ``rate_limits.F1``,
    ``margins.rope_tension.fraction``, ``retime.rate_outputs``); other keys are ignored."""
    nested = nest_dotted({k: v for k, v in params.items()
                          if str(k).split('.')[0] in KEYS[1:]})
    return limits_from_mapping(nested, model, where)


def limits_from_mapping(doc: Mapping[str, Any], model: Model, where: str = 'limits') -> Limits:
    """Limits for ``model`` from a mapping with the keys of the module docstring. Keys other
    than those are refused when the mapping is a limits document; a parameter or model
    file passes only the part it holds (``{k: doc[k] for k in KEYS if k in doc}``)."""
    unknown = [k for k in doc if k not in KEYS]
    if unknown:
        raise InputError(f'{where}: unknown key {unknown[0]!r} (known: {", ".join(KEYS)})')
    system = doc.get('system')
    if system is not None and str(system) != model.name:
        raise InputError(f'{where}: limits for {system!r}, not for {model.name}')
    inputs = {name: _range(where, name, value)
              for name, value in _section(doc, 'limits', where, model.u_names, 'input').items()}
    rates = {name: _positive(where, f'rate_limits.{name}', value)
             for name, value in _section(doc, 'rate_limits', where, model.u_names,
                                         'input').items()}
    names = tuple(mg.name for mg in _model_margins(model))
    section = _section(_margin_names(doc, names), 'margins', where, names, 'margin')
    margins = {name: _margin(where, name, value) for name, value in section.items()}
    retime = doc.get('retime') or {}
    if not isinstance(retime, Mapping) or any(k != 'rate_outputs' for k in retime):
        raise InputError(f'{where}: retime: expected {{rate_outputs: [OUTPUT, ...]}}')
    outs = retime.get('rate_outputs') or []
    if not isinstance(outs, (list, tuple)) or not all(isinstance(o, str) for o in outs):
        raise InputError(f'{where}: retime.rate_outputs must be a list of output names')
    bad = [o for o in outs if o not in model.output_names]
    if bad:
        raise InputError(f'{where}: retime.rate_outputs: unknown output {bad[0]!r} for '
                         f'{model.name} (outputs: {", ".join(model.output_names)})')
    return Limits(system=model.name, inputs=inputs, rates=rates, margins=margins,
                  rate_outputs=tuple(outs), where=where)


def margin_key(name: str) -> str:
    """A margin's name as a ROS parameter name can hold it ('delta_max - |delta|' ->
    'delta_max_delta'); either form is accepted."""
    return re.sub(r'[^0-9A-Za-z]+', '_', name).strip('_')


def _margin_names(doc: Mapping[str, Any], names: Sequence[str]) -> Mapping[str, Any]:
    """doc with the margins named by ``margin_key`` renamed to the model's names."""
    sec = doc.get('margins')
    if not isinstance(sec, Mapping):
        return doc
    alias = {margin_key(n): n for n in names}
    return dict(doc, margins={alias.get(str(k), k): v for k, v in sec.items()})


def _model_margins(model: Model):
    from .symbolic import symbolic
    return symbolic(model).margins


def _section(doc: Mapping[str, Any], key: str, where: str, known: Sequence[str],
             what: str) -> Mapping[str, Any]:
    sec = doc.get(key) or {}
    if not isinstance(sec, Mapping):
        raise InputError(f'{where}: {key} must be a mapping {what}: value')
    for name in sec:
        if name not in known:
            listing = ', '.join(known) if known else 'none'
            raise InputError(f'{where}: {key}: unknown {what} {name!r} (this system has: '
                             f'{listing})')
    return sec


def _number(where: str, what: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)):
        raise InputError(f'{where}: {what} must be a finite number, got {value!r}')
    return float(value)


def _range(where: str, name: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(f'{where}: limits.{name} must be [min, max], got {value!r}')
    lo, hi = (_number(where, f'limits.{name}', v) for v in value)
    if not lo < hi:
        raise InputError(f'{where}: limits.{name}: min {lo:g} is not below max {hi:g}')
    return lo, hi


def _positive(where: str, what: str, value: Any) -> float:
    x = _number(where, what, value)
    if not x > 0:
        raise InputError(f'{where}: {what} must be positive, got {value!r}')
    return x


def _margin(where: str, name: str, value: Any) -> MarginLimit:
    if not isinstance(value, Mapping) or any(k not in MARGIN_KEYS for k in value):
        raise InputError(f'{where}: margins.{name} must be a mapping with min and/or fraction')
    minimum = _number(where, f'margins.{name}.min', value.get('min', 0.0))
    fraction = _number(where, f'margins.{name}.fraction', value.get('fraction', 0.0))
    if not 0.0 <= fraction < 1.0:
        raise InputError(f'{where}: margins.{name}.fraction must be in [0, 1), got {fraction:g}')
    return MarginLimit(name=name, minimum=minimum, fraction=fraction)


# --- checking a solved motion ----------------------------------------------------------

def margin_values(problem, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                  a: np.ndarray) -> np.ndarray:
    """(N, number of margins): the model's margins at rows of states, inputs and the
    accelerations a (``Result.a``)."""
    sym = problem.sym
    if not sym.margins or len(q) == 0:
        return np.zeros((len(q), 0))
    out = sym.f_margins(q.T, v.T, u.T, a.T, problem.p)     # CasADi maps over the columns
    return np.array(out.full(), dtype=float).T


def margin_bounds(limits: Limits, names: Sequence[str],
                  static: np.ndarray | None) -> np.ndarray:
    """(N, margins) or (1, margins): the required floor of each margin; ``static`` the
    margins' quasi-static values at the same rows (needed where a fraction is given)."""
    n = len(names)
    rows = 1 if static is None else len(static)
    out = np.zeros((rows, n))
    for j, name in enumerate(names):
        mg = limits.margins.get(name)
        if mg is None:
            continue
        out[:, j] = mg.minimum
        if mg.fraction > 0:
            if static is None:
                raise ValueError(f'{limits.where}: margins.{name}.fraction needs the '
                                 'quasi-static margins along the motion')
            out[:, j] = np.maximum(out[:, j], mg.fraction * static[:, j])
    return out


def evaluate(problem, result, limits: Limits, *,
             static: Callable[[np.ndarray], np.ndarray] | None = None,
             tighten: float = 0.0) -> Evaluation:
    """The solved ``result`` against ``limits``. ``static(t)`` gives the margins'
    quasi-static values (N, margins) at the result's times (for ``fraction`` bounds);
    ``tighten`` narrows every limit by that share of its scale (a search's reserve).
    A solve that did not succeed is infeasible, its message the reason."""
    model = problem.model
    if not result.success:
        t = result.t_fail if result.t_fail is not None else float('nan')
        c = Constraint('solver', result.message, t, float('nan'), float('nan'), -1.0, -1.0)
        return Evaluation(False, (c,), result.message)
    cons = _input_constraints(model, result, limits, tighten)
    cons += _rate_constraints(model, result, limits, tighten)
    cons += _margin_constraints(problem, result, limits, static, tighten)
    cons.sort(key=lambda c: c.share)
    feasible = all(c.slack >= 0 for c in cons)
    msg = '' if feasible else f'beyond its limit: {cons[0].describe()}'
    return Evaluation(feasible, tuple(cons), msg)


def _input_constraints(model: Model, result, limits: Limits, tighten: float) -> list:
    out = []
    for name, (lo, hi) in limits.inputs.items():
        j = model.u_names.index(name)
        u = result.u[:, j]
        span = hi - lo
        lo_t, hi_t = lo + tighten * span, hi - tighten * span
        i_lo, i_hi = int(np.argmin(u)), int(np.argmax(u))
        below, above = u[i_lo] - lo_t, hi_t - u[i_hi]
        if below < above:
            out.append(Constraint('input', name, float(result.t[i_lo]), float(u[i_lo]), lo,
                                  float(below), float(below / span)))
        else:
            out.append(Constraint('input', name, float(result.t[i_hi]), float(u[i_hi]), hi,
                                  float(above), float(above / span)))
    return out


def _rate_constraints(model: Model, result, limits: Limits, tighten: float) -> list:
    out = []
    if len(result.t) < 2:
        return out
    dt = np.diff(result.t)
    for name, rmax in limits.rates.items():
        j = model.u_names.index(name)
        rate = np.abs(np.diff(result.u[:, j]) / dt)
        i = int(np.argmax(rate))
        slack = rmax * (1 - tighten) - rate[i]
        t_mid = 0.5 * float(result.t[i] + result.t[i + 1])
        out.append(Constraint('rate', name, t_mid, float(rate[i]), rmax, float(slack),
                              float(slack / rmax)))
    return out


def _margin_constraints(problem, result, limits: Limits, static, tighten: float) -> list:
    names = [mg.name for mg in problem.sym.margins]
    if not names:
        return []
    g = margin_values(problem, result.q, result.v, result.u, result.a)
    ref = static(result.t) if static is not None and limits.needs_static else None
    bound = margin_bounds(limits, names, ref)
    scale = np.maximum(np.abs(ref) if ref is not None else np.zeros_like(g), np.abs(bound))
    scale = np.where(scale > 0, scale, np.max(np.abs(g), axis=0, keepdims=True) + 1e-300)
    slack = g - bound - tighten * scale
    share = slack / scale
    out = []
    for j, name in enumerate(names):
        i = int(np.argmin(share[:, j]))
        b = float(bound[min(i, len(bound) - 1), j])
        out.append(Constraint('margin', name, float(result.t[i]), float(g[i, j]), b,
                              float(slack[i, j]), float(share[i, j])))
    return out


# --- saturation (for a plant) ------------------------------------------------------------

def clip_inputs(limits: Limits, model: Model, u: np.ndarray) -> np.ndarray:
    """u (m,) or (N, m) clipped to the input limits."""
    u = np.array(u, dtype=float)
    for name, (lo, hi) in limits.inputs.items():
        j = model.u_names.index(name)
        u[..., j] = np.clip(u[..., j], lo, hi)
    return u


def clip_rates(limits: Limits, model: Model, u_prev: np.ndarray, u: np.ndarray,
               dt: float) -> np.ndarray:
    """u (m,) moved towards from u_prev by at most rate * dt per input, then clipped."""
    u = np.array(u, dtype=float)
    for name, rmax in limits.rates.items():
        j = model.u_names.index(name)
        step = rmax * dt
        u[j] = min(max(u[j], u_prev[j] - step), u_prev[j] + step)
    return clip_inputs(limits, model, u)
