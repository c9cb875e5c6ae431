"""YAML text laid out as yaml-cpp's ``YAML::Dump`` lays it out (what rosbag2 writes).

Block style, two spaces per level, sequences inside mappings indented, no trailing
newline, ``~`` for null, ``[]``/``{}`` for empty collections, ``""`` for the empty string.
Only what bag metadata needs: mappings, sequences, str, int, float, bool, None.
"""
from __future__ import annotations

import json
import re
from typing import Any

INDENT = 2
_PLAIN = re.compile(r'[A-Za-z0-9_/][A-Za-z0-9_/.\-+]*')
_RESERVED = re.compile(r'(?i:true|false|yes|no|on|off|null|~|y|n)|[-+]?(\d[\d_]*)?(\.\d*)?([eE][-+]?\d+)?'
                       r'|[-+]?\.(inf|nan)|0x[0-9a-fA-F]+|0o[0-7]+')


def dump(value: Any) -> str:
    """The YAML document for ``value``, as yaml-cpp would emit it."""
    if _is_block(value):
        return '\n'.join(_block(value, 0))
    return scalar(value)


def scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return '{}'
    if isinstance(value, (list, tuple)):
        return '[]'
    if not isinstance(value, str):
        raise TypeError(f'yaml scalar: expected str, int, float, bool or None, got '
                        f'{type(value).__name__}')
    if _PLAIN.fullmatch(value) and not _RESERVED.fullmatch(value):
        return value
    return json.dumps(value, ensure_ascii=False)


def _is_block(value: Any) -> bool:
    return isinstance(value, (dict, list, tuple)) and len(value) > 0


def _block(value: Any, indent: int) -> list[str]:
    pad = ' ' * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for key, item in value.items():
            if _is_block(item):
                lines.append(f'{pad}{scalar(str(key))}:')
                lines.extend(_block(item, indent + INDENT))
            elif isinstance(item, (list, tuple)):     # yaml-cpp puts an empty [] below
                lines.append(f'{pad}{scalar(str(key))}:')
                lines.append(f'{pad}{" " * INDENT}[]')
            else:
                lines.append(f'{pad}{scalar(str(key))}: {scalar(item)}')
        return lines
    for item in value:
        if _is_block(item):
            sub = _block(item, indent + INDENT)
            if isinstance(item, dict):
                lines.append(f'{pad}- {sub[0].lstrip()}')
                lines.extend(sub[1:])
            else:
                lines.append(f'{pad}-')
                lines.extend(sub)
        else:
            lines.append(f'{pad}- {scalar(item)}')
    return lines
