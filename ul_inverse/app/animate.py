"""``ul-inverse animate BAG [-o FILE.gif|.mp4] [--fps N] [--max-frames N]``: a run as a movie.

Everything comes from the bag (decoded with its own schemas, no ROS needed):

* the machine, drawn by ``ul_inverse.loop.drawing`` from ``joint_states`` (an offline solve's
  bag: ``predicted_state``), in 3-D (cranes, aircraft) or in its plane (two_mass and the
  elastic arm from the side, the ship from above);
* the desired path: Phi of the ``plan`` positions (as spliced by the feedforward), else
  the ``desired_outputs`` points, else Phi of ``predicted_state``; the goal's points are
  marked (x); the actual output trace (``outputs``, else Phi(q)) grows with the frames;
* the outputs over time (desired dashed, actual solid) and the inputs as a strip chart,
  each scaled by its peak (``applied_control``, else ``control``), with a time cursor.

The system: ``--system``, else the model the bag's ``custom_data`` names (a solve's bag),
else the one whose coordinate names are the joint names of ``joint_states``. Parameters:
the model's defaults, or ``--params FILE`` (the plant's own set is not in the bag).

Frames: one every 1/fps s of the run (real time) from the first to the last state, at most
``--max-frames`` (then spread over the run, which plays faster). A GIF needs Pillow only;
an MP4 needs ffmpeg on the PATH.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

DEFAULT_FPS = 15.0
DEFAULT_MAX_FRAMES = 300
DEFAULT_DPI = 80
FIGSIZE = (9.6, 5.4)            # inches: 768 x 432 px at the default dpi
BODY_SHARE = 0.12               # ship: drawn at least this share of the path's size
FOLLOW = {'aircraft': 3.0}      # views that follow the machine: cube side / machine size
MARGIN = 0.06                   # share of the scene's size around it
FORMATS = ('.gif', '.mp4')
PALETTE_SAMPLES = 8             # frames that make the GIF's one palette
_NS = 1e-9


class AnimateError(Exception):
    """What the user must fix: one line."""


@dataclass(frozen=True)
class Run:
    """A recorded run as arrays; times in s from the first state."""
    system: str
    model: Any
    params: dict                # parameter values (the drawing's)
    t: np.ndarray               # (N,) states
    q: np.ndarray               # (N, n)
    state_topic: str
    y_t: np.ndarray             # (K,) actual outputs
    y: np.ndarray               # (K, m)
    yd_t: np.ndarray            # (L,) desired outputs (path); L may be 0
    yd: np.ndarray              # (L, m)
    desired_source: str
    targets: np.ndarray         # (P, m) the desired_outputs points
    u_t: np.ndarray
    u: np.ndarray               # (J, m_u); J may be 0
    input_topic: str


# --- reading ---------------------------------------------------------------------------

def _table(series: Any, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """(times [ns], values (N, k)) of the named channels, on the first one's times."""
    data = series.data
    if not names or any(n not in data or not data[n][0] for n in names):
        return None
    t_ref = np.asarray(data[names[0]][0], dtype=np.int64)
    order = np.argsort(t_ref, kind='stable')
    t_ref = t_ref[order]
    cols = []
    for n in names:
        t, v = np.asarray(data[n][0], dtype=np.int64), np.asarray(data[n][1], dtype=float)
        if len(t) == len(t_ref) and np.array_equal(np.sort(t), t_ref):
            cols.append(v[np.argsort(t, kind='stable')])
        else:
            k = np.argsort(t, kind='stable')
            cols.append(np.interp(t_ref.astype(float), t[k].astype(float), v[k]))
    return t_ref, np.column_stack(cols)


