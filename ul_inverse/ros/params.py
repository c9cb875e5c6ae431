"""ROS parameters of the loop's nodes: declared with descriptors, read back as plain values.

The node settings come from their tables (``ul_inverse.loop.settings``); the model's own
parameters are declared from ``model.parameters`` with their units in the description; they
take ints or floats (dynamic typing) and are checked by the model
(``Model.parameter_values``), so ``-p k:=100`` works as well as ``k:=100.0``.
"""
from __future__ import annotations

from typing import Any, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)

from ..core.model import Model
from ..core.models import SYSTEMS, get_model

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def declare(node, name: str, default: Any, description: str, *,
            low: float | None = None, high: float | None = None, read_only: bool = False,
            constraints: str = '', array_of: type | None = None,
            dynamic: bool = False) -> Any:
    """Declare one parameter (typed, with a range if given) and return its value.
    ``dynamic``: any type accepted (e.g. integers for a list of floats); checked by the
    caller."""
    desc = ParameterDescriptor(name=name, description=description, read_only=read_only,
                               additional_constraints=constraints)
    if dynamic:
        desc.dynamic_typing = True
        value = node.declare_parameter(name, default, desc).value
        return list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') \
            else value
    if array_of is not None:
        desc.type = {float: ParameterType.PARAMETER_DOUBLE_ARRAY,
                     str: ParameterType.PARAMETER_STRING_ARRAY,
                     int: ParameterType.PARAMETER_INTEGER_ARRAY}[array_of]
    else:
        desc.type = _TYPES[type(default)]
    if low is not None and isinstance(default, float):
        desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                        to_value=float(high), step=0.0)]
    elif low is not None and isinstance(default, int) and not isinstance(default, bool):
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
    if array_of is not None:
        from rclpy.parameter import Parameter
        ptype = {float: Parameter.Type.DOUBLE_ARRAY, str: Parameter.Type.STRING_ARRAY,
                 int: Parameter.Type.INTEGER_ARRAY}[array_of]
        value = node.declare_parameter(name, ptype, desc).value \
            if not default else node.declare_parameter(name, list(default), desc).value
        return list(value) if value is not None else []
    return node.declare_parameter(name, default, desc).value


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
    for p in model.parameters:
        desc = ParameterDescriptor(
            name=p.name, description=f'{model.name} parameter {p.name} [{p.unit}]: {p.doc}',
            dynamic_typing=True)
        default = list(p.default) if isinstance(p.default, tuple) else p.default
        if plant and p.name in model.plant_params:
            default = model.plant_params[p.name]
        value = node.declare_parameter(p.name, default, desc).value
        if value is not None:
            overrides[p.name] = list(value) if isinstance(value, (list, tuple)) or \
                hasattr(value, 'tolist') else value
    return model, overrides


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
