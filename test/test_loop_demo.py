"""ul-inverse demo: the whole loop as processes, ending by itself, leaving the bag and the
plot under bags/ and printing the summary."""
import os
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros


def test_the_demo_runs_the_crane_loop_and_leaves_a_bag_and_a_plot(tmp_path):
    env = dict(os.environ, UL_INVERSE_BAGS=str(tmp_path / 'bags'))
    start = time.monotonic()
    # it ends by itself: the timeout only guards against a hang (its wall time, about a
    # minute on an idle machine, is printed, not asserted: it depends on the load)
    proc = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', 'demo'], env=env,
                          capture_output=True, text=True, timeout=600)
    elapsed = time.monotonic() - start
    print(f'demo: {elapsed:.1f} s wall', proc.stdout, proc.stderr[-2000:])
    assert proc.returncode == 0
    bags = sorted((tmp_path / 'bags').glob('overhead_crane-*.mcap'))
    pngs = sorted((tmp_path / 'bags').glob('overhead_crane-*.png'))
    assert len(bags) == 1 and len(pngs) == 1
    assert bags[0].stat().st_size > 100_000 and pngs[0].stat().st_size > 20_000
    assert 'tracking |y - y_d| after 2 s: RMS' in proc.stdout
    assert 'us/step' in proc.stdout and 'CPU s' in proc.stdout
    from ul_inverse.bag.reader import BagReader
    with BagReader(bags[0]) as reader:
        assert {'/control', '/outputs', '/desired_outputs', '/clock'} <= set(reader.topics)


def test_the_demo_runs_the_urdf_crane_on_the_mujoco_plant_within_1_cm(tmp_path):
    import re
    env = dict(os.environ, UL_INVERSE_BAGS=str(tmp_path / 'bags'))
    proc = subprocess.run([sys.executable, '-m', 'ul_inverse.app.cli', 'demo', '--engine',
                           'mujoco'], env=env, capture_output=True, text=True,
                          timeout=600)      # only a hang guard, as above (the load sets it)
    print(proc.stdout, proc.stderr[-2000:])
    assert proc.returncode == 0
    assert 'overhead_crane_urdf.yaml' in proc.stdout and 'plant engine mujoco' in proc.stdout
    assert len(list((tmp_path / 'bags').glob('overhead_crane_urdf-mujoco-*.mcap'))) == 1
    rms = float(re.search(r'after 2 s: RMS ([0-9.e+-]+),', proc.stdout).group(1))
    assert rms <= 0.01
