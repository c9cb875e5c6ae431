"""Message definitions for MCAP schemas, as rosbag2 writes them (encoding ``ros2msg``).

The text is the type's .msg file followed, for each dependency (depth first, in sorted
order, each once), by a line of 80 ``=``, ``MSG: pkg/Type`` and that type's .msg file —
rosbag2_cpp ``LocalMessageDefinitionSource::get_full_text``. The .msg files come from the
installed message packages (``share/<pkg>/msg``: the ament index, ``AMENT_PREFIX_PATH``, or
the virtual environment's ``share``); when a file is missing, the text is generated from
the rosidl Python type support (fields and constants, without comments).

Type hashes (``RIHS01_...``) come from the packages' ``share/<pkg>/msg/<Type>.json``.
"""
from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

SEPARATOR = '=' * 80 + '\n'
# rosbag2_cpp's regexes: package/type names, and field types in .msg text
_TYPENAME = re.compile(r'^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$')
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
PRIMITIVE_TYPES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                             'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'})
# rosidl Python type support names (IDL) -> .msg names, for the generated fallback
_IDL_TO_MSG = {'boolean': 'bool', 'octet': 'byte', 'char': 'char', 'float': 'float32',
               'double': 'float64', 'int8': 'int8', 'uint8': 'uint8', 'int16': 'int16',
               'uint16': 'uint16', 'int32': 'int32', 'uint32': 'uint32', 'int64': 'int64',
               'uint64': 'uint64', 'string': 'string', 'wstring': 'wstring'}
MAX_DEPTH = 50


@dataclass(frozen=True)
class MessageDefinition:
    """A schema: ``type`` as ``pkg/msg/Type``, ``encoding`` ``ros2msg``, the full text."""
    type: str
    encoding: str
    text: str


def split_type(msgtype: str) -> tuple[str, str]:
    """``('pkg', 'Type')`` of ``pkg/msg/Type`` or ``pkg/Type``; ValueError otherwise."""
    match = _TYPENAME.match(msgtype)
    if not match:
        raise ValueError(f'message type must look like pkg/msg/Type, got {msgtype!r}')
    return match.group(1), match.group(2)


def normalize_type(msgtype: str) -> str:
    """``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``."""
    package, name = split_type(msgtype)
    return f'{package}/msg/{name}'


def share_dirs(package: str) -> list[Path]:
    """Where ``share/<package>`` may be, most specific first (existing ones only)."""
    found: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        found.append(Path(get_package_share_directory(package)))
    except Exception:   # no ament index here: the other places remain
        pass
    for prefix in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        found.append(Path(prefix) / 'share' / package)
    found.append(Path(sys.prefix) / 'share' / package)
    unique: list[Path] = []
    for path in found:
        if path.is_dir() and path not in unique:
            unique.append(path)
    return unique


def _interface_file(msgtype: str, suffix: str) -> Path | None:
    package, name = split_type(msgtype)
    for share in share_dirs(package):
        path = share / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


def msg_file_text(msgtype: str) -> str | None:
    """The installed .msg file of ``msgtype``, exactly as written, or None."""
    path = _interface_file(msgtype, '.msg')
    if path is None:
        return None
    with open(path, encoding='utf-8', newline='') as f:
        return f.read()


def msg_dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of .msg ``text`` as ``pkg/Type``, sorted, unique."""
    deps: set[str] = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in PRIMITIVE_TYPES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)


@functools.lru_cache(maxsize=None)
def message_definition(msgtype: str) -> MessageDefinition:
    """The full ``ros2msg`` schema text of ``msgtype`` with its dependencies."""
    root = normalize_type(msgtype)
    seen: set[str] = set()

    def full_text(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise ValueError(f'{root}: dependencies nested deeper than {MAX_DEPTH}')
        package, _ = split_type(type_name)
        text = _own_text(type_name)
        result = text
        for dep in msg_dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + SEPARATOR + f'MSG: {dep}\n' + full_text(dep, depth - 1)
        return result

    return MessageDefinition(root, 'ros2msg', full_text(root, MAX_DEPTH))


def _own_text(type_name: str) -> str:
    text = msg_file_text(type_name)
    return text if text is not None else generated_msg_text(type_name)


def message_class(msgtype: str) -> Any:
    """The rosidl Python class of ``msgtype`` (imports ``pkg.msg``); ValueError if absent."""
    package, name = split_type(msgtype)
    try:
        module = importlib.import_module(f'{package}.msg')
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'message type {msgtype!r} is not installed ({exc})') from exc


def generated_msg_text(msgtype: str) -> str:
    """.msg text rebuilt from the Python type support: constants, then fields."""
    cls = message_class(msgtype)
    lines = []
    constants = getattr(type(cls), f'_{type(cls).__name__}__constants', None) or {}
    slot_types = dict(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES))
    for cname, cvalue in constants.items():
        ctype = _constant_type(cname, cvalue)
        lines.append(f'{ctype} {cname}={_constant_literal(cvalue)}')
    for fname, idl in cls.get_fields_and_field_types().items():
        lines.append(f'{_msg_type(idl, slot_types.get(fname))} {fname}')
    return '\n'.join(lines) + '\n'


def _constant_type(name: str, value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'int64' if value < 0 else 'uint8' if value < 256 else 'int64'
    if isinstance(value, float):
        return 'float64'
    return 'string'


def _constant_literal(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


def _msg_type(idl: str, slot: Any) -> str:
    """``sequence<double>`` -> ``float64[]``, ``double[3]`` -> ``float64[3]``,
    ``sequence<string, 5>`` -> ``string[<=5]``, ``std_msgs/Header`` unchanged."""
    match = re.fullmatch(r'sequence<(.+?)(?:, (\d+))?>', idl)
    if match:
        inner, bound = match.groups()
        return f'{_msg_type(inner, None)}[{"<=" + bound if bound else ""}]'
    match = re.fullmatch(r'(.+)\[(\d+)\]', idl)
    if match:
        return f'{_msg_type(match.group(1), None)}[{match.group(2)}]'
    match = re.fullmatch(r'(w?string)<(\d+)>', idl)
    if match:
        return f'{match.group(1)}<={match.group(2)}'
    return _IDL_TO_MSG.get(idl, idl)


@functools.lru_cache(maxsize=None)
def type_hash(msgtype: str) -> str:
    """The ``RIHS01_...`` hash of ``msgtype`` from its installed .json, or ''."""
    root = normalize_type(msgtype)
    path = _interface_file(root, '.json')
    if path is None:
        return ''
    try:
        doc = json.loads(path.read_text(encoding='utf-8'))
        for entry in doc.get('type_hashes', []):
            if entry.get('type_name') == root:
                return str(entry.get('hash_string', ''))
    except (OSError, ValueError):
        return ''
    return ''
