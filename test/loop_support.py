"""Shared by the test_loop_* files: one run of the loop over DDS, read back as arrays."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ul_inverse.core.models import get_model
from ul_inverse.core.solver import Problem
from ul_inverse.app.loop_bag import read_run, tracking
from ul_inverse.app.loop_run import run_loop
from ul_inverse.app.scenarios import Scenario


def loop_run(sc: Scenario, folder: Path, name: str = 'run', **kw):
    """(result, arrays of the bag, model, nominal problem) of one run of ``sc``."""
    model = get_model(sc.system, {'links': sc.links} if sc.links else {})
    res = run_loop(sc, folder / f'{name}.mcap', log_dir=folder / f'{name}-logs', **kw)
    return res, read_run(res.bag, model), model, Problem(model)


def rms_after(problem, run, t_from: float) -> float:
    return tracking(problem, run, t_from)['rms']


def all_finite(run) -> bool:
    return all(np.all(np.isfinite(v)) for key in ('control', 'predicted_state')
               for v in run[key].values.values())
