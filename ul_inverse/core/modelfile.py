"""Models defined in a YAML file: energies, forces and outputs as expressions.

The format (README, "Your own system")::

    coordinates: [cart, rope, swing]            # q; velocities are <name>_dot
    inputs: [push, winch]                        # u
    parameters: {mc: 130.0, mp: 70.0, g: 9.81}   # name: default, or name: {value: .., unit: ..}
    kinetic_energy: "mc*cart_dot**2/2 + ..."
    potential_energy: "-mp*g*rope*cos(swing)"
    dissipation: "..."                           # optional Rayleigh function of the velocities
    generalized_forces: {cart: "push", rope: "-winch/rd", swing: "0"}
    outputs: {px: "cart + rope*sin(swing)", pz: "-rope*cos(swing)"}
    # optional: name, description, start: {output: value} (a rest position of the outputs),
    #           nominal: {coordinate: expression of outputs/parameters} (a first guess of q),
    #           margins: [{name: .., expr: "..", meaning: ".."}]  (expr >= 0 required)

From it M = d2T/dq'2 and Q = dT/dq - (d2T/dq'dq) q' - dV/dq - dR/dq' + forces (Lagrange's
equations, ``model.lagrange``); everything else (C, xi, exact Jacobians, the compiled
kernel) comes from the same pipeline as the built-in models.

A model file is data. Expressions are parsed with Python's ``ast`` into a tree that is
walked, never evaluated: numbers, the declared names, + - * / ** and unary minus, and the
functions of FUNCTIONS. Anything else is refused with the line and the offending token.
"""
from __future__ import annotations

import ast
import math
import os
from dataclasses import dataclass
from typing import Any, Callable

import casadi as ca
import numpy as np
import yaml

from .files import InputError
from .model import Equations, Margin, Model, ModelError, Parameter, Symbols, lagrange

FUNCTIONS: dict[str, Callable[..., Any]] = {
    'sin': ca.sin, 'cos': ca.cos, 'tan': ca.tan, 'asin': ca.asin, 'acos': ca.acos,
    'atan': ca.atan, 'atan2': ca.atan2, 'sinh': ca.sinh, 'cosh': ca.cosh, 'tanh': ca.tanh,
    'exp': ca.exp, 'log': ca.log, 'sqrt': ca.sqrt, 'abs': ca.fabs, 'sign': ca.sign,
    'min': ca.fmin, 'max': ca.fmax,
}
ARITY = {'atan2': 2, 'min': 2, 'max': 2}
CONSTANTS = {'pi': math.pi, 'e': math.e}
BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
          ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
          ast.Pow: lambda a, b: a ** b}
KEYS = {'name', 'description', 'coordinates', 'inputs', 'parameters', 'kinetic_energy',
        'potential_energy', 'dissipation', 'generalized_forces', 'outputs', 'nominal',
        'margins', 'start'}
IDENT_OK = str.isidentifier


@dataclass(frozen=True)
class Text:
    """A scalar from the file with the line it stands on (1-based)."""
    value: Any
    line: int


def read_mapping(path: str, raw: bytes, what: str) -> tuple[dict, dict]:
    """The YAML mapping of a model file: (data with Text scalars, line of each key);
    ModelError with the line for binary data, bad YAML or a document that is not a
    mapping (``what``: the keys a user should see named)."""
    if b'\x00' in raw:
        raise ModelError(f'{path}: not a YAML model file (binary data)')
    try:
        node = yaml.compose(raw.decode('utf-8'), Loader=yaml.SafeLoader)
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'line {mark.line + 1}: ' if mark else ''
        raise ModelError(f'{path}: {where}not valid YAML') from None
    if not isinstance(node, yaml.MappingNode):
        raise ModelError(f'{path}: a model file is a YAML mapping ({what}, ...)')
    doc = _plain(node, path)
    lines = {k.value: k.start_mark.line + 1 for k, _ in node.value}
    return doc, lines