def _unique(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the last sample of each time (increasing times for interpolation)."""
    if not len(t):
        return t, values
    keep = np.append(np.diff(t) > 0, True)
    return t[keep], values[keep]


def detect_system(names: Sequence[str], custom: dict[str, str] | None) -> tuple[str, int | None]:
    """(system, links) from a solve bag's custom data or the joint names of the states."""
    from ..core.models import SYSTEMS, get_model
    from ..core.model import ModelError
    custom = custom or {}
    candidates: list[tuple[str, int | None]] = []
    for system in SYSTEMS:
        for links in ((1, 2) if system == 'elastic_arm' else (None,)):
            try:
                model = get_model(system, {'links': links} if links else {})
            except ModelError:
                continue
            candidates.append((system, links))
            if custom.get('ul_inverse.model') == system and \
                    custom.get('ul_inverse.q_names', '').split(',') == list(model.q_names):
                return system, links
    wanted = set(names)
    for system, links in candidates:
        model = get_model(system, {'links': links} if links else {})
        if set(model.q_names) == wanted:
            return system, links
    raise AnimateError(f'cannot tell the system from the bag: the joint names '
                       f'{sorted(wanted)} are no model\'s coordinates; pass --system')


def load_run(bag: str | Path, *, system: str | None = None, params: str | None = None,
             links: int | None = None) -> Run:
    """The run recorded in ``bag`` (see the module docstring for what is taken from where)."""
    from .bagplot import collect
    from ..bag.reader import BagReader
    from ..loop.drawing import Machine
    with BagReader(bag) as reader:
        series = collect(reader)
        meta = reader.rosbag2_metadata() or {}
    custom = meta.get('custom_data') or {}
    state_key = 'state' if series['state'] else 'predicted'
    state_topic = 'joint_states' if state_key == 'state' else 'predicted_state'
    if not series[state_key]:
        raise AnimateError(f'{bag}: nothing to animate: neither joint_states nor '
                           'predicted_state has messages')
    names = sorted(series[state_key].data)
    if system is None:
        system, links = detect_system(names, custom)
    model, values = _model(system, params, links)
    machine = Machine(model, values)
    state = _table(series[state_key], model.q_names)
    if state is None:
        raise AnimateError(f'{bag}: {state_topic} lacks coordinates of {model.name} '
                           f'(has {", ".join(names)}; needs {", ".join(model.q_names)})')
    t_ns, q = _unique(*state)
    t0 = int(t_ns[0])
    sec = lambda ns: (np.asarray(ns, dtype=np.int64) - t0) * _NS   # noqa: E731
    y_tab = _table(series['actual'], model.output_names)
    if y_tab is not None:
        y_t, y = _unique(*y_tab)
    else:
        y_t, y = t_ns, np.array([machine.outputs(row) for row in q])
    yd_t, yd, source = _desired(series, machine)
    targets = _table(series['desired'], model.output_names)
    u_tab = _table(series['applied'], model.u_names)
    input_topic = 'applied_control'
    if u_tab is None:
        u_tab, input_topic = _table(series['feedforward'], model.u_names), 'control'
    if u_tab is None:
        u_tab, input_topic = (np.zeros(0, np.int64), np.zeros((0, model.m))), ''
    u_t, u = _unique(*u_tab)
    return Run(system=model.name, model=model, params=machine.params, t=sec(t_ns), q=q,
               state_topic=state_topic, y_t=sec(y_t), y=y, yd_t=sec(yd_t), yd=yd,
               desired_source=source,
               targets=targets[1] if targets is not None else np.zeros((0, model.m)),
               u_t=sec(u_t), u=u, input_topic=input_topic)


def _desired(series: dict[str, Any], machine: Any) -> tuple[np.ndarray, np.ndarray, str]:
    model = machine.model
    plan = _table(series['plan'], model.q_names)
    if plan is not None and len(plan[0]) >= 2:
        t, q = _unique(*plan)
        return t, np.array([machine.outputs(row) for row in q]), 'plan'
    goal = _table(series['desired'], model.output_names)
    if goal is not None and len(goal[0]) >= 2:
        return (*_unique(*goal), 'desired_outputs')
    pred = _table(series['predicted'], model.q_names)
    if pred is not None:
        t, q = _unique(*pred)
        return t, np.array([machine.outputs(row) for row in q]), 'predicted_state'
    return np.zeros(0, np.int64), np.zeros((0, model.m)), ''


def _model(system: str, params: str | None, links: int | None) -> tuple[Any, dict]:
    """The model and the parameter overrides of the file (names it does not know, such
    as node settings, are left out)."""
    from ..core.files import read_params
    from ..core.models import get_model
    overrides = dict(read_params(params)) if params else {}
    structural = {'links': links} if links else {}
    structural.update({k: overrides[k] for k in ('links',) if k in overrides})
    model = get_model(system, structural)
    known = {p.name for p in model.parameters} | set(model.structural)
    return model, {k: v for k, v in overrides.items() if k in known}


# --- frames ----------------------------------------------------------------------------

def frame_count(duration: float, fps: float, max_frames: int) -> int:
    """Frames of a run of ``duration`` s: one each 1/fps s (both ends), at most max_frames."""
    return max(1, min(int(max_frames), int(math.floor(duration * fps + 1e-9)) + 1))


def frame_times(t0: float, t1: float, fps: float, max_frames: int) -> np.ndarray:
    n = frame_count(t1 - t0, fps, max_frames)
    if n == int(math.floor((t1 - t0) * fps + 1e-9)) + 1:
        return t0 + np.arange(n) / fps          # real time
    return np.linspace(t0, t1, n)               # capped: spread over the run


def _at(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Linear interpolation of each column (held at the ends)."""
    if len(t) == 1:
        return np.repeat(values[:1], len(times), axis=0)
    return np.column_stack([np.interp(times, t, values[:, j]) for j in range(values.shape[1])])


# --- the scene -------------------------------------------------------------------------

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
    from ..loop.drawing import Machine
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
    q = _at(run.t, run.q, frames)
    parts = [[p for p in machine.parts(row) if p.name != 'desired_path'] for row in q]
    F = len(frames)
    if run.system in FOLLOW:     # a cube around the output point, moving with it
        centre = _at(run.y_t, trace, frames) if len(trace) else np.zeros((F, 3))
        half = FOLLOW[run.system] * machine.size / 2
        return Scene(machine, frames, q, parts, path, trace, targets, centre - half,
                     centre + half, True)
    allp = np.vstack([motion] + [p.outline() for frame in parts for p in frame])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = MARGIN * max(float(np.max(hi - lo)), 1e-3)
    return Scene(machine, frames, q, parts, path, trace, targets, np.tile(lo - pad, (F, 1)),
                 np.tile(hi + pad, (F, 1)), False)


# --- drawing ---------------------------------------------------------------------------

PLANE = {'xz': (0, 2), 'xy': (0, 1)}
AXIS_LABELS = {'ship': ('east [m]', 'north [m]', 'up [m]'),
               'aircraft': ('east [m]', 'north [m]', 'up [m]')}


def _darker(color: tuple) -> tuple:
    r, g, b, a = color
    return (0.6 * r, 0.6 * g, 0.6 * b, a)


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (monotone chain) of 2-D points, counter-clockwise."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out
    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


class Painter:
    """Draws parts on a 2-D axes (a plane of the world) or a 3-D axes."""

    def __init__(self, ax: Any, view: str, points_per_unit: float) -> None:
        self.ax, self.view, self.ppu = ax, view, points_per_unit

    def lw(self, width: float) -> float:
        return float(np.clip(width * self.ppu, 0.8, 6.0))

    def draw(self, part: Any, z: int) -> list:
        return self._draw3d(part) if self.view == '3d' else self._draw2d(part, z)

    def _draw2d(self, part: Any, z: int) -> list:
        from matplotlib.patches import Circle, Polygon
        i, j = PLANE[self.view]
        ax = self.ax
        if part.kind == 'line':
            return ax.plot(part.points[:, i], part.points[:, j], '-', color=part.color,
                           lw=self.lw(part.size[0]), zorder=z, solid_capstyle='round')
        if part.kind == 'points':
            return [ax.scatter(part.points[:, i], part.points[:, j], color=part.color,
                               s=max(4.0, (part.size[0] * self.ppu) ** 2), zorder=z)]
        if part.kind == 'sphere':
            patch = Circle((part.center[i], part.center[j]), part.size[0] / 2, fc=part.color,
                           ec=_darker(part.color), lw=0.8, zorder=z)
        else:
            hull = _hull(part.outline()[:, [i, j]])
            if len(hull) < 3:
                return ax.plot(hull[:, 0], hull[:, 1], color=part.color, zorder=z)
            patch = Polygon(hull, closed=True, fc=part.color, ec=_darker(part.color), lw=0.8,
                            zorder=z)
        ax.add_patch(patch)
        return [patch]

    def _draw3d(self, part: Any) -> list:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        ax = self.ax
        if part.kind == 'line':
            p = part.points
            return ax.plot(p[:, 0], p[:, 1], p[:, 2], '-', color=part.color,
                           lw=self.lw(part.size[0]))
        if part.kind in ('sphere', 'points'):
            p = part.points
            return ax.plot(p[:, 0], p[:, 1], p[:, 2], 'o', color=part.color,
                           mec=_darker(part.color), ms=max(3.0, part.size[0] * self.ppu))
        o = part.outline()
        if part.kind == 'box':    # corners ordered by (sx, sy, sz) in {-1, 1}^3
            faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4],
                     [1, 3, 7, 5]]
        else:                     # cylinder: rings 0..15 and 16..31
            faces = [[k, (k + 1) % 16, 16 + (k + 1) % 16, 16 + k] for k in range(16)]
            faces += [list(range(16)), list(range(16, 32))]
        coll = Poly3DCollection([o[f] for f in faces], facecolor=part.color,
                                edgecolor=_darker(part.color), linewidth=0.3)
        ax.add_collection3d(coll)
        return [coll]


def render(run: Run, scene: Scene, out: Path, *, fps: float, dpi: int) -> int:
    """Write the animation; returns the number of frames written."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib import animation
    fig = plt.figure(figsize=FIGSIZE)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.25, 1], hspace=0.35, wspace=0.28,
                          left=0.06, right=0.97, top=0.9, bottom=0.1)
    view = scene.machine.view
    ax_m = fig.add_subplot(gs[:, 0], projection='3d' if view == '3d' else None)
    ax_y = fig.add_subplot(gs[0, 1])
    ax_u = fig.add_subplot(gs[1, 1], sharex=ax_y)
    painter = Painter(ax_m, view, _setup_machine_axes(ax_m, run, scene, fig))
    trace_line = _draw_static_machine(ax_m, view, scene)
    cursors, dots = _draw_time_panels(ax_y, ax_u, run)
    title = fig.suptitle('', fontsize=11)
    drawn: list = []
    frame_t = scene.frames
    decimals = 2 if len(frame_t) < 2 or np.min(np.diff(frame_t)) >= 0.01 else 3

    def update(k: int) -> list:
        for artist in drawn:
            artist.remove()
        drawn.clear()
        for z, part in enumerate(scene.parts[k]):
            drawn.extend(painter.draw(part, 10 + z))
        t = frame_t[k]
        if scene.follow:
            _set_limits(ax_m, scene.lo[k], scene.hi[k])
        upto = scene.trace[run.y_t <= t + 1e-9] if len(scene.trace) else scene.trace
        _set_line(trace_line, view, upto)
        for c in cursors:
            c.set_xdata([t, t])
        for dot, (tt, vals, scale) in dots:
            v = _at(tt, vals, np.array([t]))[0] / scale
            dot.set_data(np.full(len(v), t), v)
        title.set_text(f'{run.system}: t = {t:.{decimals}f} s')
        return drawn

    anim = animation.FuncAnimation(fig, update, frames=len(frame_t), blit=False,
                                   cache_frame_data=False, repeat=False)
    writer = (gif_writer(fps) if out.suffix.lower() == '.gif'
              else animation.FFMpegWriter(fps=fps, codec='libx264', extra_args=[
                  '-pix_fmt', 'yuv420p', '-vf', 'pad=ceil(iw/2)*2:ceil(ih/2)*2']))
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        anim.save(str(out), writer=writer, dpi=dpi)
    finally:
        plt.close(fig)
    return len(frame_t)


