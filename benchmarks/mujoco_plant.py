#!/usr/bin/env python3
"""Speed of the plant's two engines and of the models built from URDFs, as one JSON document.

    .venv/bin/python benchmarks/mujoco_plant.py [--quick]

* ``plant``: simulated seconds per wall second at 1 kHz (h = 1 ms), advancing 5 steps per
  call as the plant node does at its default step_period of 5 ms, for the MuJoCo plant
  (``MujocoSim``) and the model's own RK4 plant (``PlantSim``) on the same machine in the same
  run, interleaved: open loop (the solved feedforward) and under the configured gains
  (closed on the solved plan). The simulation alone, no DDS: the node's ceiling. Best of the
  repeats; ``*_cpu_s``: the thread's CPU time, less disturbed by other load;
  ``mj_step_us``: MuJoCo's step alone (the rest of ``mujoco_us_per_step`` is the Python loop
  around it: the feedback law, the indexing).
* ``urdf_build``: building the model of a URDF model file the first time in a process (the
  file's contents made new by a comment, so the in-process cache misses; best of the
  repeats) and when cached (the same contents again).
* ``kernel``: the compiled kernel's speed for the payload arm, the URDF crane and the
  built-in crane (bdf4, a 2 s window at 1 ms: ``bench.bench_method`` of benchmarks/run).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

from bench import bench_method, machine  # noqa: E402
from ul_inverse.core import urdf  # noqa: E402
from ul_inverse.core.modelfile import load_model_file  # noqa: E402
from ul_inverse.core.models import get_model  # noqa: E402
from ul_inverse.core.problem import Problem  # noqa: E402
from ul_inverse.core.solver import solve  # noqa: E402
from ul_inverse.core.stepper import Options  # noqa: E402
from ul_inverse.core.trajectory import RestToRest  # noqa: E402
from ul_inverse.loop.gains import default_gains  # noqa: E402
from ul_inverse.loop.mujoco_plant import MujocoSim  # noqa: E402
from ul_inverse.loop.simulation import PlantSim  # noqa: E402
from ul_inverse.paths import config_dir  # noqa: E402

MODELS = os.path.join(ROOT, 'config', 'models')
H = 1e-3            # s: the plant's default rate, 1 kHz
CHUNK = 5           # steps per advance: the node's default step_period / h
# system (model file or built-in), rest-to-rest move (from, to, duration)
MOVES = {
    'overhead_crane_urdf.yaml': ([0.0, 0.0, -1.0], [2.0, 1.0, -3.0], 6.0),
    'payload_arm_urdf.yaml': ([0.55, 0.0, -0.1, 0.0], [0.25, 0.45, 0.05, 0.3], 3.0),
    'elastic_arm_urdf.yaml': ([-1.2, 0.4], [-0.3, 1.1], 3.0),
    'overhead_crane': ([0.0, 0.0, -1.0], [2.0, 1.0, -3.0], 6.0),
}
ENGINES = {'mujoco': MujocoSim, 'rk4': PlantSim}


def system_path(name: str) -> str:
    return os.path.join(MODELS, name) if name.endswith('.yaml') else name


def feedforward(problem: Problem, name: str):
    y0, y1, T = MOVES[name]
    return RestToRest(y0, y1, 0.0, T), solve(problem, RestToRest(y0, y1, 0.0, T),
                                             Options(dt=H))


def run_plant(engine, problem, result, gains) -> tuple[float, float]:
    """(wall s, CPU s) of the move after its first chunk in chunks of CHUNK steps (the
    set-up and the first chunk, where PlantSim builds its step function, not counted)."""
    N = (len(result.t) - 1) // CHUNK * CHUNK
    sim = engine(problem, result.q[0], result.v[0], h=H, gains=gains)
    sim.advance(result.u[:CHUNK], result.q[:CHUNK], result.v[:CHUNK])
    t0, c0 = time.perf_counter(), time.thread_time()
    for j in range(CHUNK, N, CHUNK):
        sim.advance(result.u[j:j + CHUNK], result.q[j:j + CHUNK], result.v[j:j + CHUNK])
    return time.perf_counter() - t0, time.thread_time() - c0


def bench_plant(name: str, repeats: int) -> list[dict]:
    problem = Problem(get_model(system_path(name)))
    _, result = feedforward(problem, name)
    sim_s = ((len(result.t) - 1) // CHUNK - 1) * CHUNK * H
    out = []
    for loop in ('open', 'feedback'):
        gains = None if loop == 'open' else \
            default_gains(problem, config_dir(), result.q[0], result.u[0])
        best = {e: (np.inf, np.inf) for e in ENGINES}
        for _ in range(repeats):
            for e, engine in ENGINES.items():
                wall, cpu = run_plant(engine, problem, result, gains)
                best[e] = (min(best[e][0], wall), min(best[e][1], cpu))
        entry = {'system': name, 'loop': loop, 'rate_hz': 1 / H, 'steps_per_call': CHUNK,
                 'simulated_s': sim_s}
        for e in ENGINES:
            entry[f'{e}_sim_s_per_wall_s'] = sim_s / best[e][0]
            entry[f'{e}_sim_s_per_cpu_s'] = sim_s / best[e][1]
            entry[f'{e}_us_per_step'] = best[e][0] / sim_s * H * 1e6
        entry['mujoco_vs_rk4_wall'] = best['rk4'][0] / best['mujoco'][0]
        entry['mj_step_us'] = mj_step_us(problem, result, repeats)
        out.append(entry)
    return out


def mj_step_us(problem, result, repeats: int) -> float:
    """MuJoCo's own RK4 step (mj_step alone, the feedforward's first input held), best of."""
    import mujoco
    sim = MujocoSim(problem, result.q[0], result.v[0], h=H)
    sim.data.ctrl[sim.act] = result.u[0]
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(1000):
            mujoco.mj_step(sim.mj, sim.data)
        best = min(best, (time.perf_counter() - t0) / 1000)
    return best * 1e6


def bench_build(name: str, repeats: int) -> dict:
    """First build (new contents each time) and cached load of a URDF model file."""
    folder = tempfile.mkdtemp(prefix='ul_inverse-bench-urdf-')
    try:
        text = open(os.path.join(MODELS, name)).read()
        urdf_file = next(line.split(':', 1)[1].strip() for line in text.splitlines()
                         if line.startswith('urdf:'))
        shutil.copy(os.path.join(MODELS, urdf_file), folder)
        path = os.path.join(folder, name)
        first, cached = [], []
        for i in range(repeats):
            with open(path, 'w') as f:
                f.write(text + f'\n# build {i} {time.time()}\n')
            builds = urdf.STATS['builds']
            t0 = time.perf_counter()
            model = load_model_file(path)
            first.append(time.perf_counter() - t0)
            assert urdf.STATS['builds'] == builds + 1
            t0 = time.perf_counter()
            again = load_model_file(path)
            cached.append(time.perf_counter() - t0)
            assert again is model
        return {'system': name, 'first_ms': min(first) * 1e3, 'first_median_ms':
                float(np.median(first)) * 1e3, 'cached_ms': min(cached) * 1e3}
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def bench_kernel(name: str, repeats: int) -> dict:
    problem = Problem(get_model(system_path(name)))
    t0 = time.perf_counter()
    problem.kernel          # compiled the first time, then loaded from the disk cache
    load_s = time.perf_counter() - t0
    traj, _ = feedforward(problem, name)
    entry = bench_method(problem, traj, 'bdf4', repeats, ('chord',))
    return {'system': name, 'method': 'bdf4', 'dt': H, 'kernel_load_s': load_s,
            'compiled': problem.kernel.compiled,
            **{k: entry[k] for k in ('steps_per_s', 'window_2s_ms', 'window_2s_cpu_ms',
                                     'newton_iters_per_step', 'status')},
            'real_time_factor': entry['steps_per_s'] * H}


def main(argv) -> int:
    parser = argparse.ArgumentParser(prog='benchmarks/mujoco_plant.py')
    parser.add_argument('--quick', action='store_true', help='fewer repeats')
    args = parser.parse_args(argv)
    repeats = 2 if args.quick else 5
    doc = {'machine': machine(),
           'plant': [e for name in MOVES if name.endswith('.yaml')
                     for e in bench_plant(name, repeats)],
           'urdf_build': [bench_build(name, repeats) for name in MOVES if name.endswith('.yaml')],
           'kernel': [bench_kernel(name, repeats) for name in
                      ('payload_arm_urdf.yaml', 'overhead_crane_urdf.yaml', 'overhead_crane')],
           'notes': 'one core; best of the repeats, the engines interleaved in every repeat; '
                    'plant: the simulation alone (no DDS), 5 steps per call as the node at '
                    'its default step_period; sim_s_per_wall_s is the real-time factor'}
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
