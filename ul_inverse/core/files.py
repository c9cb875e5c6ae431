"""Files users hand us: trajectories (CSV/YAML), parameter files (YAML); files we write:
result CSV, trajectory CSV (the samples of a retimed motion).

Every problem with a file raises ``InputError`` with one line that names the file and,
where it applies, the row and the column (rows counted as in a text editor: the header is
row 1).
"""
from __future__ import annotations

import csv
import io
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from .sampled import Sampled
from .trajectory import Trajectory

MAX_FILE_BYTES = 256 * 1024 * 1024
# output units (and /s, /s^2): a trajectory value beyond this is refused, in a file as in a
# goal (far out of any working range; at 1e308 the fit's derivatives overflow)
MAX_OUTPUT_VALUE = 1e7


class InputError(ValueError):
    """A file or value given by the user is unusable; the message is one line."""


@dataclass(frozen=True)
class TrajectoryData:
    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray | None
    ydd: np.ndarray | None
    names: tuple[str, ...]

    def trajectory(self) -> Sampled:
        return Sampled(self.t, self.y, self.yd, self.ydd)


def read_text(path: str) -> str:
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise InputError(f'{path}: file too large ({size} bytes)')
        with open(path, 'rb') as f:
            raw = f.read()
    except InputError:
        raise
    except OSError as exc:
        raise InputError(f'{path}: cannot read ({exc.strerror or exc})') from exc
    if b'\x00' in raw:
        raise InputError(f'{path}: not a text file (binary data)')
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError as exc:
        raise InputError(f'{path}: not UTF-8 text (byte {exc.start})') from exc


def read_trajectory(path: str, output_names: Sequence[str]) -> TrajectoryData:
    """A trajectory file for a model with these outputs (CSV, or YAML by extension)."""
    text = read_text(path)
    if path.lower().endswith(('.yaml', '.yml')):
        table, rows = _yaml_table(path, text)
    else:
        table, rows = _csv_table(path, text)
    return _table_to_trajectory(path, table, rows, tuple(output_names))


def _csv_table(path: str, text: str) -> tuple[dict[str, list[float]], list[int]]:
    # newline=None: a lone CR (old Mac line ends) ends a row as LF does, instead of
    # failing as a newline inside an unquoted field
    reader = csv.reader(io.StringIO(text, newline=None))
    try:
        lines = list(reader)
    except csv.Error as exc:      # e.g. an unterminated quote, a field beyond the limit
        raise InputError(f'{path}: row {reader.line_num}: not valid CSV ({exc})') from None
    numbered = [(i + 1, ln) for i, ln in enumerate(lines)
                if ln and any(c.strip() for c in ln) and not ln[0].lstrip().startswith('#')]
    if not numbered:
        raise InputError(f'{path}: empty file (expected a header row starting with t)')
    header_row, header = numbered[0]
    header = [h.strip() for h in header]
    for sep, what in ((';', 'semicolons'), ('\t', 'tabs'), (' ', 'spaces')):
        if len(header) == 1 and len(header[0].split(sep)) > 1:
            raise InputError(f'{path}: row {header_row}: the header {header[0]!r} is one '
                             f'column: the columns are separated by {what}, not commas')
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(f'{path}: row {header_row}: column {dup!r} appears twice')
    table: dict[str, list[float]] = {h: [] for h in header}
    rows: list[int] = []
    for row_no, cells in numbered[1:]:
        if len(cells) != len(header):
            raise InputError(f'{path}: row {row_no}: {len(cells)} values for '
                             f'{len(header)} columns')
        for name, cell in zip(header, cells):
            table[name].append(_number(path, row_no, name, cell))
        rows.append(row_no)
    return table, rows


def _number(path: str, row: int, column: str, cell: Any) -> float:
    try:
        value = float(cell.strip() if isinstance(cell, str) else cell)
        if isinstance(cell, bool):
            raise TypeError
    except (TypeError, ValueError):
        raise InputError(f'{path}: row {row}, column {column!r}: not a number: '
                         f'{str(cell)[:40]!r}') from None
    if not math.isfinite(value):
        raise InputError(f'{path}: row {row}, column {column!r}: {cell.strip() if isinstance(cell, str) else cell} '
                         'is not a finite number')
    return value