def gif_writer(fps: float) -> Any:
    """matplotlib's Pillow writer, with one palette for all frames and no dithering: the
    GIF stores only what changed from frame to frame (a few times smaller)."""
    from matplotlib import animation
    from PIL import Image

    class GifWriter(animation.PillowWriter):
        def finish(self) -> None:
            frames = [im.convert('RGB') for im in self._frames]
            sample = frames[:: max(1, len(frames) // PALETTE_SAMPLES)][:PALETTE_SAMPLES]
            w, h = sample[0].size
            montage = Image.new('RGB', (w, h * len(sample)))
            for k, im in enumerate(sample):
                montage.paste(im, (0, k * h))
            palette = montage.quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                                       dither=Image.Dither.NONE)
            indexed = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in frames]
            # GIF stores whole centiseconds (Pillow truncates): the nearest one
            indexed[0].save(self.outfile, save_all=True, append_images=indexed[1:],
                            duration=max(10, int(round(100 / self.fps)) * 10), loop=0)

    return GifWriter(fps=fps)


def _set_line(line: Any, view: str, pts: np.ndarray) -> None:
    if view == '3d':
        line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
    else:
        i, j = PLANE[view]
        line.set_data(pts[:, i], pts[:, j])


def _set_limits(ax: Any, lo: np.ndarray, hi: np.ndarray) -> None:
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])


