"""Starting and stopping the loop's nodes as separate processes (the demo, the tests).

A ``Loop`` holds a private ROS_DOMAIN_ID (reserved with a lock file, so concurrent runs on
one machine do not hear each other), discovery on localhost only (with the quicker
announcements of ``config/fastdds_discovery.xml``), and the processes it started; each
logs to its own file. Leaving the ``with`` block stops every process it
started: SIGINT, then SIGTERM, then SIGKILL, each by its own pid.

``wrap`` runs processes under a command prefix, e.g. ``ip netns exec HOST`` to put them on
another (emulated) host (test/test_cross_host.py); ``ip netns exec`` execs the command, so
the pid is still the node's own.

No ROS import here: the processes are ``python -m ul_inverse.app.cli <subcommand> ...``
(``start``) or any other command (``start_command``: the tests' helpers, ``ros2``).
"""
from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

DOMAIN_IDS = range(1, 101)          # usable ROS_DOMAIN_IDs on Linux (ports below 32768)
LOCK_DIR = Path(tempfile.gettempdir()) / 'ul_inverse-domains'
STOP_GRACE = 5.0                    # s between SIGINT, SIGTERM and SIGKILL
CPU_SAMPLE_PERIOD = 0.25            # s between samples of the processes' CPU times
DISCOVERY_PROFILE = 'fastdds_discovery.xml'     # in config/


class LoopError(RuntimeError):
    """A process of the loop failed to start or ended badly."""