def load_yaml(path: str, text: str) -> Any:
    """The YAML document of a user's file; InputError with the line where it is not YAML."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'line {mark.line + 1}: ' if mark else ''
        raise InputError(f'{path}: {where}not valid YAML') from None


def _yaml_table(path: str, text: str) -> tuple[dict[str, list[float]], list[int]]:
    """YAML: a mapping column -> list of numbers, or a list of rows (mappings)."""
    doc = load_yaml(path, text)
    if isinstance(doc, Mapping) and 'points' in doc:
        doc = doc['points']
    if isinstance(doc, list):
        if not doc or not all(isinstance(r, Mapping) for r in doc):
            raise InputError(f'{path}: expected a list of rows (mappings) or a mapping of columns')
        header = list(doc[0].keys())
        table = {str(h): [] for h in header}
        for i, r in enumerate(doc):
            if set(r.keys()) != set(header):
                raise InputError(f'{path}: row {i + 1}: columns {sorted(map(str, r))} differ '
                                 f'from the first row {sorted(map(str, header))}')
            for h in header:
                table[str(h)].append(_number(path, i + 1, str(h), r[h]))
        return table, list(range(1, len(doc) + 1))
    if isinstance(doc, Mapping):
        table = {}
        lengths = set()
        for key, col in doc.items():
            if not isinstance(col, list):
                raise InputError(f'{path}: column {key!r} must be a list of numbers')
            table[str(key)] = [_number(path, i + 1, str(key), c) for i, c in enumerate(col)]
            lengths.add(len(col))
        if len(lengths) > 1:
            raise InputError(f'{path}: columns have different lengths {sorted(lengths)}')
        n = lengths.pop() if lengths else 0
        return table, list(range(1, n + 1))
    raise InputError(f'{path}: expected a mapping of columns or a list of rows')


def _table_to_trajectory(path: str, table: dict[str, list[float]], rows: list[int],
                         names: tuple[str, ...]) -> TrajectoryData:
    if 't' not in table:
        raise InputError(f'{path}: missing column \'t\' (the header must start with t, '
                         f'then {", ".join(names)})')
    missing = [n for n in names if n not in table]
    if missing:
        raise InputError(f'{path}: missing column {missing[0]!r} (outputs of this system: '
                         f'{", ".join(names)})')
    allowed = {'t'} | set(names) | {n + '_dot' for n in names} | {n + '_ddot' for n in names}
    unknown = [c for c in table if c not in allowed]
    if unknown:
        raise InputError(f'{path}: unknown column {unknown[0]!r} (outputs of this system: '
                         f'{", ".join(names)}, optionally with _dot and _ddot)')
    t = np.asarray(table['t'])
    if len(t) < 2:
        raise InputError(f'{path}: {len(t)} data rows; a trajectory needs at least 2')
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(f'{path}: row {rows[i]}, column \'t\': times must be strictly '
                         f'increasing ({t[i]:g} after {t[i - 1]:g})')
    y = np.column_stack([table[n] for n in names])
    yd = ydd = None
    has_d = [n + '_dot' in table for n in names]
    has_dd = [n + '_ddot' in table for n in names]
    if any(has_d):
        if not all(has_d):
            raise InputError(f'{path}: give _dot for every output or for none '
                             f'(missing {names[has_d.index(False)]}_dot)')
        yd = np.column_stack([table[n + '_dot'] for n in names])
    if any(has_dd):
        if not all(has_dd) or yd is None:
            which = names[has_dd.index(False)] + '_ddot' if not all(has_dd) else names[0] + '_dot'
            raise InputError(f'{path}: give _ddot for every output, together with _dot '
                             f'(missing {which})')
        ydd = np.column_stack([table[n + '_ddot'] for n in names])
    for suffix, arr in (('', y), ('_dot', yd), ('_ddot', ydd)):
        big = np.argwhere(np.abs(arr) > MAX_OUTPUT_VALUE) if arr is not None else ()
        if len(big):
            i, j = big[0]
            raise InputError(f'{path}: row {rows[i]}, column {names[j] + suffix!r}: '
                             f'{arr[i, j]:g} is beyond +-{MAX_OUTPUT_VALUE:g} (far out of '
                             'any working range)')
    return TrajectoryData(t=t, y=y, yd=yd, ydd=ydd, names=names)


def read_params(path: str) -> dict[str, Any]:
    """A flat YAML mapping name: value, or a ROS parameter file node: {ros__parameters}."""
    text = read_text(path)
    doc = load_yaml(path, text)
    if doc is None:
        return {}
    if not isinstance(doc, Mapping):
        raise InputError(f'{path}: expected a mapping name: value')
    if len(doc) >= 1 and all(isinstance(v, Mapping) and 'ros__parameters' in v
                             for v in doc.values()):
        merged: dict[str, Any] = {}
        for v in doc.values():
            params = v['ros__parameters'] or {}
            if not isinstance(params, Mapping):
                raise InputError(f'{path}: ros__parameters must be a mapping')
            merged.update(params)
        doc = merged
    out = {}
    for key, value in doc.items():
        if isinstance(value, Mapping):
            raise InputError(f'{path}: parameter {key!r}: nested mappings are not parameters')
        out[str(key)] = value
    return out


RESULT_BLOCK_ROWS = 4096    # rows formatted per block by result_csv_rows


def result_csv_header(names_q, names_v, names_u) -> list[str]:
    return (['t'] + [f'q.{n}' for n in names_q] + [f'v.{n}' for n in names_v]
            + [f'u.{n}' for n in names_u])


def result_csv_rows(data):
    """The data rows of a result CSV as text blocks: every value written as ``repr`` of the
    float (the shortest string that reads back as the same float64), comma-separated, each
    row ended by CRLF as ``csv.writer`` ends them: the bytes of ``csv.writer`` with
    ``repr(float(x))`` per value, from one C-level ``%`` formatting per block of rows
    instead of Python calls per value and per row (2-3x faster than that); what is left is
    mostly repr's own shortest round-trip conversion of each float."""
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.size == 0:
        return
    row = ','.join(['%r'] * data.shape[1]) + '\r\n'
    for start in range(0, len(data), RESULT_BLOCK_ROWS):
        block = data[start:start + RESULT_BLOCK_ROWS]
        yield (row * len(block)) % tuple(block.ravel().tolist())