def _plain(node: yaml.Node, path: str) -> Any:
    """YAML node -> Python data with Text for every scalar (keeps line numbers); an empty
    value is None."""
    if isinstance(node, yaml.MappingNode):
        out = {}
        for k, v in node.value:
            key = _plain(k, path)
            key = key.value if isinstance(key, Text) else key
            if not isinstance(key, (str, int, float, bool)) or key is None:
                raise _fail(path, k.start_mark.line + 1, 'a key must be a plain name')
            out[key] = _plain(v, path)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_plain(v, path) for v in node.value]
    line = node.start_mark.line + 1
    if node.tag == 'tag:yaml.org,2002:str':
        return Text(node.value, line)
    try:
        return Text(yaml.safe_load(yaml.serialize(node)) if node.value != '' else None, line)
    except yaml.YAMLError:
        raise _fail(path, line, f'not a YAML value: {node.value!r}') from None


def check_counts(path: str, line_outputs: int, line_inputs: int, m_out: int, m: int,
                 coords: str, n: int, hint: str) -> None:
    """The method's class: as many outputs as inputs, fewer inputs than coordinates
    (``coords``: how the n coordinates are called there; ``hint``: what to do)."""
    if m_out != m:
        raise _fail(path, line_outputs, f'{m_out} outputs for {m} inputs: the servo-constraint '
                    'method needs as many outputs as inputs')
    if m >= n:
        raise _fail(path, line_inputs, f'{m} inputs for {coords}: not an underactuated system '
                    f'(m < n needed{hint})')


def _fail(path: str, line: int, message: str) -> ModelError:
    return ModelError(f'{path}: line {line}: {message}')


