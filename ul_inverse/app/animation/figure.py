"""The movie: a figure of three panels (the machine with the desired path and the growing
trace; the outputs over time; the inputs, each over its peak, with a time cursor), redrawn
frame by frame, and the writers (a GIF with one palette, an MP4 by ffmpeg).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .painter import PLANE, Painter
from .run import Run
from .scene import Scene, columns_at

FIGSIZE = (9.6, 5.4)            # inches: 768 x 432 px at the default dpi
PALETTE_SAMPLES = 8             # frames that make the GIF's one palette
AXIS_LABELS = {'ship': ('east [m]', 'north [m]', 'up [m]'),
               'aircraft': ('east [m]', 'north [m]', 'up [m]')}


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
            v = columns_at(tt, vals, np.array([t]))[0] / scale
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
    from ...loop.drawing.parts import PATH, PAYLOAD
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
