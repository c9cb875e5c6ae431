"""What every test file may use: the paths of the checkout, the small_disk fixture."""
import os
import subprocess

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
