"""What every test file may use: the paths of the checkout, the small_disk fixture; after
each test module, the ros2cli daemons its ``ros2`` calls started are stopped."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV_BIN = os.path.join(ROOT, '.venv', 'bin')


@pytest.fixture
def small_disk(tmp_path):
    """A 200 KiB tmpfs (needs root; skipped where mount is not permitted)."""
    mount = tmp_path / 'small'
    mount.mkdir()
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=200k', 'tmpfs', str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {done.stderr.strip()}')
    yield mount
    subprocess.run(['umount', '-l', str(mount)], capture_output=True)


@pytest.fixture(scope='module', autouse=True)
def _ros2_daemons_stopped():
    yield
    tools = sys.modules.get('ros2_tools')
    if tools is not None:
        tools.stop_daemons()
