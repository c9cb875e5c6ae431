"""An offline inverse simulation written as a bag (``ul-inverse solve --out x.mcap``).

One ``sensor_msgs/msg/JointState`` per step on each of

- ``/predicted_state``: name = coordinate names, position = q_d, velocity = v_d;
- ``/control``: name = input names, effort = u_d;

as the feedforward node publishes them (doc/interfaces.md, Topics), header stamp and log
time = the step's time (plus ``start_time_ns``), so plots and replays of a solve and of a
live run look alike. The model's name and name lists go into the bag's ``custom_data``.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .cdr import encode_joint_state
from .metadata import Topic
from .qos import QosProfile
from .schemas import type_hash
from .writer import BagWriter, WriterOptions

JOINT_STATE = 'sensor_msgs/msg/JointState'
PREDICTED_STATE_TOPIC = '/predicted_state'
CONTROL_TOPIC = '/control'
# what a default rclpy publisher (depth 10) offers
RESULT_QOS = QosProfile()
# an offline bag is written in one go: chunks are closed by size only
_OPTIONS = WriterOptions(flush_period=1e9, flush_messages=10**9)


def _check(name: str, array: Any, rows: int, names: tuple[str, ...]) -> np.ndarray:
    a = np.asarray(array, dtype=float)
    if a.ndim != 2 or a.shape != (rows, len(names)):
        raise ValueError(f'write_result_mcap: result.{name} must have shape ({rows}, '
                         f'{len(names)}) for {len(names)} names, got {a.shape}')
    return a


def write_result_mcap(path: str | os.PathLike, model: Any, result: Any, *,
                      start_time_ns: int = 0) -> Path:
    """Write ``result`` (t, q, v, u arrays) of ``model`` (q_names, v_names, u_names,
    output_names) as a bag at ``path``; never overwrites (``BagExistsError``)."""
    t = np.asarray(result.t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f'write_result_mcap: result.t must be 1-D, got shape {t.shape}')
    q_names, v_names, u_names = (tuple(model.q_names), tuple(model.v_names),
                                 tuple(model.u_names))
    q = _check('q', result.q, len(t), q_names)
    v = _check('v', result.v, len(t), v_names)
    u = _check('u', result.u, len(t), u_names)
    stamps = np.round(t * 1e9).astype(np.int64) + int(start_time_ns)
    if len(stamps) and stamps.min() < 0:
        raise ValueError('write_result_mcap: times before the epoch; pass start_time_ns '
                         f'>= {-int(stamps.min())}')
    custom = {'ul_inverse.model': str(getattr(model, 'name', '')),
              'ul_inverse.q_names': ','.join(q_names), 'ul_inverse.v_names': ','.join(v_names),
              'ul_inverse.u_names': ','.join(u_names),
              'ul_inverse.output_names': ','.join(getattr(model, 'output_names', ())),
              'ul_inverse.status': str(getattr(result, 'status', ''))}
    with BagWriter(path, options=_OPTIONS, custom_data=custom) as writer:
        th = type_hash(JOINT_STATE)
        state = writer.add_topic(Topic(PREDICTED_STATE_TOPIC, JOINT_STATE, (RESULT_QOS,), th))
        control = writer.add_topic(Topic(CONTROL_TOPIC, JOINT_STATE, (RESULT_QOS,), th))
        with_velocity = len(v_names) == len(q_names)
        for k, stamp in enumerate(stamps.tolist()):
            writer.write(state, encode_joint_state(stamp, q_names, q[k],
                                                   v[k] if with_velocity else ()), stamp)
            writer.write(control, encode_joint_state(stamp, u_names, effort=u[k]), stamp)
    return writer.path