def _setup_machine_axes(ax: Any, run: Run, scene: Scene, fig: Any) -> float:
    """Limits, labels, equal scales; returns points per world unit (for line widths)."""
    lo, hi = scene.lo[0], scene.hi[0]
    labels = AXIS_LABELS.get(run.system, ('x [m]', 'y [m]', 'z [m]'))
    bbox = ax.get_position()
    height_pt = bbox.height * fig.get_figheight() * 72
    width_pt = bbox.width * fig.get_figwidth() * 72
    if scene.machine.view == '3d':
        _set_limits(ax, lo, hi)
        ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-6)))
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
        ax.view_init(elev=22, azim=-58)
        ax.tick_params(labelsize=7)
        return 0.6 * min(height_pt, width_pt) / float(np.max(hi - lo))
    i, j = PLANE[scene.machine.view]
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlim(lo[i], hi[i])
    ax.set_ylim(lo[j], hi[j])
    ax.set_xlabel(labels[i])
    ax.set_ylabel(labels[j])
    ax.grid(True, alpha=0.25)
    ax.tick_params(labelsize=7)
    return min(height_pt / (hi[j] - lo[j]), width_pt / (hi[i] - lo[i]))


def _draw_static_machine(ax: Any, view: str, scene: Scene) -> Any:
    from ..loop.drawing.parts import PATH, PAYLOAD
    clip = {'axlim_clip': True} if scene.follow else {}

    def plot(p: np.ndarray, *args: Any, **kw: Any) -> list:
        if view == '3d':
            return ax.plot(p[:, 0], p[:, 1], p[:, 2], *args, **kw, **clip)
        i, j = PLANE[view]
        return ax.plot(p[:, i], p[:, j], *args, **kw)
    if len(scene.path):
        plot(scene.path, '--', color=PATH, lw=1.4, label='desired', zorder=5)
    if len(scene.targets):
        plot(scene.targets, 'x', color=PATH, ms=8, mew=2, label='goal', zorder=6)
    trace, = plot(np.zeros((0, 3)), '-', color=PAYLOAD, lw=1.2, label='actual', zorder=7)
    ax.legend(loc='lower left', bbox_to_anchor=(0.0, 1.0), ncol=3, fontsize=7,
              frameon=False)
    return trace