def ros_value(value: Any) -> str:
    """A value as written after ``-p name:=`` (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if ('.' in repr(value) or 'e' in repr(value)) else f'{value}.0'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(ros_value(float(v) if isinstance(v, int) and
                                         not isinstance(v, bool) else v) for v in value) + ']'
    return str(value)


def ros_args(params: Mapping[str, Any] | None = None, params_files: Sequence[str] = ()
             ) -> list[str]:
    """``--ros-args --params-file F ... -p name:=value ...`` (files first: -p wins)."""
    out = ['--ros-args']
    for f in params_files:
        out += ['--params-file', str(f)]
    for k, v in (params or {}).items():
        out += ['-p', f'{k}:={ros_value(v)}']
    return out


def discovery_profile() -> Path | None:
    """config/fastdds_discovery.xml: quicker discovery for processes that join late."""
    from ..paths import config_dir
    path = config_dir() / DISCOVERY_PROFILE
    return path if path.is_file() else None


def reserve_domain_id() -> tuple[int, Any]:
    """A ROS_DOMAIN_ID nobody else on this machine holds, and its lock (keep it open)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(DOMAIN_IDS)
    random.shuffle(ids)
    for i in ids:
        f = open(LOCK_DIR / f'{i}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        return i, f
    raise LoopError('no free ROS_DOMAIN_ID (all of 1..100 are held by other runs)')


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen
    log: Path
    started: float

    @property
    def pid(self) -> int:
        return self.popen.pid

    def running(self) -> bool:
        return self.popen.poll() is None

    def wait(self, timeout: float) -> int:
        """Its exit code once it ended by itself; LoopError (with its log) if it does not
        within ``timeout`` s."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise LoopError(f'{self.name} did not end within {timeout:g} s; log:\n'
                            f'{self.tail()}') from None

    def lines(self) -> list[str]:
        """What it wrote so far (stdout and stderr), line by line, without the first line
        ``$ command``."""
        return self._log_lines()[1:]

    def tail(self, lines: int = 30) -> str:
        """The last ``lines`` lines of its log (the command line first, if in)."""
        return '\n'.join(self._log_lines()[-lines:])

    def _log_lines(self) -> list[str]:
        try:
            return self.log.read_text(errors='replace').splitlines()
        except OSError:
            return []

    def wait_for_line(self, pred: Callable[[str], bool], timeout: float) -> str | None:
        """The first line of its output for which ``pred`` is true, once it is there; None
        on timeout, or when it ended without it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ended = not self.running()
            line = next((x for x in self.lines() if pred(x)), None)
            if line is not None or ended:
                return line
            time.sleep(0.05)
        return None


class Loop:
    """Processes of one run, in one private ROS domain."""

    def __init__(self, log_dir: str | Path | None = None, *, env: Mapping[str, str] | None = None,
                 python: str = sys.executable,
                 wrap: Mapping[str, Sequence[str]] | None = None):
        self.domain_id, self._lock = reserve_domain_id()
        self.log_dir = Path(log_dir or tempfile.mkdtemp(prefix='ul_inverse-loop-'))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.python = python
        self.env = dict(os.environ)
        self.env.update({'ROS_DOMAIN_ID': str(self.domain_id),
                         'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                         'PYTHONUNBUFFERED': '1'})
        self.env.pop('ROS_LOCALHOST_ONLY', None)
        profile = discovery_profile()
        if profile is not None and 'FASTRTPS_DEFAULT_PROFILES_FILE' not in self.env:
            self.env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
        self.env.update(env or {})
        # process name (or its name without a trailing number, or '*') -> command prefix
        self.wrap = {k: [str(a) for a in v] for k, v in (wrap or {}).items()}
        self.procs: dict[str, Proc] = {}
        self.cpu: dict[str, float] = {}     # s of CPU (user + system), last sample
        self._sampling = threading.Event()
        self._sampler = threading.Thread(target=self._sample_cpu, daemon=True)
        self._sampler.start()

    def _sample_cpu(self) -> None:
        try:
            import psutil
        except ImportError:
            return
        while not self._sampling.wait(CPU_SAMPLE_PERIOD):
            for name, p in list(self.procs.items()):
                if p.running():
                    try:
                        t = psutil.Process(p.pid).cpu_times()
                        self.cpu[name] = t.user + t.system
                    except psutil.Error:
                        pass

    def __enter__(self) -> 'Loop':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
        self._sampling.set()
        self._lock.close()

    def start(self, name: str, args: Sequence[str], **kw: Any) -> Proc:
        """Start ``python -m ul_inverse.app.cli ARGS`` as ``name`` (see :meth:`start_command`)."""
        return self.start_command(name, [self.python, '-m', 'ul_inverse.app.cli', *args], **kw)

    def start_command(self, name: str, cmd: Sequence[Any], *, env: Mapping[str, str] | None = None,
                      cwd: str | Path | None = None) -> Proc:
        """Start any command as ``name``: in the loop's domain and environment (``env``
        added), under its prefix (``wrap``), in a session of its own, with SIGINT at its
        default (a process started in the background of a non-interactive shell would
        inherit it ignored); stdout and stderr to <log_dir>/<name>.log, after a first line
        ``$ command``. Stopped with the loop."""
        if name in self.procs and self.procs[name].running():
            raise LoopError(f'{name} is already running')
        log = self.log_dir / f'{name}.log'
        cmd = [*self.prefix(name), *[str(a) for a in cmd]]
        with open(log, 'w') as out:
            out.write('$ ' + ' '.join(cmd) + '\n')
            out.flush()
            popen = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                     env={**self.env, **(env or {})}, cwd=cwd,
                                     start_new_session=True, preexec_fn=_sigint_default)
        proc = Proc(name, popen, log, time.monotonic())
        self.procs[name] = proc
        return proc

    def prefix(self, name: str) -> list[str]:
        """The command prefix ``name`` runs under (``wrap``): by its name, its name without
        a trailing number (goal2 -> goal), or '*'; none by default."""
        for key in (name, name.rstrip('0123456789'), '*'):
            if key in self.wrap:
                return list(self.wrap[key])
        return []

    def wait(self, name: str, timeout: float) -> int:
        """Wait for ``name`` to end by itself; LoopError (with its log) if it does not."""
        return self.procs[name].wait(timeout)

    def stop(self, name: str, grace: float = STOP_GRACE) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL (each after ``grace`` s) to ``name``'s pid;
        then SIGKILL to what is left of its process group (every process here starts a
        session of its own: the nodes of a ``ros2 launch`` killed before it could stop
        them would run on)."""
        proc = self.procs[name]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not proc.running():
                break
            try:
                os.kill(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.popen.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                continue
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass                                # (the group is empty: the usual case)
        return proc.popen.poll()

    def stop_all(self, grace: float = STOP_GRACE) -> dict[str, int | None]:
        """Stop every running process (all get SIGINT first, then the stragglers)."""
        running = [p for p in self.procs.values() if p.running()]
        for p in running:
            try:
                os.kill(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        for p in running:
            try:
                p.popen.wait(timeout=max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                pass
        for p in running:
            self.stop(p.name, grace)            # (stragglers; then each one's group)
        return {name: p.popen.poll() for name, p in self.procs.items()}

    def tail(self, name: str, lines: int = 30) -> str:
        """The last ``lines`` lines of ``name``'s log (the command line first, if in)."""
        return self.procs[name].tail(lines)

    def wait_for_log(self, name: str, text: str, timeout: float) -> bool:
        """True once ``text`` appears in ``name``'s output (False on timeout or exit)."""
        return self.procs[name].wait_for_line(lambda line: text in line, timeout) is not None


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
