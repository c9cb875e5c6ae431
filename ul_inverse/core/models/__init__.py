"""The built-in systems of doc/models.md, and the look-up of a system by name or model file."""
from __future__ import annotations

from typing import Any, Mapping

from ..model import Model, ModelError
from . import elastic_arm, two_mass

SYSTEMS = ('two_mass', 'elastic_arm', 'overhead_crane', 'rotary_crane', 'aircraft', 'ship')


def _builtin(name: str, overrides: Mapping[str, Any]) -> Model:
    if name == 'two_mass':
        return two_mass.MODEL
    if name == 'elastic_arm':
        links = overrides.get('links', 2)
        if links not in (1, 2) or isinstance(links, bool):
            raise ModelError(f'parameters: links must be 1 or 2, got {links!r}')
        return elastic_arm.variant(int(links))
    if name == 'overhead_crane':
        from . import overhead_crane
        return overhead_crane.MODEL
    if name == 'rotary_crane':
        from . import rotary_crane
        return rotary_crane.MODEL
    if name == 'ship':
        from . import ship
        return ship.MODEL
    if name == 'aircraft':
        from . import aircraft
        return aircraft.MODEL
    raise ModelError(f'unknown system {name!r} (one of: {", ".join(SYSTEMS)}, or a model file)')


def get_model(system: str, overrides: Mapping[str, Any] | None = None) -> Model:
    """The model called ``system`` (a built-in name, or the path of a YAML model file)."""
    overrides = dict(overrides or {})
    if system.endswith(('.yaml', '.yml')) or '/' in system:
        from ..modelfile import load_model_file
        return load_model_file(system)
    return _builtin(system, overrides)