def _draw_time_panels(ax_y: Any, ax_u: Any, run: Run) -> tuple[list, list]:
    import matplotlib.pyplot as plt
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    dots = []
    for j, name in enumerate(run.model.output_names):
        c = colors[j % len(colors)]
        if len(run.yd):
            ax_y.plot(run.yd_t, run.yd[:, j], '--', color=c, lw=1.0)
        ax_y.plot(run.y_t, run.y[:, j], '-', color=c, lw=1.2, label=name)
    dot_y, = ax_y.plot([], [], 'o', color='k', ms=3)
    dots.append((dot_y, (run.y_t, run.y, np.ones(run.y.shape[1]))))
    ax_y.set_ylabel('outputs' + (f' (dashed: {run.desired_source})' if len(run.yd) else ''),
                    fontsize=8)
    ax_y.legend(loc='best', fontsize=7, ncol=min(4, run.model.m))
    if len(run.u):
        peak = np.maximum(np.max(np.abs(run.u), axis=0), 1e-12)
        for j, name in enumerate(run.model.u_names):
            ax_u.plot(run.u_t, run.u[:, j] / peak[j], '-', color=colors[j % len(colors)],
                      lw=1.0, label=f'{name} / {peak[j]:.3g}')
        dot_u, = ax_u.plot([], [], 'o', color='k', ms=3)
        dots.append((dot_u, (run.u_t, run.u, peak)))
        ax_u.set_ylim(-1.1, 1.1)
        ax_u.legend(loc='lower left', fontsize=7, ncol=min(4, len(run.model.u_names)))
    else:
        ax_u.text(0.5, 0.5, 'no inputs recorded', transform=ax_u.transAxes, ha='center')
    ax_u.set_ylabel(f'inputs / peak ({run.input_topic or "none"})', fontsize=8)
    ax_u.set_xlabel('t [s]')
    span = (run.t[0], max(run.t[-1], run.t[0] + 1e-6))
    ax_y.set_xlim(*span)
    cursors = []
    for ax in (ax_y, ax_u):
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        cursors.append(ax.axvline(run.t[0], color='k', lw=0.8, alpha=0.6))
    return cursors, dots


