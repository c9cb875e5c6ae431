"""Goals as users write them, sent to the running loop with ``ul-inverse goal --file``:
positions alone (no derivative columns), sampled every 1 ms and every 50 ms, at rest for
1 s before the move. The published control is compared with the closed form of the motion
the samples came from (test/flat.py, test/flat_cranes.py: no code shared with the model),
the rows at rest included: a start-up spike or a wrong first guess of the derivatives at
the ends of the samples would show there first.

The motion: a C4 rest-to-rest polynomial (its derivatives up to the 4th vanish at both
ends, so the inputs are continuous), 1 s at rest, the move, 1 s at rest; both nodes start
at rest at the file's first row (run_loop), the plant is the nominal model without an
offset, so what the feedforward publishes is all there is."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flat
import flat_cranes
from loop_support import loop_run
from ul_inverse.app.loop_run import GOAL_AT
from ul_inverse.app.scenarios import Scenario

pytestmark = pytest.mark.ros

REST = 1.0                  # s at rest at the start and at the end of the file
# p(x) = 126 x^5 - 420 x^6 + 540 x^7 - 315 x^8 + 70 x^9: p(0) = 0, p(1) = 1, p' .. p''''
# vanish at both ends
C4 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])


class RestToRest:
    """y(t) = y0 + (y1 - y0) p((t - t0) / T) for t0 <= t <= t0 + T, at rest outside."""

    def __init__(self, y0, y1, t0: float, T: float) -> None:
        self.y0, self.dy = np.asarray(y0, float), np.asarray(y1, float) - np.asarray(y0, float)
        self.t0, self.T = t0, T

    def derivative(self, t, k: int) -> np.ndarray:
        x = np.clip((np.asarray(t, float) - self.t0) / self.T, 0.0, 1.0)
        p = C4.deriv(k)(x) / self.T ** k if k else C4(x)
        return (self.y0 if k == 0 else 0.0) + np.outer(p, self.dy)


def goal_file(folder: Path, names, motion: RestToRest, end: float, spacing: float) -> Path:
    """The motion's positions at ``spacing`` from 0 to ``end``, a CSV with header t, names."""
    t = np.arange(0.0, end + spacing / 2, spacing)
    path = folder / f'goal-{spacing:g}.csv'
    np.savetxt(path, np.column_stack([t, motion.derivative(t, 0)]), delimiter=',',
               header=','.join(['t', *names]), comments='', fmt='%.17g')
    return path


def run_goal(tmp_path: Path, system: str, names, motion: RestToRest, end: float,
             spacing: float, ff: dict | None = None, **settings):
    """One loop run of the file goal (``settings`` for both nodes, ``ff`` for the
    feedforward alone); (ticks t, published u, closed-form time of t)."""
    sc = Scenario(system, file=str(goal_file(tmp_path, names, motion, end, spacing)),
                  plant_params=dict(settings), ff_params={**settings, **(ff or {})})
    res, run, model, problem = loop_run(sc, tmp_path)
    status = run['status'][-1]
    assert int(status['goals_accepted']) == 1 and status['failed_windows'] == '0', status
    t = run['control'].t
    return t, run['control'].values['effort'], t - GOAL_AT     # the file's time 0 at GOAL_AT


