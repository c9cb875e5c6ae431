"""The real ROS 2 command-line tools for tests: ``ros2`` (ros2cli, param, action, topic,
lifecycle, launch) in this venv.

A ROS user has them from their ROS install; here they come as wheels built from the
upstream jazzy branches (``UL_INVERSE_ROS2_CLI``, default ../shared/ros2-cli/wheels beside
the repository). ``require_ros2()`` installs them into the test venv when they are not
there yet, and skips the test with the reason when neither is available.
"""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WHEELS = Path(os.environ.get('UL_INVERSE_ROS2_CLI',
                             ROOT.parent / 'shared' / 'ros2-cli' / 'wheels'))
ROS2 = Path(sys.executable).with_name('ros2')
# what the wheels need from the package registry (their README)
REGISTRY_PINS = ('osrf-pycommon==2.0.2', 'catkin-pkg==1.1.1', 'argcomplete==3.9.1')


def _have_ros2() -> bool:
    probe = subprocess.run([sys.executable, '-c', 'import ros2cli, ros2param, ros2action, '
                            'ros2launch, launch_ros, rosidl_runtime_py'],
                           capture_output=True)
    return probe.returncode == 0 and ROS2.is_file()


def require_ros2() -> Path:
    """The ``ros2`` executable of this venv (installed from the wheels if needed; one test
    process at a time installs, under a lock in the venv, as the suite runs in several)."""
    if _have_ros2():
        return ROS2
    wheels = sorted(WHEELS.glob('*.whl')) if WHEELS.is_dir() else []
    if not wheels:
        pytest.skip(f'the ROS 2 command-line tools are not installed and there are no wheels '
                    f'in {WHEELS} (set UL_INVERSE_ROS2_CLI)')
    with open(Path(sys.prefix) / '.ros2-cli-install.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _have_ros2():        # (another process may have installed them meanwhile)
            _install(wheels)
    if not _have_ros2():
        pytest.skip('the ROS 2 command-line tools installed but do not import')
    return ROS2


def _install(wheels: list[Path]) -> None:
    pip = [sys.executable, '-m', 'pip', 'install', '-q', '--disable-pip-version-check']
    for cmd in (pip + list(REGISTRY_PINS), pip + ['--no-deps', *map(str, wheels)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            pytest.skip(f'installing the ROS 2 command-line tools failed: '
                        f'{proc.stderr.strip().splitlines()[-1:]}')


def require_interfaces() -> None:
    """Skip unless ul_inverse_interfaces (the action; built by ./setup.sh) imports."""
    probe = subprocess.run([sys.executable, '-c', 'from ul_inverse_interfaces.action import '
                            'FollowOutputs'], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip('ul_inverse_interfaces is not built in this venv (./setup.sh builds it): '
                    + (probe.stderr.strip().splitlines() or [''])[-1])


_DAEMON_ENVS: dict[str, dict] = {}     # ROS_DOMAIN_ID -> an environment of that domain


def stop_daemons() -> None:
    """``ros2 daemon stop`` in every domain ``ros2`` ran in since the last call: ros2cli
    leaves a daemon per domain running after the verbs that use it; it would outlive the
    test and serve the next test given the same domain a graph cached from this one
    (conftest.py calls this after each test module)."""
    for env in _DAEMON_ENVS.values():
        subprocess.run([str(ROS2), 'daemon', 'stop'], env=env, capture_output=True,
                       timeout=60)
    _DAEMON_ENVS.clear()


def ros2(loop, *args: str, timeout: float = 60.0, check: bool = False
         ) -> subprocess.CompletedProcess:
    """``ros2 ARGS`` in the loop's ROS domain; output as text."""
    _DAEMON_ENVS.setdefault(loop.env.get('ROS_DOMAIN_ID', '0'), dict(loop.env))
    proc = subprocess.run([str(ROS2), *args], env=loop.env, capture_output=True, text=True,
                          timeout=timeout)
    if check:
        assert proc.returncode == 0, f'ros2 {" ".join(args)}: {proc.stdout}\n{proc.stderr}'
    return proc


def echo_once(loop, topic: str, msg_type: str, timeout: float = 60.0) -> str:
    """``ros2 topic echo --once TOPIC TYPE``: the first message it gets. The type is given
    so that the echo subscribes at once; without it, it looks the topic up in the graph and
    gives up ("does not appear to be published yet") when discovery is slow (a busy
    machine)."""
    return ros2(loop, 'topic', 'echo', '--once', topic, msg_type, timeout=timeout).stdout


def wait_until(what, timeout: float, period: float = 0.2):
    """``what()``'s first true value within ``timeout`` s, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = what()
        if value:
            return value
        time.sleep(period)
    return None


PACKAGE_FILES = ('setup.py', 'setup.cfg', 'package.xml', 'README.md', 'resource', 'config',
                 'launch', 'ul_inverse')


def colcon_workspace(ws: Path) -> Path:
    """A copy of the package built with ``colcon build`` in ``ws`` (src/ul_inverse); the
    install prefix of ul_inverse."""
    import shutil
    src = ws / 'src' / 'ul_inverse'
    src.mkdir(parents=True)
    for name in PACKAGE_FILES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns('__pycache__'))
        elif path.exists():
            shutil.copy2(path, src / name)
    colcon = Path(sys.executable).with_name('colcon')
    proc = subprocess.run([str(colcon), 'build', '--paths', 'src/ul_inverse'], cwd=ws,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / 'install' / 'ul_inverse'


def installed_env(prefix: Path) -> dict:
    """What sourcing the workspace sets: the package's prefix on AMENT_PREFIX_PATH (with
    the venv's, where the wheels' packages and ul_inverse_interfaces are indexed) and
    its site-packages on PYTHONPATH."""
    import sysconfig
    venv = Path(sys.prefix)
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / \
        'site-packages'
    return {'AMENT_PREFIX_PATH': os.pathsep.join([str(prefix), str(venv)]),
            'PYTHONPATH': os.pathsep.join([str(site), sysconfig.get_paths()['purelib']])}
