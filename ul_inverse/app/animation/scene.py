"""What each frame shows: the frame times (real time, or spread over the run when capped),
the machine's parts at each, the desired path, the actual trace, the goal's points, and the
view's limits (fixed around everything, or a cube following the aircraft).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .run import Run

BODY_SHARE = 0.12               # ship: drawn at least this share of the path's size
FOLLOW = {'aircraft': 3.0}      # views that follow the machine: cube side / machine size
MARGIN = 0.06                   # share of the scene's size around it


def frame_count(duration: float, fps: float, max_frames: int) -> int:
    """Frames of a run of ``duration`` s: one each 1/fps s (both ends), at most max_frames."""
    return max(1, min(int(max_frames), int(math.floor(duration * fps + 1e-9)) + 1))


def frame_times(t0: float, t1: float, fps: float, max_frames: int) -> np.ndarray:
    n = frame_count(t1 - t0, fps, max_frames)
    if n == int(math.floor((t1 - t0) * fps + 1e-9)) + 1:
        return t0 + np.arange(n) / fps          # real time
    return np.linspace(t0, t1, n)               # capped: spread over the run


def columns_at(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Linear interpolation of each column (held at the ends)."""
    if len(t) == 1:
        return np.repeat(values[:1], len(times), axis=0)
    return np.column_stack([np.interp(times, t, values[:, j]) for j in range(values.shape[1])])


@dataclass(frozen=True)
class Scene:
    machine: Any
    frames: np.ndarray          # (F,) times
    q: np.ndarray               # (F, n)
    parts: list                 # per frame: the parts
    path: np.ndarray            # (L, 3) desired path, world
    trace: np.ndarray           # (K, 3) actual output points, world
    targets: np.ndarray         # (P, 3)
    lo: np.ndarray              # (F, 3) the view's lower corner per frame
    hi: np.ndarray              # (F, 3)
    follow: bool                # the view moves with the machine


def build_scene(run: Run, frames: np.ndarray) -> Scene:
    from ...loop.drawing import Machine
    probe = Machine(run.model, run.params)
    path = probe.output_points(run.yd) if len(run.yd) else np.zeros((0, 3))
    trace = probe.output_points(run.y) if len(run.y) else np.zeros((0, 3))
    targets = probe.output_points(run.targets) if len(run.targets) else np.zeros((0, 3))
    motion = np.vstack([path, trace, targets]) if len(path) + len(trace) + len(targets) else \
        np.zeros((1, 3))
    bounds = np.array([motion.min(axis=0), motion.max(axis=0)])
    scale = 1.0
    if run.system == 'ship':
        extent = float(np.linalg.norm(bounds[1] - bounds[0]))
        scale = max(1.0, BODY_SHARE * extent / probe.size)
    machine = Machine(run.model, run.params, bounds=bounds, scale=scale)
    q = columns_at(run.t, run.q, frames)
    parts = [[p for p in machine.parts(row) if p.name != 'desired_path'] for row in q]
    F = len(frames)
    if run.system in FOLLOW:     # a cube around the output point, moving with it
        centre = columns_at(run.y_t, trace, frames) if len(trace) else np.zeros((F, 3))
        half = FOLLOW[run.system] * machine.size / 2
        return Scene(machine, frames, q, parts, path, trace, targets, centre - half,
                     centre + half, True)
    allp = np.vstack([motion] + [p.outline() for frame in parts for p in frame])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = MARGIN * max(float(np.max(hi - lo)), 1e-3)
    return Scene(machine, frames, q, parts, path, trace, targets, np.tile(lo - pad, (F, 1)),
                 np.tile(hi + pad, (F, 1)), False)