def write_result_csv(path: str, t, q, v, u, names_q, names_v, names_u, *,
                     status_comment: str | None = None) -> None:
    """Header t, q.<name>.., v.<name>.., u.<name>..; refuses to write non-finite values."""
    data = np.column_stack([t, q, v, u])
    if not np.all(np.isfinite(data)):
        raise ValueError('refusing to write non-finite values')
    tmp = path + '.part'
    with open(tmp, 'w', newline='') as f:
        if status_comment:
            f.write(f'# {status_comment}\n')
        csv.writer(f).writerow(result_csv_header(names_q, names_v, names_u))
        for block in result_csv_rows(data):
            f.write(block)
    os.replace(tmp, path)


def sample(traj: Trajectory, spacing: float, orders: int,
           names: Sequence[str]) -> TrajectoryData:
    """Samples of ``traj`` every ``spacing`` from its start, its end included."""
    if not spacing > 0:
        raise InputError(f'spacing must be a positive number of seconds, got {spacing!r}')
    count = int(math.floor((traj.t_end - traj.t0) / spacing + 1e-9))
    t = traj.t0 + spacing * np.arange(count + 1)
    if traj.t_end - t[-1] > 1e-9 * spacing:
        t = np.append(t, traj.t_end)
    cols = [traj.derivative(t, k) for k in range(orders)]
    return TrajectoryData(t=t, y=cols[0], yd=cols[1] if orders > 1 else None,
                          ydd=cols[2] if orders > 2 else None, names=tuple(names))


def trajectory_table(data: TrajectoryData) -> tuple[list[str], np.ndarray]:
    """(header, rows) of samples as a trajectory file: t, the outputs, then _dot and _ddot
    where present."""
    names = list(data.names)
    header = ['t'] + names
    cols = [data.t[:, None], data.y]
    if data.yd is not None:
        header += [f'{n}_dot' for n in names]
        cols.append(data.yd)
    if data.ydd is not None:
        header += [f'{n}_ddot' for n in names]
        cols.append(data.ydd)
    return header, np.hstack(cols)


def write_trajectory_csv(path: str | None, data: TrajectoryData) -> None:
    """The samples as a trajectory file at ``path`` (written whole, then renamed), or on
    stdout (None), every value at full precision."""
    header, table = trajectory_table(data)
    if path is None:
        w = csv.writer(sys.stdout)
        w.writerow(header)
        w.writerows([repr(float(x)) for x in row] for row in table)
        return
    tmp = path + '.part'
    with open(tmp, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([repr(float(x)) for x in row] for row in table)
    os.replace(tmp, path)