@pytest.mark.parametrize('spacing, dt, bound, rest_bound', [
    # of the peak of F: measured 4.5e-4 (1 ms samples), 1.9e-5 (20 ms and 50 ms), 2.7e-3
    # (1 ms samples solved at 5 ms steps), each at the first ticks of the move, where the
    # 5th derivative jumps from 0; at rest 5e-21, 3.1e-12, 5.9e-14 and 2.4e-11 N
    (0.001, None, 1.5e-3, 1e-12),
    (0.02, None, 6e-5, 1e-11),
    (0.05, None, 6e-5, 2e-13),
    (0.001, 0.005, 8e-3, 1e-10),
])
def test_two_mass_follows_a_file_of_positions(tmp_path, spacing, dt, bound, rest_bound):
    """At the feedforward's steps (dt, default 1 ms) finer and coarser than the samples."""
    motion = RestToRest([0.0], [1.0], REST, 3.0)
    t, u, tf = run_goal(tmp_path, 'two_mass', ['s'], motion, REST + 3.0 + REST, spacing,
                        ff={'dt': dt} if dt else None)
    D = np.array([motion.derivative(tf, k)[:, 0] for k in range(5)])
    _, _, F = flat.two_mass(D, m1=1.0, m2=1.0, k=100.0, d=0.5)
    peak = float(np.max(np.abs(F)))
    err = np.abs(u - F)
    at_rest = tf < REST
    print(f'{spacing * 1e3:g} ms samples: F against the closed form, max {err.max():.3g} N '
          f'({err.max() / peak:.3g} of the peak {peak:.3g} N) at t = '
          f'{t[np.argmax(err[:, 0])]:.3f} s; at rest before the move max |F| '
          f'{np.max(np.abs(u[at_rest])):.3g} N over {np.count_nonzero(at_rest)} ticks')
    assert np.count_nonzero(at_rest) > 100
    assert np.max(np.abs(u[at_rest])) <= rest_bound
    assert err.max() <= bound * peak


# of each input's dynamic peak; measured F1 1.1e-2, F2 1.6e-3, Mw 7.6e-8 (overhead) and Mb
# 7.3e-3, F 2.5e-3, Mw 2.1e-7 (rotary), each at the first tick of the move (t = 1.005 s), the
# corner where the motion's 5th derivative jumps from 0 and the inputs' slope with it (a
# step of the method there, not the samples: the offline solve at 5 ms with the exact
# file has 4.3e-2 for Mb); 1.8e-3 / 1.2e-3 after it. At rest before the move: 3.5e-18 and
# 2.1e-8 of the peaks.
CRANE_BOUNDS = {'overhead_crane': [3.3e-2, 5e-3, 3e-7], 'rotary_crane': [2.2e-2, 7.5e-3, 6e-7]}
REST_BOUND = 1e-7


@pytest.mark.parametrize('system, y0, y1', [
    ('overhead_crane', [0.0, 0.0, -4.0], [1.0, 0.5, -3.0]),
    ('rotary_crane', [4.0, 1.0, -4.0], [3.0, 2.5, -3.5]),
])
def test_a_crane_follows_a_file_of_positions_sampled_every_ms(tmp_path, system, y0, y1):
    """Payload x, y, z (positions alone, 1 ms): F1, F2, Mw (overhead) or Mb, F, Mw (rotary)
    against the closed form, each relative to its dynamic peak (the static Mw holding the
    payload is in both and left out of the peak only). Limits off: at the corner of the
    move F1 changes at 2666 N/s, beyond config/limits/overhead_crane.yaml (this is about
    the accuracy, the limits have tests of their own)."""
    from ul_inverse.core.models import get_model
    model = get_model(system)
    motion = RestToRest(y0, y1, REST, 4.0)
    t, u, tf = run_goal(tmp_path, system, list(model.output_names), motion,
                        REST + 4.0 + REST, 0.001, limits_file='none')
    exact = getattr(flat_cranes, system)(motion, tf).u
    dyn = np.max(np.abs(exact - exact[0]), axis=0)
    err = np.max(np.abs(u - exact), axis=0) / dyn
    at_rest = tf < REST
    rest_err = np.max(np.abs(u[at_rest] - exact[at_rest]), axis=0) / dyn
    print(f'{system}, 1 ms samples: u against the closed form, max {err.tolist()} of the '
          f'dynamic peaks {np.round(dyn, 2).tolist()} at t = '
          f'{[round(float(t[i]), 3) for i in np.argmax(np.abs(u - exact), axis=0)]}; at rest '
          f'before the move {rest_err.tolist()} over {np.count_nonzero(at_rest)} ticks')
    assert np.count_nonzero(at_rest) > 100
    assert np.all(rest_err <= REST_BOUND)
    assert np.all(err <= CRANE_BOUNDS[system])
