"""The recorder as a process, from Python, without loading rclpy:
:func:`start_recording` starts ``ul-inverse record`` and returns a :class:`Recording`, whose
``wait_for_topics`` waits for its subscriptions and ``stop()`` ends it cleanly (SIGINT: the
bag is finished). Also the lines the recorder says on stderr (``READY_PREFIX``,
``MATCHED_PREFIX``), for whoever reads its log."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ..bag.errors import BagError

READY_PREFIX = 'recorder: recording '   # + TOPIC (TYPE): its subscription is made
MATCHED_PREFIX = 'recorder: matched '   # + TOPIC: a publisher of it has matched


@dataclass
class Recording:
    """A recorder process started by :func:`start_recording`."""
    process: subprocess.Popen
    path: Path
    topics: dict[str, str] = field(default_factory=dict)     # topic -> type, as subscribed
    stderr_lines: list[str] = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def wait_for_topics(self, names: Sequence[str], timeout: float = 10.0) -> bool:
        """Until the recorder subscribed to all ``names`` (absolute); False on timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._lock:
                if all(n in self.topics for n in names):
                    return True
            if self.process.poll() is not None:
                return False
            time.sleep(0.05)
        return False

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, wait for the bag to be finished; the exit status (kills on timeout)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()


def start_recording(output: str | os.PathLike | None = None, topics: Sequence[str] = (), *,
                    extra_args: Sequence[str] = (), env: dict[str, str] | None = None,
                    timeout: float = 20.0) -> Recording:
    """Start ``ul-inverse record`` as a process of this Python; returns once the bag exists.

    ``extra_args`` e.g. ``['--ros-args', '-r', '__ns:=/robot']``. Stop it with
    :meth:`Recording.stop`.
    """
    cmd = [sys.executable, '-m', 'ul_inverse.app.cli', 'record', *topics]
    if output is not None:
        cmd += ['-o', os.fspath(output)]
    cmd += list(extra_args)
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=env)
    line = _readline(process, timeout)
    if not line:
        process.wait(5)
        err = process.stderr.read() if process.stderr else ''
        raise BagError(f'the recorder did not start: {err.strip().splitlines()[-1] if err.strip() else "no output"}')
    recording = Recording(process, Path(line.strip()))

    def follow() -> None:
        assert process.stderr is not None
        for text in process.stderr:
            with recording._lock:
                recording.stderr_lines.append(text.rstrip('\n'))
                if text.startswith(READY_PREFIX):
                    name, _, rest = text[len(READY_PREFIX):].strip().partition(' ')
                    recording.topics[name] = rest.strip('()')
    threading.Thread(target=follow, daemon=True).start()
    return recording


def _readline(process: subprocess.Popen, timeout: float) -> str:
    result: list[str] = []
    reader = threading.Thread(target=lambda: result.append(process.stdout.readline()),
                              daemon=True)
    reader.start()
    reader.join(timeout)
    return result[0] if result else ''
