"""What every test file may use: the paths of the checkout, the small_disk fixture (SmallDisk); after
each test module, the ros2cli daemons its ``ros2`` calls started are stopped."""
import contextlib
import os
import resource
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV_BIN = os.path.join(ROOT, '.venv', 'bin')


SMALL_DISK_BYTES = 200 * 1024


class SmallDisk:
    """A folder where a file cannot grow past SMALL_DISK_BYTES, in one of two ways:

    - ``tmpfs``: a tmpfs of that size (needs root; skipped where mount is not permitted):
      writes past it fail with ENOSPC, as on a full disk;
    - ``file_size_limit``: any folder, with RLIMIT_FSIZE at that size on the processes that
      write (``applied()`` for this one, ``limit(pid)`` for a child): writes past it fail with
      EFBIG, which the bag writer takes as a full disk (Python ignores SIGXFSZ, so the write
      returns the error rather than killing the process). No root needed.
    """

    def __init__(self, kind: str, path):
        self.kind, self.path = kind, path

    @contextlib.contextmanager
    def applied(self):
        """This process's file size limited while the block runs (tmpfs: nothing to do)."""
        if self.kind == 'tmpfs':
            yield
            return
        old = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (SMALL_DISK_BYTES, old[1]))
        try:
            yield
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, old)

    def fill(self) -> None:
        """Leave less room than a page: the tmpfs filled with a file; under the file size
        limit (call it within applied()), the limit lowered to 8 bytes."""
        if self.kind == 'file_size_limit':
            resource.setrlimit(resource.RLIMIT_FSIZE,
                               (8, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
            return
        with open(self.path / 'filler', 'wb', buffering=0) as f:
            try:
                while f.write(b'\0' * 4096):
                    pass
            except OSError:     # the disk is full now
                pass

    def limit(self, pid: int) -> None:
        """The running process ``pid``'s file size limited (tmpfs: nothing to do)."""
        if self.kind == 'file_size_limit':
            hard = resource.prlimit(pid, resource.RLIMIT_FSIZE)[1]
            resource.prlimit(pid, resource.RLIMIT_FSIZE, (SMALL_DISK_BYTES, hard))


@pytest.fixture(params=['tmpfs', 'file_size_limit'])
def small_disk(request, tmp_path):
    """A SmallDisk of each kind (see there)."""
    folder = tmp_path / 'small'
    folder.mkdir()
    if request.param == 'file_size_limit':
        yield SmallDisk('file_size_limit', folder)
        return
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={SMALL_DISK_BYTES}', 'tmpfs',
                           str(folder)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {done.stderr.strip()}')
    yield SmallDisk('tmpfs', folder)
    subprocess.run(['umount', '-l', str(folder)], capture_output=True)


@pytest.fixture(scope='module', autouse=True)
def _ros2_daemons_stopped():
    yield
    tools = sys.modules.get('ros2_tools')
    if tools is not None:
        tools.stop_daemons()
