"""ROS parameters of the loop's nodes: declared with descriptors, read back as plain values.

Every parameter is declared typed and with a value (so ``ros2 param dump`` and ``ros2 param
get`` work; an empty list is an empty double array, never "not set"), and read-only: the
nodes take their parameters at start and do not re-read them, so a change at run time is
refused with the reason ("Trying to set a read-only parameter") instead of being silently
ignored. This holds for the model's parameters too: the feedforward's plan and the
plant's simulation are built with them, and a model changed in the middle of a goal would
need the plan re-solved and re-checked; restart the node with ``-p name:=value`` instead.

The node settings come from their tables (``ul_inverse.loop.settings``); the model's own
parameters are declared from ``model.parameters`` with their units in the description,
typed after their defaults (a float, a list of floats, a switch; an optional one, such as
the ship's x_P, with the value the model derives). An integer given where a float is meant
(``-p k:=100``) is taken as that float; anything else of the wrong type is refused at start
with one line naming the parameter.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)

from ..core.model import Model
from ..core.models import SYSTEMS, get_model

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
_ARRAYS = {float: ParameterType.PARAMETER_DOUBLE_ARRAY,
           str: ParameterType.PARAMETER_STRING_ARRAY,
           int: ParameterType.PARAMETER_INTEGER_ARRAY}
_TYPE_WORDS = {ParameterType.PARAMETER_BOOL: 'true or false',
               ParameterType.PARAMETER_INTEGER: 'an integer',
               ParameterType.PARAMETER_DOUBLE: 'a number',
               ParameterType.PARAMETER_STRING: 'a string',
               ParameterType.PARAMETER_DOUBLE_ARRAY: 'a list of numbers',
               ParameterType.PARAMETER_STRING_ARRAY: 'a list of strings',
               ParameterType.PARAMETER_INTEGER_ARRAY: 'a list of integers'}
READ_ONLY_NOTE = 'read-only: set at start (-p or --params-file); the node does not re-read it'


class ParameterError(ValueError):
    """A parameter given with the wrong type (the message names it)."""


def _given(node, name: str):
    """The value given for ``name`` (-p, --params-file, parameter_overrides), or None."""
    p = node._parameter_overrides.get(name)    # rclpy keeps no public accessor for these
    return None if p is None else p.value


def _coerced(name: str, value: Any, ptype: int) -> Any:
    """``value`` as ``ptype`` (an integer where a float is meant, 0/1 for a switch, an
    empty list of any type), else ParameterError naming the parameter."""
    def number(x):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise TypeError
        return float(x)
    try:
        if ptype == ParameterType.PARAMETER_DOUBLE:
            return number(value)
        if ptype == ParameterType.PARAMETER_DOUBLE_ARRAY:
            if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
                raise TypeError
            return [number(x) for x in value]
        if ptype == ParameterType.PARAMETER_BOOL:
            if isinstance(value, bool):
                return value
            if isinstance(value, (int, float)) and value in (0, 1):
                return bool(value)
            raise TypeError
        if ptype == ParameterType.PARAMETER_INTEGER:
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError
            return value
        if ptype == ParameterType.PARAMETER_STRING:
            if not isinstance(value, str):
                raise TypeError
            return value
        if ptype in (ParameterType.PARAMETER_STRING_ARRAY,
                     ParameterType.PARAMETER_INTEGER_ARRAY):
            return list(value)
    except TypeError:
        shown = list(value) if hasattr(value, 'tolist') or isinstance(value, tuple) else value
        raise ParameterError(f'parameter {name} must be {_TYPE_WORDS[ptype]}, got '
                             f'{shown!r}') from None
    return value


def _declare_typed(node, name: str, value: Any, desc: ParameterDescriptor) -> Any:
    """Declare ``name`` of type ``desc.type`` with ``value`` (a given override of a
    compatible type wins) and return the value. An empty list is declared as an empty
    array of that type (rclpy would infer a byte array from ``[]``)."""
    if node.has_parameter(name):    # configured again (a lifecycle node): as declared
        return node.get_parameter(name).value
    given = _given(node, name)
    if given is not None:
        value = _coerced(name, given, desc.type)
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f'parameter {name} must be finite, got {value!r}')
    if isinstance(value, list) and not value:
        from rclpy.parameter import Parameter
        ptype = Parameter.Type(desc.type)
        node.declare_parameter(name, ptype, desc, ignore_override=True)
        # initialised: GetParameters (param get, param dump) fails for a whole request
        # that holds a parameter not set
        node._parameters[name] = Parameter(name, ptype, [])
        return []
    return node.declare_parameter(name, value, desc, ignore_override=True).value


def declare(node, name: str, default: Any, description: str, *,
            low: float | None = None, high: float | None = None, read_only: bool = True,
            constraints: str = '', array_of: type | None = None) -> Any:
    """Declare one parameter (typed, with a range if given, read-only unless told) and
    return its value (a list for an array)."""
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only,
                               additional_constraints='; '.join(
                                   c for c in (constraints,
                                               READ_ONLY_NOTE if read_only else '') if c))
    desc.type = _ARRAYS[array_of] if array_of is not None else _TYPES[type(default)]
    if low is not None and isinstance(default, float):
        desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                        to_value=float(high), step=0.0)]
    elif low is not None and isinstance(default, int) and not isinstance(default, bool):
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    value = _declare_typed(node, name, list(default) if array_of is not None else default,
                           desc)
    return list(value) if array_of is not None else value


DECLARED_BY_MODEL = ('system', 'links')   # declare_model declares these


def declare_settings(node, table: Sequence[Any]) -> dict[str, Any]:
    """Declare every setting of ``table`` (but system and links: ``declare_model``) and
    return their values, lists as lists of floats."""
    out: dict[str, Any] = {}
    for s in table:
        if s.name in DECLARED_BY_MODEL:
            continue
        constraints = 'one of ' + ', '.join(s.choices) if s.choices else ''
        value = declare(node, s.name, list(s.default) if s.is_list else s.default,
                        s.description, low=s.low, high=s.high, read_only=s.read_only,
                        constraints=constraints, array_of=float if s.is_list else None)
        out[s.name] = float_list(value) if s.is_list else value
    return out


def declare_model(node, default_system: str = 'two_mass', *, plant: bool = False
                  ) -> tuple[Model, dict[str, Any]]:
    """Declare ``system`` (and ``links`` for elastic_arm) and the model's parameters; return
    the model and the parameter overrides given (to be checked by the model). ``plant``:
    the defaults are those of the plant simulator (``Model.plant_params``: the aircraft's
    full model, control_forces true)."""
    system = declare(node, 'system', default_system,
                     'the machine: one of ' + ', '.join(SYSTEMS) + ', or a model file',
                     read_only=True)
    structural: dict[str, Any] = {}
    if system == 'elastic_arm':
        structural['links'] = declare(node, 'links', 2, 'elastic_arm: number of links',
                                      low=1, high=2, read_only=True)
    model = get_model(system, structural)
    overrides: dict[str, Any] = dict(structural)
    given = {p.name: _given(node, p.name) for p in model.parameters}
    given = {k: v for k, v in given.items() if v is not None}
    defaults: dict[str, Any] = {}
    for p in model.parameters:
        d = model.plant_params[p.name] if plant and p.name in model.plant_params \
            else p.default
        defaults[p.name] = list(d) if isinstance(d, tuple) else d
    derived: dict[str, Any] | None = None
    for p in model.parameters:
        default = defaults[p.name]
        if default is None:         # optional: the value the model derives (ship x_P)
            if derived is None:
                derived = model.parameter_values(
                    {**{k: v for k, v in defaults.items() if v is not None},
                     **{k: _plain(v) for k, v in given.items()}},
                    where=f'{node.get_name()} parameters')
            default = derived[p.name]
        kind = (float if isinstance(p.default, tuple) else
                bool if isinstance(p.default, bool) else float)
        desc = ParameterDescriptor(
            name=p.name, read_only=True, additional_constraints=READ_ONLY_NOTE,
            description=f'{model.name} parameter {p.name} [{p.unit}]: {p.doc}')
        desc.type = ParameterType.PARAMETER_DOUBLE_ARRAY if isinstance(p.default, tuple) \
            else _TYPES[kind]
        value = _declare_typed(node, p.name, list(map(float, default))
                               if isinstance(default, (list, tuple)) else
                               (bool(default) if kind is bool else float(default)), desc)
        if defaults[p.name] is not None or p.name in given:
            overrides[p.name] = list(value) if isinstance(value, (list, tuple)) else value
    return model, overrides


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') \
        else value


def model_values(model: Model, overrides: dict[str, Any]) -> dict[str, Any]:
    """Overrides converted for ``Problem`` (arrays as lists, links dropped)."""
    out = {}
    for k, v in overrides.items():
        if k in model.structural:
            continue
        out[k] = [float(x) for x in v] if isinstance(v, (list, tuple)) else v
    return out


def float_list(value: Sequence[Any]) -> list[float]:
    return [float(x) for x in value]


def refuse_changes(node, names: Sequence[str] = ('use_sim_time',)) -> None:
    """Refuse, with the reason, run-time changes of parameters that rclpy declares itself
    (writable there) but that the node reads only at start: ``use_sim_time`` (the node's
    clock and timers are set up for one time source)."""
    from rcl_interfaces.msg import SetParametersResult

    def check(params):
        for p in params:
            if p.name in names:
                return SetParametersResult(successful=False, reason=(
                    f'{p.name} is read at start only (the node keeps time on one clock): '
                    f'restart the node with -p {p.name}:=...'))
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(check)