# --- command line ----------------------------------------------------------------------

def parse(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog='ul-inverse animate', description='Render a recorded '
                                'run (bag) as a GIF or an MP4: the machine, the desired and '
                                'actual paths, the outputs and the inputs over time.')
    p.add_argument('bag')
    p.add_argument('-o', '--out', help='FILE.gif or FILE.mp4 (default: the bag\'s name .gif)')
    p.add_argument('--fps', type=float, default=DEFAULT_FPS,
                   help=f'frames per second of the run (default {DEFAULT_FPS:g})')
    p.add_argument('--max-frames', type=int, default=DEFAULT_MAX_FRAMES,
                   help=f'at most this many frames (default {DEFAULT_MAX_FRAMES})')
    p.add_argument('--dpi', type=int, default=DEFAULT_DPI,
                   help=f'resolution: {FIGSIZE[0]:g} x {FIGSIZE[1]:g} in at this dpi '
                        f'(default {DEFAULT_DPI})')
    p.add_argument('--system', help='the machine (default: from the bag)')
    p.add_argument('--links', type=int, choices=(1, 2), help='elastic_arm with --system')
    p.add_argument('--params', help='parameter file (default: the model\'s defaults)')
    return p.parse_args(argv)


def check_output(out: Path) -> None:
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise AnimateError(f'{out}: the output must end in .gif or .mp4, not {suffix!r}')
    if suffix == '.mp4':
        from matplotlib import animation
        if not animation.writers.is_available('ffmpeg'):
            raise AnimateError(f'{out}: writing MP4 needs ffmpeg, which is not installed '
                               '(install it, or write a GIF: -o FILE.gif)')


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(list(sys.argv[1:] if argv is None else argv))
    if not (args.fps > 0 and math.isfinite(args.fps)):
        return _fail(f'--fps must be a positive number, got {args.fps:g}')
    if args.max_frames < 1:
        return _fail(f'--max-frames must be at least 1, got {args.max_frames}')
    if args.dpi < 10:
        return _fail(f'--dpi must be at least 10, got {args.dpi}')
    out = Path(args.out) if args.out else Path(args.bag).with_suffix('.gif')
    try:
        check_output(out)
        run = load_run(args.bag, system=args.system, params=args.params, links=args.links)
        frames = frame_times(float(run.t[0]), float(run.t[-1]), args.fps, args.max_frames)
        scene = build_scene(run, frames)
        n = render(run, scene, out, fps=args.fps, dpi=args.dpi)
    except AnimateError as exc:
        return _fail(str(exc))
    print(f'animate: {run.system} from {run.state_topic}, desired path from '
          f'{run.desired_source or "nothing"}, inputs from {run.input_topic or "nothing"}: '
          f'{n} frames at {args.fps:g} fps', file=sys.stderr)
    print(out)
    return 0


def _fail(message: str) -> int:
    print(f'ul-inverse animate: {message}', file=sys.stderr)
    return 2