class ExpressionParser:
    """Turns one expression string into a CasADi expression over the allowed names."""

    def __init__(self, path: str, names: dict[str, Any]):
        self.path, self.names = path, names

    def parse(self, text: Text, what: str) -> Any:
        src = text.value
        if isinstance(src, bool) or src is None:
            raise _fail(self.path, text.line, f'{what}: expected an expression, got {src!r}')
        if isinstance(src, (int, float)):
            return ca.SX(float(src))
        if not isinstance(src, str):
            raise _fail(self.path, text.line, f'{what}: expected an expression string')
        if '^' in src:
            raise _fail(self.path, text.line, f"{what}: '^' is not a power here, write '**'")
        try:
            tree = ast.parse(src.strip(), mode='eval')
        except SyntaxError as exc:
            token = (exc.text or src)[max((exc.offset or 1) - 1, 0):][:12].strip() or src[:12]
            raise _fail(self.path, text.line, f'{what}: not an expression (at {token!r})') from None
        return self._walk(tree.body, text.line, what)

    def _walk(self, node: ast.AST, line: int, what: str) -> Any:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise _fail(self.path, line, f'{what}: only numbers may stand as constants, '
                            f'not {node.value!r}')
            return ca.SX(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in self.names:
                return self.names[node.id]
            if node.id in CONSTANTS:
                return ca.SX(CONSTANTS[node.id])
            raise _fail(self.path, line, f'{what}: undefined name {node.id!r}')
        if isinstance(node, ast.BinOp) and type(node.op) in BINARY:
            return BINARY[type(node.op)](self._walk(node.left, line, what),
                                         self._walk(node.right, line, what))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            inner = self._walk(node.operand, line, what)
            return -inner if isinstance(node.op, ast.USub) else inner
        if isinstance(node, ast.Call):
            func = node.func
            if not isinstance(func, ast.Name) or func.id not in FUNCTIONS:
                raise _fail(self.path, line, f'{what}: function {_token(func)!r} is not allowed '
                            f'(allowed: {", ".join(sorted(FUNCTIONS))})')
            if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
                raise _fail(self.path, line, f'{what}: {func.id}() takes plain arguments only')
            want = ARITY.get(func.id, 1)
            if len(node.args) != want:
                raise _fail(self.path, line, f'{what}: {func.id}() takes {want} argument(s), '
                            f'got {len(node.args)}')
            return FUNCTIONS[func.id](*(self._walk(a, line, what) for a in node.args))
        raise _fail(self.path, line, f'{what}: {_token(node)!r} is not allowed in an expression '
                    '(numbers, declared names, + - * / **, and the listed functions only)')


def _token(node: ast.AST) -> str:
    try:
        return ast.unparse(node)[:40]
    except Exception:   # pragma: no cover - unparse handles every node the parser makes
        return type(node).__name__


def _names_list(doc: dict, key: str, path: str, line: int) -> list[str]:
    items = doc.get(key)
    if not isinstance(items, list) or not items:
        raise _fail(path, line, f'{key!r} must be a non-empty list of names')
    names = []
    for it in items:
        name = it.value if isinstance(it, Text) else it
        if not isinstance(name, str) or not IDENT_OK(name) or name in FUNCTIONS or name in CONSTANTS:
            raise _fail(path, getattr(it, 'line', line), f'{key}: {name!r} is not a usable name')
        names.append(name)
    if len(set(names)) != len(names):
        raise _fail(path, line, f'{key}: a name appears twice')
    return names


def _parameters(doc: dict, path: str) -> list[Parameter]:
    raw = doc.get('parameters', {}) or {}
    if not isinstance(raw, dict):
        raise _fail(path, getattr(raw, 'line', 1), "'parameters' must be a mapping name: value")
    params = []
    for name, spec in raw.items():
        line = spec.line if isinstance(spec, Text) else 1
        if isinstance(spec, dict):
            value = spec.get('value')
            unit = spec.get('unit', Text('', line))
            line = value.line if isinstance(value, Text) else line
            value, unit = getattr(value, 'value', value), getattr(unit, 'value', unit)
        else:
            value, unit = spec.value, ''
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(float(value)):
            raise _fail(path, line, f'parameter {name!r}: the default must be a finite number, '
                        f'got {value!r}')
        if not isinstance(name, str) or not IDENT_OK(name):
            raise _fail(path, line, f'parameter name {name!r} is not usable')
        params.append(Parameter(name, float(value), str(unit or '')))
    return params


def load_model_file(path: str) -> Model:
    """The Model described by the YAML file at ``path`` (ModelError on any problem)."""
    from .urdf import is_urdf_model, load_urdf_model   # `urdf: PATH`: the URDF is the model
    if is_urdf_model(path):
        return load_urdf_model(path)
    try:
        with open(path, 'rb') as f:
            raw = f.read()
    except OSError as exc:
        raise InputError(f'{path}: cannot read model file ({exc.strerror or exc})') from exc
    doc, lines = read_mapping(path, raw, 'coordinates, inputs')
    coords, inputs, params, outputs = _declarations(path, doc, lines)
    equations = _equations_of(path, doc, lines, coords, inputs, outputs)
    nominal = _nominal_of(path, doc, coords, outputs)
    model = Model(name=str(getattr(doc.get('name'), 'value', None)
                           or os.path.splitext(os.path.basename(path))[0]),
                  q_names=tuple(coords), v_names=tuple(coords), u_names=tuple(inputs),
                  output_names=tuple(outputs), parameters=tuple(params), equations=equations,
                  nominal=nominal, description=str(getattr(doc.get('description'), 'value', '')),
                  rest_outputs=_start_of(path, doc, lines, outputs))
    # parse everything now, so that a broken file fails at load with its line
    s, _ = model.symbols()
    equations(s)
    nominal(model.parameter_values())
    return model


def _declarations(path: str, doc: dict, lines: dict) -> tuple[list, list, list, list]:
    """The coordinates, inputs, parameters and outputs the file declares, checked."""
    for key in doc:
        if key not in KEYS:
            raise _fail(path, lines.get(key, 1), f'unknown key {key!r} (known: {", ".join(sorted(KEYS))})')
    for key in ('coordinates', 'inputs', 'kinetic_energy', 'potential_energy',
                'generalized_forces', 'outputs'):
        if key not in doc:
            raise ModelError(f'{path}: missing key {key!r}')
    coords = _names_list(doc, 'coordinates', path, lines['coordinates'])
    inputs = _names_list(doc, 'inputs', path, lines['inputs'])
    params = _parameters(doc, path)
    for k in ('generalized_forces', 'outputs'):
        if not isinstance(doc[k], dict):
            raise _fail(path, lines[k], f'{k!r} must be a mapping')
    outputs = list(doc['outputs'])
    forces = doc['generalized_forces']
    check_counts(path, lines['outputs'], lines['inputs'], len(outputs), len(inputs),
                 f'{len(coords)} coordinates', len(coords), '')
    for name in forces:
        if name not in coords:
            raise _fail(path, forces[name].line, f'generalized_forces: {name!r} is not a coordinate')
    all_names = coords + [c + '_dot' for c in coords] + inputs + [p.name for p in params] + outputs
    if len(set(all_names)) != len(all_names):
        dup = next(n for n in all_names if all_names.count(n) > 1)
        raise ModelError(f'{path}: the name {dup!r} is declared twice')
    return coords, inputs, params, outputs


def _equations_of(path: str, doc: dict, lines: dict, coords: list, inputs: list,
                  outputs: list) -> Callable[[Symbols], Equations]:
    """The model's equations function: Lagrange's equations of the file's energies and forces.

    Velocity-dependent generalized forces are allowed (explicit damping); an output may depend
    on the coordinates only, and some input must appear in the forces.
    """
    forces = doc['generalized_forces']

    def equations(s: Symbols) -> Equations:
        table = {c: s.q[i] for i, c in enumerate(coords)}
        table.update({c + '_dot': s.v[i] for i, c in enumerate(coords)})
        table.update({u: s.u[j] for j, u in enumerate(inputs)})
        table.update({p: s.p[p] for p in s.p})
        parser = ExpressionParser(path, table)
        T = parser.parse(doc['kinetic_energy'], 'kinetic_energy')
        V = parser.parse(doc['potential_energy'], 'potential_energy')
        R = parser.parse(doc['dissipation'], 'dissipation') if 'dissipation' in doc else 0
        F = ca.vertcat(*[parser.parse(forces[c], f'generalized_forces.{c}') if c in forces
                         else ca.SX(0) for c in coords])
        Phi = []
        for o in outputs:
            expr = parser.parse(doc['outputs'][o], f'outputs.{o}')
            if not ca.depends_on(expr, s.q):
                raise _fail(path, doc['outputs'][o].line, f'output {o!r} depends on no coordinate')
            if ca.depends_on(expr, ca.vertcat(s.v, s.u)):
                raise _fail(path, doc['outputs'][o].line,
                            f'output {o!r} may depend on the coordinates only')
            Phi.append(expr)
        if not ca.depends_on(ca.vertcat(F), s.u):
            raise _fail(path, lines['generalized_forces'], 'no input appears in the generalized forces')
        M, Q = lagrange(s.q, s.v, T, V, F, R)
        with_accelerations = {**table, **{f'{c}_ddot': s.a[k] for k, c in enumerate(coords)}}
        margins = tuple(
            Margin(str(getattr(mg.get('name'), 'value', f'margin{i}')),
                   ExpressionParser(path, with_accelerations).parse(mg['expr'], f'margins[{i}].expr'),
                   str(getattr(mg.get('meaning'), 'value', 'feasibility margin violated')))
            for i, mg in enumerate(doc.get('margins') or []))
        return Equations(M=M, Q=Q, Phi=ca.vertcat(*Phi), margins=margins)
    return equations


def _nominal_of(path: str, doc: dict, coords: list, outputs: list) -> Callable:
    """The model's nominal-configuration function, from the file's ``nominal`` mapping."""
    def nominal(p, y0=None, yd=None):
        spec_nom = doc.get('nominal') or {}
        q = np.zeros(len(coords))
        if not spec_nom:
            return q
        syms = {o: ca.SX.sym(o) for o in outputs}
        syms.update({k: ca.SX(v) for k, v in p.items()})
        parser = ExpressionParser(path, syms)
        for c, text in spec_nom.items():
            if c not in coords:
                raise _fail(path, text.line, f'nominal: {c!r} is not a coordinate')
            expr = parser.parse(text, f'nominal.{c}')
            f = ca.Function('nom', [ca.vertcat(*syms_list(syms, outputs))], [expr])
            q[coords.index(c)] = float(f(np.zeros(len(outputs)) if y0 is None else y0))
        return q
    return nominal


def _start_of(path: str, doc: dict, lines: dict, outputs: list) -> tuple[float, ...] | None:
    """The file's ``start`` outputs (where the machine rests), or None when it gives none."""
    start = doc.get('start')
    if start is None:
        return None
    if not isinstance(start, dict) or set(start) != set(outputs):
        raise _fail(path, lines['start'], f"'start' must give a number for each output ({', '.join(outputs)})")
    rest = []
    for o in outputs:
        val = start[o].value
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise _fail(path, start[o].line, f'start.{o}: expected a finite number, got {val!r}')
        rest.append(float(val))
    return tuple(rest)


def syms_list(syms: dict, outputs: list[str]) -> list:
    return [syms[o] for o in outputs]
