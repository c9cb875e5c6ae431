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
from pathlib import Path
from typing import Sequence

from .animation.figure import FIGSIZE, render
from .animation.run import AnimateError, load_run
from .animation.scene import build_scene, frame_times

DEFAULT_FPS = 15.0
DEFAULT_MAX_FRAMES = 300
DEFAULT_DPI = 80
FORMATS = ('.gif', '.mp4')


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
